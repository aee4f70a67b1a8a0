#!/usr/bin/env bash
# Builds the documentation site (MkDocs Material, the API reference from the docstrings, the
# getting-started notebook) strictly into build/site and serves it on http://127.0.0.1:8000.
# `bash scripts/docs.sh [--build-only]`; installs .venv from the test lock first if needed.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/mkdocs ] || bash scripts/install.sh test
export NO_MKDOCS_2_WARNING=1   # Material 9.7+ prints a notice about its successor on every build
.venv/bin/mkdocs build --strict --site-dir build/site
[ "${1:-}" = "--build-only" ] && exit 0
exec .venv/bin/mkdocs serve --strict --dev-addr 127.0.0.1:8000
