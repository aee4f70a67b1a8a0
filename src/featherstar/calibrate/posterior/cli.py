"""``calibrate feather --posterior``: its flags, their checks (before any simulation) and the run.

    featherstar calibrate feather ... --posterior [--walkers W] [--samples N | --steps S] [--seed K]

Kept apart from ``calibrate/cli.py`` so that file's other subcommands and flags change without it.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

from featherstar.cli_types import int_at_least

log = logging.getLogger(__name__)

#: The corner plot's file in --out.
CORNER_NAME = "posterior_corner.png"


@dataclasses.dataclass(frozen=True)
class PosteriorSettings:
    """Checked ``--posterior`` flags: walkers, and samples (kept) or steps (run)."""

    walkers: int
    samples: int | None
    steps: int | None
    seed: int


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--posterior`` flags of ``calibrate feather``."""
    from featherstar.calibrate.posterior.settings import DEFAULT_SAMPLES, MIN_DEFAULT_WALKERS, WALKERS_PER_PARAMETER

    g = p.add_argument_group("posterior (emcee; the calibrate extra)")
    g.add_argument("--posterior", action="store_true",
                   help="also sample the posterior over uniform priors on the parameters' bounds (emcee), write its "
                        f"samples into the model file's [posterior] table and draw {CORNER_NAME}")
    g.add_argument("--walkers", type=int_at_least(2, 10_000, "and at least 2 x the fitted parameters"), default=None,
                   help=f"ensemble size, at least 2 x parameters (default max({MIN_DEFAULT_WALKERS}, "
                        f"{WALKERS_PER_PARAMETER} x parameters))")
    ex = g.add_mutually_exclusive_group()
    ex.add_argument("--samples", type=int_at_least(1, 1_000_000, "a million samples describe a posterior of a few "
                                                             "parameters; at about 0.1 s per evaluation more "
                                                             "would run for weeks"), default=None, metavar="N",
                    help=f"posterior samples to keep after burn-in and thinning (default {DEFAULT_SAMPLES}); the "
                         "chain runs until it has them")
    ex.add_argument("--steps", type=int_at_least(1, 100_000, "each step simulates every walker's designs: more "
                                                          "would run for weeks"), default=None, metavar="S",
                    help="run exactly this many steps instead and keep what follows the burn-in")
    g.add_argument("--seed", type=int_at_least(0, 2**32 - 1, "numpy's seeds are 32-bit"), default=0,
                   help="the sampler's seed (default 0); a rerun with the same seed replays the evaluated points "
                        "from DIR/evaluations.jsonl")


def settings(args, n_params: int, figures: bool) -> PosteriorSettings | None:
    """The checked settings, or None without ``--posterior``; ValueError naming a bad value (and a
    missing emcee or corner as ModuleNotFoundError naming the extra), all before any simulation."""
    from featherstar.calibrate.posterior.settings import DEFAULT_SAMPLES, check_settings
    from featherstar.errors import require_int_at_least

    if not args.posterior:
        given = [f for f, v in (("--walkers", args.walkers), ("--samples", args.samples), ("--steps", args.steps))
                 if v is not None]
        if given:
            raise ValueError(f"{', '.join(given)} need --posterior")
        return None
    samples = args.samples if args.samples is not None or args.steps is not None else DEFAULT_SAMPLES
    walkers, samples, steps = check_settings(n_params, args.walkers, samples, args.steps)
    seed = require_int_at_least("--seed", args.seed, 0)
    import emcee  # noqa: F401  (the calibrate extra; named by the CLI when missing)

    if figures:
        import corner  # noqa: F401
    return PosteriorSettings(walkers, samples, steps, seed)


def run(s: PosteriorSettings, data, names, fit_result, model, options, out: Path, figures: bool):
    """The posterior (PosteriorResult) and the files drawn ([] or [corner plot path])."""
    from featherstar.calibrate.posterior.sampler import posterior

    log.info("calibrate: posterior of %s with %d walkers, %s", ", ".join(names), s.walkers,
             f"{s.samples} samples" if s.samples is not None else f"{s.steps} steps")
    post = posterior(data, names, fit_result, model=model, options=options, cache=out / "evaluations.jsonl",
                     walkers=s.walkers, samples=s.samples, steps=s.steps, seed=s.seed, progress=log.info)
    log.info("calibrate: posterior: %d samples, acceptance %.2f, %s; %d simulations", len(post.samples),
             post.acceptance, post.burn_rule, post.simulations)
    files = []
    if figures:
        from featherstar.calibrate.figures import posterior_corner

        files.append(str(posterior_corner(names, post.samples, out / CORNER_NAME, best=fit_result.best,
                                          jacobian_std=fit_result.std)))
    return post, files


def text_lines(post) -> list[str]:
    """The plain-text report of a posterior (without --json)."""
    lines = [f"posterior {n}: mean {m:.5g}, std {s:.2g}, 95 % [{a:.5g}, {b:.5g}]"
             for n, m, s, a, b in zip(post.names, post.mean, post.std, post.q025, post.q975)]
    lines.append(f"posterior: {len(post.samples)} samples (effective {post.effective_samples:.0f}), {post.walkers} "
                 f"walkers x {post.steps} steps, acceptance {post.acceptance:.2f}; {post.burn_rule}; "
                 f"{post.simulations} simulations")
    if post.screen_from is not None:
        lines.append(f"posterior: delayed acceptance from step {post.screen_from}: {post.screened} proposals screened "
                     f"out unsimulated, second-stage acceptance {post.screen_confirmed:.3f}")
    if post.settle is not None:
        lines.append(f"posterior: settled cycles per item {post.settle['cycles']}: {post.settle['short']} designs run "
                     f"short, {post.settle['fallbacks']} rerun with every cycle")
    return lines + [f"warning: {w}" for w in post.warnings]
