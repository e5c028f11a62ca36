"""The physical world: a pymunk 2D field with rocks, craters and rover bodies.

The field is a walled rectangle; rocks are small static circles, craters
(optional) are large static circles that rovers must drive around, which is
what makes real travel longer than the scheduler's straight-line estimate.
Rovers are dynamic bodies with infinite moment (they do not spin); the
behavioural layer's motor skill sets their velocity every control tick and
pymunk resolves contacts.  Rovers do not collide with each other (they are
assumed to give way locally; the paper's cost model has no interference).

The world never advances time on its own: the mission's control loop calls
:meth:`World.step` from the one simulation clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymunk

from marsmarket.errors import InputError
from marsmarket.problem import Problem, Task

__all__ = ["ROCK_RADIUS", "ROVER_RADIUS", "Crater", "World", "make_craters"]

#: Radius of a rover's body, m.
ROVER_RADIUS = 0.35
#: Radius of a rock, m.
ROCK_RADIUS = 0.15
_ROVER_GROUP = 1


@dataclass(frozen=True, slots=True)
class Crater:
    """A circular obstacle: centre and radius in metres.

    Examples
    --------
    >>> Crater(10.0, 20.0, 4.0).radius
    4.0
    """

    x: float
    y: float
    radius: float


def make_craters(
    problem: Problem,
    n: int,
    seed: int = 0,
    radius: tuple[float, float] = (3.0, 7.0),
    extra_points: Sequence[tuple[float, float]] = (),
) -> tuple[Crater, ...]:
    """Place ``n`` non-overlapping craters on the field, seeded.

    A crater keeps clear of every rock, every rover start, the field's edge
    and the other craters by at least 2 m, so every rock stays reachable.

    Parameters
    ----------
    problem
        The field, its rocks and rover starts.
    n
        Number of craters (>= 0); fewer are placed when the field is full.
    seed
        Seed of the placement.
    radius
        Range of radii, m.
    extra_points
        More points to keep clear of (e.g. hidden rocks of a survey).

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> cs = make_craters(mars(0), 5, seed=1)
    >>> len(cs), all(3.0 <= c.radius <= 7.0 for c in cs)
    (5, True)
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= 1000:
        raise InputError(f"must be an integer in [0, 1000], got {n!r}", field="obstacles")
    rng = np.random.default_rng(seed)
    keep = [(float(x), float(y)) for x, y in problem.task_xy] + [(float(x), float(y)) for x, y in problem.rover_xy]
    keep += [(float(x), float(y)) for x, y in extra_points]
    pts = np.array(keep, dtype=float).reshape(-1, 2)
    out: list[Crater] = []
    clear = 2.0
    for _ in range(200 * max(n, 1)):
        if len(out) >= n:
            break
        r = float(rng.uniform(*radius))
        x = float(rng.uniform(r + clear, problem.width - r - clear))
        y = float(rng.uniform(r + clear, problem.height - r - clear))
        if len(pts) and float(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y))) < r + clear:
            continue
        if any(math.hypot(c.x - x, c.y - y) < c.radius + r + 2 * clear for c in out):
            continue
        out.append(Crater(x, y, r))
    return tuple(out)


