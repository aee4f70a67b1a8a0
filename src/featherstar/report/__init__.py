"""The reproduction report (``featherstar reproduce``), the top floor of the package.

One module per section (``feather``, ``robot``, ``swim``, ``sweep``), each with
``reproduce_section(out_dir: Path, quick: bool) -> Section``; ``run`` assembles them and is the
command. Sections may import any concept package; no concept package imports this one.
"""

from featherstar.report.section import Section

__all__ = ["Section"]
