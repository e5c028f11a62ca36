"""Tests of the scenario subcommand's TSPLIB and VRPLIB kinds (marsmarket.cli.scenario)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from marsmarket.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"


def test_scenario_from_tsplib_and_vrplib(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`scenario tsplib FILE --rovers M` writes a runnable scenario; `scenario vrplib FILE -o X.vrp` writes VRPLIB,
    a CVRP whose vehicles return and carry a capacity, which `run` plans (every route within its capacity, the
    written solution accepted by `verify`) and `verify` checks."""
    out = tmp_path / "e.toml"
    assert main(["scenario", "tsplib", str(DATA / "tsplib" / "eil51.tsp"), "--rovers", "3", "-o", str(out)]) == 0
    assert main(["run", str(out), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out.splitlines()[-1])["routes"]) == 3
    vrp, sol = tmp_path / "d.vrp", tmp_path / "d.sol"
    assert main(["scenario", "vrplib", str(DATA / "vrplib" / "depot3.vrp"), "-o", str(vrp)]) == 0
    capsys.readouterr()
    assert main(["run", str(vrp), "-o", str(sol)]) == 0 and sol.exists()
    capsys.readouterr()
    assert main(["verify", str(sol), "--scenario", str(vrp)]) == 0
    capsys.readouterr()
    sol.write_text("Route #1: 3 4 5\nRoute #2: 6 7\n")  # 0-based: the depots are 0-2, the tasks 3-7
    assert main(["verify", str(sol), "--scenario", str(vrp), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["schedule"]["r1"]["load"] == 9.0
    assert main(["scenario", "tsplib", "-o", str(tmp_path / "x.toml")]) == 2


def test_scenario_kinds_and_files_must_agree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`scenario mars FILE` and `scenario vrplib` without FILE exit 2 with one line naming the arguments."""
    tsp = str(DATA / "tsplib" / "eil51.tsp")
    assert main(["scenario", "mars", tsp, "-o", str(tmp_path / "m.toml")]) == 2
    assert main(["scenario", "vrplib", "-o", str(tmp_path / "v.toml")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(line.startswith("marsmarket: error: arguments:") for line in err)
    assert not (tmp_path / "m.toml").exists() and not (tmp_path / "v.toml").exists()


def test_scenario_output_may_not_be_its_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`scenario vrplib F.vrp -o F.vrp` is refused before anything is written: the input stays as it was."""
    f = tmp_path / "d.vrp"
    f.write_bytes((DATA / "vrplib" / "depot3.vrp").read_bytes())
    before = f.read_bytes()
    assert main(["scenario", "vrplib", str(f), "-o", str(f)]) == 2
    assert f.read_bytes() == before and "d.vrp" in capsys.readouterr().err


def test_every_command_spells_its_output_file_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`scenario --out` writes like `-o`; `--output` is refused, naming `-o/--out` (exit 2, nothing written)."""
    long, old = tmp_path / "long.toml", tmp_path / "old.toml"
    assert main(["scenario", "mars", "--rocks", "4", "--rovers", "2", "--out", str(long)]) == 0
    assert len(tomllib.loads(long.read_text())["tasks"]) == 4
    capsys.readouterr()
    assert main(["scenario", "mars", "--output", str(old)]) == 2
    err = capsys.readouterr().err
    assert "-o/--out" in err and err.startswith("marsmarket: error:") and not old.exists()
