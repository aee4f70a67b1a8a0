"""One part of the reproduction report."""

from __future__ import annotations

import dataclasses
from typing import Any


@dataclasses.dataclass
class Section:
    """One part of the report: a title, markdown text and the numbers behind it."""

    title: str
    markdown: str
    data: dict[str, Any]
