"""``python -m robotctl``: the same as the ``robotctl`` command."""

from robotctl.cli import app

app()
