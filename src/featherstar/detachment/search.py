"""Searching the configurations reachable by shedding feathers.

Detachment only removes feathers, so the candidates from a configuration with n attached
feathers are its 2^n subsets (or those with at most K shed). A scorer maps a batch of
configurations (k, n_slots) 0/1 to keys (k, n_keys), compared lexicographically (larger is
better), each key quantised by its tolerance so that round-off does not decide. Ties after the
keys go to fewer feathers shed, then to the first in enumeration order.

- :func:`exhaustive` enumerates every candidate (2^12 = 4096 for the preset; chunked).
- :func:`beam` sheds one feather per level keeping the ``width`` best, then improves the best by
  local moves (shed one more, put one back, swap one shed for one attached) until none helps.
  Cost is about width x n^2 evaluations instead of 2^n; checked against exhaustive in the tests.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from typing import Callable

import numpy as np

from featherstar.errors import require_int_at_least

log = logging.getLogger(__name__)

Scorer = Callable[[np.ndarray], np.ndarray]

#: Largest number of candidates :func:`exhaustive` is allowed to enumerate by default.
EXHAUSTIVE_LIMIT = 1 << 20
#: Candidates scored per chunk in exhaustive search (bounds memory).
CHUNK = 1 << 14


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """Best configuration found.

    Attributes:
        attached: (n_slots,) bool, the chosen configuration.
        keys: (n_keys,) its keys (unquantised).
        n_evaluated: configurations scored.
        method: ``exhaustive`` or ``beam``.
    """

    attached: np.ndarray
    keys: np.ndarray
    n_evaluated: int
    method: str


def _quantise(keys: np.ndarray, tols: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        q = np.round(keys / tols)
    return np.where(np.isfinite(q), q, -1e300)


def _order(keys: np.ndarray, tols: np.ndarray, n_shed: np.ndarray) -> np.ndarray:
    """Indices best first: keys descending, then fewer shed, then enumeration order."""
    q = _quantise(keys, tols)
    cols = [np.arange(len(q)), n_shed] + [-q[:, i] for i in range(q.shape[1] - 1, -1, -1)]
    return np.lexsort(cols)


def count_candidates(n_attached: int, max_shed: int | None) -> int:
    """Number of configurations reachable by shedding at most ``max_shed`` of ``n_attached``."""
    k = n_attached if max_shed is None else min(max_shed, n_attached)
    return sum(math.comb(n_attached, i) for i in range(k + 1))


def check_max_shed(max_shed, n_attached: int) -> int | None:
    """Validate a shed limit against the attached count (None = no limit)."""
    if max_shed is None:
        return None
    k = require_int_at_least("max shed", max_shed, 0)
    if k > n_attached:
        raise ValueError(f"max shed {k} is more than the {n_attached} attached feathers")
    return k


def _subsets(attached: np.ndarray, max_shed: int | None):
    """Yield chunks (k, n_slots) of candidate configurations."""
    idx = np.flatnonzero(attached)
    n = len(idx)
    if max_shed is None or max_shed >= n:
        total = 1 << n
        for start in range(0, total, CHUNK):
            masks = np.arange(start, min(start + CHUNK, total), dtype=np.int64)
            bits = (masks[:, None] >> np.arange(n)) & 1           # 1 = shed
            out = np.repeat(attached[None, :], len(masks), axis=0)
            out[:, idx] = bits == 0
            yield out
        return
    buf = []
    for k in range(max_shed + 1):
        for combo in itertools.combinations(range(n), k):
            row = attached.copy()
            row[idx[list(combo)]] = False
            buf.append(row)
            if len(buf) == CHUNK:
                yield np.array(buf)
                buf = []
    if buf:
        yield np.array(buf)


def exhaustive(attached, scorer: Scorer, tols, max_shed: int | None = None,
               limit: int = EXHAUSTIVE_LIMIT) -> SearchResult:
    """Score every configuration reachable by shedding (at most ``max_shed``) feathers."""
    a0 = np.asarray(attached, dtype=bool)
    tols = np.asarray(tols, dtype=float)
    n_cand = count_candidates(int(a0.sum()), max_shed)
    if n_cand > limit:
        raise ValueError(f"exhaustive search over {n_cand} configurations exceeds the limit {limit}; "
                         f"use the beam method")
    best: np.ndarray | None = None
    best_keys: np.ndarray | None = None
    n_eval = 0
    for chunk in _subsets(a0, max_shed):
        keys = np.asarray(scorer(chunk), dtype=float)
        n_eval += len(chunk)
        if best is not None and best_keys is not None:
            chunk = np.vstack([best[None], chunk])
            keys = np.vstack([best_keys[None], keys])
        n_shed = (a0[None] & ~chunk).sum(axis=1)
        i = _order(keys, tols, n_shed)[0]
        best, best_keys = chunk[i].copy(), keys[i].copy()
    assert best is not None and best_keys is not None      # _subsets yields at least the start itself
    return SearchResult(attached=best, keys=best_keys, n_evaluated=n_eval, method="exhaustive")


def _unique_rows(rows: np.ndarray) -> np.ndarray:
    packed = np.packbits(rows, axis=1)
    _, first = np.unique(packed, axis=0, return_index=True)
    return rows[np.sort(first)]


def beam(attached, scorer: Scorer, tols, max_shed: int | None = None, width: int = 32) -> SearchResult:
    """Beam search over shedding one feather per level, then local improvement (see module doc)."""
    a0 = np.asarray(attached, dtype=bool)
    tols = np.asarray(tols, dtype=float)
    width = require_int_at_least("beam width", width, 1)
    depth = int(a0.sum()) if max_shed is None else min(max_shed, int(a0.sum()))
    level = a0[None].copy()
    pool = [level]
    pool_keys = [np.asarray(scorer(level), dtype=float)]
    n_eval = 1
    for _ in range(depth):
        children = []
        for row in level:
            on = np.flatnonzero(row)
            kids = np.repeat(row[None], len(on), axis=0)
            kids[np.arange(len(on)), on] = False
            children.append(kids)
        if not children:
            break
        kids = _unique_rows(np.vstack(children))
        keys = np.asarray(scorer(kids), dtype=float)
        n_eval += len(kids)
        keep = _order(keys, tols, np.zeros(len(kids), dtype=int))[:width]
        level = kids[keep]
        pool.append(level)
        pool_keys.append(keys[keep])
    cand = np.vstack(pool)
    keys = np.vstack(pool_keys)
    i = _order(keys, tols, (a0[None] & ~cand).sum(axis=1))[0]
    best, best_keys = cand[i].copy(), keys[i].copy()
    best, best_keys, n_local = _improve(a0, best, best_keys, scorer, tols, depth)
    return SearchResult(attached=best, keys=best_keys, n_evaluated=n_eval + n_local, method="beam")


def _improve(a0, best, best_keys, scorer, tols, depth):
    """Local moves from ``best`` (shed one, restore one, swap) while they improve the keys."""
    n_eval = 0
    for _ in range(4 * len(a0)):
        on = np.flatnonzero(best)
        off = np.flatnonzero(a0 & ~best)
        moves = []
        for k in on:
            if len(off) < depth:
                m = best.copy()
                m[k] = False
                moves.append(m)
        for k in off:
            m = best.copy()
            m[k] = True
            moves.append(m)
        for k in on:
            for j in off:
                m = best.copy()
                m[k] = False
                m[j] = True
                moves.append(m)
        if not moves:
            break
        cand = np.vstack([best[None], np.array(moves)])
        keys = np.vstack([best_keys[None], np.asarray(scorer(cand[1:]), dtype=float)])
        n_eval += len(moves)
        i = _order(keys, tols, (a0[None] & ~cand).sum(axis=1))[0]
        if i == 0:
            break
        best, best_keys = cand[i].copy(), keys[i].copy()
    return best, best_keys, n_eval


def search(attached, scorer: Scorer, tols, max_shed: int | None = None, method: str = "auto",
           width: int = 32) -> SearchResult:
    """Exhaustive when the candidates are few (<= 2^16), beam otherwise; or as ``method`` says."""
    if method not in ("auto", "exhaustive", "beam"):
        raise ValueError(f"search method must be one of ['auto', 'beam', 'exhaustive'], got {method!r}")
    a0 = np.asarray(attached, dtype=bool)
    if method == "auto":
        method = "exhaustive" if count_candidates(int(a0.sum()), max_shed) <= (1 << 16) else "beam"
    log.debug("detachment search: %s over %d attached", method, int(a0.sum()))
    if method == "exhaustive":
        return exhaustive(a0, scorer, tols, max_shed)
    return beam(a0, scorer, tols, max_shed, width)
