"""Scenario generators: a Mars rock field in the spirit of the paper's experiment, and variations of it.

Goldberg et al. (2003, Sec. 5.2) say only this about their setup: "6 rovers
start clustered near the center of a rock field; 1 OpTrader initially
allocates 50 rocks with known locations", with 8 s auctions.  They give no
field size, no rock durations, no start spread, no speed and no epsilon.
Every number below (100 m field, 5 s per rock, a 5 m start disc, 1 m/s) is
**our** choice; with them the market's total costs come out on the
paper's scale (about 800 s for 50 rocks).  ``notebooks/gaps.py`` tests how
each choice moves the numbers of the paper's Table 1.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from marsmarket.problem import Problem, Rover, Task
from marsmarket.validate import integer, number

__all__ = ["MARS_CLUSTER_RADIUS", "MARS_DURATION", "MARS_FIELD", "SOL", "constrain", "joint", "mars"]

#: Side of the square field, m (our choice; the paper gives no size).
MARS_FIELD = 100.0
#: Seconds to characterise one rock (our choice; the paper gives no durations).
MARS_DURATION = 5.0
#: One Mars solar day, s (88 775.244 s); the default shift and the horizon of illumination windows.
SOL = 88775.0
#: Radius of the rovers' start disc around the centre, m (our choice; the paper: "clustered near the center").
MARS_CLUSTER_RADIUS = 5.0


def mars(
    seed: int = 0,
    rocks: int = 50,
    rovers: int = 6,
    *,
    cluster_radius: float = MARS_CLUSTER_RADIUS,
    speed: float = 1.0,
    duration: float = MARS_DURATION,
    size: float = MARS_FIELD,
) -> Problem:
    """A Mars rock-characterisation field like the experiment of Goldberg et al. (2003).

    The paper's setup gives the counts (6 rovers clustered near the centre,
    50 rocks) and nothing else; the rest are our defaults: a ``size`` x
    ``size`` field (100 m); ``rovers`` rovers placed uniformly at random in
    the disc of radius ``cluster_radius`` (5 m) around the centre; ``rocks``
    rocks uniform over the field, each taking ``duration`` (5 s) to
    characterise; every rover drives at ``speed`` (1 m/s) and can do every rock.

    Parameters
    ----------
    seed
        Seed of the field; the same seed gives the same field.
    rocks, rovers
        Numbers of rocks (>= 0) and rovers (>= 1).
    cluster_radius
        Radius of the start disc; 0 puts every rover at the centre, half the
        field size and more spreads them over the field (clipped to it).
    speed, duration, size
        Rover speed (m/s), seconds per rock, and the side of the field (m).

    Examples
    --------
    >>> p = mars(seed=1)
    >>> p.n_tasks, p.n_rovers, p.tasks[0].duration
    (50, 6, 5.0)
    >>> bool(np.all(np.hypot(p.rover_xy[:, 0] - 50, p.rover_xy[:, 1] - 50) <= 5))
    True
    """
    rocks = integer(rocks, "rocks", low=0, high=100_000)
    rovers = integer(rovers, "rovers", low=1, high=10_000)
    cluster_radius = number(cluster_radius, "cluster_radius", low=0.0, high=1e6)
    size = number(size, "size", low=0.0, low_open=True, high=1e6)
    duration = number(duration, "duration", low=0.0, high=1e6)
    rng = np.random.default_rng(seed)
    c = size / 2.0
    # uniform in a disc: radius ~ R sqrt(U), angle uniform
    radius = cluster_radius * np.sqrt(rng.random(rovers))
    angle = 2.0 * np.pi * rng.random(rovers)
    rx = np.clip(c + radius * np.cos(angle), 0.0, size)
    ry = np.clip(c + radius * np.sin(angle), 0.0, size)
    xy = rng.random((rocks, 2)) * size
    width = max(2, len(str(rocks)))
    return Problem(
        tuple(Rover(f"r{i + 1}", float(rx[i]), float(ry[i]), speed) for i in range(rovers)),
        tuple(Task(f"rock-{i + 1:0{width}d}", float(xy[i, 0]), float(xy[i, 1]), duration) for i in range(rocks)),
        name=f"mars-{seed}",
        width=size,
        height=size,
    )


def joint(
    seed: int = 0,
    rocks: int = 20,
    rovers: int = 4,
    *,
    pairs: int = 4,
    size: float = MARS_FIELD,
    duration: float = MARS_DURATION,
) -> Problem:
    """A field where some rocks need two instruments on two rovers at the same time.

    Half the rovers (rounded up) carry a ``spectrometer``, the others a
    ``camera``.  Of the ``rocks`` rocks, ``pairs`` are joint measurements:
    each is two tasks at the same place, ``<rock>-spec`` (spectrometer) and
    ``<rock>-cam`` (camera), that name each other as ``together``; the rover
    that arrives first waits for the other (its executive waits for the
    partner's arrival, across rovers).  The other rocks need one of the two
    instruments, alternately.  The rest of the setup is :func:`mars`'s.

    Examples
    --------
    >>> p = joint(0, rocks=6, rovers=2, pairs=2)
    >>> [t.id for t in p.tasks][:2], p.tasks[0].together
    (['rock-01-spec', 'rock-01-cam'], 'rock-01-cam')
    """
    rocks = integer(rocks, "rocks", low=0, high=100_000)
    rovers = integer(rovers, "rovers", low=2, high=10_000)
    pairs = integer(pairs, "pairs", low=0, high=rocks)
    base = mars(seed, rocks, rovers, size=size, duration=duration)
    kinds = ("spectrometer", "camera")
    crew = tuple(Rover(r.id, r.x, r.y, r.speed, frozenset({kinds[k % 2]})) for k, r in enumerate(base.rovers))
    tasks: list[Task] = []
    for j, t in enumerate(base.tasks):
        if j < pairs:
            spec, cam = f"{t.id}-spec", f"{t.id}-cam"
            tasks.append(Task(spec, t.x, t.y, t.duration, "spectrometer", together=cam))
            tasks.append(Task(cam, t.x, t.y, t.duration, "camera", together=spec))
        else:
            tasks.append(Task(t.id, t.x, t.y, t.duration, kinds[j % 2]))
    return Problem(crew, tuple(tasks), name=f"joint-{seed}", width=size, height=size)


def constrain(
    problem: Problem,
    seed: int = 0,
    *,
    windows: float | None = None,
    shift: float | None = None,
    returns: bool = False,
    capacity: int | None = None,
) -> Problem:
    """A field with a rover day's constraints: illumination windows, a shift, a return to the lander, sample tubes.

    Parameters
    ----------
    problem
        The field (e.g. :func:`mars` or :func:`joint`); positions and durations are kept.
    seed
        Seed of the windows (a stream of its own: the same field and seed give the same windows).
    windows
        Each rock is lit for ``windows`` seconds, opening uniformly at random
        in ``[0, horizon - windows]``; the horizon is ``shift``, else one
        :data:`SOL`.  ``None``: no windows.  The two halves of a joint
        rock (``together``) share one window.
    shift
        Every rover's shift is ``[0, shift]`` s (a sol is :data:`SOL`).  ``None``: no shift.
    returns
        Every rover drives back to the lander, at the field's centre, by its shift end.
    capacity
        Sample tubes per rover; every rock then takes one (demand 1).

    Nothing promises a feasible field: :func:`marsmarket.timing.unreachable_tasks`
    (and ``marsmarket verify``) names a rock no rover can reach in its window.

    Examples
    --------
    >>> p = constrain(mars(0, rocks=4, rovers=2), 0, windows=3600, shift=SOL, returns=True, capacity=3)
    >>> p.rovers[0].shift, p.rovers[0].end, p.rovers[0].capacity, p.tasks[0].demand
    ((0.0, 88775.0), (50.0, 50.0), 3.0, 1.0)
    >>> all(t.window[1] - t.window[0] == 3600 for t in p.tasks)
    True
    >>> constrain(mars(0, rocks=4, rovers=2), 0, windows=3600) == constrain(mars(0, rocks=4, rovers=2), 0, windows=3600)
    True
    """
    horizon = SOL if shift is None else number(shift, "shift", low=0.0, low_open=True, high=1e9)
    lander = (problem.width / 2.0, problem.height / 2.0)
    if windows is not None:
        windows = number(windows, "windows", low=0.0, high=horizon)
    if capacity is not None:
        capacity = integer(capacity, "capacity", low=0, high=1_000_000)
    rng = np.random.default_rng([int(seed), 27])
    opens = rng.random(problem.n_tasks) * (horizon - (windows or 0.0))
    for j, t in enumerate(problem.tasks):  # a joint rock's two halves are lit together: the first half's window
        k = problem.task_index.get(t.together) if t.together is not None else None
        if k is not None and k < j:
            opens[j] = opens[k]
    tasks = tuple(
        replace(
            t,
            window=None if windows is None else (float(opens[j]), float(opens[j]) + windows),
            demand=0.0 if capacity is None else 1.0,
        )
        for j, t in enumerate(problem.tasks)
    )
    rovers = tuple(
        replace(
            r,
            shift=None if shift is None else (0.0, horizon),
            end=lander if returns else "open",
            capacity=None if capacity is None else float(capacity),
        )
        for r in problem.rovers
    )
    return replace(problem, rovers=rovers, tasks=tasks)
