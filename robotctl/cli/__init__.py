"""The ``robotctl`` command line (Typer): one module per command, each only parsing and printing.

:mod:`robotctl.cli.app` holds the Typer app and the options every command shares; each command
module (``check``, ``ik``, ``init``, ``list``, ``run``, ``sweep``, ``tune``, ``view``) registers itself on it
when imported, here. The library never imports this package.
"""

from robotctl.cli import check, ik, init, listing, run, sweep, tune, view  # noqa: F401 - each registers its command
from robotctl.cli.app import app

__all__ = ["app"]
