"""A small name -> object registry filled by decorator (controllers, optimisers, task kinds).

Looking up a name that is not registered raises :class:`UnknownNameError`, which lists the
known names. A registry given ``modules`` (name -> the module that registers it) knows its names
from the start and imports a name's module when the name is first looked up, so that a caller
loads only what it uses.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from typing import Generic, TypeVar

from robotctl.errors import UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Names of one kind of thing (``kind`` is used in error messages, e.g. ``"controller"``).

    ``modules``: name -> the module (dotted) whose import registers it; its names, in that order, are
    the registry's from the start, each imported on its first :meth:`get`.
    """

    def __init__(self, kind: str, *, modules: Mapping[str, str] | None = None) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}
        self._modules = dict(modules or {})

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator: register the decorated object under ``name`` (names are unique)."""

        def decorate(obj: T) -> T:
            if name in self._items:
                raise ValueError(f"{self.kind} {name!r} registered twice")
            self._items[name] = obj
            return obj

        return decorate

    def get(self, name: str) -> T:
        """The object registered as ``name``; :class:`UnknownNameError` if there is none."""
        if name not in self._items and name in self._modules:
            importlib.import_module(self._modules[name])
        try:
            return self._items[name]
        except KeyError:
            raise UnknownNameError(self.kind, name, self.names()) from None

    def names(self) -> list[str]:
        """The names: those of ``modules`` in their order, then the others registered, in registration order."""
        return list(dict.fromkeys([*self._modules, *self._items]))

    def __contains__(self, name: object) -> bool:
        return name in self._items or name in self._modules

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
