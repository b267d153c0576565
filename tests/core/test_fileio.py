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
