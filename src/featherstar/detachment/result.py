"""The outcome of a detachment decision."""

from __future__ import annotations

import dataclasses
from typing import Any

from featherstar.robot.configuration import Configuration


@dataclasses.dataclass(frozen=True)
class DetachmentResult:
    """Which feathers to shed, and what that gives.

    Attributes:
        before, after: configurations; shed: (layer, slot) numbers (1-based) of the feathers shed.
        objective: ``thrust`` (eq. 8) or ``controllability`` (eq. 9).
        value_before, value_after: the objective's numbers before and after.
        method: search used; n_evaluated: configurations scored; settings: the objective's options.
    """

    before: Configuration
    after: Configuration
    shed: list[tuple[int, int]]
    objective: str
    value_before: dict[str, Any]
    value_after: dict[str, Any]
    method: str
    n_evaluated: int
    settings: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        """JSON form; ``shed`` as [layer, slot] numbers (1-based)."""
        return {
            "robot": self.before.robot.name,
            "objective": self.objective,
            "attached_before": str(self.before),
            "attached_after": str(self.after),
            "shed": [list(p) for p in self.shed],
            "n_shed": len(self.shed),
            "before": self.value_before,
            "after": self.value_after,
            "method": self.method,
            "n_evaluated": self.n_evaluated,
            **self.settings,
        }
