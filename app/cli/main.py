"""The ``delineate`` command: a click group, one module per command, rio-style.

User errors end in one line on stderr and exit status 2, never a traceback:
click's usage errors and every :class:`delineate.core.errors.CoreError` are caught here
and printed as ``delineate: error: <message>``. Set ``DELINEATE_DEBUG=1`` to
let unexpected exceptions through with their traceback.

A run stopped by SIGTERM (a job runner's stop or timeout) or SIGINT (Ctrl-C)
unwinds as an exception, so that its pools stop (running tiles finish, none
start) and temporary files go; it then says one line, ``delineate:
terminated`` (exit status 143) or ``delineate: interrupted`` (130). A second
SIGTERM during that cleanup is ignored. Outputs appear only complete.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from types import FrameType
from typing import Any, NoReturn

import click

from delineate.core import __version__
from delineate.core.errors import CoreError

#: command name → "module:attribute"; modules are imported when first used,
#: so ``delineate --version`` does not pay for GDAL and OpenCV.
COMMANDS: dict[str, str] = {
    "roads": "delineate.app.cli.roads:roads",
    "detect": "delineate.app.cli.detect:detect",
    "synth": "delineate.app.cli.synth:synth",
    "evaluate": "delineate.app.cli.evaluate:evaluate",
    "stereo": "delineate.app.cli.stereo:stereo",
    "serve": "delineate.app.cli.serve:serve",
    "submit": "delineate.app.cli.submit:submit",
    "train": "delineate.app.cli.train:train",
}

EXIT_USER_ERROR = 2
#: Exit statuses of a run stopped by SIGINT (Ctrl-C) and by SIGTERM: 128 + the signal's number.
EXIT_INTERRUPTED = 128 + signal.SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that cleanup runs as it does for Ctrl-C."""


class _Stopped(BaseException):
    """A run stopped by a signal, once it has unwound (click would turn it into ``Abort``)."""

    def __init__(self, cause: KeyboardInterrupt) -> None:
        super().__init__(str(cause))
        self.terminated = isinstance(cause, Terminated)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # let the cleanup finish
    raise Terminated()


def _stopped(terminated: bool) -> NoReturn:
    """The one line and the exit status of a run stopped by SIGTERM (143) or SIGINT (130)."""
    click.echo("delineate: terminated" if terminated else "delineate: interrupted", err=True)
    sys.exit(EXIT_TERMINATED if terminated else EXIT_INTERRUPTED)


def fail(message: str) -> None:
    """Print one error line on stderr (no traceback)."""
    text = " ".join(str(message).split())
    click.echo(f"delineate: error: {text}", err=True)


class DelineateGroup(click.Group):
    """A group that loads its commands lazily and turns errors into one line and exit 2."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Names of every command, sorted."""
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """Import and return a command (None for an unknown name)."""
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attr = target.split(":")
        return getattr(importlib.import_module(module_name), attr)

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command; a signal that stopped it comes out as ``_Stopped``, after its cleanup."""
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Stopped(exc) from None

    def main(self, *args: Any, **kwargs: Any) -> Any:
        """Run the command; map errors to one stderr line and an exit status."""
        kwargs["standalone_mode"] = False
        if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, _on_sigterm)
        try:
            rv = super().main(*args, **kwargs)
        except _Stopped as exc:
            _stopped(exc.terminated)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.Abort as exc:
            if isinstance(exc.__cause__, KeyboardInterrupt):  # a signal while the command was loading
                _stopped(isinstance(exc.__cause__, Terminated))
            click.echo("delineate: aborted", err=True)
            sys.exit(1)
        except click.ClickException as exc:
            fail(exc.format_message())
            sys.exit(EXIT_USER_ERROR)
        except CoreError as exc:
            fail(str(exc))
            sys.exit(EXIT_USER_ERROR)
        except KeyboardInterrupt as exc:  # before click took over
            _stopped(isinstance(exc, Terminated))
        except BrokenPipeError:
            sys.exit(1)
        except Exception as exc:
            if os.environ.get("DELINEATE_DEBUG"):
                raise
            fail(f"internal error: {type(exc).__name__}: {exc} (set DELINEATE_DEBUG=1 for details)")
            sys.exit(1)
        if isinstance(rv, int) and rv:
            sys.exit(rv)
        return rv


@click.group(cls=DelineateGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="delineate",
                      message="%(prog)s %(version)s")
def cli() -> None:
    """Delineate: road networks from orthophotos, certified stereo matches, and their evaluation.

    Every command takes -h/--help. Errors print one line and exit with status 2.
    """
