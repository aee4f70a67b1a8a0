"""The example notebook runs from start to end (nbclient, a fresh kernel, in a temporary folder)
and shows what it says: figures from every section, the sweep's dataset written and read back."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "getting_started.ipynb"
#: Per-cell limit: the whole notebook takes about 10 s here (numba cache warm; a cold cache
#: compiles the feather kernels once, up to about a minute on a loaded 2-core machine).
CELL_TIMEOUT_S = 300


def test_getting_started_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb_path = tmp_path / NOTEBOOK.name
    shutil.copy(NOTEBOOK, nb_path)
    nb = nbformat.read(nb_path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    figures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(figures) >= 4, f"{len(figures)} figures"
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "12 designs, 12 computed in this run" in text
    assert "controllability rank" in text and "detach 1:3 at 4 s" in text
    assert (tmp_path / "sweep.nc").stat().st_size > 0 and (tmp_path / "store.sqlite").exists()
