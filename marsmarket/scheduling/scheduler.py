"""The scheduler of one rover: the trader's oracle for feasibility and cost.

It answers the RoboTrader's questions (Goldberg et al. 2003, Sec. 3): can
this rover do the task, what does adding it cost, what does removing one
save; and it keeps the rover's schedule, an open path from its position.

Prices are conservative estimates the market can rely on: the cost of adding
a task is its cheapest insertion into the current schedule, the saving of
removing one is splicing it out.  After every change the schedule is
re-optimised starting from exactly that route, so the real cost is never
above the estimate; this is what makes every accepted trade lower the true
total cost.  (With ``pricing="whistling"`` the WHISTLING scheduler finds
both by its search and keeps the routes it priced, with the same guarantee:
:mod:`marsmarket.scheduling.pricing`.)

Two schedulers share this interface:

* :class:`~marsmarket.scheduling.whistling_scheduler.WhistlingScheduler`
  re-optimises with WHISTLING (VBSS) after each change (the paper's
  scheduler); the schedule was a local optimum before the change, so its
  local search examines only the edges the change made;
* :class:`InsertionScheduler` only inserts and splices (deterministic
  cheapest insertion, a fast baseline).

Under windows, a shift, an end point or a capacity (the atlas is
:attr:`~marsmarket.scheduling.atlas.Atlas.constrained`) the prices are the
change of the min-sum cost, the leg to the end point included, with
constant-time feasibility checks (:mod:`marsmarket.feasible`: Savelsbergh's
forward time slack): a task that fits nowhere costs ``inf`` (no bid), a
removal always fits.  Re-optimisation keeps the route feasible
(:mod:`marsmarket.scheduling.timed`).  Bundles, swaps and pair schedules are
not priced under constraints yet: they cost ``inf``, so they never trade.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from marsmarket.errors import InputError
from marsmarket.feasible import RoverTimes, timed_insertions, timed_removals, timed_schedule
from marsmarket.insertion import cheapest_insertion
from marsmarket.scheduling.atlas import Atlas
from marsmarket.scheduling.bundles import best_bundle_insertion, bundle_insertion_costs, bundle_removal_saving
from marsmarket.scheduling.pricing import PRICINGS
from marsmarket.scheduling.rendezvous import arrival_times, waits_behind
from marsmarket.scheduling.routes import removal_deltas
from marsmarket.scheduling.swaps import exchange_matrix
from marsmarket.scheduling.whistling import WhistlingParams

__all__ = ["InsertionScheduler", "Scheduler", "SchedulerSpec", "make_scheduler"]


class Scheduler(Protocol):
    """What a RoboTrader asks of its rover's scheduler (task indices of its :class:`Atlas`, seconds).

    ``version`` counts the changes of the schedule or of the rover's
    position: prices asked twice at one version are the same.  ``pricing``
    says how prices are found (:data:`~marsmarket.scheduling.pricing.PRICINGS`).
    """

    atlas: Atlas
    name: str
    version: int
    pricing: str

    @property
    def route(self) -> tuple[int, ...]:
        """The current schedule (task indices in execution order)."""
        ...

    def feasible(self, task: int) -> bool:
        """Whether the rover can do ``task`` (it has the instrument)."""
        ...

    def cost(self) -> float:
        """Cost (s) of the current schedule."""
        ...

    def add_costs(self, tasks: np.ndarray, best: int = 0) -> np.ndarray:
        """Marginal cost (s) of adding each task; ``inf`` where infeasible or held.

        ``best > 0``: only the ``best`` lowest prices will be used (a search may spend its
        budget on the cheapest candidates; every price returned is one the rover can meet).
        """
        ...

    def removal_savings(self, tasks: Sequence[int]) -> np.ndarray:
        """Cost (s) saved by removing each of ``tasks`` (held) alone (a seller's reserves)."""
        ...

    def add(self, task: int) -> None:
        """Add ``task`` to the schedule."""
        ...

    def remove(self, task: int) -> None:
        """Remove ``task`` from the schedule."""
        ...

    def relocate(self, x: float, y: float) -> None:
        """The rover is at ``(x, y)`` now: price and measure the schedule from there."""
        ...

    def position(self) -> tuple[float, float]:
        """Where the schedule starts: the rover's start, or where :meth:`relocate` last put it."""
        ...

    def bundle_cost(self, tasks: Sequence[int]) -> float:
        """Cost (s) of inserting all of ``tasks`` (1-3) at once, exactly; ``inf`` if one is infeasible or held."""
        ...

    def bundle_costs(self, bundles: Sequence[tuple[int, ...]]) -> np.ndarray:
        """:meth:`bundle_cost` of each bundle (vectorised per bundle size)."""
        ...

    def add_bundle(self, tasks: Sequence[int]) -> None:
        """Add all of ``tasks`` where :meth:`bundle_cost` priced them."""
        ...

    def bundle_saving(self, tasks: Sequence[int]) -> float:
        """Cost (s) saved by splicing all of ``tasks`` (held) out at once."""
        ...

    def remove_bundle(self, tasks: Sequence[int]) -> None:
        """Remove all of ``tasks`` at once."""
        ...

    def exchange_costs(self, out: int, tasks: np.ndarray) -> np.ndarray:
        """Cost change (s) of splicing held ``out`` out and inserting each of ``tasks`` at its cheapest
        place in what is left (a swap's side); ``inf`` where infeasible or held, or if ``out`` is not held."""
        ...

    def exchange_table(self, tasks: np.ndarray) -> np.ndarray:
        """:meth:`exchange_costs` for every task of the route (rows, in route order) at once."""
        ...

    def exchange(self, out: int, task: int) -> None:
        """Splice ``out`` out and insert ``task`` where :meth:`exchange_costs` priced it, in one step."""
        ...

    def release(self, task: int) -> None:
        """Splice ``task`` out without re-optimising (a swap's proposer, until the other task arrives)."""
        ...

    def starts(self) -> np.ndarray:
        """Distances (m) from the rover's position to every task."""
        ...

    def order_cost(self, order: Sequence[int]) -> float:
        """Cost (s) of doing ``order`` from the rover's position; ``inf`` if it cannot do one of them."""
        ...

    def adopt(self, order: Sequence[int]) -> None:
        """Make ``order`` the schedule (a pair contract's route), then re-optimise (never dearer)."""
        ...

    def partner_waiting(self, task: int) -> None:
        """The partner of held joint ``task`` is at the rock, waiting: price its idle time from now on
        (:mod:`marsmarket.scheduling.rendezvous`)."""
        ...


class _RouteScheduler:
    """Shared state and pricing; subclasses decide how to re-optimise."""

    pricing = "insertion"

    def __init__(self, atlas: Atlas) -> None:
        self.atlas = atlas
        self.name = atlas.rover.id
        self._speed = atlas.speed
        self._route: list[int] = []
        self._held: set[int] = set()
        size = atlas.capacity
        self._blocked = np.ones(size, dtype=bool)  # tasks it cannot take: incapable, held, or not known
        self._blocked[: atlas.n] = ~atlas.capable
        # insertion prices of the current route (NaN: not priced yet); a rover is asked for the
        # same tasks in auction after auction while its route stays the same
        self._prices = np.full(size, np.nan)
        self._bundle_prices: dict[tuple[int, ...], float] = {}  # likewise for bundles
        self._waited: set[int] = set()  # held joint tasks whose partner waits at the rock (rendezvous.py)
        self.version = 0
        atlas.on_learn(self._learned)

    def _learned(self, task: int) -> None:
        """The rover was told about a new task (its atlas's index ``task``)."""
        if task >= self._prices.size:
            size = self.atlas.capacity
            self._blocked = np.concatenate((self._blocked, np.ones(size - self._blocked.size, dtype=bool)))
            self._prices = np.concatenate((self._prices, np.full(size - self._prices.size, np.nan)))
        self._blocked[task] = not self.atlas.capable[task]
        self._prices[task] = np.nan

    @property
    def route(self) -> tuple[int, ...]:
        return tuple(self._route)

    @property
    def timed(self) -> bool:
        """Whether the rover plans with windows, a shift, an end point or a capacity (:mod:`marsmarket.feasible`)."""
        return self.atlas.constrained

    def times(self) -> RoverTimes:
        """The rover and every task it knows, as the timed arithmetic takes them (valid until the next learn)."""
        a = self.atlas
        r = a.rover
        s0, s1 = r.shift or (0.0, float("inf"))
        return RoverTimes(
            start=a.start,
            dist=a.dist,
            end=a.end,
            durations=a.durations,
            windows=a.windows,
            demands=a.demands,
            capable=a.capable,
            speed=self._speed,
            shift_start=float(s0),
            shift_end=float(s1),
            capacity=float("inf") if r.capacity is None else float(r.capacity),
            returns=r.returns,
        )

    def feasible(self, task: int) -> bool:
        return bool(self.atlas.capable[task])

    def cost(self) -> float:
        if not self._route:
            return 0.0
        if self.timed:
            return timed_schedule(self.times(), self._route).cost
        r = np.asarray(self._route, dtype=np.intp)
        a = self.atlas
        length = float(a.start[r[0]] + a.dist[r[:-1], r[1:]].sum())
        return length / self._speed + float(a.durations[r].sum())

    def add_costs(self, tasks: np.ndarray, best: int = 0) -> np.ndarray:
        tasks = np.asarray(tasks, dtype=np.intp)
        cached = self._prices[tasks]
        todo = np.isnan(cached)
        if todo.any():
            fresh = tasks[todo]
            cost, _ = self._insertions(fresh)
            cost[self._blocked[fresh]] = np.inf
            self._prices[fresh] = cost
            cached[todo] = cost
        return cached

    def _insertion(self, route: Sequence[int], tasks: Sequence[int] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.timed:
            cost, pos, _ = timed_insertions(self.times(), route, tasks)
            return cost, pos
        a = self.atlas
        return cheapest_insertion(a.start, a.dist, route, tasks, self._speed, a.durations)

    def _insertions(self, tasks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cheapest insertion cost and position of each task; while a partner waits, the delay it is put
        off by counts too, and the cheapest place after the last waited task is the other choice."""
        a, route = self.atlas, self._route
        cost, pos = self._insertion(route, tasks)
        if self._waited:
            cost = cost * (1 + waits_behind(route, self._waited, pos))
            last = max(i for i, t in enumerate(route) if t in self._waited)
            later, at = cheapest_insertion(
                a.dist[route[last]], a.dist, route[last + 1 :], tasks, self._speed, a.durations
            )
            cost, pos = np.minimum(cost, later), np.where(later < cost, at + last + 1, pos)
        return cost, pos

    def _changed(self) -> None:
        """The route or the rover's position changed: every price is stale."""
        self._waited &= self._held
        self._prices.fill(np.nan)
        self._bundle_prices.clear()
        self.version += 1

    def removal_savings(self, tasks: Sequence[int]) -> np.ndarray:
        route, a = self._route, self.atlas
        where = {t: i for i, t in enumerate(route)}
        pos = np.array([where[t] for t in tasks], dtype=np.intp)
        if not pos.size:
            return np.zeros(0)
        if self.timed:
            return np.asarray(timed_removals(self.times(), route)[pos], dtype=float)
        saving = (
            removal_deltas(a.start, a.dist, route)[pos] / self._speed + a.durations[np.asarray(tasks, dtype=np.intp)]
        )
        if self._waited:
            saving = saving * (1 + waits_behind(route, self._waited, pos + 1))
        return np.asarray(saving, dtype=float)

    def partner_waiting(self, task: int) -> None:
        if task in self._held and task not in self._waited:
            self._waited.add(task)
            self._changed()

    def _with_wait(self, route: Sequence[int]) -> float:
        """The route's cost plus the arrival times at the waited tasks (each partner's idle grows with them)."""
        a = self.atlas
        waits = arrival_times(a.start, a.dist, route, self._speed, a.durations, self._waited)
        return self.order_cost(route) + waits

    def _reoptimise_waiting(self, changed: list[int]) -> None:
        """Re-optimise; while a partner waits, keep the new route only if it puts nobody off for more."""
        before = list(self._route)
        self._reoptimise(changed)
        if self._waited and self._with_wait(self._route) > self._with_wait(before) + 1e-9:
            self._route = before

    def add(self, task: int) -> None:
        if task in self._held:
            raise ValueError(f"task {task} already scheduled on rover {self.name}")
        if not self.atlas.capable[task]:
            raise ValueError(f"rover {self.name} cannot do task {task}")
        # insert exactly where add_costs priced it, then improve from that route
        cost, pos = self._insertions(np.array([task], dtype=np.intp))
        if not cost[0] < np.inf:
            raise ValueError(f"rover {self.name} cannot fit task {task} into its schedule")
        self._route.insert(int(pos[0]), task)
        self._held.add(task)
        self._blocked[task] = True
        self._reoptimise_waiting([task])
        self._changed()

    def _splice(self, task: int) -> int:
        """Take ``task`` out of the route (its neighbours joined); where it was."""
        pos = self._route.index(task)
        del self._route[pos]
        self._held.discard(task)
        self._blocked[task] = False
        return pos

    def remove(self, task: int) -> None:
        pos = self._splice(task)
        # the splice joined the removed task's neighbours
        self._reoptimise_waiting(self._route[max(0, pos - 1) : pos + 1])
        self._changed()

    def bundle_cost(self, tasks: Sequence[int]) -> float:
        return float(self.bundle_costs([tuple(tasks)])[0])

    def bundle_costs(self, bundles: Sequence[tuple[int, ...]]) -> np.ndarray:
        out = np.full(len(bundles), np.inf)
        if self.timed:  # not priced under constraints (module notes)
            return out
        known = self._bundle_prices
        ok = [i for i, b in enumerate(bundles) if len(set(b)) == len(b) and not self._blocked[list(b)].any()]
        todo = [i for i in ok if tuple(bundles[i]) not in known]
        a = self.atlas
        for size in sorted({len(bundles[i]) for i in todo}):
            same = [i for i in todo if len(bundles[i]) == size]
            costs = bundle_insertion_costs(
                a.start, a.dist, self._route, np.array([bundles[i] for i in same]), self._speed, a.durations
            )
            known.update(zip((tuple(bundles[i]) for i in same), costs.tolist(), strict=True))
        for i in ok:
            out[i] = known[tuple(bundles[i])]
        return out

    def _bundle_insertion(self, tasks: Sequence[int]) -> tuple[float, list[int]]:
        a = self.atlas
        return best_bundle_insertion(a.start, a.dist, self._route, tasks, self._speed, a.durations)

    def add_bundle(self, tasks: Sequence[int]) -> None:
        if any(self._blocked[t] for t in tasks) or len(set(tasks)) != len(tasks):
            raise ValueError(f"rover {self.name} cannot take bundle {list(tasks)}")
        _, self._route = self._bundle_insertion(tasks)  # exactly where bundle_cost priced it
        self._held.update(tasks)
        self._blocked[list(tasks)] = True
        self._reoptimise(list(tasks))
        self._changed()

    def bundle_saving(self, tasks: Sequence[int]) -> float:
        a = self.atlas
        return bundle_removal_saving(a.start, a.dist, self._route, tasks, self._speed, a.durations)

    def remove_bundle(self, tasks: Sequence[int]) -> None:
        gone = set(tasks)
        if not gone <= self._held:
            raise ValueError(f"rover {self.name} does not hold all of {sorted(gone)}")
        neighbours = [
            t for i, t in enumerate(self._route) if t not in gone and (
                (i > 0 and self._route[i - 1] in gone) or (i + 1 < len(self._route) and self._route[i + 1] in gone)
            )
        ]  # fmt: skip
        self._route = [t for t in self._route if t not in gone]
        self._held -= gone
        self._blocked[list(gone)] = False
        self._reoptimise(neighbours)  # the splices joined these
        self._changed()

    def exchange_costs(self, out: int, tasks: np.ndarray) -> np.ndarray:
        tasks = np.asarray(tasks, dtype=np.intp)
        if out not in self._held:
            return np.full(tasks.size, np.inf)
        return self.exchange_table(tasks)[self._route.index(out)]

    def exchange_table(self, tasks: np.ndarray) -> np.ndarray:
        tasks = np.asarray(tasks, dtype=np.intp)
        if self.timed:  # not priced under constraints (module notes)
            return np.full((len(self._route), tasks.size), np.inf)
        a = self.atlas
        table = exchange_matrix(a.start, a.dist, self._route, tasks, self._speed, a.durations)
        table[:, self._blocked[tasks]] = np.inf  # incapable, or held
        return table

    def exchange(self, out: int, task: int) -> None:
        if task in self._held or not self.atlas.capable[task] or out not in self._held:
            raise ValueError(f"rover {self.name} cannot exchange task {out} for {task}")
        pos = self._route.index(out)
        rest = self._route[:pos] + self._route[pos + 1 :]
        joined = rest[max(0, pos - 1) : pos + 1]  # the splice joined these
        _, at = self._insertion(rest, [task])
        rest.insert(int(at[0]), task)  # exactly where exchange_costs priced it
        self._route = rest
        self._held.discard(out)
        self._held.add(task)
        self._blocked[out] = False
        self._blocked[task] = True
        self._reoptimise([task, *joined])
        self._changed()

    def release(self, task: int) -> None:
        self._splice(task)
        self._changed()

    def starts(self) -> np.ndarray:
        return self.atlas.start

    def order_cost(self, order: Sequence[int]) -> float:
        if not len(order):
            return 0.0
        r = np.asarray(order, dtype=np.intp)
        a = self.atlas
        if not a.capable[r].all() or self.timed:  # a pair's schedule is not priced under constraints yet
            return float("inf")
        length = float(a.start[r[0]] + a.dist[r[:-1], r[1:]].sum())
        return length / self._speed + float(a.durations[r].sum())

    def adopt(self, order: Sequence[int]) -> None:
        route = [int(t) for t in order]
        a = self.atlas
        if len(set(route)) != len(route) or not a.capable[route].all():
            raise ValueError(f"rover {self.name} cannot take the schedule {route}")
        self._route = route
        self._held = set(route)
        self._blocked[:] = True
        self._blocked[: a.n] = ~a.capable
        self._blocked[route] = True
        self._reoptimise(list(route))
        self._changed()

    def position(self) -> tuple[float, float]:
        return self.atlas.position

    def relocate(self, x: float, y: float) -> None:
        here = (float(x), float(y))
        if here != self.atlas.position:
            self.atlas.relocate(*here)
            self._changed()

    def _reoptimise(self, changed: list[int]) -> None:  # pragma: no cover - overridden
        """Improve the route; only the edges at ``changed`` are new since the last optimum."""
        raise NotImplementedError


class InsertionScheduler(_RouteScheduler):
    """Deterministic cheapest insertion and splicing, no re-optimisation.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> s = InsertionScheduler(Atlas(Rover("r", 0, 0), [Task("a", 2, 0), Task("b", 1, 0)]))
    >>> s.add(0); s.add(1); s.route, s.cost()
    ((1, 0), 2.0)
    """

    def _reoptimise(self, changed: list[int]) -> None:
        return None


@dataclass(frozen=True)
class SchedulerSpec:
    """Which scheduler every rover runs, and its parameters.

    Examples
    --------
    >>> SchedulerSpec("insertion").kind
    'insertion'
    """

    kind: Literal["whistling", "insertion"] = "whistling"
    whistling: WhistlingParams = field(default_factory=WhistlingParams)

    def __post_init__(self) -> None:
        if self.kind not in ("whistling", "insertion"):
            raise InputError(f"must be 'whistling' or 'insertion', got {self.kind!r}", field="scheduler")


def make_scheduler(
    spec: SchedulerSpec, atlas: Atlas, rng: np.random.Generator, pricing: str = "insertion"
) -> Scheduler:
    """Build the scheduler ``spec`` names for the rover of ``atlas``, pricing as ``pricing`` says.

    Examples
    --------
    >>> from marsmarket.problem import Rover
    >>> s = make_scheduler(SchedulerSpec(), Atlas(Rover("r", 0, 0)), np.random.default_rng(0))
    >>> type(s).__name__
    'WhistlingScheduler'
    >>> make_scheduler(SchedulerSpec("insertion"), s.atlas, s.rng, "whistling")
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: pricing: whistling pricing needs the whistling scheduler, not insertion
    """
    if pricing not in PRICINGS:
        raise InputError(f"must be one of {', '.join(PRICINGS)}, got {pricing!r}", field="pricing")
    if spec.kind == "insertion":
        if pricing != "insertion":
            raise InputError(f"{pricing} pricing needs the whistling scheduler, not insertion", field="pricing")
        return InsertionScheduler(atlas)
    from marsmarket.scheduling.whistling_scheduler import WhistlingScheduler  # it builds on this module

    return WhistlingScheduler(atlas, spec.whistling, rng, pricing)
