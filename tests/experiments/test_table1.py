"""Tests of marsmarket.experiments.table1."""

from __future__ import annotations

from marsmarket.experiments.table1 import format_table1, run_table1


def test_table1_has_fifteen_rows_and_the_baseline() -> None:
    """Table 1 has 5 modes x 3 MAPA rows plus the baseline, and paper values only for the paper's field."""
    rows = run_table1(trials=2, rocks=10, rovers=3)
    assert [(r.mode, r.mapa) for r in rows][:3] == [("nrta", 1), ("nrta", 3), ("nrta", 6)]
    assert len(rows) == 16 and rows[-1].mode == "nrta-otrand"
    assert all(r.paper_cost is None and r.paper_auctions is None for r in rows)
    assert "nrta-otrand" in format_table1(rows)


def test_workers_do_not_change_results() -> None:
    """Running in parallel gives the same rows as running serially."""
    a = run_table1(trials=2, rocks=8, rovers=3, workers=1)
    b = run_table1(trials=2, rocks=8, rovers=3, workers=2)
    assert a == b
