"""Events during a swim: shed a feather, or switch a layer on or off, at a given time."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from featherstar.errors import require_choice, require_int_at_least
from featherstar.io import read_toml
from featherstar.robot.configuration import Configuration

KINDS = ("detach", "layer_on", "layer_off")


@dataclasses.dataclass(frozen=True)
class Event:
    """One event.

    Attributes:
        time: when [s], inside (0, duration).
        kind: ``detach``, ``layer_on`` or ``layer_off``.
        layer: layer number, 1-based.
        slot: slot number in the layer, 1-based (``detach`` only; 0 for a layer switch).
    """

    time: float
    kind: str
    layer: int
    slot: int = 0

    def __post_init__(self) -> None:
        require_choice("event kind", self.kind, KINDS)
        object.__setattr__(self, "layer", require_int_at_least("event layer number", self.layer, 1))
        if self.kind == "detach":
            object.__setattr__(self, "slot", require_int_at_least("detach event slot number", self.slot, 1))
        elif self.slot != 0:
            raise ValueError(f"a {self.kind} event switches a whole layer and takes no slot, got slot {self.slot!r}")


def parse_detach(text: str) -> Event:
    """``"T:LAYER:SLOT"`` (seconds, 1-based layer and slot) -> a detach Event."""
    parts = str(text).split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        t, layer, slot = float(parts[0]), int(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"detach event must be TIME:LAYER:SLOT (e.g. 10:2:4), got {text!r}") from None
    return Event(t, "detach", layer, slot)


def parse_layer_switch(text: str, on: bool) -> Event:
    """``"T:LAYER"`` -> a layer_on / layer_off Event."""
    parts = str(text).split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        t, layer = float(parts[0]), int(parts[1])
    except ValueError:
        raise ValueError(f"layer switch must be TIME:LAYER (e.g. 5:1), got {text!r}") from None
    return Event(t, "layer_on" if on else "layer_off", layer)


def load_events(path: str | Path) -> list[Event]:
    """Events from a TOML file of ``[[event]]`` tables with ``time_s``, ``detach = [LAYER, SLOT]``
    or ``layer_on = LAYER`` / ``layer_off = LAYER`` (1-based)."""
    p = Path(path)
    data = read_toml(p, "events file")
    unknown = sorted(set(data) - {"event"})
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r} in events file {p.name}; allowed: ['event']")
    raw = data.get("event", [])
    if not isinstance(raw, list):
        raise ValueError(f"'event' in events file {p.name} must be [[event]] tables, got {raw!r}")
    if not raw:     # a file given for its events that holds none is a mistake (the wrong file?)
        raise ValueError(f"events file {str(p)!r} holds no events: expected [[event]] tables with time_s and "
                         "detach = [LAYER, SLOT], layer_on = LAYER or layer_off = LAYER")
    events = []
    for i, e in enumerate(raw):
        where = f"event {i + 1} of {p.name}"
        if not isinstance(e, dict):
            raise ValueError(f"{where} must be a table, got {e!r}")
        bad = sorted(set(e) - {"time_s", "detach", "layer_on", "layer_off"})
        if bad:
            raise ValueError(f"unknown key {bad[0]!r} in {where}")
        if "time_s" not in e:
            raise ValueError(f"missing key 'time_s' in {where}")
        time = e["time_s"]
        if isinstance(time, bool) or not isinstance(time, (int, float)):
            raise ValueError(f"time_s in {where} must be a number of seconds, got {time!r}")
        actions = [k for k in ("detach", "layer_on", "layer_off") if k in e]
        if len(actions) != 1:
            raise ValueError(f"{where} needs exactly one of detach, layer_on or layer_off, got {actions or 'none'}")
        kind = actions[0]
        value = e[kind]
        if kind == "detach":
            if (not isinstance(value, list) or len(value) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
                raise ValueError(f"detach in {where} must be [LAYER, SLOT] (1-based integers), got {value!r}")
            events.append(Event(float(time), "detach", value[0], value[1]))
        else:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{kind} in {where} must be a layer number (1-based integer), got {value!r}")
            events.append(Event(float(time), kind, value))
    return events


def validate_events(events: list[Event], config: Configuration, duration: float) -> list[Event]:
    """Sort by time and check each against the run: time inside (0, duration), layer and slot
    exist, a detached slot holds a feather at that moment. Raises ValueError naming the value."""
    robot = config.robot
    attached = list(config.attached)
    out = sorted(events, key=lambda e: e.time)
    for e in out:
        if not (0.0 < e.time < duration):
            raise ValueError(f"event time {e.time!r} s is outside the run (0, {duration}) s")
        try:
            robot.layer_position(e.layer)
            if e.kind == "detach":
                k = robot.flat_index(e.layer, e.slot)
        except ValueError as err:
            raise ValueError(f"{err} in event at {e.time} s") from None
        if e.kind == "detach":
            if not attached[k]:
                raise ValueError(f"slot {e.slot} of layer {e.layer} is already detached at {e.time} s")
            attached[k] = False
    return out
