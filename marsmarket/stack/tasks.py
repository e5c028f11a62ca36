"""Task trees of the executive: nodes, constraints, actions, the rock decomposition.

A :class:`Node` is a task; a composite node has children (run one after
another when ``serial``), a leaf carries an :class:`Action` that drives the
behavioural layer.  Synchronisation constraints (Goldberg et al. 2003,
Sec. 2; TDL-style) are attached to nodes:

* serialise: the children of a ``serial`` node run in order;
* ``wait_for``: the node starts only when every named node is done;
* ``start_after``: the node starts only once every named node has started.

Constraints may name nodes on other rovers with :class:`Ref`.

:func:`characterise_rock` is the decomposition of the paper's task:
characterise-rock = navigate (close to the rock, avoiding obstacles),
approach (to the instrument's stand-off), measure (keep still for the
task's duration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

from marsmarket.problem import Task
from marsmarket.stack.skills import Goal

if TYPE_CHECKING:
    from marsmarket.stack.executive import Executive

__all__ = [
    "APPROACH_DISTANCE",
    "STANDOFF",
    "Action",
    "Backoff",
    "Measure",
    "Navigate",
    "Node",
    "NodeState",
    "Ref",
    "RetryPolicy",
    "characterise_rock",
    "survey_point",
]

#: Centre-to-centre distance of rover and rock while measuring, m.
STANDOFF = 0.6
#: Navigation ends this far from the rock; the approach does the rest, m.
APPROACH_DISTANCE = 2.0


class NodeState(StrEnum):
    """Life cycle of a task node."""

    PENDING = "pending"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


@dataclass(frozen=True, slots=True)
class Ref:
    """A node on (possibly) another rover's executive, by rover and node id."""

    rover: str
    node: str


class Action:
    """What a leaf does; the executive calls :meth:`start` and asks :meth:`remaining`."""

    #: Whether the leaf needs the rover's body (only one such leaf runs at a time).
    uses_body = True

    def start(self, ex: Executive, node: Node) -> float:
        """Begin; return the expected duration (s) for the monitor."""
        raise NotImplementedError

    def remaining(self, ex: Executive) -> float | None:
        """Distance left to the goal (m), or ``None`` when progress is not spatial."""
        return None


@dataclass
class Navigate(Action):
    """Drive to ``standoff`` m from ``(x, y)``, on the line from where the rover is."""

    x: float
    y: float
    standoff: float = 0.0
    tol: float = 0.3
    exclude: str = ""
    goal: Goal | None = None

    def start(self, ex: Executive, node: Node) -> float:
        px, py = ex.behaviour_pose()
        dx, dy = self.x - px, self.y - py
        d = math.hypot(dx, dy)
        if d <= self.standoff + self.tol or d <= 1e-9:
            gx, gy = px, py
        else:
            k = (d - self.standoff) / d
            gx, gy = px + dx * k, py + dy * k
        if self.standoff > 0 and not ex.is_free(gx, gy, self.exclude):
            # the stand-off point on the way in is blocked (a neighbouring rock, a crater rim):
            # take the free point of the stand-off circle nearest to the rover
            gx, gy = _free_on_circle(ex, self.x, self.y, self.standoff, px, py, self.exclude, (gx, gy))
        self.goal = Goal(gx, gy, self.tol, self.exclude, node.id)
        ex.behaviour.go_to(self.goal)
        return math.hypot(gx - px, gy - py) / ex.speed

    def remaining(self, ex: Executive) -> float | None:
        if self.goal is None:
            return None
        px, py = ex.behaviour_pose()
        return math.hypot(self.goal.x - px, self.goal.y - py)


def _free_on_circle(
    ex: Executive,
    cx: float,
    cy: float,
    radius: float,
    px: float,
    py: float,
    exclude: str,
    fallback: tuple[float, float],
) -> tuple[float, float]:
    points = [(cx + radius * math.cos(a * math.pi / 18), cy + radius * math.sin(a * math.pi / 18)) for a in range(36)]
    points.sort(key=lambda q: (q[0] - px) ** 2 + (q[1] - py) ** 2)
    for q in points:
        if ex.is_free(q[0], q[1], exclude):
            return q
    return fallback


