#!/usr/bin/env bash
# Installs featherstar into .venv from a committed lock file: `bash scripts/install.sh main|test`.
# main: core, plot and video (what `scripts/reproduce.sh` needs); test: every extra and the test,
# static-check and docs tools. Every package comes pinned, with its hashes, from requirements/*.lock
# (`scripts/update-lock.sh` re-resolves them); nothing is resolved here, so a new release upstream
# cannot change what a fresh machine gets.
set -euo pipefail
cd "$(dirname "$0")/.."
lock="requirements/${1:?usage: install.sh main|test}.lock"
[ -f "$lock" ] || { echo "install.sh: no lock file $lock (expected main or test)" >&2; exit 2; }
[ -x .venv/bin/python ] || python3 -m venv .venv
# --no-deps: the lock already holds the whole closure; a package missing from it fails pip check below.
.venv/bin/python -m pip install -q --disable-pip-version-check --require-hashes --no-deps -r "$lock"
.venv/bin/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
.venv/bin/python -m pip check >&2
