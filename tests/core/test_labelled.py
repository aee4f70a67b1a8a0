"""consistent_dataset builds what xarray's constructor builds, and refuses what it would refuse."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from featherstar import labelled
from featherstar.labelled import consistent_dataset


def _parts(designs: int = 3, samples: int = 5) -> tuple[dict, dict, dict]:
    rng = np.random.default_rng(1)
    data_vars = {
        "force": (("design", "sample", "axis"), rng.normal(size=(designs, samples, 2)), {"units": "N"}),
        "mean": (("design",), rng.normal(size=designs), {"units": "N"}),
        "ok": (("design",), rng.normal(size=designs) > 0, {"units": "1"}),
        "steps": (("design",), np.arange(designs, dtype=np.int64), {"units": "1"}),
        "method": (("design",), np.array(["rk4"] * designs), {"units": "1"}),
        "scalar": ((), 2.5, {"units": "s"}),
    }
    coords = {
        "design": ("design", np.arange(designs), {"units": "1"}),
        "sample": ("sample", np.arange(samples), {"units": "1"}),
        "phase": ("sample", np.arange(samples) / 4.0, {"units": "1"}),
        "time": (("design", "sample"), rng.uniform(size=(designs, samples)), {"units": "s"}),
        "axis": ("axis", ["x", "z"], {"units": "1"}),
        "width": (("design",), [0.01 * (i + 1) for i in range(designs)], {"units": "m"}),
    }
    return data_vars, coords, {"model_version": "test", "cycles": 3}


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    xr.testing.assert_identical(a, b)
    assert list(a.variables) == list(b.variables)
    assert list(a.coords) == list(b.coords)
    assert dict(a.sizes) == dict(b.sizes) and list(a.sizes) == list(b.sizes)
    assert {k: v.dtype for k, v in a.variables.items()} == {k: v.dtype for k, v in b.variables.items()}
    assert list(a.xindexes) == list(b.xindexes)
    for name in a.xindexes:
        assert a.xindexes[name].equals(b.xindexes[name])


def test_equals_the_constructor():
    assert labelled._DIRECT is not None  # the lock file's xarray has its direct constructor: the fast path runs
    data_vars, coords, attrs = _parts()
    _same(consistent_dataset(data_vars, coords, attrs), xr.Dataset(data_vars, coords, attrs))


def test_equals_the_constructor_after_selection_and_a_new_index():
    data_vars, coords, attrs = _parts()
    ours, theirs = consistent_dataset(data_vars, coords, attrs), xr.Dataset(data_vars, coords, attrs)
    _same(ours.set_xindex("phase"), theirs.set_xindex("phase"))
    _same(ours.isel(design=1), theirs.isel(design=1))
    _same(ours.sel(axis="z"), theirs.sel(axis="z"))


def test_a_dimension_of_two_sizes_is_refused_naming_the_variable():
    data_vars, coords, attrs = _parts()
    data_vars["mean"] = (("design",), np.zeros(4), {"units": "N"})
    with pytest.raises(ValueError, match=r"'mean'.*'design' of size 4, elsewhere 3"):
        consistent_dataset(data_vars, coords, attrs)
    with pytest.raises(ValueError):  # the constructor refuses it too
        xr.Dataset(data_vars, coords, attrs)


def test_values_of_the_wrong_rank_are_refused():
    data_vars, coords, attrs = _parts()
    data_vars["mean"] = (("design", "sample"), np.zeros(3), {"units": "N"})
    with pytest.raises(ValueError, match=r"'mean'.*shape \(3,\)"):
        consistent_dataset(data_vars, coords, attrs)


def test_the_values_are_not_copied():
    data_vars, coords, attrs = _parts()
    ds = consistent_dataset(data_vars, coords, attrs)
    assert np.shares_memory(ds.force.values, data_vars["force"][1])


def test_without_the_direct_constructor_the_public_one_builds_it(monkeypatch):
    data_vars, coords, attrs = _parts()
    monkeypatch.setattr(labelled, "_DIRECT", None)
    _same(consistent_dataset(data_vars, coords, attrs), xr.Dataset(data_vars, coords, attrs))


def test_what_the_constructor_would_treat_otherwise_is_refused():
    data_vars, coords, attrs = _parts()
    with pytest.raises(ValueError, match=r"both data variables and coordinates: \['width'\]"):
        consistent_dataset({**data_vars, "width": coords["width"]}, coords, attrs)
    with pytest.raises(ValueError, match=r"'sample' is named as its dimension"):
        consistent_dataset({**data_vars, "sample": coords["sample"]}, {k: v for k, v in coords.items()
                                                                        if k != "sample"}, attrs)
