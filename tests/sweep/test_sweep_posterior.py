"""Design under uncertainty: ``featherstar sweep --model-file F`` with a posterior in F.

Truths: (1) equal draws give exactly the plain sweep at that value (std 0, P(best) 1 on its best);
(2) P(best) and ranks on hand-built thrusts with ties and NaN; (3) on a grid whose best design
changes with the modulus, P(best) equals the count of draws in which two plain sweeps, run
separately, put each design first; (4) a killed run resumes without resimulating; (5) bad input
is refused with exit 2 before anything is simulated.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from featherstar.cli import main
from featherstar.model.modelfile import load_model, model_from_dict
from featherstar.sweep import Axis, Grid, ResultStore, SweepOptions, SweepSpec, build_dataset, load_dataset, run_sweep
from featherstar.sweep.analysis import best_design, design_view
from featherstar.sweep.posterior import (build_posterior_dataset, p_best, ranks, run_posterior_sweep, select_draws,
                                         uncertain_ranking)

#: A batch run in lock-step lanes equals its designs run alone to round-off, not bit for bit
#: (featherstar.feather.simulate.LANES; tests/feather/test_lanes.py).
ROUND_OFF = 1e-12

#: 4 designs whose best changes between E = 1.2 GPa (40 x 120 mm) and 1.3 GPa (40 x 100 mm) at
#: 2 cycles of a 4-element chain (measured when the test was written; the test checks it holds).
GRID = Grid(axes=(Axis("width_mm", (30.0, 40.0)), Axis("length_mm", (100.0, 120.0))))
GRID_TOML = """
[grid]
width_mm = [30, 40]
length_mm = [100, 120]
[options]
cycles = 2
elements = 4
"""


def _model(samples, names=("modulus_gpa",)):
    return model_from_dict({"posterior": {"names": list(names), "samples": [list(r) for r in samples]}})


def _spec(model) -> SweepSpec:
    return SweepSpec(GRID, SweepOptions(cycles=2, elements=4, model=model), name="posterior-test")


def _plain(tmp_path: Path, modulus_gpa: float, name: str):
    """The plain sweep (no posterior) with the modulus set by a model file, in its own store."""
    spec = _spec(model_from_dict({"feather": {"modulus_gpa": modulus_gpa}}))
    with ResultStore(tmp_path / f"{name}.sqlite") as store:
        run = run_sweep(spec, store)
        return build_dataset(spec, store, run.keys)


def _posterior(tmp_path: Path, samples, name: str = "posterior", **kw):
    with ResultStore(tmp_path / f"{name}.sqlite") as store:
        prun = run_posterior_sweep(_spec(_model(samples)), store, **kw)
        return prun, build_posterior_dataset(prun, store)


def _model_file(path: Path, samples, names=("modulus_gpa",)) -> Path:
    rows = ", ".join("[" + ", ".join(repr(float(v)) for v in r) + "]" for r in samples)
    path.write_text(f'schema = "featherstar-model-1"\n[posterior]\nnames = {json.dumps(list(names))}\n'
                    f"samples = [{rows}]\n", encoding="utf-8")
    return path


# (1) ----------------------------------------------------------------------------------------------

def test_equal_draws_are_exactly_the_plain_sweep(tmp_path):
    prun, ds = _posterior(tmp_path, [[1.4], [1.4], [1.4], [1.4]])
    plain = _plain(tmp_path, 1.4, "plain")
    assert prun.draws == 4 and ds.sizes["draw"] == 4
    # The four draws are one design each (equal FeatherParams, equal keys): 4 simulations, not 16.
    assert prun.run.computed == 4
    np.testing.assert_array_equal(ds.thrust_mean.values, plain.mean_thrust.values)
    np.testing.assert_array_equal(ds.thrust_std.values, 0.0)
    expected = np.zeros(plain.mean_thrust.shape)
    expected[np.unravel_index(int(np.nanargmax(plain.mean_thrust.values)), expected.shape)] = 1.0
    np.testing.assert_array_equal(ds.p_best.values, expected)
    # Every reading of the Dataset (best design, the posterior-mean view) agrees with the plain sweep.
    assert best_design(ds)["mean_thrust_N"] == best_design(plain)["mean_thrust_N"]
    np.testing.assert_array_equal(design_view(ds).cycle_mean_thrust.values, plain.cycle_mean_thrust.values)
    np.testing.assert_array_equal(ds.modulus_gpa.values, [1.4] * 4)
    summary = uncertain_ranking(ds)
    assert summary["robust"] and summary["best_of_mean"]["p_best"] == 1.0 and summary["expected_regret_N"] == 0.0
    assert summary["credible_set_90"] == 1 and len(summary["most_likely_best"]) == 1
    # 95 % Wilson interval of 4 agreeing draws: lower end 0.510 (by hand: z = 1.96, (1 + z^2/8 -
    # z sqrt(z^2/64)) / (1 + z^2/4)); 3 agreeing draws (0.438) are too few to call a ranking robust.
    assert summary["p_best_interval"][0] == pytest.approx(0.5101, abs=1e-4)
    three = uncertain_ranking(ds.isel(draw=slice(0, 3)).assign(p_best=ds.p_best))
    assert three["p_best_interval"][0] == pytest.approx(0.4385, abs=1e-4) and not three["robust"]


# (2) ----------------------------------------------------------------------------------------------

def test_p_best_and_ranks_on_hand_built_thrusts():
    nan = np.nan
    thrust = np.array([[1.0, 3.0, 2.0],    # design 2 best
                       [3.0, 3.0, 1.0],    # designs 1 and 2 tie: half each
                       [nan, 0.0, 5.0],    # design 3 best; design 1 diverged
                       [nan, nan, nan]])   # every design diverged: nobody scores
    # Hand count: design 1: 0.5 / 4; design 2: 1.5 / 4; design 3: 1 / 4 (binary fractions: exact).
    np.testing.assert_array_equal(p_best(thrust), [0.125, 0.375, 0.25])
    np.testing.assert_array_equal(ranks(thrust), [[3, 1, 2], [1.5, 1.5, 3], [nan, 2, 1], [nan, nan, nan]])
    # Three designs tied in one draw share it in thirds; a single draw is a 0/1 answer.
    np.testing.assert_allclose(p_best(np.array([[2.0, 2.0, 2.0]])), [1 / 3] * 3, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(p_best(np.array([[0.5, -1.0]])), [1.0, 0.0])
    for bad in (np.zeros(3), np.zeros((0, 3)), np.zeros((2, 0))):
        with pytest.raises(ValueError, match="draws, designs"):
            p_best(bad)


def test_select_draws_spreads_a_seeded_subset():
    np.testing.assert_array_equal(select_draws(5, 32), np.arange(5))     # fewer rows than draws: all
    rows = select_draws(1000, 10, seed=3)
    # One row from each block of 100 rows, ascending, and the same for the same seed.
    np.testing.assert_array_equal(rows // 100, np.arange(10))
    np.testing.assert_array_equal(rows, select_draws(1000, 10, seed=3))
    assert not np.array_equal(rows, select_draws(1000, 10, seed=4))
    for draws in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="posterior-draws"):
            select_draws(10, draws)


def test_a_chunk_holds_pairs_of_several_draws(tmp_path):
    """The kernel gets (design, draw) pairs in one batch, not one grid per draw."""
    from featherstar.sweep.posterior import draw_specs
    from featherstar.sweep.runner import iter_chunks, missing_keys

    model = _model([[1.2], [1.3], [1.3]])
    specs = draw_specs(_spec(model), model, [0, 1, 2])
    with ResultStore(tmp_path / "empty.sqlite") as store:
        missing = missing_keys(specs, store)
    assert len(missing) == 8, "rows 2 and 3 are equal: one set of keys"
    [(tasks, _)] = list(iter_chunks(specs, missing, chunk_size=8))
    assert sorted({t.feather.youngs_modulus for t in tasks}) == [1.2e9, 1.3e9]


# (3) ----------------------------------------------------------------------------------------------

def test_p_best_counts_the_best_of_two_plain_sweeps(tmp_path):
    samples = [[1.2], [1.3], [1.3], [1.2], [1.3]]
    prun, ds = _posterior(tmp_path, samples)
    plains = {e: _plain(tmp_path, e, f"plain-{e}") for e in (1.2, 1.3)}
    best = {e: np.unravel_index(int(np.nanargmax(p.mean_thrust.values)), p.mean_thrust.shape)
            for e, p in plains.items()}
    assert best[1.2] != best[1.3], "the grid must have another best design at each modulus for this test"
    # Two distinct values: 8 simulations for the 20 (design, draw) pairs.
    assert prun.run.computed == 8
    for d, (e,) in enumerate(samples):
        np.testing.assert_allclose(ds.mean_thrust.isel(draw=d).values, plains[e].mean_thrust.values, rtol=ROUND_OFF,
                                   atol=0)
    counts = np.zeros(ds.p_best.shape)
    for (e,) in samples:
        counts[best[e]] += 1
    np.testing.assert_array_equal(ds.p_best.values, counts / len(samples))
    summary = uncertain_ranking(ds)
    assert [r["p_best"] for r in summary["most_likely_best"]] == [0.6, 0.4]
    assert not summary["robust"]
    # Expected regret from the plain sweeps: mean over draws of (draw's best - best-of-mean's thrust).
    i = np.unravel_index(int(np.nanargmax(ds.thrust_mean.values)), ds.thrust_mean.shape)
    regret = np.mean([float(plains[e].mean_thrust.values.max() - plains[e].mean_thrust.values[i]) for (e,) in samples])
    assert summary["expected_regret_N"] == pytest.approx(regret, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("helper", [False, True], ids=["here", "in-the-helper"])
def test_cli_posterior_json_text_figures_and_warm_rerun(tmp_path, capsys, monkeypatch, helper):
    # The outputs written here, or by the helper process the command uses where it starts fresh
    # (featherstar.sidecar; a test process has their imports done, so it is forced).
    monkeypatch.setattr("featherstar.sweep.summary.helper_worthwhile", lambda figures, own_process: helper)
    config = tmp_path / "grid.toml"
    config.write_text(GRID_TOML, encoding="utf-8")
    model = _model_file(tmp_path / "post.toml", [[1.2], [1.3]])
    out = tmp_path / "out"
    args = ["sweep", "--config", str(config), "--model-file", str(model), "--out", str(out), "--quiet"]
    assert main([*args, "--json", "--suggest", "1", "--controllers", "1"]) == 0
    first = json.loads(capsys.readouterr().out)
    post = first["posterior"]
    assert (first["designs"], first["computed"], post["draws"], post["simulations"]) == (4, 8, 2, 8)
    assert post["draw_rows"] == [1, 2] and post["names"] == ["modulus_gpa"]
    assert sum(r["p_best"] for r in post["most_likely_best"]) == 1.0
    assert first["best"]["p_best"] == post["best_of_mean"]["p_best"]
    ds = load_dataset(out / "sweep.nc")
    assert ds.mean_thrust.dims == ("draw", "width_mm", "length_mm")
    for name, unit in (("thrust_mean", "N"), ("thrust_std", "N"), ("p_best", "1"), ("rank_mean", "1")):
        assert ds[name].dims == ("width_mm", "length_mm") and ds[name].attrs["units"] == unit
        assert ds[name].attrs["long_name"]
    assert ds.modulus_gpa.dims == ("draw",) and ds.attrs["posterior_draws"] == 2
    assert first["best"]["mean_thrust_N"] == float(ds.thrust_mean.max())
    assert (out / "figures" / "heatmap.png").stat().st_size > 1000
    # A rerun simulates nothing and rewrites nothing; the text summary names the likely best.
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "0 computed" in text and "most likely best" in text and "P(best) 0.50" in text


# (4) ----------------------------------------------------------------------------------------------

#: 8 designs x 4 distinct draws = 32 pairs, one per chunk for the run to be killed (a row every few
#: ms, so the kill lands mid-run); the reruns take chunks of 32 (the chunk size is not in the keys).
KILL_TOML = """
[grid]
width_mm = [20, 30, 40, 50]
length_mm = [80, 120]
[options]
cycles = 2
elements = 4
"""
KILL_SAMPLES = [[1.2], [1.25], [1.3], [1.35]]
PAIRS = 32


def _rows(store: Path) -> int:
    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5) as db:
            return int(db.execute("SELECT COUNT(*) FROM designs").fetchone()[0])
    except sqlite3.OperationalError:  # the table is not created yet
        return 0


def test_killed_posterior_sweep_resumes_without_resimulating(tmp_path):
    config = tmp_path / "grid.toml"
    config.write_text(KILL_TOML, encoding="utf-8")
    model = _model_file(tmp_path / "post.toml", KILL_SAMPLES)
    out = tmp_path / "out"

    def cmd(chunk: int) -> list[str]:
        return [sys.executable, "-m", "featherstar", "sweep", "--config", str(config), "--model-file", str(model),
                "--out", str(out), "--chunk-size", str(chunk), "--no-figures", "--quiet", "--json"]

    proc = subprocess.Popen(cmd(1), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120.0  # imports take 1-2 s, the first rows a few more
        while _rows(out / "store.sqlite") < 3:
            if proc.poll() is not None:
                pytest.fail(f"the sweep ended before it could be killed: {proc.stderr.read().decode()}")
            if time.monotonic() > deadline:
                pytest.fail("no stored rows appeared in time")
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=60) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    kept = _rows(out / "store.sqlite")
    assert 3 <= kept < PAIRS, f"the kill must land mid-run (kept {kept} of {PAIRS})"

    def rerun() -> dict:
        res = subprocess.run(cmd(32), capture_output=True, text=True, timeout=300, check=True)
        return json.loads(res.stdout)

    second = rerun()
    assert (second["computed"], second["stored"]) == (PAIRS - kept, kept)
    third = rerun()
    assert (third["computed"], third["stored"]) == (0, PAIRS)
    assert third["posterior"] == second["posterior"]
    # The resumed numbers are those of one uninterrupted run in a fresh store.
    from featherstar.sweep import load_config

    spec = load_config(config)
    spec = SweepSpec(spec.grid, SweepOptions(cycles=2, elements=4, model=load_model(model)), name=spec.name)
    with ResultStore(tmp_path / "clean.sqlite") as store:
        clean = build_posterior_dataset(run_posterior_sweep(spec, store), store)
    resumed = load_dataset(out / "sweep.nc")
    for name in ("cycle_mean_thrust", "thrust_mean", "thrust_std"):
        np.testing.assert_allclose(resumed[name].values, clean[name].values, rtol=ROUND_OFF, atol=0, err_msg=name)
    for name in ("p_best", "rank_mean"):  # counts and ranks: exact unless two designs tie to round-off
        np.testing.assert_array_equal(resumed[name].values, clean[name].values, err_msg=name)


# (5) ----------------------------------------------------------------------------------------------

def _refused(capsys, tmp_path: Path, *extra: str, config: str = GRID_TOML) -> str:
    path = tmp_path / "grid.toml"
    path.write_text(config, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["sweep", "--config", str(path), "--out", str(out), "--quiet", "--json", *extra])
    assert code == 2
    assert not (out / "store.sqlite").exists(), "nothing may be simulated (or stored) before the refusal"
    return capsys.readouterr().err


def test_bad_posterior_input_is_refused_before_any_simulation(tmp_path, capsys):
    model = str(_model_file(tmp_path / "post.toml", [[1.2], [1.3]]))
    assert "--posterior-draws" in _refused(capsys, tmp_path, "--model-file", model, "--posterior-draws", "0")
    # --posterior-draws without a posterior to draw from.
    err = _refused(capsys, tmp_path, "--posterior-draws", "4")
    assert "--posterior-draws needs a --model-file with a [posterior]" in err
    plain = tmp_path / "plain.toml"
    plain.write_text('schema = "featherstar-model-1"\n[feather]\nmodulus_gpa = 1.3\n', encoding="utf-8")
    assert "without one" in _refused(capsys, tmp_path, "--model-file", str(plain), "--posterior-seed", "2")
    # A posterior of a parameter the grid sweeps (the grid would silently win), or fixes.
    swept = GRID_TOML.replace("[options]", "modulus_gpa = [1.2, 1.5]\n[options]")
    err = _refused(capsys, tmp_path, "--model-file", model, config=swept)
    assert "posterior varies modulus_gpa, which the grid also sets" in err
    fixed = GRID_TOML.replace("[options]", "modulus_gpa = 1.5\n[options]")
    assert "modulus_gpa" in _refused(capsys, tmp_path, "--model-file", model, config=fixed)
    # A sample outside the key's physical range (a modulus in Pa where GPa is expected).
    bad = str(_model_file(tmp_path / "bad.toml", [[1.2], [1.3e9]]))
    assert "row 2: modulus_gpa must be in" in _refused(capsys, tmp_path, "--model-file", bad)
    # --max-steps counts every draw: the grid alone is about 1,900 steps, under the limit; 32 draws are not.
    many = str(_model_file(tmp_path / "many.toml", [[1.2 + 0.001 * i] for i in range(32)]))
    err = _refused(capsys, tmp_path, "--model-file", many, "--max-steps", "10000")
    assert "x 32 posterior draws" in err


# The report's section ------------------------------------------------------------------------------

def test_report_lines_name_the_likely_best_and_the_verdict(tmp_path):
    from featherstar.report.sweep import uncertainty_lines

    _, ds = _posterior(tmp_path, [[1.2], [1.3], [1.3], [1.2], [1.3]])
    text = "\n".join(uncertainty_lines(uncertain_ranking(ds), ["modulus_gpa"], 5))
    assert "5 samples of modulus_gpa" in text and "5 draws" in text
    assert "| 0.60 | [40, 100] |" in text and "| 0.40 | [40, 120] |" in text
    assert "is the best in 60% of the draws" in text and "**not robust**" in text


@pytest.mark.slow
def test_report_section_with_a_posterior_model(tmp_path):
    from featherstar.report.sweep import REPORT_DRAWS, reproduce_section

    model = _model([[1.3], [1.35]])
    section = reproduce_section(tmp_path, quick=True, model=model)
    post = section.data["posterior"]
    assert post["draws"] == 2 <= REPORT_DRAWS[True] and post["simulations"] == 96
    assert "Design under uncertainty" in section.markdown and "posterior means" in section.markdown
    ds = load_dataset(tmp_path / "sweep" / "sweep.nc")
    assert ds.sizes["draw"] == 2 and float(ds.p_best.sum()) == pytest.approx(1.0)
    assert section.data["best"]["mean_thrust_N"] == post["best_of_mean"]["thrust_mean_N"]
    # Without a model the section is the plain one (no draw dimension, no posterior numbers).
    plain = reproduce_section(tmp_path / "plain", quick=True)
    assert "posterior" not in plain.data and "draw" not in load_dataset(tmp_path / "plain" / "sweep" / "sweep.nc").dims
