"""The Dask path against a real LocalCluster (scheduler and two worker processes on loopback)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from featherstar.cli import main
from featherstar.sweep import ResultStore, build_dataset, load_config, load_dataset, run_sweep
from featherstar.sweep import runner as runner_mod

#: A batch run in lock-step lanes equals its designs run alone to round-off, not bit for bit
#: (featherstar.feather.simulate.LANES; tests/feather/test_lanes.py).
ROUND_OFF = 1e-12

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as c:
        yield c


def _forbidden(*args, **kwargs):  # pragma: no cover - reaching it is the failure
    raise AssertionError("the --scheduler run simulated in the client process, not on the cluster")


def test_dask_results_equal_the_local_run(cluster, small_toml, write_toml, tmp_path, capsys, monkeypatch):
    config = write_toml(small_toml)
    out = tmp_path / "dask"
    with monkeypatch.context() as m:
        # The client may not simulate: every design must come back from the worker processes.
        m.setattr(runner_mod, "simulate_chunk", _forbidden)
        code = main(["sweep", "--config", str(config), "--out", str(out), "--scheduler",
                     cluster.scheduler_address, "--chunk-size", "2", "--no-figures", "--json", "--quiet"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["designs"], result["computed"]) == (8, 8)
    spec = load_config(config)
    with ResultStore(tmp_path / "local.sqlite") as store:
        run_sweep(spec, store, chunk_size=8)
        local = build_dataset(spec, store)
    remote = load_dataset(out / "sweep.nc")
    for name in ("cycle_mean_thrust", "mean_thrust", "peak_force", "peak_thrust", "servo_power", "peak_torque",
                 "reach", "periodic"):
        if name == "periodic":
            np.testing.assert_array_equal(remote[name].values, local[name].values, err_msg=name)
        else:
            np.testing.assert_allclose(remote[name].values, local[name].values, rtol=ROUND_OFF, atol=0, err_msg=name)
    # Rerun against the cluster: everything comes from the store, nothing is submitted.
    assert main(["sweep", "--config", str(config), "--out", str(out), "--scheduler", cluster.scheduler_address,
                 "--no-figures", "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["computed"] == 0


def test_unreachable_scheduler_is_bad_input(small_spec, tmp_path):
    with (ResultStore(tmp_path / "store.sqlite") as store,
          pytest.raises(ValueError, match="nothing answers at 127.0.0.1:9 within 1 s")):
        # A closed port on loopback: refused at once.
        from featherstar.sweep.distributed import run_distributed
        from featherstar.sweep.runner import iter_chunks, missing_keys

        run_distributed(iter_chunks(small_spec, missing_keys(small_spec, store), 4), "tcp://127.0.0.1:9",
                        lambda rows: None, timeout=1)


def test_no_chunk_stays_in_the_cluster_after_it_ran(cluster, small_spec, tmp_path):
    # Dask keeps the last 1000 messages of every stream (distributed.admin.low-level-log-length):
    # a chunk sent inside its compute-task message stayed in the scheduler's log after it ran, about
    # 1.5 kB per design, so the memory grew with the number of designs (bench_sweep_scale.py: 2.2 kB
    # per design from 10^3 to 10^4). Scattered, the messages name the chunk's key only. The
    # LocalCluster's scheduler lives in this process, so its objects are visible to gc here.
    import gc

    from featherstar.sweep.distributed import run_distributed
    from featherstar.sweep.execute import Task
    from featherstar.sweep.runner import grid_keys, iter_chunks, missing_keys

    keys = set(grid_keys(small_spec))
    with ResultStore(tmp_path / "store.sqlite") as store:
        run_distributed(iter_chunks(small_spec, missing_keys(small_spec, store), 2), cluster.scheduler_address,
                        store.put_many)
        assert len(store) == len(keys)
    gc.collect()
    alive = [o for o in gc.get_objects() if isinstance(o, Task) and o.key in keys]
    assert alive == [], f"{len(alive)} designs of finished chunks still held"


def test_a_chunk_whose_data_is_lost_is_sent_again(cluster, small_spec, tmp_path, monkeypatch, caplog):
    # Scattered data cannot be recomputed: when it is gone (here released before its task is
    # submitted, as when the worker holding it dies), the chunk's future is cancelled and the
    # chunk is sent again inside its task. Every design still reaches the store.
    from featherstar.sweep.distributed import run_distributed
    from featherstar.sweep.runner import iter_chunks, missing_keys

    real = distributed.Client.scatter
    lost = []

    def scatter(self, data, **kwargs):
        futures = real(self, data, **kwargs)
        if not lost:
            lost.append(futures)
            self.cancel(futures, force=True)
        return futures

    monkeypatch.setattr(distributed.Client, "scatter", scatter)
    with ResultStore(tmp_path / "store.sqlite") as store:
        run_distributed(iter_chunks(small_spec, missing_keys(small_spec, store), 2), cluster.scheduler_address,
                        store.put_many)
        assert len(store) == small_spec.grid.size and missing_keys(small_spec, store) == {}
    assert lost and "lost its data" in caplog.text
