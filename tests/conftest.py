"""Suite-wide settings: the sim:// twin keeps no EEPROM file between tests (each open is a board
with every slot attached), unless a test names a file with ?eeprom= or sets the variable itself."""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # for processes (helpers of several folders' tests)

os.environ["FEATHERSTAR_TWIN_EEPROM"] = "off"
