"""Small file helpers shared by every writer: refuse to clobber, write atomically.

A writer either leaves the complete file at its final path or nothing at all:
data goes to a hidden temporary file beside the target, which is renamed over
the target only once it is complete (``os.replace`` is atomic on POSIX).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from core.errors import OutputExistsError

__all__ = ["atomic_write_bytes", "atomic_write_chunks", "atomic_write_json", "atomic_write_text",
           "check_output"]


def check_output(path: str | os.PathLike[str], *, overwrite: bool) -> Path:
    """The output path, after refusing an existing file unless `overwrite`.

    Raises
    ------
    OutputExistsError
        `path` exists and `overwrite` is False.
    """
    out = Path(path)
    if out.exists() and not overwrite:
        raise OutputExistsError(f"{out} exists (use --overwrite to replace it)")
    if out.is_dir():
        raise OutputExistsError(f"{out} is a directory, not a file")
    return out


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, overwrite: bool = False) -> Path:
    """Write `data` to `path` atomically.

    Parameters
    ----------
    path : path-like
        Target file; its folder is created when missing.
    data : bytes
        The whole content.
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    return atomic_write_chunks(path, (data,), overwrite=overwrite)


def atomic_write_chunks(path: str | os.PathLike[str], chunks: Iterable[bytes], *,
                        overwrite: bool = False) -> Path:
    """Write the concatenation of `chunks` to `path` atomically, one chunk in memory at a time.

    The target is checked before the first chunk is made; if making a chunk
    raises, the temporary file is removed and the error propagates (nothing
    is left at `path`). Otherwise as :func:`atomic_write_bytes`.
    """
    out = check_output(path, overwrite=overwrite)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            for chunk in chunks:
                fh.write(chunk)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def atomic_write_text(path: str | os.PathLike[str], text: str, *, overwrite: bool = False) -> Path:
    """Write UTF-8 text atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


def atomic_write_json(path: str | os.PathLike[str], obj: Any, *, overwrite: bool = False,
                      indent: int | None = 2) -> Path:
    """Serialize `obj` as JSON (NaN refused) and write it atomically."""
    text = json.dumps(obj, indent=indent, allow_nan=False, ensure_ascii=False)
    return atomic_write_text(path, text + "\n", overwrite=overwrite)
