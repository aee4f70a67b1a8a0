"""Configuration: which slots hold a feather.

SPEC's C in {0,1}^(n x n_s) (slot i, layer j). Written on the command line as one string of 0/1
per layer, slots in the robot's numbering order, layers separated by commas: ``111111,011111``
means layer 2 has lost slot 1. Layers may have different slot counts, so the canonical form is a
flat boolean vector over all slots, layer-major (``Robot.slot_numbers`` gives the 1-based (layer, slot) of each).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.robot.layout import Robot


@dataclasses.dataclass(frozen=True)
class Configuration:
    """Attached feathers of a robot.

    Attributes:
        robot: the robot it belongs to.
        attached: (n_slots,) bool, layer-major flat order (see ``Robot.slot_numbers``).
    """

    robot: Robot
    attached: tuple[bool, ...]

    def __post_init__(self) -> None:
        a = tuple(bool(v) for v in np.asarray(self.attached, dtype=bool).ravel())
        if len(a) != self.robot.n_slots:
            raise ValueError(f"configuration needs {self.robot.n_slots} slots for robot {self.robot.name!r}, "
                             f"got {len(a)}")
        object.__setattr__(self, "attached", a)

    @classmethod
    def full(cls, robot: Robot) -> "Configuration":
        """Every slot holds a feather."""
        return cls(robot, (True,) * robot.n_slots)

    @classmethod
    def parse(cls, robot: Robot, text: str) -> "Configuration":
        """Parse ``"111111,011111"`` (one 0/1 string per layer, comma-separated)."""
        if not isinstance(text, str):
            raise ValueError(f"configuration must be a string like '111111,011111', got {text!r}")
        parts = text.strip().split(",")
        if len(parts) != robot.n_layers:
            raise ValueError(f"configuration {text!r} has {len(parts)} layer string(s); robot {robot.name!r} "
                             f"has {robot.n_layers} layer(s) (separate layers by commas)")
        flags: list[bool] = []
        for j, (part, n) in enumerate(zip(parts, robot.slots_per_layer)):
            part = part.strip()
            bad = sorted(set(part) - {"0", "1"})
            if bad:
                raise ValueError(f"configuration {text!r}: layer {j + 1} string {part!r} has character "
                                 f"{bad[0]!r}; use only 0 (empty) and 1 (feather)")
            if len(part) != n:
                raise ValueError(f"configuration {text!r}: layer {j + 1} string {part!r} has {len(part)} "
                                 f"characters; robot {robot.name!r} has {n} slots in layer {j + 1}")
            flags.extend(c == "1" for c in part)
        return cls(robot, tuple(flags))

    def __str__(self) -> str:
        out, k = [], 0
        for n in self.robot.slots_per_layer:
            out.append("".join("1" if v else "0" for v in self.attached[k:k + n]))
            k += n
        return ",".join(out)

    @property
    def vector(self) -> np.ndarray:
        """(n_slots,) float 0/1, layer-major."""
        return np.asarray(self.attached, dtype=float)

    @property
    def matrix(self) -> np.ndarray:
        """(n, n_s) 0/1 matrix C (slot i, layer j); needs equal slot counts per layer."""
        counts = set(self.robot.slots_per_layer)
        if len(counts) != 1:
            raise ValueError(f"layers have different slot counts {self.robot.slots_per_layer}; use .vector")
        return self.vector.reshape(self.robot.n_layers, counts.pop()).T

    @property
    def n_attached(self) -> int:
        """Number of slots holding a feather."""
        return int(sum(self.attached))

    def shed(self, pairs) -> "Configuration":
        """A copy with feathers removed; ``pairs`` are (layer, slot) numbers, 1-based. Refuses empty slots."""
        a = list(self.attached)
        for layer, slot in pairs:
            k = self.robot.flat_index(layer, slot)
            if not a[k]:
                raise ValueError(f"slot {slot} of layer {layer} holds no feather in {self}")
            a[k] = False
        return Configuration(self.robot, tuple(a))

    def detached_from(self, before: "Configuration") -> list[tuple[int, int]]:
        """(layer, slot) numbers, 1-based, attached in ``before`` and not here."""
        return [p for p, b, a in zip(self.robot.slot_numbers, before.attached, self.attached) if b and not a]
