"""``python -m delineate.app.cli`` runs the ``delineate`` command."""

from delineate.app.cli.main import cli

cli()
