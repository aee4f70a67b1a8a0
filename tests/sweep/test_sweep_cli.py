"""``featherstar sweep`` end to end on small grids: JSON, outputs, warm reruns, suggestions."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from featherstar.cli import main
from featherstar.sweep import load_dataset


def _sweep(capsys, *args) -> dict:
    assert main(["sweep", *args, "--json", "--quiet"]) == 0
    return json.loads(capsys.readouterr().out)


def test_paper_grid_json_at_low_fidelity(tmp_path, capsys):
    out = tmp_path / "paper"
    # The paper's 384 designs, cheap: 1 cycle of a 2-element chain (the full fidelity is the benchmark's).
    first = _sweep(capsys, "--grid", "paper", "--out", str(out), "--cycles", "1", "--elements", "2", "--no-figures")
    assert (first["designs"], first["computed"], first["stored"]) == (384, 384, 0)
    best = first["best"]
    for key in ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s", "mean_thrust_N"):
        assert key in best
    ds = load_dataset(out / "sweep.nc")
    assert ds.mean_thrust.dims == ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
    assert ds.mean_thrust.shape == (8, 4, 2, 2, 3)
    assert best["mean_thrust_N"] == float(ds.mean_thrust.max())
    assert float(ds.mean_thrust.sel({k: best[k] for k in ds.mean_thrust.dims})) == best["mean_thrust_N"]
    assert len(first["controllers"]) == 12
    second = _sweep(capsys, "--grid", "paper", "--out", str(out), "--cycles", "1", "--elements", "2", "--no-figures")
    assert (second["computed"], second["stored"], second["outputs_reused"]) == (0, 384, True)
    assert second["best"] == best
    # Another fidelity is another design: nothing reused.
    third = _sweep(capsys, "--grid", "paper", "--out", str(out), "--cycles", "2", "--elements", "2", "--no-figures")
    assert third["computed"] == 384


def test_config_sweep_writes_dataset_figures_and_suggestion(tmp_path, capsys, write_toml, small_toml):
    out = tmp_path / "small"
    result = _sweep(capsys, "--config", str(write_toml(small_toml)), "--out", str(out), "--suggest", "2",
                    "--controllers", "1")
    names = sorted(p.name for p in (out / "figures").iterdir())
    assert names == ["controllers.png", "controllers.svg", "heatmap.png", "heatmap.svg", "parameters.png",
                     "parameters.svg"]
    for p in (out / "figures").iterdir():
        assert p.stat().st_size > 1000
    assert (out / "figures" / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (out / "figures" / "heatmap.svg").read_bytes()[:2000]
    s = result["suggest"]
    assert len(s["geometries"]) == 2
    assert [c["role"] for c in s["controllers"]] == ["top", "control"]
    assert len(s["designs"]) == 4
    ds = load_dataset(out / "sweep.nc")
    best_geometry = ds.mean_thrust.max("hold_s")
    assert s["geometries"][0]["best_thrust_N"] == float(best_geometry.max())
    # Text mode on the warm store prints the best design and the suggestion.
    assert main(["sweep", "--config", str(write_toml(small_toml)), "--out", str(out), "--suggest", "1", "-q"]) == 0
    text = capsys.readouterr().out
    assert "0 computed, 8 from the store" in text and "best:" in text and "(control)" in text


def test_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["sweep", "--grid", "paper", "--out", str(tmp_path), "--suggest", "0"]) == 2
    assert "--suggest" in capsys.readouterr().err
    assert main(["sweep", "--config", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_manifest_rewrites_when_outputs_are_missing(tmp_path, capsys, write_toml, small_toml):
    out = tmp_path / "o"
    config = str(write_toml(small_toml))
    _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    (out / "sweep.nc").unlink()
    again = _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    assert again["computed"] == 0 and again["outputs_reused"] is False
    assert np.isfinite(load_dataset(out / "sweep.nc").mean_thrust.values).all()


def test_bad_arguments_are_refused_before_any_simulation(tmp_path, capsys, monkeypatch):
    from featherstar.sweep import runner as runner_mod

    def forbidden(*args, **kwargs):  # pragma: no cover - reaching it is the failure
        raise AssertionError("a simulation started despite bad input")

    monkeypatch.setattr(runner_mod, "simulate_chunk", forbidden)
    for args, fragment in ((["--controllers", "0"], "--controllers: expected an integer in [1, 10000]"),
                           (["--chunk-size", "0"], "--chunk-size: expected an integer in [1, 100000]"),
                           (["--chunk-size", "1" + "0" * 20], "--chunk-size: expected an integer in [1, 100000]"),
                           (["--cycles", "0"], "--cycles: cycles must be an integer in [1, 100000]"),
                           (["--elements", "1"], "--elements: elements must be an integer in [2, 400]"),
                           (["--cycles", "100000"], "would take about"),
                           (["--scheduler", "bogus"], "--scheduler 'bogus' is not a Dask scheduler address"),
                           (["--scheduler", "tcp://127.0.0.1:9"], "nothing answers at 127.0.0.1:9")):
        out = tmp_path / "o"
        assert main(["sweep", "--grid", "paper", "--out", str(out), "--json", *args]) == 2, args
        err = capsys.readouterr().err
        assert fragment in err, (args, err)
        assert not out.exists()
    afile = tmp_path / "a_file"
    afile.write_text("x")
    assert main(["sweep", "--grid", "paper", "--out", str(afile), "--json"]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_a_changed_output_file_is_rewritten(tmp_path, capsys, write_toml, small_toml):
    out = tmp_path / "o"
    config = str(write_toml(small_toml))
    _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    good = (out / "sweep.nc").read_bytes()
    (out / "sweep.nc").write_bytes(good[: len(good) // 2])  # damaged behind the manifest's back
    again = _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    assert again["computed"] == 0 and again["outputs_reused"] is False
    np.testing.assert_array_equal(load_dataset(out / "sweep.nc").mean_thrust.values,
                                  load_dataset_bytes(good, tmp_path).mean_thrust.values)
    third = _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    assert third["outputs_reused"] is True
    # The manifest names files relative to DIR, so a run from another working directory agrees.
    manifest = json.loads((out / "manifest.json").read_text())
    assert [e["name"] for e in manifest["files"]] == ["sweep.nc"]


def load_dataset_bytes(data: bytes, folder):
    path = folder / "copy.nc"
    path.write_bytes(data)
    return load_dataset(path)


def test_damaged_store_exits_2_naming_it(tmp_path, capsys, write_toml, small_toml):
    out = tmp_path / "o"
    out.mkdir()
    (out / "store.sqlite").write_bytes(b"not a store" * 100)
    assert main(["sweep", "--config", str(write_toml(small_toml)), "--out", str(out), "--json", "-q"]) == 2
    err = capsys.readouterr().err
    assert "store.sqlite" in err and "Traceback" not in err


def test_same_designs_under_other_names_rewrite_the_outputs(tmp_path, capsys, write_toml):
    """The keys see drag models, not their names; the outputs show the names, so they are redone."""
    out = tmp_path / "o"
    text = '[grid]\ndrag = ["{0}"]\nwidth_mm = [30, 40]\n[options]\ncycles = 1\nelements = 2\n[drag.{0}]\ncn = 2.0\n'
    first = _sweep(capsys, "--config", str(write_toml(text.format("plate"), "a.toml")), "--out", str(out),
                   "--no-figures")
    second = _sweep(capsys, "--config", str(write_toml(text.format("board"), "a.toml")), "--out", str(out),
                    "--no-figures")
    assert (first["computed"], second["computed"]) == (2, 0)
    assert second["outputs_reused"] is False and second["best"]["drag"] == "board"
    assert list(load_dataset(out / "sweep.nc").drag.values) == ["board"]


def test_a_damaged_dataset_with_size_and_mtime_restored_is_rewritten(tmp_path, capsys, write_toml, small_toml):
    """Issue 15: flipped bytes with the size and modification time put back are not 'up to date'
    (the manifest's SHA-256 of the content no longer matches)."""
    import os

    out = tmp_path / "o"
    config = str(write_toml(small_toml))
    _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    path = out / "sweep.nc"
    good = path.read_bytes()
    st = path.stat()
    damaged = bytearray(good)
    damaged[len(damaged) // 2] ^= 0xFF
    path.write_bytes(bytes(damaged))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert path.stat().st_size == st.st_size and path.stat().st_mtime_ns == st.st_mtime_ns
    again = _sweep(capsys, "--config", config, "--out", str(out), "--no-figures")
    assert again["computed"] == 0 and again["outputs_reused"] is False
    # Rebuilt from the store: the same content as the first run; only the history's time stamp is new.
    (tmp_path / "good.nc").write_bytes(good)
    first, rebuilt = load_dataset(tmp_path / "good.nc"), load_dataset(path)
    for ds in (first, rebuilt):
        ds.attrs["history"] = ds.attrs["history"].split(": ", 1)[1]
    xr.testing.assert_identical(first, rebuilt)
