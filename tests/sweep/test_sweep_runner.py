"""The runner: chunked results equal direct simulation, reruns compute only what is missing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from featherstar.feather import FeatherParams, simulate
from featherstar.stroke import Stroke
from featherstar.sweep import Axis, Grid, ResultStore, build_dataset, load_dataset, run_sweep, save_dataset
from featherstar.sweep import execute as execute_mod
from featherstar.sweep.runner import iter_chunks, missing_keys

#: A batch run in lock-step lanes equals its designs run alone to round-off, not bit for bit
#: (featherstar.feather.simulate.LANES; tests/feather/test_lanes.py).
ROUND_OFF = 1e-12


def test_sweep_equals_direct_simulation(small_spec, tmp_path):
    with ResultStore(tmp_path / "store.sqlite") as store:
        run = run_sweep(small_spec, store, chunk_size=3)
        assert (run.designs, run.computed, run.stored, run.diverged) == (8, 8, 0, 0)
        ds = build_dataset(small_spec, store)
    assert ds.mean_thrust.dims == ("width_mm", "length_mm", "hold_s")
    assert ds.cycle_mean_thrust.dims == ("width_mm", "length_mm", "hold_s", "cycle")
    assert float(ds.rise_s) == 0.1 and float(ds.fall_s) == 0.5 and int(ds.elements) == 4
    # One design simulated on its own, outside the sweep: the batched, chunked, stored result must
    # be the same to the last bit (the kernel is deterministic and a batch equals one-at-a-time).
    one = simulate(FeatherParams.from_mm(30, 120, elements=4), Stroke.from_deg(0.1, 0.5, 0.5),
                   small_spec.options.simulation_options())
    got = ds.sel(width_mm=30, length_mm=120, hold_s=0.5)
    assert float(got.mean_thrust) == float(one.mean_thrust)
    np.testing.assert_array_equal(got.cycle_mean_thrust.values, one.cycle_mean_thrust.values)
    assert float(got.peak_force) == float(one.peak_force)
    assert float(got.servo_power) == float(one.mean_servo_power)
    assert bool(got.periodic) == bool(one.periodic)
    assert float(got.reach) == pytest.approx(1.0, abs=1e-9)  # no servo: the root follows exactly


def test_chunk_size_does_not_change_results(small_spec, tmp_path):
    out = []
    for size in (1, 8):
        with ResultStore(tmp_path / f"s{size}.sqlite") as store:
            run_sweep(small_spec, store, chunk_size=size)
            out.append(build_dataset(small_spec, store))
    np.testing.assert_allclose(out[0].cycle_mean_thrust.values, out[1].cycle_mean_thrust.values, rtol=ROUND_OFF, atol=0)


def test_rerun_and_grown_grid_compute_only_missing(small_spec, tmp_path):
    with ResultStore(tmp_path / "store.sqlite") as store:
        assert run_sweep(small_spec, store).computed == 8
        assert run_sweep(small_spec, store).computed == 0
        axes = small_spec.grid.axes[:2] + (Axis("hold_s", (0.0, 0.5, 1.0)),)
        grown = dataclasses.replace(small_spec, grid=Grid(axes))
        run = run_sweep(grown, store)
        assert (run.computed, run.stored) == (4, 8)
        assert len(store) == 12


def test_chunks_are_bounded_balanced_and_cover_the_missing(small_spec, tmp_path):
    with ResultStore(tmp_path / "store.sqlite") as store:
        missing = missing_keys(small_spec, store)
        expected = sorted(missing)
        chunks = list(iter_chunks(small_spec, missing, chunk_size=3, window=1))
    assert [len(c) for c, _ in chunks] == [3, 3, 2]
    assert sorted(t.key for c, _ in chunks for t in c) == expected
    assert not missing, "iter_chunks consumes the missing set"


def test_chunks_share_the_cost_equally_near_their_budget(small_spec, tmp_path):
    from featherstar.feather.plan import plan_design

    with ResultStore(tmp_path / "store.sqlite") as store:
        missing = missing_keys(small_spec, store)

    def chunks(**kw):
        got = [c for c, _ in iter_chunks(small_spec, dict(missing), **kw)]
        assert sorted(t.key for c in got for t in c) == sorted(missing)  # every design, once
        return got

    whole = chunks(chunk_size=100)
    assert [len(c) for c in whole] == [8]  # the default budget takes the small grid whole
    opts = next(iter_chunks(small_spec, dict(missing), 100))[1]
    cost = {t.key: plan_design(t.feather, t.stroke, opts).sweep_cost for t in whole[0]}
    total, dearest = sum(cost.values()), max(cost.values())
    for parts in (2, 3, 4):
        got = chunks(chunk_size=100, chunk_cost=total / parts * 1.0001, min_designs=1)
        assert len(got) == parts
        for c in got:  # each within one design of an equal share
            assert abs(sum(cost[t.key] for t in c) - total / parts) <= dearest
        # sorted by cost: no design of a chunk is dearer than the next chunk's cheapest
        for a, b in zip(got, got[1:]):
            assert max(cost[t.key] for t in a) <= min(cost[t.key] for t in b)
    tiny = chunks(chunk_size=100, chunk_cost=1.0, min_designs=1)  # a budget below every design
    assert len(tiny) >= 4
    for c in tiny:  # eight equal shares, as near as whole designs allow
        assert len(c) == 1 or abs(sum(cost[t.key] for t in c) - total / 8) <= dearest
    floor = chunks(chunk_size=100, chunk_cost=1.0, min_designs=3)
    assert len(floor) == 2 and min(len(c) for c in floor) >= 3  # 8 designs hold two chunks of 3 at least
    assert max(len(c) for c in chunks(chunk_size=3, chunk_cost=1e18, min_designs=5)) <= 3  # the size wins


def test_progress_reports_every_stored_chunk(small_spec, tmp_path):
    calls = []
    with ResultStore(tmp_path / "store.sqlite") as store:
        run_sweep(small_spec, store, chunk_size=3, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(0, 8), (3, 8), (6, 8), (8, 8)]


def test_diverged_design_is_stored_and_not_retried(small_spec, tmp_path, monkeypatch):
    from featherstar.errors import SimulationDiverged

    real = execute_mod._rows

    def flaky(tasks, options):
        if any(t.params["width_mm"] == 40.0 and t.params["length_mm"] == 80.0 for t in tasks):
            raise SimulationDiverged("test divergence")
        return real(tasks, options)

    monkeypatch.setattr(execute_mod, "_rows", flaky)
    with ResultStore(tmp_path / "store.sqlite") as store:
        run = run_sweep(small_spec, store, chunk_size=4)
        assert (run.computed, run.diverged) == (8, 2)
        assert run_sweep(small_spec, store).computed == 0
        ds = build_dataset(small_spec, store)
    assert bool(ds.diverged.sel(width_mm=40, length_mm=80).all())
    assert math.isnan(float(ds.mean_thrust.sel(width_mm=40, length_mm=80, hold_s=0)))
    assert int(ds.diverged.sum()) == 2 and np.isfinite(ds.mean_thrust.sel(width_mm=30)).all()


def test_dataset_round_trip_netcdf(small_spec, tmp_path):
    with ResultStore(tmp_path / "store.sqlite") as store:
        run_sweep(small_spec, store)
        ds = build_dataset(small_spec, store)
    path = save_dataset(ds, tmp_path / "out" / "sweep.nc")
    back = load_dataset(path)
    assert back.periodic.dtype == bool
    np.testing.assert_array_equal(back.mean_thrust.values, ds.mean_thrust.values)
    assert back.attrs["model_version"] == ds.attrs["model_version"]
    assert [p.name for p in path.parent.iterdir()] == ["sweep.nc"], "no temporary file left behind"


def test_dataset_needs_every_design(small_spec, tmp_path):
    with ResultStore(tmp_path / "store.sqlite") as store, pytest.raises(ValueError, match="not in the store"):
        build_dataset(small_spec, store)


def test_drag_models_and_elements_as_dimensions(write_toml, tmp_path):
    from featherstar.hydro import ConstantDrag
    from featherstar.sweep import load_config

    spec = load_config(write_toml("""
        [grid]
        drag = ["flat_plate", "plate2", "plate2_again"]
        elements = [4, 5]
        [options]
        cycles = 2
        [drag.plate2]
        cn = 2.0
        [drag.plate2_again]
        cn = 2.0
    """))
    with ResultStore(tmp_path / "store.sqlite") as store:
        run = run_sweep(spec, store, chunk_size=8)
        # Two names for one drag model are one simulation each: the keys are equal.
        assert (run.computed, run.stored) == (4, 0) and len(store) == 4
        ds = build_dataset(spec, store)
    assert ds.mean_thrust.dims == ("drag", "elements")
    np.testing.assert_array_equal(ds.mean_thrust.sel(drag="plate2").values,
                                  ds.mean_thrust.sel(drag="plate2_again").values)
    assert not np.array_equal(ds.mean_thrust.sel(drag="plate2").values, ds.mean_thrust.sel(drag="flat_plate").values)
    one = simulate(FeatherParams.from_mm(40, 120, elements=5), Stroke.from_deg(0.1, 0.5, 0.0),
                   spec.options.simulation_options("plate2"))
    assert float(ds.mean_thrust.sel(drag="plate2", elements=5)) == float(one.mean_thrust)
    assert spec.options.drag_model("plate2") == ConstantDrag(2.0, 0.0)
    back = load_dataset(save_dataset(ds, tmp_path / "d.nc"))
    assert list(back.drag.values) == ["flat_plate", "plate2", "plate2_again"]


def test_failed_dataset_write_keeps_the_old_file(small_spec, tmp_path, monkeypatch):
    """A write that dies half way (here: an exception after half a file) leaves the previous
    dataset whole and no temporary file behind (atomic: temp file, fsync, rename)."""
    import xarray as xr

    with ResultStore(tmp_path / "store.sqlite") as store:
        run_sweep(small_spec, store)
        ds = build_dataset(small_spec, store)
    folder = tmp_path / "out"
    path = save_dataset(ds, folder / "sweep.nc")
    before = path.read_bytes()

    def dies_half_way(self, target, **kwargs):
        with open(target, "wb") as f:
            f.write(before[: len(before) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(ds * 2, path)
    assert path.read_bytes() == before
    assert [p.name for p in folder.iterdir()] == ["sweep.nc"]


def test_a_diverged_chunk_is_rerun_in_halves_down_to_the_culprit(small_spec, monkeypatch):
    from featherstar.errors import SimulationDiverged
    from featherstar.sweep.runner import iter_tasks

    tasks = [t for t, _ in iter_tasks(small_spec)]
    opts = small_spec.options.simulation_options()
    culprit = tasks[5].key
    batches = []

    def fake(chunk, options):  # stands in for the kernel: one row per design, or the batch diverges
        batches.append(len(chunk))
        if any(t.key == culprit for t in chunk):
            raise SimulationDiverged("test divergence")
        return [execute_mod._diverged(t, options.cycles) | {"status": "ok"} for t in chunk]

    monkeypatch.setattr(execute_mod, "_rows", fake)
    rows = execute_mod.simulate_chunk(tasks, opts)
    assert [r["key"] for r in rows] == [t.key for t in tasks]  # every design, in order
    assert [r["status"] for r in rows] == ["diverged" if t.key == culprit else "ok" for t in tasks]
    assert batches == [8, 4, 4, 2, 1, 1, 2]  # halves, depth first: 7 batches, not 1 + 8 one design each
