"""A sweep's outputs in its folder: the Dataset (``sweep.nc``), the figures and ``manifest.json``.

The manifest holds a fingerprint of the study (``fingerprint``: the grid's row keys, the whole
spec, the model and output versions) and, for every file written, its size, modification time and
SHA-256. A run that computed nothing and whose outputs still match the manifest rewrites nothing
(``write_outputs``); a file damaged in place, even with its size and time restored, no longer matches.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
from pathlib import Path
from typing import Iterable

from featherstar.io import write_json_atomic
from featherstar.sweep.config import SweepSpec
from featherstar.sweep.store import ResultStore
from featherstar.sweep.study import Study

log = logging.getLogger(__name__)

#: Bump when the dataset or figure layout changes (part of the manifest fingerprint).
OUTPUT_VERSION = "sweep-output-1"
DATASET_NAME = "sweep.nc"


def fingerprint(spec: SweepSpec, keys: Iterable[str]) -> str:
    """SHA-256 over the grid's row keys in order (``SweepRun.keys``), the whole spec and the output
    version.

    The spec's text (``repr``: axes with their values, fixed values, drag-model names, options,
    the sweep's name) is in it besides the keys, because the outputs show more than the keys
    decide: two grids of the same designs under other drag-model names or another config name
    give other coordinate labels and titles.
    """
    from featherstar.feather.simulate import MODEL_VERSION

    h = hashlib.sha256(f"{OUTPUT_VERSION}|{MODEL_VERSION}|{spec!r}".encode())
    for key in keys:
        h.update(key.encode())
    return h.hexdigest()


def write_outputs(study: Study, store: ResultStore, out: Path, figures: bool,
                  history: str = "featherstar.sweep.outputs.write_outputs (Python API)"):
    """(dataset, written files, whether reused) of ``study`` in ``out``; skip rewriting when the
    study computed nothing and the outputs are unchanged (the module docstring)."""
    from featherstar.sweep.dataset import save_dataset

    spec, run, posterior = study.spec, study.run, study.posterior

    def build():
        return study.dataset(store)

    tag = [] if posterior is None else [f"posterior|{posterior.seed}|{posterior.total_rows}|{list(posterior.rows)}"]
    fp = fingerprint(spec, [*run.keys, *tag])
    manifest_path = out / "manifest.json"
    ds_path = out / DATASET_NAME
    if run.computed == 0 and manifest_path.is_file():
        try:
            manifest = json.loads(manifest_path.read_text())
            files = [out / entry["name"] for entry in manifest["files"]]
            fresh = (manifest.get("fingerprint") == fp and manifest.get("figures") == figures
                     and ds_path in files and all(_stat(out / e["name"]) == [e["size"], e["mtime_ns"]]
                                                  and _digest(out / e["name"]) == e["sha256"]
                                                  for e in manifest["files"]))
        except (OSError, ValueError, KeyError, TypeError):  # unreadable or an older layout: rewrite
            fresh = False
        if fresh:
            log.info("outputs in %s are up to date; nothing rewritten", out)
            # Rebuilt from the store rather than read back: no netCDF library to import (faster).
            return build(), files, True
    ds = build()
    from featherstar.sweep.figures import FigureJobs

    # The figures are drawn in worker processes while the netCDF file is written here.
    with FigureJobs(ds, out / "figures") if figures else contextlib.nullcontext() as jobs:
        files = [save_dataset(ds, ds_path, history=history)]
        if jobs is not None:
            files += jobs.result()
    entries = [dict(zip(("name", "size", "mtime_ns"), [f.relative_to(out).as_posix(), *(_stat(f) or ())]))
               | {"sha256": _digest(f)} for f in files]
    write_json_atomic(manifest_path, {"fingerprint": fp, "figures": figures, "files": entries})
    return ds, files, False


def _digest(path: Path) -> str | None:
    """SHA-256 of a file's bytes (None when unreadable): a file damaged in place, even with its
    size and modification time restored, no longer matches the manifest."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _stat(path: Path) -> list[int] | None:
    """[size, mtime_ns] of a file, None when it is missing (a changed file does not count as ours)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


