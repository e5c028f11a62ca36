"""WHISTLING: value-biased stochastic sampling (VBSS) of routes.

Cicirello and Smith (CP 2002) randomise a constructive heuristic: at each step
every remaining choice gets a heuristic value h (higher is better); a choice
is drawn with probability proportional to a bias function of its value, here
the polynomial bias ``bias(h) = h ** p``.  The draw is their one-pass
"dominance tournament" (Algorithm 2): the first choice is the incumbent W;
each challenger T beats W with probability F_T / (F_T + F_W), and the winner
takes the loser's force (F_W <- F_W + F_T).  A challenger at position j thus
wins against the sum of the forces before it, so the last winner is drawn
exactly as a roulette wheel would draw it, in one pass and without
normalising.  Sampling is repeated for a budget of iterations, seeded with the
deterministic greedy construction, and the best route is kept.

Our heuristic is nearest-next: h(t) = (d_min + δ) / (d(cur, t) + δ), which is
scale-free (1 for the nearest task, in (0, 1] for all others).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from marsmarket.errors import InputError
from marsmarket.scheduling.routes import local_search, path_length

__all__ = ["WhistlingParams", "dominance_tournament", "greedy_route", "vbss_route", "whistling"]

_DELTA = 1e-6  # metres: keeps h finite for tasks on top of each other


@dataclass(frozen=True)
class WhistlingParams:
    """Parameters of WHISTLING.

    Parameters
    ----------
    bias_exponent
        p in bias(h) = h**p; Cicirello and Smith found p around 4-8 best.
    iterations
        Stochastic constructions per (re)schedule, besides the greedy seed.
    polish
        Apply 2-opt and or-opt to the best route found (a local-search
        finish; off gives pure VBSS).

    Examples
    --------
    >>> WhistlingParams(bias_exponent=6.0, iterations=16).iterations
    16
    >>> WhistlingParams(iterations=-1)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: iterations: must be an integer >= 0, got -1
    """

    bias_exponent: float = 6.0
    iterations: int = 16
    polish: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 0:
            raise InputError(f"must be an integer >= 0, got {self.iterations!r}", field="iterations")
        p = self.bias_exponent
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not (0.0 <= float(p) <= 64.0):
            raise InputError(f"must be a number in [0, 64], got {p!r}", field="bias_exponent")


def dominance_tournament(forces: Sequence[float], uniforms: Sequence[float]) -> int:
    """Index drawn with probability proportional to ``forces`` in one pass.

    ``uniforms`` supplies ``len(forces) - 1`` draws in [0, 1), one per
    challenger (Cicirello and Smith's Algorithm 2).

    Examples
    --------
    >>> dominance_tournament([1.0, 0.0, 0.0], [0.5, 0.5])
    0
    >>> dominance_tournament([1.0, 3.0], [0.7])  # 0.7 < 3 / (1 + 3): challenger wins
    1
    """
    winner = 0
    force = forces[0]
    for j in range(1, len(forces)):
        f = forces[j]
        total = force + f
        if total > 0.0 and uniforms[j - 1] * total < f:
            winner = j
        force = total
    return winner


def greedy_route(start: Sequence[float], d: Sequence[Sequence[float]], tasks: Sequence[int]) -> list[int]:
    """Deterministic nearest-next route (the heuristic without randomisation)."""
    remaining = list(tasks)
    route: list[int] = []
    row = start
    while remaining:
        best = min(range(len(remaining)), key=lambda i: (row[remaining[i]], i))
        t = remaining.pop(best)
        route.append(t)
        row = d[t]
    return route


def vbss_route(
    start: Sequence[float], d: Sequence[Sequence[float]], tasks: Sequence[int], p: float, rng: np.random.Generator
) -> list[int]:
    """One value-biased stochastic construction of a route through ``tasks``."""
    remaining = list(tasks)
    k = len(remaining)
    uniforms = rng.random(max(0, k * (k - 1) // 2)).tolist()
    u0 = 0
    route: list[int] = []
    row = start
    while remaining:
        ds = [row[t] for t in remaining]
        top = min(ds) + _DELTA
        forces = [(top / (x + _DELTA)) ** p for x in ds]
        i = dominance_tournament(forces, uniforms[u0:])
        u0 += len(forces) - 1
        t = remaining.pop(i)
        route.append(t)
        row = d[t]
    return route


def whistling(
    start: Sequence[float],
    d: Sequence[Sequence[float]],
    tasks: Sequence[int],
    params: WhistlingParams,
    rng: np.random.Generator,
    incumbent: Sequence[int] | None = None,
) -> list[int]:
    """Best open path through ``tasks`` found by WHISTLING.

    The greedy route (and ``incumbent``, when given, e.g. the current schedule
    with a task inserted) seed the search; ``params.iterations`` VBSS
    constructions follow; the best is polished by local search if asked.

    Examples
    --------
    >>> start = [1.0, 2.0, 3.0]
    >>> d = [[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]]
    >>> whistling(start, d, [2, 0, 1], WhistlingParams(iterations=4), np.random.default_rng(0))
    [0, 1, 2]
    """
    if len(tasks) <= 1:
        return list(tasks)
    best = greedy_route(start, d, tasks)
    best_len = path_length(start, d, best)
    if incumbent is not None and sorted(incumbent) == sorted(tasks):
        inc_len = path_length(start, d, incumbent)
        if inc_len < best_len:
            best, best_len = list(incumbent), inc_len
    for _ in range(params.iterations):
        cand = vbss_route(start, d, tasks, params.bias_exponent, rng)
        length = path_length(start, d, cand)
        if length < best_len - 1e-12:
            best, best_len = cand, length
    if params.polish:
        local_search(start, d, best)
    return best
