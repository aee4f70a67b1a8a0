"""Where a model value came from: a handbook, a fit to named data files, or the user."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

#: Kinds of source a value may have.
SOURCES = ("handbook", "fitted", "measured", "user")


def sha256_file(path: str | Path) -> str:
    """64 hex digits: SHA-256 of the file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclasses.dataclass(frozen=True)
class DataRef:
    """A data file a value was fitted from: its path (as given) and the SHA-256 of its bytes."""

    path: str
    sha256: str

    @classmethod
    def of(cls, path: str | Path) -> "DataRef":
        return cls(str(path), sha256_file(path))


@dataclasses.dataclass(frozen=True)
class Provenance:
    """The source of one value.

    Attributes:
        source: one of SOURCES.
        std: one standard deviation in the value's unit, or None when unknown.
        data: the data files of a fit.
        fitted_at: ISO 8601 time of the fit (UTC), or None.
        note: free text (a handbook reference, the fit's settings).
    """

    source: str = "user"
    std: float | None = None
    data: tuple[DataRef, ...] = ()
    fitted_at: str | None = None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"source": self.source}
        if self.std is not None:
            out["std"] = float(self.std)
        if self.data:
            out["data"] = [{"path": d.path, "sha256": d.sha256} for d in self.data]
        if self.fitted_at:
            out["fitted_at"] = self.fitted_at
        if self.note:
            out["note"] = self.note
        return out
