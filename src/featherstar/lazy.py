"""Lazy public names of a package: each submodule is imported on first use of one of its names.

A package's ``__init__`` that imports every submodule makes ``import featherstar.X.cli`` (and so
``featherstar --help``) pay for numba, scipy and xarray. Instead it calls

    lazy_package(__name__, {"featherstar.feather.simulate": ("simulate", "MODEL_VERSION"), ...})

and ``featherstar.feather.simulate`` is imported when ``featherstar.feather.simulate`` (the name) or
``from featherstar.feather import simulate`` is first asked for (PEP 562, a module subclass as the
Python reference's "Customizing module attribute access" shows). Static analysers see the same
names through an ``if TYPE_CHECKING:`` block of plain imports beside the call.

Where a public name equals a submodule's name (``featherstar.rig.measure``, the function, in the
module ``featherstar/rig/measure.py``), the eager ``__init__`` rebound the package attribute to
the function after the import system had bound it to the module; the lazy package never binds
such a submodule over the name, so the name keeps its old meaning (the module stays in sys.modules).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Iterable, Mapping


class _LazyPackage(types.ModuleType):
    """A package module whose exported names resolve on first access (see the module docstring)."""

    _lazy_exports: dict[str, str]

    def __getattr__(self, name: str):
        exports = self.__dict__.get("_lazy_exports", {})
        if name not in exports:
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(exports[name]), name)
        types.ModuleType.__setattr__(self, name, value)
        return value

    def __setattr__(self, name: str, value) -> None:
        exports = self.__dict__.get("_lazy_exports", {})
        if name in exports and isinstance(value, types.ModuleType) and value.__name__ == f"{self.__name__}.{name}":
            # The import system binding the submodule ``name`` over an exported name: leave the
            # name to __getattr__, which resolves the export (as the eager __init__ did).
            return
        types.ModuleType.__setattr__(self, name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(self.__dict__) | set(self.__dict__.get("_lazy_exports", {})))


def lazy_package(package: str, exports: Mapping[str, Iterable[str]]) -> None:
    """Make the public names of ``package`` (already in sys.modules) lazy.

    exports: module name -> the names it defines that the package exports. Raises ValueError if
    a name is given for two modules.
    """
    table: dict[str, str] = {}
    for module, names in exports.items():
        for name in names:
            if name in table:
                raise ValueError(f"{package}: {name!r} exported from both {table[name]} and {module}")
            table[name] = module
    mod = sys.modules[package]
    mod.__dict__["_lazy_exports"] = table
    mod.__class__ = _LazyPackage
