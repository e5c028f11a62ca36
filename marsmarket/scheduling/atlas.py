"""What one rover knows of the field: itself, and the tasks it has been told about.

A rover agent is built from its own :class:`~marsmarket.problem.Rover` only
(docs/architecture.md, "What each agent knows"); a task's data (id,
position, duration, instrument, joint partner) reaches it in the message that
first names the task (a call for bids, an award, a bid), and the trader hands
it to the atlas with :meth:`Atlas.learn`.  Tasks get local indices in the
order the rover learned them; the scheduler works in those.

There is no all-tasks distance matrix: :class:`Distances` computes the
distance of any pair of known tasks from their positions when asked, with
the arithmetic of :class:`~marsmarket.problem.Problem` (so every value is the
one its matrices hold, bit for bit), and the distances from where the rover
is to every known task are kept as one row, extended as tasks arrive and
recomputed when the rover moves.  Memory is O(tasks known) per rover.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from marsmarket.problem import Problem, Rover, Task

__all__ = ["Atlas", "Distances", "Matrix", "TaskConflictError"]


class TaskConflictError(ValueError):
    """A message describes a known task differently from how the rover first learned it."""


def _grown(a: np.ndarray, size: int, fill: Any) -> np.ndarray:
    out = np.full((size, *a.shape[1:]), fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


class Distances:
    """Distances (m) between known tasks, computed on demand from their positions.

    Indexed like the dense matrix it replaces: ``d[i, j]`` (a number), ``d[i, js]``, ``d[is_, js]``
    (element-wise, broadcast as numpy's integer indexing is, so ``d[np.ix_(r, c)]`` is a block), and
    ``d[i]`` (the row of task ``i`` to every known task).

    Examples
    --------
    >>> a = Atlas(Rover("r", 0, 0), [Task("a", 0, 0), Task("b", 3, 4), Task("c", 6, 8)])
    >>> float(a.dist[0, 1]), a.dist[np.ix_([0, 2], [1])].tolist(), a.dist[1].tolist()
    (5.0, [[5.0], [5.0]], [5.0, 0.0, 5.0])
    """

    __slots__ = ("_atlas",)

    def __init__(self, atlas: Atlas) -> None:
        self._atlas = atlas

    def __getitem__(self, key: Any) -> Any:
        atlas = self._atlas
        if isinstance(key, tuple):
            a, b = key
        else:
            a, b = key, slice(None)
        x, y = atlas._x, atlas._y
        if isinstance(b, slice):  # a whole row: only the known tasks
            x, y = x[: atlas.n], y[: atlas.n]
        # the arithmetic of marsmarket.problem._distances, element by element: (xa - xb)^2 + (ya - yb)^2, sqrt
        dx = x[a] - x[b]
        dy = y[a] - y[b]
        return np.sqrt(dx * dx + dy * dy)

    def __len__(self) -> int:
        return self._atlas.n


#: Task-to-task distances as route arithmetic takes them: a problem's dense matrix or a rover's :class:`Distances`.
Matrix = np.ndarray | Distances


class Atlas:
    """One rover's knowledge: its rover, where it is now, and the tasks it has been told about.

    Parameters
    ----------
    rover
        The rover itself (id, start, speed, instruments).
    tasks
        Tasks it knows from the start (a configuration's initial holdings).

    Examples
    --------
    >>> a = Atlas(Rover("r", 0, 0, instruments=frozenset({"camera"})))
    >>> a.learn([Task("a", 3, 4), Task("d", 0, 1, instrument="drill")])
    >>> a.ids, a.capable.tolist(), a.start.tolist()
    (['a', 'd'], [True, False], [5.0, 1.0])
    >>> a.relocate(0.0, 4.0); a.start.tolist()
    [3.0, 3.0]
    """

    def __init__(self, rover: Rover, tasks: Iterable[Task] = ()) -> None:
        if not isinstance(rover, Rover):
            raise TypeError(f"an atlas is of one Rover, got {type(rover).__name__}")
        self.rover = rover
        self.ids: list[str] = []
        self.index: dict[str, int] = {}
        self.tasks: list[Task] = []
        self.n = 0
        self.position = (float(rover.x), float(rover.y))
        self.speed = float(rover.speed)
        size = 16
        self._x = np.zeros(size)
        self._y = np.zeros(size)
        self._durations = np.zeros(size)
        self._capable = np.zeros(size, dtype=bool)
        self._start = np.zeros(size)
        self._windows = np.tile(np.array([0.0, np.inf]), (size, 1))
        self._demands = np.zeros(size)
        self._end = np.zeros(size)
        #: whether the rover or a task it knows has a window, demand, shift, end point or capacity
        #: (the scheduler then plans with them, :mod:`marsmarket.feasible`); never reset
        self.constrained = rover.shift is not None or rover.end != "open" or rover.capacity is not None
        self._listeners: list[Callable[[int], None]] = []
        self.dist = Distances(self)
        self.learn(tasks)

    @classmethod
    def of(cls, problem: Problem, rover: int) -> Atlas:
        """The atlas of rover ``rover`` of ``problem`` told every task, in the problem's order (so its indices
        are the problem's): for tools and tests that study one rover's scheduler on a whole scenario.

        Examples
        --------
        >>> from marsmarket.scenarios import mars
        >>> p = mars(0, rocks=5, rovers=2)
        >>> a = Atlas.of(p, 1)
        >>> a.start.tolist() == p.start_dist[1].tolist()
        True
        >>> a.dist[np.ix_([0, 4], [2])].tolist() == p.dist[[0, 4]][:, [2]].tolist()
        True
        """
        return cls(problem.rovers[rover], problem.tasks)

    # ---------------------------------------------------------------- views (valid until the next learn)
    @property
    def xy(self) -> np.ndarray:
        """Positions of the known tasks, shape (n, 2) (a copy)."""
        return np.column_stack((self._x[: self.n], self._y[: self.n]))

    @property
    def durations(self) -> np.ndarray:
        """Durations (s) of the known tasks."""
        return self._durations[: self.n]

    @property
    def capable(self) -> np.ndarray:
        """Whether this rover carries what each known task needs."""
        return self._capable[: self.n]

    @property
    def start(self) -> np.ndarray:
        """Distances (m) from where the rover is to every known task."""
        return self._start[: self.n]

    @property
    def windows(self) -> np.ndarray:
        """``(open, close)`` of the known tasks, shape (n, 2) (no window: ``(0, inf)``)."""
        return self._windows[: self.n]

    @property
    def demands(self) -> np.ndarray:
        """Demands of the known tasks."""
        return self._demands[: self.n]

    @property
    def end(self) -> np.ndarray:
        """Distances (m) from every known task to the rover's end point (0 if its end is open)."""
        return self._end[: self.n]

    @property
    def capacity(self) -> int:
        """How many tasks the arrays hold before they grow (arrays indexed by task are at least this long)."""
        return int(self._durations.size)

    # ---------------------------------------------------------------- learning
    def on_learn(self, callback: Callable[[int], None]) -> None:
        """Call ``callback(index)`` for every task learned from now on (after :attr:`capacity` has grown to hold
        it): a scheduler keeps its own per-task arrays with the atlas's."""
        self._listeners.append(callback)

    def learn(self, tasks: Iterable[Task]) -> None:
        """Learn ``tasks`` (known ones are checked against what the rover was told, not added).

        Raises :class:`TaskConflictError` if a known task comes with other data.
        """
        index, known = self.index, self.tasks
        fresh: dict[str, Task] = {}
        for t in tasks:
            j = index.get(t.id)
            k = known[j] if j is not None else fresh.setdefault(t.id, t)
            if k is not t and k != t:
                raise TaskConflictError(f"task {t.id!r} does not match what {self.rover.id} was told before")
        if fresh:
            self._add(list(fresh.values()))

    def _add(self, new: list[Task]) -> None:
        """Append ``new`` (all unknown so far), in order, then tell the listeners one index at a time."""
        first, n = self.n, self.n + len(new)
        size = self._durations.size
        while size < n:
            size *= 2
        if size > self._durations.size:
            self._x = _grown(self._x, size, 0.0)
            self._y = _grown(self._y, size, 0.0)
            self._durations = _grown(self._durations, size, 0.0)
            self._capable = _grown(self._capable, size, False)
            self._start = _grown(self._start, size, 0.0)
            self._windows = _grown(self._windows, size, 0.0)
            self._windows[first:, 1] = np.inf
            self._demands = _grown(self._demands, size, 0.0)
            self._end = _grown(self._end, size, 0.0)
        self._x[first:n] = [t.x for t in new]
        self._y[first:n] = [t.y for t in new]
        self._durations[first:n] = [t.duration for t in new]
        self._capable[first:n] = [self.rover.can_do(t) for t in new]
        x, y = self.position
        self._start[first:n] = self._from(x, y, slice(first, n))
        self._windows[first:n] = [t.window or (0.0, np.inf) for t in new]
        self._demands[first:n] = [t.demand for t in new]
        if self.rover.returns:  # marsmarket.problem's end_dist, from the rover's end point
            ex, ey = self.rover.end_xy
            self._end[first:n] = self._from(float(ex), float(ey), slice(first, n))
        self.constrained = self.constrained or any(t.window is not None or t.demand != 0.0 for t in new)
        for j, t in enumerate(new, first):
            self.ids.append(t.id)
            self.index[t.id] = j
        self.tasks.extend(new)
        self.n = n
        for j in range(first, n):
            for callback in self._listeners:
                callback(j)

    def _from(self, x: float, y: float, j: Any) -> Any:
        # marsmarket.problem.distances_from's arithmetic: (x - xt)^2 + (y - yt)^2, sqrt
        dx = x - self._x[j]
        dy = y - self._y[j]
        return np.sqrt(dx * dx + dy * dy)

    def knows(self, task: str) -> bool:
        """Whether the rover has been told about ``task``."""
        return task in self.index

    def indices(self, ids: Sequence[str]) -> list[int]:
        """Local indices of known task ids (unknown ones raise ``KeyError``)."""
        index = self.index
        return [index[t] for t in ids]

    def data(self, ids: Iterable[str]) -> tuple[Task, ...]:
        """The data of known tasks, to send with a message that names them."""
        tasks, index = self.tasks, self.index
        return tuple(tasks[index[t]] for t in ids)

    # ---------------------------------------------------------------- geometry
    def relocate(self, x: float, y: float) -> None:
        """The rover is at ``(x, y)`` now: its distances to every known task are from there."""
        self.position = (float(x), float(y))
        self._start[: self.n] = self._from(self.position[0], self.position[1], slice(0, self.n))

    def distances_from(self, x: float, y: float) -> np.ndarray:
        """Distances (m) from ``(x, y)`` to every known task (a disclosed seller's position)."""
        return np.asarray(self._from(float(x), float(y), slice(0, self.n)), dtype=float)

    def can_do(self, instruments: Sequence[str] | None) -> np.ndarray:
        """Which known tasks a rover with ``instruments`` (``None``: any) can do."""
        if instruments is None:
            return np.ones(self.n, dtype=bool)
        inst = frozenset(instruments)
        return np.array([t.instrument is None or t.instrument in inst for t in self.tasks], dtype=bool)
