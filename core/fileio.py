"""Small file helpers shared by every writer: refuse to clobber, write atomically.

A writer either leaves the complete file at its final path or nothing at all:
data goes to a hidden temporary file beside the target, which is renamed over
the target only once it is complete (``os.replace`` is atomic on POSIX).

A process killed outright (SIGKILL, a job runner's timeout) cannot remove
its temporary files. Their names therefore carry the writer's host and
process id, and the next writer of the same file (or of the same kind of
temporary folder) on the same host removes those whose process is gone.
Two hosts of the same name writing to one shared folder from different
process-id spaces are not told apart.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from delineate.core.errors import OutputExistsError, OutputNotWritableError
from delineate.core.parallel import owner_alive

__all__ = ["atomic_write_bytes", "atomic_write_chunks", "atomic_write_json", "atomic_write_text",
           "check_folder", "check_output", "owned_temp_dir", "part_file"]


def _owner() -> str:
    """The writer's part of a temporary file's name: ``HOST-PID`` of this process."""
    return f"{socket.gethostname()}-{os.getpid()}"


def _remove_orphans(folder: Path, prefix: str, *, suffix: str = "") -> None:
    """Remove the entries ``PREFIX + HOST-PID.* + SUFFIX`` of `folder` whose process on this host is gone."""
    mine = f"{prefix}{socket.gethostname()}-"
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        if not (entry.name.startswith(mine) and entry.name.endswith(suffix)):
            continue
        pid = entry.name[len(mine):].split(".", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid() or owner_alive(int(pid)):
            continue
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                os.unlink(entry.path)
        except OSError:
            pass  # another writer removed it first, or it is not ours to remove


def part_file(out: Path) -> Path:
    """A new empty hidden temporary file beside `out`: ``.NAME.HOST-PID.RANDOM.part``.

    The temporary files of `out` left by writers of this host that were
    killed are removed first.
    """
    _remove_orphans(out.parent, f".{out.name}.", suffix=".part")
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.{_owner()}.", suffix=".part", dir=out.parent)
    os.close(fd)
    return Path(tmp)


def owned_temp_dir(prefix: str) -> tempfile.TemporaryDirectory[str]:
    """A temporary folder ``PREFIX + HOST-PID.RANDOM`` in the system's temporary folder, removed on exit.

    Folders of the same prefix left by processes of this host that were
    killed are removed first.
    """
    _remove_orphans(Path(tempfile.gettempdir()), prefix)
    return tempfile.TemporaryDirectory(prefix=f"{prefix}{_owner()}.")


def check_output(path: str | os.PathLike[str], *, overwrite: bool, probe: bool = True) -> Path:
    """The output path, after refusing an existing file unless `overwrite`, and one that cannot be written.

    With `probe` (the default, for checks made before the work) the folder
    must be able to take the file (see :func:`check_folder`), so that a job
    is refused at once rather than failing at its end.

    Raises
    ------
    OutputExistsError
        `path` exists and `overwrite` is False, or it is a directory.
    OutputNotWritableError
        With `probe`: its folder cannot take a new file.
    """
    out = Path(path)
    if out.exists() and not overwrite:
        raise OutputExistsError(f"{out} exists (use --overwrite to replace it)")
    if out.is_dir():
        raise OutputExistsError(f"{out} is a directory, not a file")
    if probe:
        check_folder(out.parent, for_path=out)
    return out


def check_folder(folder: str | os.PathLike[str], *, for_path: str | os.PathLike[str] | None = None) -> Path:
    """Refuse a folder that cannot take new files: it, or the nearest existing folder above it.

    A missing folder is created on writing, so the nearest one that exists
    must take new entries. The test makes and removes an empty hidden file
    there (permission bits do not tell, e.g. for root or on a read-only or
    virtual file system). Nothing is created.

    Raises
    ------
    OutputNotWritableError
        The folder, or what stands in its way, is a file, or it takes no new files.
    """
    target = Path(folder)
    what = Path(for_path) if for_path is not None else target
    probe = target  # Path("") is Path("."), which exists
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputNotWritableError(f"cannot write {what}: {probe} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".delineate-probe.", dir=probe)
    except OSError as exc:
        raise OutputNotWritableError(
            f"cannot write {what}: {probe} takes no new files ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)
    return target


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
    out = check_output(path, overwrite=overwrite, probe=False)  # writing is the test
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = part_file(out)
    try:
        with open(tmp, "wb") as fh:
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
