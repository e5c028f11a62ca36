"""What the market can plan under windows, shifts, end points and capacities, and what it reports.

The rovers' schedulers keep every route feasible (:mod:`marsmarket.feasible`,
:mod:`marsmarket.scheduling.timed`) for the paper's single-task contracts
in round-robin turns, with the OpTrader clearing by the lowest bids, under
the ``minsum`` objective.  :func:`constrained_refusal` names the first
option (or field) of a constrained problem outside that; the session refuses
it.  :func:`unallocated_reasons` says why each task the OpTrader still holds
found no rover.
"""

from __future__ import annotations

from collections.abc import Iterable

from marsmarket.bus.sim import Faults
from marsmarket.errors import InputError
from marsmarket.market.modes import MarketConfig, Mode
from marsmarket.problem import Problem
from marsmarket.timing import unreachable_tasks

__all__ = ["constrained_refusal", "unallocated_reasons"]

_NOT_YET = "not yet under windows, shifts, end points or capacities"


def constrained_refusal(
    problem: Problem,
    mode: Mode | str = Mode.OTNORM,
    config: MarketConfig | None = None,
    faults: Faults | None = None,
    file: str | None = None,
) -> InputError | None:
    """The error for a constrained ``problem`` the market cannot plan with these options, else ``None``.

    An unconstrained problem is never refused here (its metric is :func:`marsmarket.constraints.market_refusal`'s).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, shift=(0, 9)),), (Task("t", 1, 1),))
    >>> constrained_refusal(p) is None
    True
    >>> print(constrained_refusal(p, config=MarketConfig(contracts="swap"), file="f.toml"))
    f.toml: contracts: swap: not yet under windows, shifts, end points or capacities (use single)
    """
    if not problem.constrained:
        return None
    cfg = config or MarketConfig()
    mode = Mode.parse(mode)
    checks: list[tuple[bool, str, str]] = [
        (problem.objective != "minsum", "objective", f"{problem.objective}: {_NOT_YET} (the market plans minsum)"),
        (problem.metric != "euclidean", "metric", f"{problem.metric}: {_NOT_YET} (the market plans euclidean)"),
        (any(t.together is not None for t in problem.tasks), "tasks", f"joint tasks: {_NOT_YET}"),
        (mode.random_awards, "mode", f"{mode.value}: random awards: {_NOT_YET} (use otnorm, otfirst, otafter, nrta)"),
        (cfg.sync != "round-robin", "sync", f"{cfg.sync}: {_NOT_YET} (use round-robin)"),
        (cfg.contracts != "single", "contracts", f"{cfg.contracts}: {_NOT_YET} (use single)"),
        (cfg.clearing != "paper", "clearing", f"{cfg.clearing}: {_NOT_YET} (use paper)"),
        (cfg.pricing != "insertion", "pricing", f"{cfg.pricing}: {_NOT_YET} (use insertion)"),
        (faults is not None and faults.any(), "faults", f"message faults: {_NOT_YET}"),
    ]
    for bad, name, why in checks:
        if bad:
            return InputError(why, field=name, file=file)
    return None


def unallocated_reasons(problem: Problem, tasks: Iterable[str]) -> dict[str, str]:
    """Why no rover took each of ``tasks`` (ids the OpTrader still holds): ``{id: reason}`` in that order.

    A task that no rover could do even alone is named with
    :func:`marsmarket.timing.unreachable_tasks`' reason; any other did not fit
    into any rover's schedule as the market left it.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("far", 100, 0, window=(0, 50)), Task("near", 1, 0)))
    >>> unallocated_reasons(p, ["far", "near"])["far"]
    "no rover can start it by its window's close (50 s) and finish within its shift"
    """
    alone = unreachable_tasks(problem)
    fits = "no rover could fit it into its schedule (windows, shift, end point or capacity)"
    return {t: alone.get(t, fits) for t in tasks}
