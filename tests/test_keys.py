"""The ``keys`` command (uav_search_tools.keys): create and show a mission keystore."""
import os
import stat
import subprocess

import pytest

from uav_search_agent.protocol.signing import load_signer, load_verifier, read_mission_id
from uav_search_tools.keys import main

ROOT = os.path.join(os.path.dirname(__file__), "..")


def test_create_then_show(tmp_path, capsys):
    d = str(tmp_path / "ks")
    assert main(["create", "--out", d, "--uavs", "4", "--mission-id", "trial-7"]) == 0
    assert read_mission_id(d) == "trial-7"
    assert sorted(load_verifier(d).public_keys) == [0, 1, 2, 3, 4]
    load_signer(d, 4)
    assert main(["show", d]) == 0
    out = capsys.readouterr().out
    assert "mission_id: trial-7" in out and out.count("private 0600") == 5 and "uav4" in out and "world" in out
    os.chmod(os.path.join(d, "private", "2.key"), 0o644)
    assert main(["show", d]) == 0
    assert "TOO OPEN" in capsys.readouterr().out


def test_create_refuses_to_overwrite_unless_forced(tmp_path, capsys):
    d = str(tmp_path)
    assert main(["create", "--out", d, "--uavs", "2", "--mission-id", "a"]) == 0
    assert main(["create", "--out", d, "--uavs", "3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("keys: ") and "--force" in err and err.count("\n") == 1
    assert read_mission_id(d) == "a"
    assert main(["create", "--out", d, "--uavs", "3", "--force"]) == 0
    assert read_mission_id(d) != "a" and sorted(load_verifier(d).public_keys) == [0, 1, 2, 3]


def test_export_holds_one_private_key_and_every_public_key(tmp_path, capsys):
    d, e = str(tmp_path / "ks"), str(tmp_path / "uav2")
    assert main(["create", "--out", d, "--uavs", "3", "--mission-id", "m-1"]) == 0
    assert main(["export", d, "--id", "2", "--out", e]) == 0
    assert os.listdir(os.path.join(e, "private")) == ["2.key"]
    assert stat.S_IMODE(os.stat(os.path.join(e, "private")).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(os.path.join(e, "private", "2.key")).st_mode) == 0o600
    assert read_mission_id(e) == "m-1" and sorted(load_verifier(e).public_keys) == [0, 1, 2, 3]
    signer, original = load_signer(e, 2), load_signer(d, 2)
    assert load_verifier(d).public_keys[2].verify(signer.private_key.sign(b"x"), b"x") is None
    assert signer.mission_id == original.mission_id == "m-1"
    with pytest.raises(Exception, match="no private key for id 1"):
        load_signer(e, 1)                                  # the others' keys stay on the mission's machine
    capsys.readouterr()
    assert main(["export", d, "--id", "3", "--out", e]) == 2          # refuses to overwrite
    assert "--force" in capsys.readouterr().err
    assert main(["export", d, "--id", "3", "--out", e, "--force"]) == 0
    assert os.listdir(os.path.join(e, "private")) == ["3.key"]
    assert main(["export", d, "--id", "9", "--out", str(tmp_path / "x")]) == 2    # no such participant
    assert not os.path.exists(tmp_path / "x")


def exit_code(argv):
    """main's return code, or argparse's exit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("argv", [["create", "--out", "X", "--uavs", "0"], ["create", "--out", "X", "--uavs", "two"],
                                  ["create", "--uavs", "2"], ["show", "X/none"], [], ["rotate"],
                                  ["create", "--out", "X", "--uavs", "2", "--mission-id", ""]])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv):
    argv = [a.replace("X", str(tmp_path)) for a in argv]
    assert exit_code(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith(("keys: ", "keys create: error", "keys: error"))
    assert not os.path.exists(tmp_path / "mission_id")


def test_the_installed_command_runs(tmp_path):
    d = str(tmp_path / "ks")
    r = subprocess.run([os.path.join(ROOT, "uavs"), "keys", "create", "--out", d, "--uavs", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert stat.S_IMODE(os.stat(os.path.join(d, "private", "1.key")).st_mode) == 0o600
    r = subprocess.run([os.path.join(ROOT, "uavs"), "keys", "create", "--out", d, "--uavs", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().startswith("keys: ")
