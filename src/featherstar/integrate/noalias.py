"""numba's ``noalias`` flag as a decorator option: ``numba.njit(noalias=True)``.

Without it LLVM must assume that any two arrays a compiled function receives may overlap, and
does not vectorise a loop that reads one and writes another (the lane kernels of
``featherstar.feather.lanes_rhs``: checked in their tests by the instruction mix). numba keeps
the flag for its parallel loops' bodies and has no decorator option for it; ``register`` adds
that option (a mapping onto the existing compiler flag). A function compiled with it promises
that no two of its array arguments overlap where either is written: each caller's duty.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar

_F = TypeVar("_F", bound=Callable[..., Any])


def register() -> None:
    """Make ``noalias`` a valid option of ``numba.njit`` (idempotent)."""
    from numba.core.cpu import CPUTargetOptions
    from numba.core.options import TargetOptions

    if not isinstance(getattr(CPUTargetOptions, "noalias", None), TargetOptions.Mapping):
        CPUTargetOptions.noalias = TargetOptions.Mapping("noalias")


def njit(**options: Any) -> Callable[[_F], _F]:
    """``numba.njit(noalias=True, error_model="numpy", **options)``: the lane kernels' decorator
    (numpy's error model: a division by zero gives inf instead of a branch that raises, which
    would keep the loop scalar)."""
    import numba

    register()
    return numba.njit(noalias=True, error_model="numpy", **options)  # type: ignore[call-overload]
