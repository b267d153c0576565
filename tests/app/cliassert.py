"""What every CLI test checks of a user error: exit status 2 and one line on stderr, never a traceback."""

from __future__ import annotations

from typing import Any


def assert_user_error(result: Any, *, mentions: str | None = None) -> None:
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("delineate: error:") and "Traceback" not in result.stderr
    if mentions:
        assert mentions in lines[0], lines[0]
