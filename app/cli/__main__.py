"""``python -m app.cli`` runs the ``delineate`` command."""

from app.cli.main import cli

cli()
