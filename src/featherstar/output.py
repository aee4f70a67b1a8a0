"""What a command writes for its caller: strict JSON on stdout and the exit codes.

The lowest floor of the package beside ``errors`` and ``io``: every command-line module may
import it, and it imports nothing of featherstar's.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

# numpy is not imported here (every command-line parser imports this module): a numpy value can
# only reach print_json once numpy is loaded, so it is looked up in sys.modules (_numpy).

#: Exit codes of every ``featherstar`` command (0 is success; 2 is argparse's own convention).
EXIT_BAD_INPUT = 2
EXIT_SIMULATION_FAILED = 3
EXIT_DEVICE_ERROR = 4
#: A fit that stopped without converging (``calibrate feather``/``swim`` at their --max-evaluations):
#: every simulation ran and the outputs were written, marked ``converged`` false, so neither 2 (bad
#: input, nothing written) nor 3 (a simulation failed) says it; 130 is reserved for SIGINT.
EXIT_NOT_CONVERGED = 5


def print_json(obj: Any) -> None:
    """Print one strict JSON object on stdout (NaN and infinities become null)."""
    json.dump(_finite(obj), sys.stdout, indent=2, default=_json_default, allow_nan=False)
    sys.stdout.write("\n")


def _numpy():
    """numpy if some caller has imported it, else None (then no numpy value can exist)."""
    return sys.modules.get("numpy")


def _finite(obj: Any) -> Any:
    np = _numpy()
    if isinstance(obj, float) or (np is not None and isinstance(obj, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if np is not None and isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    return obj


def _json_default(obj: Any) -> Any:
    np = _numpy()
    if np is not None and isinstance(obj, np.generic):
        return obj.item()
    if np is not None and isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot encode {type(obj).__name__} as JSON")


def device_error(exc: Exception) -> int:
    """Report a device error on stderr and return its exit code: 2 when it is bad input (a
    ``ValueError`` such as a ``sim://`` option out of range), else 4 (the board or the link)."""
    if isinstance(exc, ValueError):
        print(f"featherstar: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"featherstar: device error: {exc}", file=sys.stderr)
    return EXIT_DEVICE_ERROR
