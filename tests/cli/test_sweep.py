"""Tests of `marsmarket sweep`."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from marsmarket.cli import main

SPEC = """\
modes = ["otnorm", "nrta"]
mapa = [1, 3]
trials = 2
[[scenarios]]
mars = { seeds = [0, 1], rocks = 6, rovers = 2 }
"""


def test_sweep_writes_one_row_per_run_and_reuses_the_cache(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The CSV has a row per run; the second run reads all from the cache and writes the same table."""
    spec, out, again = tmp_path / "s.toml", tmp_path / "r.csv", tmp_path / "again.csv"
    spec.write_text(SPEC)
    cache = ["--cache", str(tmp_path / "cache"), "--workers", "1", "--json"]
    assert main(["sweep", str(spec), "-o", str(out), *cache]) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["runs"], first["computed"], first["cached"], first["written"]) == (16, 16, 0, [str(out)])
    assert main(["sweep", str(spec), "-o", str(again), *cache]) == 0
    second = json.loads(capsys.readouterr().out)
    assert (second["computed"], second["cached"]) == (0, 16) and again.read_text() == out.read_text()
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 16 and {r["mode"] for r in rows} == {"otnorm", "nrta"}


def test_sweep_summary_and_parquet(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Without --json the summary names each cell and where it ran; .parquet writes a Parquet file."""
    spec, out = tmp_path / "s.toml", tmp_path / "r.parquet"
    spec.write_text(SPEC)
    assert main(["sweep", str(spec), "-o", str(out), "--no-cache", "--workers", "1", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "otnorm" in text and "16 runs: 16 computed, 0 from the cache" in text and "1 local worker(s)" in text
    assert out.read_bytes()[:4] == b"PAR1"


@pytest.mark.parametrize(
    ("content", "args", "message"),
    [
        ("modes = [\n", [], "s.toml: invalid TOML"),
        ("colour = 1\n" + SPEC, [], "s.toml: colour: unknown key"),
        (SPEC + "colour = 1\n", [], "s.toml: scenarios[0].colour: unknown key"),
        (SPEC.replace("rocks = 6", "rocks = 6000"), [], "s.toml: scenarios[0]: 6000 tasks is more than"),
        (SPEC.replace("mapa = [1, 3]", "mapa = [1, -3]"), [], "s.toml: mapa[1]: must be an integer"),
        (SPEC, ["--scheduler", "localhost:8786"], "--scheduler: must be an address like tcp://HOST:PORT"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str, args: list[str], message: str
) -> None:
    """Bad spec or option: one stderr line naming the file and field, exit 2, no table and no cache."""
    spec, out = tmp_path / "s.toml", tmp_path / "r.csv"
    spec.write_text(content)
    assert main(["sweep", str(spec), "-o", str(out), "--cache", str(tmp_path / "cache"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_output_suffix_is_checked_before_any_work(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """An output that is neither .csv nor .parquet is refused before the spec is run."""
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert main(["sweep", str(spec), "-o", str(tmp_path / "r.xlsx"), "--no-cache"]) == 2
    assert "-o: must end in .csv or .parquet" in capsys.readouterr().err


def test_a_cache_that_is_a_file_or_a_scenario_that_is_a_directory_fails_before_any_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """--cache naming a regular file, and a scenario file that is a directory, are one error line before any work."""
    spec, out, blocker = tmp_path / "s.toml", tmp_path / "r.csv", tmp_path / "taken"
    spec.write_text(SPEC)
    blocker.write_text("not a directory")
    for cache in (blocker, blocker / "sub"):
        assert main(["sweep", str(spec), "-o", str(out), "--cache", str(cache), "--workers", "1"]) == 2
        err = capsys.readouterr().err
        assert err == f"marsmarket: error: --cache: {str(blocker)!r} is not a directory\n" and not out.exists()
    (tmp_path / "field.toml").mkdir()
    spec.write_text(SPEC.replace("mars = { seeds = [0, 1], rocks = 6, rovers = 2 }", 'file = "field.toml"'))
    assert main(["sweep", str(spec), "-o", str(out), "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scenarios[0].file:" in err and "is a directory, not a scenario file" in err
