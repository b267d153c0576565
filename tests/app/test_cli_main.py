from __future__ import annotations

import os
import subprocess
import sys

import pytest

from delineate.core import __version__


def run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", *args], capture_output=True, text=True,
                          timeout=120, env={**os.environ, **env} if env else None)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"delineate {__version__}"


def test_help_describes_every_command():
    from delineate.app.cli.main import COMMANDS

    r = run("--help")
    assert r.returncode == 0
    for name in COMMANDS:
        line = next((ln for ln in r.stdout.splitlines() if ln.strip().startswith(name + " ")), None)
        assert line is not None and len(line.split()) > 2, f"{name} has no description in --help"
    for name in COMMANDS:
        sub = run(name, "--help")
        assert sub.returncode == 0 and "Usage:" in sub.stdout


def test_unknown_command_is_one_line_exit_2():
    r = run("no-such-command")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:")
    assert "Traceback" not in r.stderr


def test_unknown_option_is_one_line_exit_2():
    r = run("--no-such-option")
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_serve_refuses_a_data_dir_that_takes_no_files(tmp_path):
    """At once, in one line, before binding a port or starting workers."""
    (tmp_path / "a-file").write_text("x")
    for data_dir in ("/proc/delineate-data", str(tmp_path / "a-file" / "data")):
        r = run("serve", "--port", "0", "--data-dir", data_dir)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error: cannot write")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize(("env", "says"), [
    ({"DELINEATE_WORKERS": "abc"}, "DELINEATE_WORKERS: Input should be a valid integer"),
    ({"DELINEATE_MAX_QUEUE": "-5"}, "DELINEATE_MAX_QUEUE: Input should be greater than or equal to 1"),
    ({"DELINEATE_DATABASE_URL": "bogus://x"}, "DELINEATE_DATABASE_URL must be postgresql://"),
    ({"DELINEATE_DATABASE_URL": "postgresql://nobody:secret@127.0.0.1:1/x"}, "cannot be opened"),
])
def test_serve_refuses_bad_settings_in_one_line(tmp_path, env, says):
    """A bad variable or an unreachable job store: one line, exit 2, no password shown, nothing started."""
    r = run("serve", "--port", "0", "--data-dir", str(tmp_path / "d"), env=env)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:") and says in r.stderr
    assert "internal error" not in r.stderr and not (tmp_path / "d").exists()
    assert "secret" not in r.stderr and "Traceback" not in r.stderr
