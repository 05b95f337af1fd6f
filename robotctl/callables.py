"""Packages that are also functions: ``robotctl.tune(...)`` and ``robotctl.sweep(...)`` run the commands.

``robotctl.tune`` is the package of tuning and the name of the command's call at once. A function
of that name in ``robotctl`` would be replaced by the package the moment the package is imported
(the import system sets it as the attribute), so the package itself is made callable
(:func:`make_callable`): calling it calls the function named, imported on first use.
"""

from __future__ import annotations

import sys
import types
from importlib import import_module
from typing import Any


class CallablePackage(types.ModuleType):
    """A package whose call is a function of one of its modules (``__command__``: ``"module:function"``)."""

    __command__: str

    @property
    def function(self) -> Any:
        """The function calling the package calls."""
        module, name = self.__command__.split(":")
        return getattr(import_module(module), name)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.function(*args, **kwargs)


def make_callable(package: str, command: str) -> None:
    """Make the (imported) package named ``package`` callable: it calls ``command`` (``"module:function"``)."""
    module = sys.modules[package]
    module.__class__ = CallablePackage
    module.__command__ = command
