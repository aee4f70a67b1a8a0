"""An xarray Dataset from labelled arrays the caller made consistent, without xarray's merge.

``simulate`` returns one Dataset per call, built from about 45 ``(dims, values, attrs)`` triples
that it made itself: their dimensions agree and nothing needs aligning. xarray's constructor
merges and checks them all the same, 1.3 ms of p*'s 10.7 ms. :func:`consistent_dataset` builds
the same Dataset (``identical``, with the same dtypes, variable order, dimension order and
indexes: ``tests/core/test_labelled.py``) in about a third of that: it checks the dimension sizes
itself, makes a pandas index for each dimension coordinate as the constructor does, and hands
the variables to xarray's internal constructor ``Dataset._construct_direct``. Where that is
missing (another xarray than the lock file's), it falls back to the public constructor.

The ground floor (beside ``io`` and ``netcdf``): it imports nothing of featherstar's.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

#: xarray's internal constructor from checked variables; None in an xarray without it.
_DIRECT = getattr(xr.Dataset, "_construct_direct", None)

#: One variable: (dims, values, attrs), as xarray's constructor takes it.
Triple = tuple[str | Sequence[str], Any, Mapping[str, Any]]


def consistent_dataset(data_vars: Mapping[str, Triple], coords: Mapping[str, Triple],
                       attrs: Mapping[str, Any]) -> xr.Dataset:
    """``xr.Dataset(data_vars, coords, attrs)`` for triples whose sizes agree, built directly.

    A coordinate named as its only dimension gets a pandas index (a dimension coordinate), as
    the constructor gives it. Values are taken as NumPy arrays (``np.asarray``; strings as
    ``<U``), not copied.

    Raises:
        ValueError: a dimension has two sizes (naming the variable), a variable's values have
            another number of dimensions than its dims name, a name is both a data variable and a
            coordinate, or a data variable is named as its dimension.
    """
    both = set(data_vars) & set(coords)
    if both:
        raise ValueError(f"names given as both data variables and coordinates: {sorted(both)}")
    construct = _DIRECT
    if construct is None:
        return xr.Dataset(data_vars, coords, dict(attrs))
    sizes: dict[Hashable, int] = {}
    variables: dict[Hashable, xr.Variable] = {}
    indexes: dict[Hashable, xr.indexes.Index] = {}
    # The constructor's order: the data variables, then the coordinates.
    for name, (dims, values, var_attrs) in [*data_vars.items(), *coords.items()]:
        dims = (dims,) if isinstance(dims, str) else tuple(dims)
        values = np.asarray(values)
        if values.ndim != len(dims):
            raise ValueError(f"variable {name!r}: values of shape {values.shape} for the dims {dims}")
        for dim, size in zip(dims, values.shape):
            if sizes.setdefault(dim, size) != size:
                raise ValueError(f"variable {name!r}: dimension {dim!r} of size {size}, elsewhere {sizes[dim]}")
        if name in data_vars and dims == (name,):  # the constructor would make it a coordinate
            raise ValueError(f"data variable {name!r} is named as its dimension: give it as a coordinate")
        variable = xr.Variable(dims, values, dict(var_attrs), fastpath=True)
        if name in coords and dims == (name,):
            index = xr.indexes.PandasIndex.from_variables({name: variable}, options={})
            indexes[name] = index
            variable = index.create_variables({name: variable})[name]
        variables[name] = variable
    return construct(variables, set(coords), sizes, dict(attrs), indexes)
