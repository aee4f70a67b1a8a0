"""The posterior's run settings and their checks, light enough for the command line's ``--help``
(no numpy, emcee or simulator import): walkers, samples or steps.
"""

from __future__ import annotations

from featherstar.errors import require_int_at_least

#: Posterior samples kept unless told otherwise (issue 9's benchmark figure).
DEFAULT_SAMPLES = 2000
#: Walkers per parameter by default (at least MIN_DEFAULT_WALKERS); emcee needs at least 2 per parameter.
WALKERS_PER_PARAMETER = 4
MIN_DEFAULT_WALKERS = 8


def default_walkers(n_params: int) -> int:
    return max(MIN_DEFAULT_WALKERS, WALKERS_PER_PARAMETER * n_params)


def check_settings(n_params: int, walkers: int | None = None, samples: int | None = DEFAULT_SAMPLES,
                   steps: int | None = None) -> tuple[int, int | None, int | None]:
    """(walkers, samples, steps) checked: ValueError naming the value unless walkers >= 2 x
    parameters (emcee's ensemble moves need it), and exactly one of samples >= 1, steps >= 1."""
    if walkers is None:
        walkers = default_walkers(n_params)
    walkers = require_int_at_least(f"--walkers (2 x {n_params} fitted parameters at least)", walkers, 2 * n_params)
    if (samples is None) == (steps is None):
        raise ValueError(f"posterior: give either samples or steps, got samples={samples!r}, steps={steps!r}")
    if samples is not None:
        samples = require_int_at_least("--samples", samples, 1)
    if steps is not None:
        steps = require_int_at_least("--steps", steps, 1)
    return walkers, samples, steps
