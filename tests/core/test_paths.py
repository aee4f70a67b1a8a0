"""Output paths checked before work; a write that runs out of space is a clean error (issue 15)."""

from __future__ import annotations

import errno
import os

import pytest

from featherstar import numba_cache
from featherstar.cli import main
from featherstar.io import atomic_path, write_text_atomic
from featherstar.paths import OutputError, check_output_dir, check_output_file


def test_output_file_refusals_name_the_option(tmp_path):
    afile = tmp_path / "a.txt"
    afile.write_text("x")
    for path, suffixes, fragment in (("", None, "empty"), (str(tmp_path), None, "is a folder"),
                                     (str(afile / "x.nc"), None, "is a file, not a folder"),
                                     (str(tmp_path / "x.txt"), (".nc",), "written as .nc")):
        with pytest.raises(ValueError, match="--out") as exc:
            check_output_file(path, "--out", suffixes)
        assert fragment in str(exc.value)
    assert check_output_file(str(tmp_path / "new" / "deeper" / "x.nc"), "--out", (".nc",)).name == "x.nc"
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_output_dir_refusals(tmp_path, monkeypatch):
    afile = tmp_path / "f"
    afile.write_text("x")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        check_output_dir(str(afile), "--out")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        check_output_dir(str(afile / "sub"), "--out")
    # A read-only folder (os.access, since the tests may run as root, who may write anywhere).
    monkeypatch.setattr(os, "access", lambda p, mode: False)
    with pytest.raises(ValueError, match="not writable"):
        check_output_dir(str(tmp_path / "new"), "--store")


def test_disk_full_is_an_output_error_and_replaces_nothing(tmp_path):
    target = tmp_path / "result.nc"
    target.write_text("old result")
    with pytest.raises(OutputError, match="result.nc") as exc:
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert "disk is full" in str(exc.value) and "MB free" in str(exc.value)
    assert target.read_text() == "old result"
    assert [p.name for p in tmp_path.iterdir()] == ["result.nc"]  # no temporary file left


def test_file_size_limit_during_a_command_exits_2(tmp_path, monkeypatch, capsys):
    """EFBIG (``ulimit -f``) while `feather thrust --out` writes: exit 2 naming the file."""
    import xarray as xr

    def too_big(self, path, *args, **kwargs):
        with open(path, "wb") as f:
            f.write(b"\0" * 10)
        raise OSError(errno.EFBIG, "File too large")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", too_big)
    out = tmp_path / "run.nc"
    rc = main(["feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5",
               "--hold", "0", "--cycles", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "run.nc" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_write_text_atomic_still_writes(tmp_path):
    assert write_text_atomic(tmp_path / "a" / "b.txt", "hi").read_text() == "hi"


def test_numba_cache_falls_back_to_a_temp_folder(tmp_path, monkeypatch):
    """Read-only source tree and HOME: NUMBA_CACHE_DIR goes under the temporary directory."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home-cache"))
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    real_access = os.access
    readonly = (str(tmp_path / "pkg"), str(tmp_path / "home-cache"), str(tmp_path))
    monkeypatch.setattr(numba_cache.os, "access",
                        lambda p, mode: False if str(p) in readonly else real_access(p, mode))
    (tmp_path / "pkg").mkdir()
    chosen = numba_cache.ensure_cache_dir(tmp_path / "pkg")
    assert chosen is not None and chosen.startswith(str(tmp_path / "tmp")) and os.path.isdir(chosen)
    assert os.environ["NUMBA_CACHE_DIR"] == chosen
    # A writable source tree: numba's own choice stands.
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(numba_cache.os, "access", real_access)
    assert numba_cache.ensure_cache_dir(tmp_path / "pkg") is None and "NUMBA_CACHE_DIR" not in os.environ


def test_stale_kernels_are_dropped_when_a_compiled_module_changes(tmp_path, monkeypatch):
    """numba checks a cached kernel against its own file only; a change to a module it inlines
    (another file) must still drop the cache, and an unchanged tree must keep it."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home-cache"))
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "sub" / "kernel.py").write_text("@numba.njit\ndef step(): return helper()\n")
    (pkg / "sub" / "helper.py").write_text("@numba.njit\ndef helper(): return 1.0\n")
    (pkg / "plain.py").write_text("x = 1\n")
    cached = [pkg / "sub" / "__pycache__" / name for name in ("kernel.step-1.py311.nbi", "kernel.step-1.py311.1.nbc")]

    def cache():
        for path in cached:
            path.write_bytes(b"compiled")

    cache()
    assert numba_cache.drop_stale_kernels(pkg) == 2  # no stamp yet: nothing cached can be trusted
    cache()
    assert numba_cache.drop_stale_kernels(pkg) == 0 and all(p.exists() for p in cached)
    (pkg / "plain.py").write_text("x = 2\n")  # not compiled: the kernels stay
    assert numba_cache.drop_stale_kernels(pkg) == 0 and all(p.exists() for p in cached)
    (pkg / "sub" / "helper.py").write_text("@numba.njit\ndef helper(): return 2.0\n")  # the inlined callee
    assert numba_cache.drop_stale_kernels(pkg) == 2 and not any(p.exists() for p in cached)


def test_a_process_with_its_own_cache_folder_leaves_the_other_caches_alone(tmp_path, monkeypatch):
    """With NUMBA_CACHE_DIR set numba reads and writes there only; the stamp there vouches for that
    folder alone, so the kernels beside the sources (another process's cache) survive."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home-cache"))
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "kernel.py").write_text("@numba.njit\ndef step(): return 1.0\n")
    beside = [pkg / "__pycache__" / name for name in ("kernel.step-1.py311.nbi", "kernel.step-1.py311.1.nbc")]
    for path in beside:
        path.write_bytes(b"compiled")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert numba_cache.drop_stale_kernels(pkg) == 2  # no stamp beside the sources: dropped
    for path in beside:
        path.write_bytes(b"compiled")
    assert numba_cache.drop_stale_kernels(pkg) == 0  # stamped now
    own = tmp_path / "own-cache"
    mirrored = own / "pkg" / "kernel.step-1.py311.nbi"
    mirrored.parent.mkdir(parents=True)
    mirrored.write_bytes(b"compiled")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(own))
    assert numba_cache.drop_stale_kernels(pkg) == 1  # a fresh folder's own stamp: its file goes ...
    assert all(p.exists() for p in beside)  # ... and the kernels beside the sources stay
    (pkg / "kernel.py").write_text("@numba.njit\ndef step(): return 2.0\n")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert numba_cache.drop_stale_kernels(pkg) == 2  # back without it: the edit is still caught there
