"""Output checks and atomic writes (core.fileio)."""

from __future__ import annotations

from pathlib import Path

import pytest

from delineate.core.errors import OutputExistsError, OutputNotWritableError
from delineate.core.fileio import atomic_write_text, check_folder, check_output


def test_a_missing_folder_is_accepted_and_not_created(tmp_path):
    out = tmp_path / "a" / "b" / "roads.geojson"
    assert check_output(out, overwrite=False) == out
    assert list(tmp_path.iterdir()) == []  # the probe left nothing, and made no folder
    atomic_write_text(out, "x")
    assert out.read_text() == "x"


def test_a_path_under_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputNotWritableError, match="is a file, not a folder"):
        check_output(tmp_path / "f" / "sub" / "out.json", overwrite=False)
    with pytest.raises(OutputNotWritableError, match="is a file"):
        check_folder(tmp_path / "f")


def test_a_folder_that_takes_no_files_is_refused():
    with pytest.raises(OutputNotWritableError, match="takes no new files"):
        check_output("/proc/delineate-out.json", overwrite=False)  # even for root


def test_existing_file_and_directory_rules_come_first(tmp_path):
    (tmp_path / "o.json").write_text("{}")
    with pytest.raises(OutputExistsError, match="exists"):
        check_output(tmp_path / "o.json", overwrite=False)
    assert check_output(tmp_path / "o.json", overwrite=True) == tmp_path / "o.json"
    with pytest.raises(OutputExistsError, match="directory"):
        check_output(tmp_path, overwrite=True)


def _chunks_then_interrupt(n: int):
    for _ in range(n):
        yield b"x" * 1024
    raise KeyboardInterrupt  # Ctrl-C, or SIGTERM raised as Terminated, in the middle of a write


def test_an_interrupted_write_leaves_neither_the_file_nor_its_temporary(tmp_path):
    from delineate.core.fileio import atomic_write_chunks

    old = tmp_path / "old.geojson"
    old.write_text("before")
    for target in (tmp_path / "new.geojson", old):
        with pytest.raises(KeyboardInterrupt):
            atomic_write_chunks(target, _chunks_then_interrupt(64), overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.geojson"]
    assert old.read_text() == "before"


def test_a_write_killed_midway_leaves_nothing_under_the_final_name(tmp_path):
    """SIGKILL in the middle of a write (a real process): at most a hidden temporary file beside it."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "roads.geojson"
    code = ("import sys, time\n"
            "from delineate.core.fileio import atomic_write_chunks\n"
            "def chunks():\n"
            "    while True:\n"
            "        yield b'x' * 65536\n"
            "        time.sleep(0.01)\n"
            "atomic_write_chunks(sys.argv[1], chunks())\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)])
    deadline = time.monotonic() + 30
    while not any(p.stat().st_size > 0 for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.02)  # the temporary file is growing
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    left = list(tmp_path.iterdir())
    assert not out.exists()
    assert len(left) == 1 and left[0].name.startswith(".roads.geojson.") and left[0].name.endswith(".part")
    assert str(proc.pid) in left[0].name

    # the next write of that file, on this host, removes what the killed writer left
    atomic_write_text(out, "done", overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["roads.geojson"]
    assert out.read_text() == "done"


def _sleeper():
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])


def test_only_the_temporary_files_of_gone_writers_of_this_host_are_removed(tmp_path):
    import socket

    host = socket.gethostname()
    live, dead = _sleeper(), _sleeper()
    dead.kill()
    dead.wait()
    try:
        names = {
            "gone": f".roads.geojson.{host}-{dead.pid}.abc.part",
            "running": f".roads.geojson.{host}-{live.pid}.abc.part",
            "other host": f".roads.geojson.{host}x-{dead.pid}.abc.part",
            "other file": f".roads.gpkg.{host}-{dead.pid}.abc.part",
            "not a part": f".roads.geojson.{host}-{dead.pid}.abc.txt",
            "old style": ".roads.geojson.abc123.part",
        }
        for name in names.values():
            (tmp_path / name).write_text("x")
        atomic_write_text(tmp_path / "roads.geojson", "y")
        left = {p.name for p in tmp_path.iterdir()}
        assert left == {"roads.geojson", *names.values()} - {names["gone"]}
    finally:
        live.kill()
        live.wait()


def test_a_temporary_folder_of_a_killed_process_is_removed_by_the_next_one(tmp_path, monkeypatch):
    import signal
    import subprocess
    import sys
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    code = ("import sys, time, tempfile\n"
            "tempfile.tempdir = sys.argv[1]\n"
            "from delineate.core.fileio import owned_temp_dir\n"
            "with owned_temp_dir('delineate-prob-') as d:\n"
            "    open(d + '/probability.tif', 'w').write('x')\n"
            "    print(d, flush=True)\n"
            "    time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    killed = Path(proc.stdout.readline().strip())
    assert killed.parent == tmp_path and (killed / "probability.tif").exists()

    from delineate.core.fileio import owned_temp_dir

    with owned_temp_dir("delineate-prob-") as mine:
        assert killed.exists()  # its process still runs
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    proc.stdout.close()
    assert killed.exists()  # nothing could remove it
    with owned_temp_dir("delineate-prob-") as mine:
        assert not killed.exists()
        assert Path(mine).is_dir()
    assert list(tmp_path.iterdir()) == []
