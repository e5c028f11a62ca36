"""The replay tests' mission: 30 rocks, 5 rovers, OTrand (many trades), craters, the busiest rover killed."""

from __future__ import annotations

from pathlib import Path

import pytest

from marsmarket.formats.trace import TraceFile, read_trace
from marsmarket.scenarios import mars
from marsmarket.stack import MissionOptions, plan_and_execute
from marsmarket.stack.trace import write_trace

#: The mission: field, mode and faults (r5 is the rover holding most rocks at quiescence).
PROBLEM = mars(2, rocks=30, rovers=5)
OPTIONS = MissionOptions(kill=(("r5", 60.0),), obstacles=4)


@pytest.fixture(scope="session")
def mission_trace(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, TraceFile]:
    """The mission's trace file and the trace read back from it."""
    _, rep = plan_and_execute(PROBLEM, "otrand", 1, 1, options=OPTIONS)
    path = tmp_path_factory.mktemp("replay") / "mission.jsonl"
    write_trace(rep.trace, path)
    return path, read_trace(path)
