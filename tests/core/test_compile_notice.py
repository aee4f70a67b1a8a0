"""The first run's compilation is announced on the log, and `featherstar warmup` compiles."""

import json
import logging

from featherstar.cli import main
from featherstar.integrate.compile_notice import announce_compile, is_cached


class _Fresh:
    """A dispatcher that nothing has compiled and whose cache has no entry."""

    signatures: list = []

    class _cache:  # noqa: N801 - mimics numba's attribute
        class _cache_file:  # noqa: N801
            @staticmethod
            def _load_index():
                return {}


class _Loaded:
    signatures = [("float64",)]


def test_compilation_is_announced_before_and_timed_after(caplog):
    assert not is_cached(_Fresh())
    with caplog.at_level(logging.INFO, logger="featherstar.integrate.compile_notice"):
        with announce_compile(_Fresh(), "the feather kernels"):
            pass
    messages = [r.getMessage() for r in caplog.records]
    assert messages[0].startswith("compiling the feather kernels") and "featherstar warmup" in messages[0]
    assert messages[1].startswith("compiled the feather kernels in")


def test_nothing_is_said_when_the_kernel_is_compiled_or_cached(caplog):
    with caplog.at_level(logging.INFO, logger="featherstar.integrate.compile_notice"):
        with announce_compile(_Loaded(), "the feather kernels"):
            pass
    assert caplog.records == []


def test_warmup_compiles_both_integrators_and_the_lanes(capsys):
    assert main(["warmup", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["feather_kernel_s"]) == {"rk4", "rosw", "lanes"}  # the lanes are on by default
    from featherstar.feather import kernel, lanes

    assert is_cached(kernel.BATCH_KERNELS[kernel.FAMILY_RK4, False])
    assert is_cached(lanes.lanes_batch) and is_cached(lanes.lanes_batch_parallel)
