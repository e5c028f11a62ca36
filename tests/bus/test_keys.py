"""Key pairs and the team file: written private, read back, bad input named."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from marsmarket.bus.keys import TEAM_FILE, key_filename, load_private_key, load_team, public_bytes, write_team
from marsmarket.errors import InputError


def test_team_round_trip_and_private_modes(tmp_path: Path) -> None:
    """Every agent's key is 0600 and matches the team file's public key."""
    agents = ["<optrader>", "r1", "r2"]
    team = load_team(write_team(tmp_path / "t", agents, "demo"))
    for a in agents:
        path = tmp_path / "t" / key_filename(a)
        assert os.stat(path).st_mode & 0o777 == 0o600
        assert public_bytes(load_private_key(path).public_key()) == public_bytes(team[a])


def test_keys_are_never_overwritten(tmp_path: Path) -> None:
    """A directory that already holds a key is refused before anything is written."""
    write_team(tmp_path, ["r1"])
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(InputError, match="already exists"):
        write_team(tmp_path, ["r2", "r1"])
    assert sorted(os.listdir(tmp_path)) == before


def test_a_key_readable_by_others_is_refused(tmp_path: Path) -> None:
    """A private key with group or other bits is bad input."""
    write_team(tmp_path, ["r1"])
    path = tmp_path / key_filename("r1")
    os.chmod(path, 0o644)
    with pytest.raises(InputError, match="chmod 600"):
        load_private_key(path)


@pytest.mark.parametrize(
    ("doc", "field"),
    [({"format": "x"}, "format"), ({"format": "marsmarket-team", "version": 1, "members": {}}, "members"),
     ({"format": "marsmarket-team", "version": 1, "members": {"r1": "!!"}}, "members.r1")],
)  # fmt: skip
def test_bad_team_files_name_the_field(tmp_path: Path, doc: dict[str, object], field: str) -> None:
    """A malformed team file is an InputError naming the field."""
    path = tmp_path / TEAM_FILE
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError) as err:
        load_team(path)
    assert err.value.field == field


def test_a_missing_team_file_or_a_directory_is_said_as_such(tmp_path: Path) -> None:
    """A team path that does not exist or is a directory is named for that, not as a file of bad JSON."""
    with pytest.raises(InputError, match="file not found"):
        load_team(tmp_path / "nosuch.json")
    with pytest.raises(InputError, match="is a directory"):
        load_team(tmp_path)
