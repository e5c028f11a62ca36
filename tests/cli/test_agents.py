"""marsmarket keys, optrader and rover: a team started by hand, one command per agent (on 127.0.0.1)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marsmarket.cli import main
from marsmarket.fleet.driver import free_port

FIELD = ["--seed", "5", "--rocks", "5", "--rovers", "2"]


def test_keys_writes_private_keys_and_the_team_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """keys TEAM_DIR: one 0600 key per agent and team.json; a second run refuses to overwrite (status 2)."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert sorted(out["keys"]) == ["<optrader>", "r1", "r2"]
    assert all(os.stat(f).st_mode & 0o777 == 0o600 for f in out["keys"].values())
    assert main(["keys", str(team), "--scenario", "mars", *FIELD]) == 2
    assert "already exists" in capsys.readouterr().err


def test_a_team_started_one_process_per_agent(tmp_path: Path) -> None:
    """The OpTrader listens, each rover connects with its own key: the run ends quiescent with run's plan."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "-q"]) == 0
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    py = [sys.executable, "-m", "marsmarket"]
    common = ["--scenario", "mars", *FIELD]
    rovers = []
    for r in ("r1", "r2"):
        argv = [*py, "rover", r, *common, "--connect", endpoint, "--key", str(team / f"rover-{r}.key"), "-q"]
        rovers.append(subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    try:
        op = subprocess.run([*py, "optrader", *common, "--listen", endpoint, "--key", str(team / "optrader.key"),
                             "--auction-seconds", "0.1", "--timeout", "120", "--json", "-q"],
                            capture_output=True, timeout=300)  # fmt: skip
        codes = [r.wait(timeout=60) for r in rovers]
    finally:
        for r in rovers:
            if r.poll() is None:
                r.kill()
                r.wait()
    assert op.returncode == 0, op.stderr
    assert codes == [0, 0]
    out = json.loads(op.stdout)
    ref = subprocess.run([*py, "run", *FIELD, "--json"], capture_output=True, check=True)
    assert out["routes"] == json.loads(ref.stdout)["routes"] and out["quiescent"]


def test_a_rover_with_a_key_others_can_read_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """rover --key with mode 0644: one line naming the file, status 2, nothing started."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "-q"]) == 0
    key = team / "rover-r1.key"
    os.chmod(key, 0o644)
    code = main(["rover", "r1", "--scenario", "mars", *FIELD, "--connect", "tcp/127.0.0.1:1", "--key", str(key)])
    err = capsys.readouterr().err
    assert code == 2 and str(key) in err and "chmod 600" in err


def test_a_rover_not_in_the_team_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A key of another team: the rover says its key is not the one the team file lists (status 2)."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["keys", str(a), "--scenario", "mars", *FIELD, "-q"]) == 0
    assert main(["keys", str(b), "--scenario", "mars", *FIELD, "-q"]) == 0
    code = main(["rover", "r1", "--scenario", "mars", *FIELD, "--connect", "tcp/127.0.0.1:1",
                 "--key", str(a / "rover-r1.key"), "--team", str(b / "team.json")])  # fmt: skip
    assert code == 2 and "--key" in capsys.readouterr().err


def test_keys_refuses_a_team_too_large_naming_itself(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`keys --rovers` beyond the limit is refused in the words of `keys`, before anything is written."""
    assert main(["keys", str(tmp_path / "team"), "--rovers", "1000000000"]) == 2
    err = capsys.readouterr().err
    assert err == "marsmarket: error: --rovers: 1000000000 rovers is more than `keys` supports (100 rovers)\n"
    assert not (tmp_path / "team").exists()


def test_a_rover_s_key_and_team_errors_name_their_file_and_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A missing key, no team file beside the key, a rover the team lacks, another rover's key: one line naming the
    file and the field that is wrong, status 2, before any connection."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "-q"]) == 0
    lone = tmp_path / "lone" / "rover-r1.key"
    lone.parent.mkdir()
    lone.write_bytes((team / "rover-r1.key").read_bytes())
    lone.chmod(0o600)
    listed = team / "team.json"
    cases = [
        ("r1", ["--key", str(tmp_path / "MISSING")], f"{tmp_path / 'MISSING'}: --key: file not found"),
        ("r1", ["--key", str(lone)], f"{lone.parent / 'team.json'}: --team: file not found"),
        ("r1", ["--key", str(team / "rover-r1.key"), "--team", str(team / "rover-r1.key")],
         f"{team / 'rover-r1.key'}: --team: not a JSON team file"),
        ("r2", ["--key", str(team / "rover-r1.key")], f"{team / 'rover-r1.key'}: --key: not the key {listed} lists"),
    ]  # fmt: skip
    for rover, argv, message in cases:
        code = main(["rover", rover, "--scenario", "mars", *FIELD, "--connect", "tcp/127.0.0.1:1", *argv])
        err = capsys.readouterr().err
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    more = ["--rocks", "3", "--rovers", "3"]  # a third rover, whom the team of two does not list
    code = main(["rover", "r3", "--scenario", "mars", *more, "--connect", "tcp/127.0.0.1:1",
                 "--key", str(team / "rover-r1.key")])  # fmt: skip
    assert code == 2 and f"{listed}: members: has no member 'r3'" in capsys.readouterr().err
    code = main(["optrader", "--scenario", "mars", *more, "--listen", "tcp/127.0.0.1:1",
                 "--key", str(team / "optrader.key")])  # fmt: skip
    assert code == 2 and f"{listed}: members: has no member 'r3'" in capsys.readouterr().err


def test_an_optrader_on_a_port_in_use_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--listen on a port another process listens on: one line saying the address is in use, status 2."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "-q"]) == 0
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        code = main(["optrader", "--scenario", "mars", *FIELD, "--listen", f"tcp/127.0.0.1:{port}",
                     "--key", str(team / "optrader.key")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"--listen tcp/127.0.0.1:{port}: address already in use (" in err and "os error" not in err


@pytest.mark.slow  # the OpTrader waits 10 wall seconds for a rover to come back
def test_an_optrader_whose_rovers_all_died_ends_the_run_as_failed(tmp_path: Path) -> None:
    """Both rover processes SIGKILLed once the market is open: the standalone OpTrader, which declares no one dead
    while it hears no one, ends the run as failed (stopped no-rovers, exit 1, every task undone) long before
    its --timeout."""
    team = tmp_path / "team"
    assert main(["keys", str(team), "--scenario", "mars", *FIELD, "-q"]) == 0
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    py = [sys.executable, "-m", "marsmarket"]
    common = ["--scenario", "mars", *FIELD]
    op = subprocess.Popen([*py, "optrader", *common, "--listen", endpoint, "--key", str(team / "optrader.key"),
                           "--auction-seconds", "100", "--timeout", "600", "--json", "-q"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    rovers = []
    try:
        for r in ("r1", "r2"):
            argv = [*py, "rover", r, *common, "--connect", endpoint, "--key", str(team / f"rover-{r}.key"), "-q"]
            rovers.append(subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        time.sleep(5.0)  # joined, and the first (100 s) auction is open
        for r in rovers:
            r.kill()
            r.wait()
        out, err = op.communicate(timeout=300)
    finally:
        for p in (*rovers, op):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert op.returncode == 1, err
    result = json.loads(out)
    assert result["stopped"] == "no-rovers" and not result["quiescent"]
    assert result["undone"] == [f"rock-{i:02d}" for i in range(1, 6)]
