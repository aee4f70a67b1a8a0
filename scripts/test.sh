#!/usr/bin/env bash
# Installs everything the tests need on a fresh Debian machine (system packages for the AVR
# firmware and its simulator, then the Python package with its test extras in .venv) and runs
# the whole test suite. Run from anywhere: `bash scripts/test.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."

mapfile -t apt_packages < <(grep -vE '^\s*(#|$)' requirements/apt-packages.txt)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "installing system packages: ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

bash scripts/install.sh test   # every Python package pinned with hashes from requirements/test.lock
.venv/bin/ruff check src tests benchmarks firmware   # pyflakes and pycodestyle (settings in pyproject.toml)
.venv/bin/mypy                                        # types on src/featherstar (the package ships py.typed)
NO_MKDOCS_2_WARNING=1 .venv/bin/mkdocs build --strict --quiet --site-dir build/site   # the docs site: a broken link or reference fails
.venv/bin/featherstar warmup   # compile the kernels once, with a message (about 30 s)
exec .venv/bin/python -m pytest "$@"
