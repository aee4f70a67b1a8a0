#!/usr/bin/env bash
# The one deliberate step that moves dependencies: re-resolves both lock files to the newest
# versions that pyproject.toml's ranges allow (uv pip compile, with hashes, for this machine's
# Python 3.11 on Linux), prints what moved, reinstalls .venv from the new test lock and runs the
# whole suite (static checks included). Commit requirements/*.lock only if it passes.
# `bash scripts/update-lock.sh [--no-test]`.
set -euo pipefail
cd "$(dirname "$0")/.."
tools=.venv-lock
[ -x "$tools/bin/uv" ] || { python3 -m venv "$tools" && "$tools/bin/python" -m pip install -q uv; }
"$tools/bin/python" -m pip install -q --upgrade uv
uv="$tools/bin/uv"
old=$(mktemp); cat requirements/test.lock > "$old" 2>/dev/null || true
common=(--generate-hashes --python-version 3.11 --python-platform x86_64-manylinux_2_28 --no-header --quiet)
"$uv" pip compile pyproject.toml requirements/build.in --extra test --upgrade "${common[@]}" -o requirements/test.lock
# main.lock is test.lock's subset (same versions), so both scripts share one set of builds and numba caches.
"$uv" pip compile pyproject.toml requirements/build.in --extra plot --extra video -c requirements/test.lock \
  "${common[@]}" -o requirements/main.lock
echo "versions moved (old -> new):" >&2
diff <(grep -E '^[A-Za-z0-9_.-]+==' "$old" | cut -d' ' -f1 | sort) \
     <(grep -E '^[A-Za-z0-9_.-]+==' requirements/test.lock | cut -d' ' -f1 | sort) | grep -E '^[<>]' >&2 || echo "  none" >&2
rm -f "$old"
[ "${1:-}" = "--no-test" ] && exit 0
rm -rf .venv
exec bash scripts/test.sh
