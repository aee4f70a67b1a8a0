"""The board's EEPROM for the twin: the detached set in a JSON file, surviving a reset (a reopen)."""

from __future__ import annotations

import json

from featherstar.device import limits as L
from featherstar.io import write_json_atomic

_MASK = (1 << (L.N_LAYERS * L.N_SLOTS)) - 1


def load_detached(path: str | None) -> int:
    """The detached mask stored at ``path`` (0 without a file or with an unreadable one)."""
    if not path:
        return 0
    try:
        with open(path, encoding="utf-8") as f:
            return int(json.load(f)["detached"]) & _MASK
    except (OSError, ValueError, KeyError, TypeError):
        return 0


def store_detached(path: str | None, detached: int) -> None:
    """Store the detached mask at ``path`` (nothing without a path)."""
    if path:
        write_json_atomic(path, {"detached": detached})