class World:
    """The pymunk space of one mission.

    Parameters
    ----------
    problem
        Rover starts and (known) rocks.
    craters
        Obstacles.
    hidden_rocks
        Rocks that exist but are not tasks yet (a survey discovers them).
    not_rocks
        Task ids that are places, not rocks (survey waypoints).

    Attributes
    ----------
    obstacles : ndarray, shape (k, 3)
        ``x, y, radius`` of every rock, then every crater.
    obstacle_keys : list of str
        Task id of each rock obstacle, ``""`` for craters.

    Examples
    --------
    >>> from marsmarket.problem import Rover
    >>> w = World(Problem((Rover("r1", 0.0, 0.0),), ()))
    >>> w.set_velocity(0, 1.0, 0.0); w.step(1.0); round(w.pose(0)[0], 6)
    1.0
    """

    def __init__(
        self,
        problem: Problem,
        craters: Sequence[Crater] = (),
        hidden_rocks: Sequence[Task] = (),
        not_rocks: frozenset[str] = frozenset(),
    ) -> None:
        self.problem = problem
        self.craters = tuple(craters)
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        static = self.space.static_body
        pad = 3.0
        lo_x = min(0.0, float(problem.rover_xy[:, 0].min())) - pad
        lo_y = min(0.0, float(problem.rover_xy[:, 1].min())) - pad
        hi_x = max(problem.width, float(problem.rover_xy[:, 0].max())) + pad
        hi_y = max(problem.height, float(problem.rover_xy[:, 1].max())) + pad
        corners = [(lo_x, lo_y), (hi_x, lo_y), (hi_x, hi_y), (lo_x, hi_y)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            self.space.add(pymunk.Segment(static, a, b, 0.5))
        rocks = [t for t in problem.tasks if t.id not in not_rocks] + list(hidden_rocks)
        rows: list[tuple[float, float, float]] = []
        self.obstacle_keys: list[str] = []
        for t in rocks:
            self.space.add(pymunk.Circle(static, ROCK_RADIUS, (t.x, t.y)))
            rows.append((t.x, t.y, ROCK_RADIUS))
            self.obstacle_keys.append(t.id)
        for c in self.craters:
            self.space.add(pymunk.Circle(static, c.radius, (c.x, c.y)))
            rows.append((c.x, c.y, c.radius))
            self.obstacle_keys.append("")
        self.obstacles = np.array(rows, dtype=float).reshape(-1, 3)
        self.bodies: list[pymunk.Body] = []
        for r in problem.rovers:
            body = pymunk.Body(100.0, math.inf)
            body.position = (r.x, r.y)
            shape = pymunk.Circle(body, ROVER_RADIUS)
            shape.filter = pymunk.ShapeFilter(group=_ROVER_GROUP)
            shape.friction = 0.0
            self.space.add(body, shape)
            self.bodies.append(body)
        self.speeds = [r.speed for r in problem.rovers]
        self._bogged_until = [-math.inf] * problem.n_rovers
        self._stopped = [False] * problem.n_rovers
        self.now = 0.0

    # ------------------------------------------------------------ sensing
    def pose(self, rover: int) -> tuple[float, float]:
        """Position ``(x, y)`` of rover ``rover`` (index in the problem)."""
        p = self.bodies[rover].position
        return float(p.x), float(p.y)

    def obstacles_near(
        self, x0: float, y0: float, x1: float, y1: float, margin: float
    ) -> list[tuple[float, float, float, str]]:
        """Obstacles within ``margin`` (plus their radius) of the segment (x0, y0)-(x1, y1).

        Examples
        --------
        >>> from marsmarket.problem import Rover
        >>> w = World(Problem((Rover("r", 0, 0),), (Task("a", 5, 1),)))
        >>> [k for *_, k in w.obstacles_near(0, 0, 10, 0, 1.0)]
        ['a']
        """
        obs = self.obstacles
        if not len(obs):
            return []
        dx, dy = x1 - x0, y1 - y0
        seg2 = dx * dx + dy * dy
        px, py = obs[:, 0] - x0, obs[:, 1] - y0
        t = np.clip((px * dx + py * dy) / seg2, 0.0, 1.0) if seg2 > 0 else np.zeros(len(obs))
        d = np.hypot(px - t * dx, py - t * dy)
        keep = np.flatnonzero(d <= obs[:, 2] + margin)
        return [(float(obs[i, 0]), float(obs[i, 1]), float(obs[i, 2]), self.obstacle_keys[i]) for i in keep]

    def clearance(self, x: float, y: float, exclude: str = "") -> float:
        """Distance from ``(x, y)`` to the nearest obstacle's surface (``exclude``: a rock id to ignore).

        Examples
        --------
        >>> from marsmarket.problem import Rover
        >>> w = World(Problem((Rover("r", 0, 0),), (Task("a", 1, 0), Task("b", 5, 0))))
        >>> round(w.clearance(0.0, 0.0, exclude="a"), 6)
        4.85
        """
        obs = self.obstacles
        if not len(obs):
            return math.inf
        d = np.hypot(obs[:, 0] - x, obs[:, 1] - y) - obs[:, 2]
        if exclude:
            d = d[[k != exclude for k in self.obstacle_keys]]
        return float(d.min()) if len(d) else math.inf

    # ------------------------------------------------------------ acting
    def set_velocity(self, rover: int, vx: float, vy: float) -> None:
        """Motor command: drive at ``(vx, vy)`` (clipped to the rover's speed)."""
        if self._stopped[rover] or self._bogged_until[rover] > self.now:
            self.bodies[rover].velocity = (0.0, 0.0)
            return
        s = math.hypot(vx, vy)
        top = self.speeds[rover]
        if s > top:
            vx, vy = vx * top / s, vy * top / s
        self.bodies[rover].velocity = (vx, vy)

    def bog(self, rover: int, until: float) -> None:
        """Fault: rover ``rover`` is stuck (wheels bogged on an obstacle) until ``until``."""
        self._bogged_until[rover] = until
        self.bodies[rover].velocity = (0.0, 0.0)

    def bogged(self, rover: int) -> bool:
        """Whether rover ``rover`` is stuck now."""
        return self._bogged_until[rover] > self.now

    def stop(self, rover: int) -> None:
        """Rover ``rover`` is dead: it never moves again."""
        self._stopped[rover] = True
        self.bodies[rover].velocity = (0.0, 0.0)

    def step(self, dt: float) -> None:
        """Advance the physics by ``dt`` seconds (called by the control loop only)."""
        for k, body in enumerate(self.bodies):
            if self._bogged_until[k] > self.now or self._stopped[k]:
                body.velocity = (0.0, 0.0)
        self.space.step(dt)
        self.now += dt