@dataclass
class Backoff(Navigate):
    """Recovery: drive ``distance`` m sideways-back from the current heading (seeded)."""

    distance: float = 1.5

    def start(self, ex: Executive, node: Node) -> float:
        px, py = ex.behaviour_pose()
        angle = ex.rng_angle()
        self.x, self.y = px + self.distance * math.cos(angle), py + self.distance * math.sin(angle)
        return super().start(ex, node)


@dataclass
class Measure(Action):
    """Keep still for ``duration`` s (the instrument works)."""

    duration: float

    def start(self, ex: Executive, node: Node) -> float:
        ex.behaviour.keep_still(ex.sim.now + self.duration, node.id)
        return self.duration


@dataclass(frozen=True)
class RetryPolicy:
    """Exception handling of a composite node.

    A failure of a child is retried at most ``max_retries`` times; before
    each retry a :class:`Backoff` recovery leaf is inserted (drive sideways
    ``backoff`` m to get free).  When retries are exhausted the node itself
    fails, which hands the exception to its parent (for a root: the task
    goes back to the planning layer).
    """

    max_retries: int = 2
    backoff: float = 1.5


@dataclass(eq=False)
class Node:
    """A task node: composite (``children``) or leaf (``action``).

    Examples
    --------
    >>> n = Node("t", children=[Node("a", action=Measure(1.0)), Node("b", action=Measure(2.0))])
    >>> [c.name for c in n.children], n.serial
    (['a', 'b'], True)
    """

    name: str
    kind: str = "task"
    children: list[Node] = field(default_factory=list)
    action: Action | None = None
    serial: bool = True
    wait_for: list[Node | Ref] = field(default_factory=list)
    start_after: list[Node | Ref] = field(default_factory=list)
    policy: RetryPolicy | None = None
    timeout: float | None = None
    task: str = ""
    # run-time state (set by the executive)
    id: str = ""
    parent: Node | None = field(default=None, repr=False)
    state: NodeState = NodeState.PENDING
    started_at: float = math.nan
    ended_at: float = math.nan
    deadline: float = math.inf
    retries: int = 0
    reason: str = ""

    def walk(self) -> list[Node]:
        """This node and its descendants, depth first."""
        out = [self]
        for c in self.children:
            out.extend(c.walk())
        return out


def characterise_rock(task: Task, policy: RetryPolicy | None = None, timeout: float | None = None) -> Node:
    """The characterise-rock tree: navigate, approach, measure (serial).

    Examples
    --------
    >>> n = characterise_rock(Task("rock-01", 10.0, 5.0, duration=5.0))
    >>> n.name, [c.kind for c in n.children]
    ('rock-01', ['navigate', 'approach', 'measure'])
    """
    return Node(
        task.id,
        kind="characterise-rock",
        task=task.id,
        policy=policy or RetryPolicy(),
        timeout=timeout,
        children=[
            Node("navigate", kind="navigate", action=Navigate(task.x, task.y, APPROACH_DISTANCE, 0.3, task.id)),
            Node("approach", kind="approach", action=Navigate(task.x, task.y, STANDOFF, 0.05, task.id)),
            Node("measure", kind="measure", action=Measure(task.duration)),
        ],
    )


def survey_point(task: Task, policy: RetryPolicy | None = None, timeout: float | None = None) -> Node:
    """A survey waypoint: navigate to it (its sensor sweeps on the way).

    Examples
    --------
    >>> [c.kind for c in survey_point(Task("survey-01", 1.0, 1.0)).children]
    ['navigate']
    """
    return Node(
        task.id,
        kind="survey",
        task=task.id,
        policy=policy or RetryPolicy(),
        timeout=timeout,
        children=[Node("navigate", kind="navigate", action=Navigate(task.x, task.y, 0.0, 0.3))],
    )
