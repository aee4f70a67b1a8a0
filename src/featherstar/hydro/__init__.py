"""Fluid media and the hydrodynamic drag-coefficient models of a feather element."""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.hydro.drag import ConstantDrag, DragModel, FlatPlateDrag, TableDrag, default_drag
    from featherstar.hydro.medium import AIR, MEDIA, VACUUM, WATER, Medium, medium_by_name

lazy_package(__name__, {
    "featherstar.hydro.drag": ("ConstantDrag", "DragModel", "FlatPlateDrag", "TableDrag", "default_drag"),
    "featherstar.hydro.medium": ("AIR", "MEDIA", "VACUUM", "WATER", "Medium", "medium_by_name"),
})

__all__ = [
    "AIR", "MEDIA", "VACUUM", "WATER", "Medium", "medium_by_name",
    "ConstantDrag", "DragModel", "FlatPlateDrag", "TableDrag", "default_drag",
]
