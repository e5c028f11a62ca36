"""A trader's stable storage: through a journal file and back into a fresh trader, nothing changes."""

from __future__ import annotations

from pathlib import Path

from marsmarket.fleet.journal import Journal, Record
from marsmarket.fleet.node import codec
from marsmarket.market.session import MarketSession
from marsmarket.scenarios import mars


def test_stable_state_survives_a_journal_into_a_new_trader(tmp_path: Path) -> None:
    """stable() -> journal -> recover() in another session's trader: the same state, the same holdings."""
    problem = mars(3, rocks=10, rovers=3)
    done = MarketSession(problem, seed=3)
    done.run()
    fresh = MarketSession(problem, seed=3)
    for old, new in zip(done.robots, fresh.robots, strict=True):
        journal = Journal(tmp_path / f"{old.name}.journal", codec())
        journal.write(Record(old.name, "d", 0.0, old.stable(), None))
        record = journal.load()
        assert record is not None
        new.recover(record.state)
        a, b = old.stable(), new.stable()
        assert sorted(a.pop("route")) == sorted(b.pop("route"))  # re-scheduled from the journal: order may differ
        assert a == b and not new.alive
        assert sorted(new.holdings()) == sorted(old.holdings())
