"""Options, parameter types and helpers shared by the commands."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import click

F = TypeVar("F", bound=Callable[..., Any])
T = TypeVar("T")

overwrite_opt = click.option("--overwrite", is_flag=True, default=False,
                             help="Replace output files that exist.")
quiet_opt = click.option("-q", "--quiet", is_flag=True, default=False,
                         help="Quiet: no progress on stderr and no summary line.")

#: An input file that must exist (checked by click with a one-line error).
input_file = click.Path(exists=True, dir_okay=False, readable=True)


def echo_json(obj: Any) -> None:
    """Print a JSON document on stdout."""
    click.echo(json.dumps(obj, indent=2, allow_nan=False, ensure_ascii=False))


def note(message: str, *, quiet: bool) -> None:
    """A line for the user on stderr, unless quiet."""
    if not quiet:
        click.echo(message, err=True)


def progress(items: Iterable[T], *, label: str, quiet: bool,
             length: int | None = None) -> Iterator[T]:
    """Iterate with a progress bar on stderr (a plain pass-through when quiet or not a TTY)."""
    if quiet or not sys.stderr.isatty():
        yield from items
        return
    with click.progressbar(items, label=label, length=length, file=sys.stderr) as bar:
        yield from bar


class StageProgress:
    """``progress(stage, done, total)`` for core's long work: a bar per stage on stderr.

    On a terminal each stage of more than one step gets a click progress bar
    (per tile, per strip) and a one-step stage a line (``stage ...``). When
    stderr is not a terminal nothing is written, so that a user error stays
    the one line on stderr, unless `lines` asks for the stage lines (for a
    command whose errors all come before its work). Nothing with ``-q``.
    Call :meth:`close` at the end (also after an error).
    """

    def __init__(self, quiet: bool, *, lines: bool = False) -> None:
        self.tty = sys.stderr.isatty()
        self.quiet = quiet or not (self.tty or lines)
        self.bar: Any = None
        self.stage = ""
        self.done = 0

    def __call__(self, stage: str, done: int, total: int) -> None:
        """Report that `done` of `total` steps of `stage` are finished."""
        if self.quiet:
            return
        if stage != self.stage:
            self.close()
            self.stage, self.done = stage, 0
            if self.tty and total > 1:
                self.bar = click.progressbar(length=total, label=stage, file=sys.stderr)
                self.bar.__enter__()
            else:
                note(f"{stage} ...", quiet=False)
        if self.bar is not None and done > self.done:
            self.bar.update(done - self.done)
        self.done = max(self.done, done)
        if total and done >= total:
            self.close()

    def close(self) -> None:
        """Finish the current bar."""
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None
