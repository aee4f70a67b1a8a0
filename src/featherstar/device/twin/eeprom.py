"""The board's EEPROM for the twin: the detached set in a JSON file, surviving a reset (a reopen).

A board keeps its detached slots in EEPROM across resets; so does the twin, by default in
``$FEATHERSTAR_TWIN_EEPROM`` or else ``$XDG_STATE_HOME/featherstar/twin-eeprom[-rig].json``
(``~/.local/state`` without XDG_STATE_HOME; one file per build, as a robot and a rig are two
boards). ``eeprom=FILE`` names another file; ``eeprom=off`` (or the variable set to ``off``)
gives a blank EEPROM at every open and stores nothing.

The file is ``{"format": "featherstar-twin-eeprom", "version": 1, "detached": MASK,
"detached_slots": ["LAYER:SLOT", ...]}`` (``detached_slots`` is for people; the mask is read).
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
_MASK = (1 << (L.N_LAYERS * L.N_SLOTS)) - 1


class EepromFileError(ValueError):
    """The twin's EEPROM file cannot be used (not the twin's, unreadable, a directory)."""


def default_path(rig: bool) -> str | None:
    """The EEPROM file used without ``eeprom=`` (None: ``off`` or no writable place, warned)."""
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip().lower() == OFF else env
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    path = Path(base) / "featherstar" / f"twin-eeprom{'-rig' if rig else ''}.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        log.warning("sim:// cannot keep its EEPROM in %s (%s): detachments last only while the port is "
                    "open; give ?eeprom=FILE to keep them", path.parent, exc)
        return None
    if not os.access(path.parent, os.W_OK):
        log.warning("sim:// cannot write its EEPROM in %s: detachments last only while the port is open; "
                    "give ?eeprom=FILE to keep them", path.parent)
        return None
    return str(path)


def slot_names(detached: int) -> list[str]:
    """``["1:2", ...]`` for a detached mask (bit (layer - 1) * N_SLOTS + slot - 1)."""
    return [f"{i // L.N_SLOTS + 1}:{i % L.N_SLOTS + 1}" for i in range(L.N_LAYERS * L.N_SLOTS) if detached >> i & 1]


def load_detached(path: str | None) -> int:
    """The detached mask stored at ``path``: 0 without a path or for a file not there yet.

    Raises:
        EepromFileError: ``path`` is a directory, cannot be read, is not the twin's EEPROM file
            (wrong content, truncated), or its folder cannot be written (a detach must be stored).
    """
    if not path:
        return 0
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
        return 0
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
    if (not isinstance(obj, dict) or obj.get("format") != FORMAT or obj.get("version") != VERSION
            or isinstance(mask, bool) or not isinstance(mask, int) or not 0 <= mask <= _MASK):
        raise EepromFileError(f"sim:// eeprom {path!r} is not a twin EEPROM file (expected {{\"format\": "
                              f"\"{FORMAT}\", \"version\": {VERSION}, \"detached\": 0..{_MASK}}}); it is left as "
                              f"it is; {hint}")
    return mask


def store_detached(path: str | None, detached: int) -> None:
    """Store the detached mask at ``path`` (nothing without a path), atomically."""
    if path:
        write_json_atomic(path, {"format": FORMAT, "version": VERSION, "detached": detached,
                                 "detached_slots": slot_names(detached)})
