"""The ``delineate`` command: a click group, one module per command, rio-style.

User errors end in one line on stderr and exit status 2, never a traceback:
click's usage errors and every :class:`delineate.core.errors.CoreError` are caught here
and printed as ``delineate: error: <message>``. Set ``DELINEATE_DEBUG=1`` to
let unexpected exceptions through with their traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import Any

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

    def main(self, *args: Any, **kwargs: Any) -> Any:
        """Run the command; map errors to one stderr line and an exit status."""
        kwargs["standalone_mode"] = False
        try:
            rv = super().main(*args, **kwargs)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("delineate: aborted", err=True)
            sys.exit(1)
        except click.ClickException as exc:
            fail(exc.format_message())
            sys.exit(EXIT_USER_ERROR)
        except CoreError as exc:
            fail(str(exc))
            sys.exit(EXIT_USER_ERROR)
        except KeyboardInterrupt:
            click.echo("delineate: interrupted", err=True)
            sys.exit(130)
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
