"""Tests of marsmarket.scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from marsmarket.errors import InputError
from marsmarket.scenarios import joint, mars


def test_mars_defaults() -> None:
    """Our Mars field defaults: 50 rocks, 6 rovers within 5 m of the centre, 5 s per rock, 1 m/s, 100 m."""
    p = mars(7)
    assert (p.n_tasks, p.n_rovers) == (50, 6)
    assert np.all(np.hypot(p.rover_xy[:, 0] - 50, p.rover_xy[:, 1] - 50) <= 5.0 + 1e-9)
    assert np.all((p.task_xy >= 0) & (p.task_xy <= 100))
    assert set(p.durations.tolist()) == {5.0}
    assert set(p.speeds.tolist()) == {1.0}


def test_mars_is_deterministic_per_seed() -> None:
    """The same seed gives the same field; another seed another field."""
    assert mars(3) == mars(3)
    assert mars(3).tasks != mars(4).tasks


@pytest.mark.parametrize("kw", [{"rocks": -1}, {"rovers": 0}, {"rocks": 1.5}])
def test_mars_rejects_bad_sizes(kw) -> None:  # type: ignore[no-untyped-def]
    """Impossible sizes raise InputError."""
    with pytest.raises(InputError):
        mars(0, **kw)


def test_mars_size_and_duration_scale_the_field() -> None:
    """size scales every position (same seed), duration sets every rock's time."""
    a, b = mars(2), mars(2, size=50.0, cluster_radius=2.5, duration=9.0)
    assert np.allclose(b.task_xy, a.task_xy / 2) and np.allclose(b.rover_xy, a.rover_xy / 2)
    assert set(b.durations.tolist()) == {9.0} and (b.width, b.height) == (50.0, 50.0)


@pytest.mark.parametrize("kw", [{"size": 0.0}, {"duration": -1.0}])
def test_mars_rejects_bad_size_and_duration(kw) -> None:  # type: ignore[no-untyped-def]
    """A field of no size or a negative duration raises InputError naming it."""
    with pytest.raises(InputError, match=next(iter(kw))):
        mars(0, **kw)


def test_joint_field_pairs_need_two_rovers_at_one_rock() -> None:
    """A joint field: every pair names its partner back, at the same place, and no rover can do both halves."""
    p = joint(3, rocks=10, rovers=4, pairs=3)
    pairs = [t for t in p.tasks if t.together]
    assert len(pairs) == 6 and p.n_tasks == 13
    index = p.task_index
    for t in pairs:
        other = p.tasks[index[t.together]]
        assert other.together == t.id and (other.x, other.y) == (t.x, t.y)
        assert not (p.capable[:, index[t.id]] & p.capable[:, index[other.id]]).any()
    assert not p.unassignable
    assert joint(3, rocks=10, rovers=4, pairs=3) == p


def test_joint_refuses_more_pairs_than_rocks_and_one_rover() -> None:
    """Impossible joint fields are input errors naming the argument."""
    with pytest.raises(InputError, match="pairs"):
        joint(0, rocks=2, pairs=3)
    with pytest.raises(InputError, match="rovers"):
        joint(0, rovers=1)


def test_the_halves_of_a_joint_rock_share_one_window() -> None:
    """Under --windows the two halves of a joint rock are lit together (their instruments measure at once)."""
    from marsmarket.scenarios import constrain

    p = constrain(joint(1, rocks=10, rovers=3), 0, windows=300.0, shift=2000.0)
    pairs = [(t, p.tasks[p.task_index[t.together]]) for t in p.tasks if t.together is not None]
    assert pairs and all(a.window == b.window for a, b in pairs)
    assert len({t.window for t in p.tasks}) > 1  # the rocks' windows still differ
