"""Experiments: the paper's Table 1 and sweeps."""

from marsmarket.experiments.table1 import MAPAS, PAPER_TABLE1, Table1Row, format_table1, run_table1

__all__ = ["MAPAS", "PAPER_TABLE1", "Table1Row", "format_table1", "run_table1"]
