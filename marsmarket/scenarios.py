"""Scenario generators: the paper's Mars field and variations of it."""

from __future__ import annotations

import numpy as np

from marsmarket.errors import InputError
from marsmarket.problem import Problem, Rover, Task

__all__ = ["MARS_DURATION", "MARS_FIELD", "mars"]

#: The paper's field: 100 m x 100 m.
MARS_FIELD = 100.0
#: Seconds to characterise one rock.
MARS_DURATION = 5.0


def mars(
    seed: int = 0,
    rocks: int = 50,
    rovers: int = 6,
    *,
    cluster_radius: float = 5.0,
    speed: float = 1.0,
    duration: float = MARS_DURATION,
) -> Problem:
    """The Mars rock-characterisation field of Goldberg et al. (2003).

    A 100 m x 100 m field; ``rovers`` rovers placed uniformly at random in the
    disc of radius ``cluster_radius`` (5 m) around the centre; ``rocks`` rocks
    uniform over the field, each taking ``duration`` (5 s) to characterise;
    every rover drives at ``speed`` (1 m/s) and can do every rock.

    Parameters
    ----------
    seed
        Seed of the field; the same seed gives the same field.
    rocks, rovers
        Numbers of rocks (>= 0) and rovers (>= 1).
    cluster_radius
        Radius of the start disc; 0 puts every rover at the centre, 50 and
        more spreads them over the field (clipped to it).

    Examples
    --------
    >>> p = mars(seed=1)
    >>> p.n_tasks, p.n_rovers, p.tasks[0].duration
    (50, 6, 5.0)
    >>> bool(np.all(np.hypot(p.rover_xy[:, 0] - 50, p.rover_xy[:, 1] - 50) <= 5))
    True
    """
    if isinstance(rocks, bool) or not isinstance(rocks, (int, np.integer)) or rocks < 0:
        raise InputError(f"must be an integer >= 0, got {rocks!r}", field="rocks")
    if isinstance(rovers, bool) or not isinstance(rovers, (int, np.integer)) or rovers < 1:
        raise InputError(f"must be an integer >= 1, got {rovers!r}", field="rovers")
    if rocks > 100_000 or rovers > 10_000:
        raise InputError("too large (at most 100000 rocks and 10000 rovers)", field="rocks")
    if not (0.0 <= cluster_radius <= 1e6):
        raise InputError(f"must be in [0, 1e6], got {cluster_radius}", field="cluster_radius")
    rng = np.random.default_rng(seed)
    c = MARS_FIELD / 2.0
    # uniform in a disc: radius ~ R sqrt(U), angle uniform
    radius = cluster_radius * np.sqrt(rng.random(rovers))
    angle = 2.0 * np.pi * rng.random(rovers)
    rx = np.clip(c + radius * np.cos(angle), 0.0, MARS_FIELD)
    ry = np.clip(c + radius * np.sin(angle), 0.0, MARS_FIELD)
    xy = rng.random((rocks, 2)) * MARS_FIELD
    width = max(2, len(str(rocks)))
    return Problem(
        tuple(Rover(f"r{i + 1}", float(rx[i]), float(ry[i]), speed) for i in range(rovers)),
        tuple(Task(f"rock-{i + 1:0{width}d}", float(xy[i, 0]), float(xy[i, 1]), duration) for i in range(rocks)),
        name=f"mars-{seed}",
        width=MARS_FIELD,
        height=MARS_FIELD,
    )
