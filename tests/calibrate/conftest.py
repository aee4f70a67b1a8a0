"""Calibration tests: their helpers (known truths) sit beside them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # for calibrate_helpers
