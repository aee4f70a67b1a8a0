"""The ``sim://`` URL's options, each checked when the port opens (a bad one names itself).

``sim://[?rig=0|1][&seed=N][&clock=real|virtual][&speed=X][&log=PATH][&hx711=model|pattern][&width_mm=W][&length_mm=L]
[&noise_n=N][&counts_per_newton=C][&eeprom=FILE|off][&model=FILE]``; see featherstar.device.twin.
``model``: a model file (featherstar.model, loaded and checked when the port opens) for the
feather behind the rig's load cell.
"""

from __future__ import annotations

import dataclasses
import math
import urllib.parse

from featherstar.design.presets import P_STAR
from featherstar.design.quantities import RANGES
from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON

#: Fastest board clock against the wall clock: the twin runs each 20 ms servo frame and each
#: 12.5 ms HX711 conversion in Python (about 10 us each), so at 100x it spends about 13 % of a
#: core keeping up; much beyond that it falls behind and every timing it shows is wrong.
MAX_SPEED = 100.0
#: Load-cell noise [N] (1 s.d.): above 10 N the rig's 1 kg cell would be reading noise only.
MAX_NOISE_N = 10.0
TRUE, FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")
#: The board's time base: "real" follows the host's wall clock (times ``speed``), for the live
#: console and a person at the keyboard; "virtual" advances only as the host waits on the port
#: (each read moves board time to the next thing the board does, or to the read's timeout), so
#: the samples, and with them the noise drawn from ``seed``, are the same on any machine, under
#: any load, run after run.
CLOCKS = ("real", "virtual")


class SimOptionError(ValueError):
    """A ``sim://`` option with a value the twin cannot take (the message names it)."""


@dataclasses.dataclass(frozen=True)
class TwinOptions:
    """The twin's settings from its URL: feather size [m], noise [N], calibration [counts/N]."""

    rig: bool = False
    seed: int = 0
    clock: str = "real"
    speed: float = 1.0
    log: str | None = None
    hx711: str = "model"
    width: float = P_STAR.width
    length: float = P_STAR.length
    noise_n: float = 0.002
    counts_per_newton: float = DEFAULT_COUNTS_PER_NEWTON
    eeprom: str | None = None  # None: the default (twin.eeprom.default_path: this process's); "off": none
    model: str | None = None  # a model file (featherstar.model) for the rig's feather, or None: the defaults


def _number(key: str, text: str, low: float, high: float, unit: str, *, low_open: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v) or v > high or v < low or (low_open and v == low):
        span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise SimOptionError(f"sim:// option {key} must be a finite number in {span}{' ' + unit if unit else ''}, "
                             f"got {text!r}")
    return v


def parse_url(url: str) -> TwinOptions:
    """The options of a ``sim://`` URL; SimOptionError for an unknown, repeated or bad one."""
    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "sim":
        raise SimOptionError(f"expected a sim:// URL, got {url!r}")
    fields = {f.name for f in dataclasses.fields(TwinOptions)} - {"width", "length"} | {"width_mm", "length_mm"}
    raw: dict[str, str] = {}
    for key, values in urllib.parse.parse_qs(parts.query, keep_blank_values=True).items():
        if key not in fields:
            raise SimOptionError(f"unknown sim:// option {key!r}; known: {sorted(fields)}")
        if len(values) > 1:
            raise SimOptionError(f"sim:// option {key} given {len(values)} times ({', '.join(map(repr, values))})")
        raw[key] = values[0]
    opts: dict = {}
    for key, text in raw.items():
        if key == "rig":
            if text.lower() not in TRUE + FALSE:
                raise SimOptionError(f"sim:// option rig must be 0 (robot build) or 1 (rig build), got {text!r}")
            opts["rig"] = text.lower() in TRUE
        elif key == "seed":
            if not text.isdigit() or int(text) >= 2**32:
                raise SimOptionError(f"sim:// option seed must be an integer in [0, 2^32), got {text!r}")
            opts["seed"] = int(text)
        elif key == "clock":
            if text not in CLOCKS:
                raise SimOptionError(f"sim:// option clock must be one of {', '.join(CLOCKS)}, got {text!r}")
            opts["clock"] = text
        elif key == "speed":
            opts["speed"] = _number(key, text, 0.0, MAX_SPEED, "x real time", low_open=True)
        elif key in ("log", "eeprom", "model"):
            if not text.strip():
                raise SimOptionError(f"sim:// option {key} must be a file path{' or off' if key == 'eeprom' else ''}, "
                                     "got ''")
            opts[key] = text
        elif key == "hx711":
            if text not in ("model", "pattern"):
                raise SimOptionError(f"sim:// option hx711 must be 'model' or 'pattern', got {text!r}")
            opts["hx711"] = text
        elif key in ("width_mm", "length_mm"):  # the feather's own ranges (featherstar.design.quantities)
            try:
                mm = RANGES[key].check(float(text), "sim:// option")
            except ValueError as exc:
                msg = str(exc) if "must be" in str(exc) else f"sim:// option {key} must be a number [mm], got {text!r}"
                raise SimOptionError(msg) from None
            opts[key[:-3]] = mm / 1000
        elif key == "noise_n":
            opts["noise_n"] = _number(key, text, 0.0, MAX_NOISE_N, "N")
        else:  # counts_per_newton
            opts["counts_per_newton"] = _number(key, text, 0.0, math.inf, "counts/N", low_open=True)
    if opts.get("clock") == "virtual" and "speed" in opts:
        raise SimOptionError(f"sim:// option speed ({raw['speed']}) applies to clock=real only: a virtual clock "
                             "runs as fast as the host asks")
    return TwinOptions(**opts)
