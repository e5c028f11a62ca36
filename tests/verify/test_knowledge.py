"""What an agent holds that it was not told (marsmarket.verify.knowledge): each way a position can be held."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from marsmarket.problem import Problem, Rover, Task
from marsmarket.verify.knowledge import knowledge_leaks, reachable

ROCK = Task("hidden", 30.5, 40.25)
P = Problem((Rover("r1", 0.0, 0.0), Rover("r2", 12.5, 7.5)), (Task("a", 12.5, 7.5), ROCK))


@dataclass
class _Spot:
    x: float
    y: float


@pytest.mark.parametrize(
    "holder",
    [np.array([[1.0, 2.0], [ROCK.x, ROCK.y]]), (ROCK.x, ROCK.y), [ROCK.x, ROCK.y], _Spot(ROCK.x, ROCK.y)],
    ids=["array-row", "tuple", "list", "object"],
)
def test_an_unseen_rocks_position_is_found_however_it_is_held(holder: object) -> None:
    """An unseen rock's position is a leak whether the agent holds it as a row of an n x 2 float array, a pair
    of floats or an object with float x and y."""
    leaks = knowledge_leaks(reachable([P.rovers[0], holder]), P, set(), P.rovers[0], unseen=[ROCK])
    assert leaks == [f"the position of unseen rock {ROCK.id}"]


def test_a_start_at_the_position_of_a_told_task_is_no_leak() -> None:
    """r2 starts where task a lies: an agent told of a holds that point through a, which reveals nothing of r2;
    holding it without being told of a reveals where r2 starts."""
    spot = (P.tasks[0].x, P.tasks[0].y)
    assert knowledge_leaks(reachable([P.rovers[0], P.tasks[0], spot]), P, {"a"}, P.rovers[0]) == []
    assert knowledge_leaks(reachable([P.rovers[0], spot]), P, set(), P.rovers[0]) == ["the start of r2"]


@dataclass
class _Cell:
    x: float
    y: int


def test_an_object_with_an_integer_coordinate_is_not_read_as_a_position() -> None:
    """A position is held as floats only: an object whose y is an integer (a grid cell, a counter) is no point,
    as a pair with an integer is none, even where its values equal a rover's start."""
    p = Problem((Rover("r1", 0.0, 0.0), Rover("r2", 12.5, 7.0)), (Task("a", 1.0, 1.0),))
    assert knowledge_leaks(reachable([p.rovers[0], _Cell(12.5, 7)]), p, set(), p.rovers[0]) == []
    assert knowledge_leaks(reachable([p.rovers[0], (12.5, 7)]), p, set(), p.rovers[0]) == []
    assert knowledge_leaks(reachable([p.rovers[0], _Spot(12.5, 7.0)]), p, set(), p.rovers[0]) == ["the start of r2"]
