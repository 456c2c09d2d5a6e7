"""The shipped run configs' ports live in this user's own folder (`{runtime}`), never a shared one."""

from __future__ import annotations

import os
import tempfile

import pytest
from tensegrity_roll.onboard.app import runtime_dir
from tensegrity_roll.onboard.app.cli import build_parser
from tensegrity_roll.onboard.app.hw.setup import setup_from_args
from tensegrity_roll.onboard.app.named import shipped
from tensegrity_roll.onboard.app.run_config import load_run_config
from tensegrity_roll.onboard.core.errors import TensegrityError


@pytest.fixture
def no_session(monkeypatch, tmp_path):
    """No runtime folder named in the environment; the temporary folder is `tmp_path`."""
    monkeypatch.delenv(runtime_dir.ENV, raising=False)
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


def test_shipped_ports_are_in_a_folder_of_this_user_made_private(no_session):
    own = no_session / f"tensegrity-{os.getuid()}"
    for name in shipped("config"):
        bus = load_run_config(name).bus
        assert bus.imu_port == str(own / name / "imu")
        assert bus.port == (str(own / name / "board") if bus.kind == "serial" else None)
    assert own.is_dir() and (own.stat().st_mode & 0o777) == 0o700


def test_a_login_session_or_the_variable_gives_each_user_and_pair_its_own_ports(no_session, monkeypatch):
    ports = set()
    for session in ("alice", "bob"):
        (no_session / session).mkdir(mode=0o700)
        monkeypatch.setenv("XDG_RUNTIME_DIR", str(no_session / session))
        ports.add(load_run_config("six-rod-serial").bus.port)
    assert ports == {str(no_session / user / "tensegrity" / "six-rod-serial" / "board") for user in ("alice", "bob")}
    monkeypatch.setenv(runtime_dir.ENV, str(no_session / "pair-2"))  # before the session's folder
    assert load_run_config("six-rod-serial").bus.imu_port == str(no_session / "pair-2" / "six-rod-serial" / "imu")


def test_hw_resolves_the_shipped_ports_too(no_session):
    setup = setup_from_args(build_parser().parse_args(["hw", "scan", "--config", "six-rod-serial"]))
    assert setup.hal["port"] == str(no_session / f"tensegrity-{os.getuid()}" / "six-rod-serial" / "board")


@pytest.mark.parametrize("unsafe", ["others can write", "symlink", "another user's"])
def test_a_folder_someone_else_could_have_planted_is_refused(no_session, monkeypatch, unsafe):
    uid = os.getuid() + (1 if unsafe == "another user's" else 0)
    monkeypatch.setattr(os, "getuid", lambda: uid)  # the folder below is the real user's: another's to `uid`
    folder = no_session / f"tensegrity-{uid}"
    if unsafe == "symlink":
        (no_session / "planted").mkdir(mode=0o700)
        folder.symlink_to(no_session / "planted")
    else:
        folder.mkdir()
        folder.chmod(0o777 if unsafe == "others can write" else 0o700)
    reason = {"others can write": "others can write to it", "symlink": "it is not a folder (a symlink or a file)",
              "another user's": f"it belongs to user id {uid - 1}, not to you ({uid})"}[unsafe]  # fmt: skip
    with pytest.raises(TensegrityError) as refused:
        load_run_config("six-rod-serial")
    assert str(refused.value) == (f"runtime folder '{folder}' is not safe for device ports: {reason} "
                                  f"(set {runtime_dir.ENV} to a folder of your own)")  # fmt: skip


def test_other_ports_are_left_as_they_are():
    assert runtime_dir.resolve_ports({"port": "/dev/ttyACM0"}) == {"port": "/dev/ttyACM0"}
    assert runtime_dir.resolve_ports({"kind": "can", "channel": "can0"}) == {"kind": "can", "channel": "can0"}
    assert runtime_dir.resolve_ports(None) is None


@pytest.mark.parametrize("session", ["relative", "missing"])
def test_a_session_folder_this_user_cannot_use_is_passed_over(no_session, monkeypatch, session):
    """A relative XDG_RUNTIME_DIR the spec says to ignore; one that is gone is no folder to use."""
    (no_session / "rt").mkdir(mode=0o700)
    if session == "relative":
        monkeypatch.chdir(no_session)
    monkeypatch.setenv("XDG_RUNTIME_DIR", "rt" if session == "relative" else str(no_session / "gone"))
    assert runtime_dir.runtime_folder() == no_session / f"tensegrity-{os.getuid()}"


def test_another_users_session_folder_is_not_taken(no_session, monkeypatch):
    """After `su` without `-`, XDG_RUNTIME_DIR still names the other user's folder."""
    (no_session / "session").mkdir(mode=0o700)
    assert runtime_dir._own_session_folder(str(no_session / "session"))
    uid = os.getuid() + 1
    monkeypatch.setattr(os, "getuid", lambda: uid)
    assert not runtime_dir._own_session_folder(str(no_session / "session"))


def test_the_variable_must_be_absolute_and_may_start_with_a_tilde(no_session, monkeypatch):
    monkeypatch.setenv(runtime_dir.ENV, "pair")
    with pytest.raises(TensegrityError, match="must be an absolute path, got 'pair'"):
        runtime_dir.runtime_folder()
    monkeypatch.setenv("HOME", str(no_session))
    monkeypatch.setenv(runtime_dir.ENV, "~/pair")
    assert runtime_dir.runtime_folder() == no_session / "pair"
