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
