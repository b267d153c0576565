"""Options, parameter types and helpers shared by the commands."""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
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


#: Seconds between the plain progress lines within a stage when stderr is not a terminal.
PLAIN_INTERVAL_S = 30.0
#: Environment variable that sets another interval (seconds, > 0), e.g. for a busy log or a test.
PLAIN_INTERVAL_ENV = "DELINEATE_PROGRESS_INTERVAL_S"


def plain_interval_s() -> float:
    """Seconds between plain progress lines: :data:`PLAIN_INTERVAL_ENV` if set, else :data:`PLAIN_INTERVAL_S`.

    Raises
    ------
    click.UsageError
        The variable is not a positive number of seconds.
    """
    text = os.environ.get(PLAIN_INTERVAL_ENV, "").strip()
    if not text:
        return PLAIN_INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise click.UsageError(f"{PLAIN_INTERVAL_ENV} must be a positive number of seconds, got {text!r}")
    return value


class PlainProgress:
    """``progress(stage, done, total)`` as plain lines, for a log (stderr not a terminal).

    A line when a stage is done, and one at least every `interval_s` while
    work goes on (also within a single long step, from a timer thread), each
    with the seconds since the start::

        delineate: 30 s: LD tiles 40/64 (62 %)
        delineate: 45 s: LD tiles 64/64 done
        delineate: 75 s: linking, still running
        delineate: 80 s: linking done

    A stage that fails before it is done and before the interval is up (on an
    input it cannot read, say) has written nothing, so that its error stays
    the one line on stderr.

    Parameters
    ----------
    interval_s : float
        Longest time between two lines while work goes on, seconds.
    clock : callable
        Monotonic seconds (``time.monotonic``).
    write : callable
        Takes one line (default: to stderr).
    timer : bool
        Start the thread that writes the lines due within a step; without it
        lines are due only when :meth:`tick` or the reporter is called.
    """

    def __init__(self, interval_s: float = PLAIN_INTERVAL_S, *, clock: Callable[[], float] = time.monotonic,
                 write: Callable[[str], None] | None = None, timer: bool = True) -> None:
        self.interval_s = interval_s
        self.clock = clock
        self.write = write or (lambda line: click.echo(line, err=True))
        self.start = clock()
        self.last = self.start
        self.stage = ""
        self.done = self.total = 0
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None
        if timer:
            self.thread = threading.Thread(target=self._run, name="delineate-progress", daemon=True)
            self.thread.start()

    def __call__(self, stage: str, done: int, total: int) -> None:
        """Report that `done` of `total` steps of `stage` are finished."""
        with self.lock:
            if stage != self.stage:  # the next line is due an interval after the stage's start
                self.stage, self.done, self.last = stage, 0, self.clock()
            was_finished = self._finished()
            self.done, self.total = max(self.done, done), total
            if self._finished() and not was_finished:
                self._line()
                return
        self.tick()

    def tick(self) -> None:
        """Write a line if the last one is `interval_s` old and work goes on."""
        with self.lock:
            if self.clock() - self.last >= self.interval_s and not self._finished():
                self._line()

    def close(self) -> None:
        """Stop the timer thread (the lines of later calls are still written)."""
        self.stop.set()
        if self.thread is not None and self.thread is not threading.current_thread():
            self.thread.join()
        self.thread = None

    def _finished(self) -> bool:
        return bool(self.stage) and self.total > 0 and self.done >= self.total

    def _text(self) -> str:
        if not self.stage:
            return "starting"
        if self.total > 1:
            state = "done" if self._finished() else f"({100 * self.done // self.total} %)"
            return f"{self.stage} {self.done}/{self.total} {state}"
        return f"{self.stage} done" if self._finished() else f"{self.stage}, still running"

    def _line(self) -> None:
        now = self.clock()
        self.last = now
        self.write(f"delineate: {now - self.start:.0f} s: {self._text()}")

    def _run(self) -> None:
        while not self.stop.wait(min(self.interval_s, 1.0)):
            self.tick()


class StageProgress:
    """``progress(stage, done, total)`` for core's long work: bars on a terminal, plain lines off one.

    On a terminal each stage of more than one step gets a click progress bar
    (per tile, per strip) and a one-step stage a line (``stage ...``). When
    stderr is not a terminal (a scheduler's log) a :class:`PlainProgress`
    writes a line as each stage is done and one at least every
    :func:`plain_interval_s` seconds within a long one. Nothing with ``-q``. Call :meth:`close` at the
    end (also after an error).
    """

    def __init__(self, quiet: bool) -> None:
        self.tty = sys.stderr.isatty()
        self.quiet = quiet
        self.bar: Any = None
        self.stage = ""
        self.done = 0
        self.plain: PlainProgress | None = None
        if not self.quiet and not self.tty:
            self.plain = PlainProgress(plain_interval_s())

    def __call__(self, stage: str, done: int, total: int) -> None:
        """Report that `done` of `total` steps of `stage` are finished."""
        if self.quiet:
            return
        if self.plain is not None:
            self.plain(stage, done, total)
            return
        if stage != self.stage:
            self.close_bar()
            self.stage, self.done = stage, 0
            if total > 1:
                self.bar = click.progressbar(length=total, label=stage, file=sys.stderr)
                self.bar.__enter__()
            else:
                note(f"{stage} ...", quiet=False)
        if self.bar is not None and done > self.done:
            self.bar.update(done - self.done)
        self.done = max(self.done, done)
        if total and done >= total:
            self.close_bar()

    def close_bar(self) -> None:
        """Finish the current bar (a terminal's)."""
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None

    def close(self) -> None:
        """Finish the current bar, or stop the plain lines."""
        self.close_bar()
        if self.plain is not None:
            self.plain.close()
