"""One varied field of a sweep, as the plan writes it into each sample's spec and as its rows and summary hold it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from robotctl.spec import VarySpec
from robotctl.sweep.paths import Location


@dataclass(frozen=True)
class Parameter:
    """One varied field: its key as written in ``sweep.vary``, how it varies, where it lands, its columns.

    ``locations`` are the concrete key lists of the spec it lands at (several for
    ``controllers.*.gains.kp``; :func:`robotctl.sweep.paths.locations`); ``columns`` its columns in the
    rows: ``(key,)``, or ``(key.<joint>, ...)`` for a value per joint (known once the arm's joints are:
    :meth:`with_columns`).
    """

    key: str
    """The spec path as the user wrote it, e.g. ``robot.payload.mass``."""
    vary: VarySpec
    locations: tuple[Location, ...] = ()
    columns: tuple[str, ...] = ()

    @property
    def grid(self) -> bool:
        """True: listed values (``values``, ``linspace``); False: random draws (``uniform``, ``normal``)."""
        return not self.vary.random

    @property
    def scale(self) -> bool:
        """True: the values are factors on the spec's own value (``scale: true``)."""
        return self.vary.scale

    @property
    def summary_columns(self) -> tuple[str, ...]:
        """Its ``column`` values in the summary: the key of a grid parameter, each column of a random one."""
        return (self.key,) if self.grid else self.columns

    def with_columns(self, columns: tuple[str, ...]) -> Parameter:
        """The same parameter with its columns in the rows."""
        return dataclasses.replace(self, columns=tuple(columns))
