"""MkDocs hook: one API reference page per public module of ``featherstar``, made at build time.

The pages are generated from the package tree (not written by hand), so a module that is added,
moved or removed changes the reference by itself, and mkdocstrings resolves each ``:::`` against
the source; with ``strict: true`` a module it cannot load fails the build.
"""

from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "featherstar"


def _modules() -> list[str]:
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__main__" or any(p.startswith("_") and p != "__init__" for p in parts):
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join(parts))
    return names


def on_files(files: Files, config) -> Files:
    """Add the home page and one reference page per module to the site's files."""
    modules = _modules()
    index = ["# API reference", "", "Generated from the docstrings, one page per module.", ""]
    for name in modules:
        uri = f"api/{name.replace('.', '/')}.md"
        index.append(f"- [`{name}`]({uri.removeprefix('api/')})")
        files.append(File.generated(config, uri, content=f"# `{name}`\n\n::: {name}\n"))
    files.append(File.generated(config, "api/index.md", content="\n".join(index) + "\n"))
    # The home page is the README itself, so the two never drift apart.
    files.append(File.generated(config, "index.md", content=(ROOT / "README.md").read_text(encoding="utf-8")))
    return files
