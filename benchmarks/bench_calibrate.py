"""Speed of `featherstar calibrate feather`: a 2-parameter fit (E, drag scale) to 15 designs (the
source's 5 experimental geometries x 3 controllers) at N = 10 elements, 10 cycles, cold (no cache)
and warm (the evaluated points from a cache file), with the simulations used and the designs per
second sustained; the baseline in the same process is one batch of the 15 designs simulated once.

    .venv/bin/python benchmarks/bench_calibrate.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "calibrate"))

from calibrate_helpers import CONTROLLERS, GEOMETRIES, TRUTH, simulator_csv_rows, write_csv  # noqa: E402

from featherstar.calibrate.readers import load_data  # noqa: E402
from featherstar.calibrate.fit import fit  # noqa: E402
from featherstar.feather import SimulationOptions  # noqa: E402
from featherstar.calibrate.predict import predict  # noqa: E402


def main() -> None:
    opts = SimulationOptions(cycles=10)
    rows = simulator_csv_rows(TRUTH, GEOMETRIES, CONTROLLERS, cycles=10)  # also compiles the kernel
    with tempfile.TemporaryDirectory() as tmp:
        data = load_data([write_csv(Path(tmp) / "d.csv", rows, std_N=4e-4)])
        t = time.perf_counter()
        predict(data, ("modulus_gpa", "drag_scale"), [[1.3, 1.0]], options=opts)
        base = time.perf_counter() - t
        cache = Path(tmp) / "evaluations.jsonl"
        t = time.perf_counter()
        cold = fit(data, ("modulus_gpa", "drag_scale"), options=opts, cache=cache)
        t_cold = time.perf_counter() - t
        t = time.perf_counter()
        warm = fit(data, ("modulus_gpa", "drag_scale"), options=opts, cache=cache)
        t_warm = time.perf_counter() - t
    print(f"baseline: one batch of 15 designs: {base:.2f} s ({15 / base:.1f} designs/s)")
    print(f"cold fit: {t_cold:.1f} s, {cold.simulations} simulations, {cold.simulations / t_cold:.1f} designs/s, "
          f"ratio to the baseline {t_cold / base:.1f}x; fitted {dict(zip(cold.names, cold.best.round(6)))}")
    print(f"warm fit (cache): {t_warm:.2f} s, {warm.simulations} simulations")


if __name__ == "__main__":
    main()
