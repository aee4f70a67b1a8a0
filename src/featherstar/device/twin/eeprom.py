"""The board's EEPROM for the twin: the detached set and the emergency-stop latch, surviving a
reset (a reopen).

A board keeps its detached slots and its emergency-stop latch in EEPROM across resets; so does
the twin. By default a fresh
board per process: the set lives in this process's memory (one per build, as a robot and a rig
are two boards), so reopening the port keeps it, while a new run (a test, a mission run again)
starts with every slot attached instead of inheriting the last run's detachments. Kept across
processes only when asked: ``eeprom=FILE`` (or the file in ``$FEATHERSTAR_TWIN_EEPROM``) stores
it in a JSON file; ``eeprom=off`` (or the variable set to ``off``) gives a blank EEPROM at every
open and stores nothing.

The file is ``{"format": "featherstar-twin-eeprom", "version": 1, "detached": MASK,
"detached_slots": ["LAYER:SLOT", ...], "estop": BOOL}`` (``detached_slots`` is for people; the mask
is read; a file without ``estop``, from before the emergency stop, reads as not latched).
A file that is not one of these (any other JSON, not JSON at all, truncated, a directory) is
refused and never overwritten: the twin would otherwise forget a detachment and fire the slot
again, which the board never does.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from featherstar.device import limits as L
from featherstar.io import write_json_atomic

log = logging.getLogger(__name__)

FORMAT = "featherstar-twin-eeprom"
VERSION = 1
OFF = "off"
ENV = "FEATHERSTAR_TWIN_EEPROM"
#: Prefix of the in-process EEPROMs (the default), which are not files.
MEMORY = "memory:"
_MASK = (1 << (L.N_LAYERS * L.N_SLOTS)) - 1
#: The in-process EEPROMs: name -> (detached mask, emergency stop latched).
_IN_PROCESS: dict[str, tuple[int, bool]] = {}


class EepromFileError(ValueError):
    """The twin's EEPROM file cannot be used (not the twin's, unreadable, a directory)."""


def default_path(rig: bool) -> str | None:
    """The EEPROM used without ``eeprom=``: the file in ``$FEATHERSTAR_TWIN_EEPROM`` (None when it
    says ``off``), else this process's own EEPROM of the build (``memory:robot`` or ``memory:rig``)."""
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip().lower() == OFF else env
    return MEMORY + ("rig" if rig else "robot")


def slot_names(detached: int) -> list[str]:
    """``["1:2", ...]`` for a detached mask (bit (layer - 1) * N_SLOTS + slot - 1)."""
    return [f"{i // L.N_SLOTS + 1}:{i % L.N_SLOTS + 1}" for i in range(L.N_LAYERS * L.N_SLOTS) if detached >> i & 1]


def load_eeprom(path: str | None) -> tuple[int, bool]:
    """The detached mask and the emergency-stop latch stored at ``path``: (0, False) without a
    path or for a file not there yet.

    Raises:
        EepromFileError: ``path`` is a directory, cannot be read, is not the twin's EEPROM file
            (wrong content, truncated), or its folder cannot be written (a detach must be stored).
    """
    if not path:
        return 0, False
    if path.startswith(MEMORY):
        return _IN_PROCESS.get(path, (0, False))
    p = Path(path)
    hint = "give another ?eeprom=FILE, ?eeprom=off for none, or remove the file to start with every slot attached"
    if p.is_dir():
        raise EepromFileError(f"sim:// eeprom must be a file, got the directory {path!r}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise EepromFileError(f"sim:// eeprom {path!r}: its folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise EepromFileError(f"sim:// eeprom {path!r}: its folder {str(parent)!r} is not writable "
                              "(a detach is stored before the solenoid fires)")
    if not p.exists():
        return 0, False
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise EepromFileError(f"sim:// eeprom {path!r} cannot be read ({exc}); {hint}") from exc
    try:
        obj = json.loads(text)
    except ValueError as exc:
        raise EepromFileError(f"sim:// eeprom {path!r} is not a twin EEPROM file (not JSON or truncated: {exc}); "
                              f"it is left as it is; {hint}") from exc
    mask = obj.get("detached") if isinstance(obj, dict) else None
    estop = obj.get("estop", False) if isinstance(obj, dict) else None
    if (not isinstance(obj, dict) or obj.get("format") != FORMAT or obj.get("version") != VERSION
            or isinstance(mask, bool) or not isinstance(mask, int) or not 0 <= mask <= _MASK
            or not isinstance(estop, bool)):
        raise EepromFileError(f"sim:// eeprom {path!r} is not a twin EEPROM file (expected {{\"format\": "
                              f"\"{FORMAT}\", \"version\": {VERSION}, \"detached\": 0..{_MASK}, \"estop\": "
                              f"true|false}}); it is left as it is; {hint}")
    return mask, estop


def store_eeprom(path: str | None, detached: int, estop: bool) -> None:
    """Store the detached mask and the emergency-stop latch at ``path`` (nothing without a path),
    atomically."""
    if path and path.startswith(MEMORY):
        _IN_PROCESS[path] = (detached, estop)
    elif path:
        write_json_atomic(path, {"format": FORMAT, "version": VERSION, "detached": detached,
                                 "detached_slots": slot_names(detached), "estop": estop})
