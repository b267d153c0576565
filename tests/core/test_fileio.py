"""Output checks and atomic writes (core.fileio)."""

from __future__ import annotations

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
