#!/usr/bin/env bash
# Installs featherstar in .venv and runs the main job on embedded defaults, writing the report
# to ./report (or the folder given as the first argument). `bash scripts/reproduce.sh [DIR]`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh main   # core, plot, video pinned from requirements/main.lock (figures; the tracking section renders a video)
.venv/bin/featherstar warmup   # compile the kernels once, with a message (about 30 s)
exec .venv/bin/featherstar reproduce --out "${1:-report}"
