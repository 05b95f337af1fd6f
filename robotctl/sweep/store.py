"""A sweep folder on disk: its plan, one results file per finished unit, and reading them back.

``sweep.parquet/`` is a folder of ``part-<unit>.parquet`` files (a parquet dataset): each unit's
rows are written atomically (a hidden temporary, then a rename) as soon as the unit finishes, so an
interrupted or crashed sweep keeps every finished unit and ``--resume`` runs only the missing ones.
``plan.json`` records what the folder's sweep is (its fingerprint, the parameters, the units), so a
resumed sweep can be checked to be the same one. Rows are read back in unit order, which is
sample order: the table does not depend on which unit finished first.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from robotctl.results import write_atomic
from robotctl.resume import MANIFEST, read_manifest, write_manifest
from robotctl.sweep.plan import SweepFolderError

if TYPE_CHECKING:
    import pandas as pd

RESULTS = "sweep.parquet"
PLAN = MANIFEST


def part_path(folder: Path, unit: int) -> Path:
    """Where unit ``unit``'s rows go."""
    return folder / RESULTS / f"part-{unit:05d}.parquet"


def write_plan(folder: Path, info: dict[str, Any]) -> None:
    """``plan.json``: the fingerprint and what was planned (:func:`robotctl.resume.write_manifest`)."""
    (folder / RESULTS).mkdir(parents=True, exist_ok=True)
    write_manifest(folder, info)


def read_plan(folder: Path) -> dict[str, Any]:
    """The folder's ``plan.json``; :class:`~robotctl.sweep.plan.SweepFolderError` when it is not a sweep folder
    (:func:`robotctl.resume.read_manifest`)."""
    return read_manifest(folder, what="sweep", error=SweepFolderError)


def write_unit(folder: Path, unit: int, rows: pd.DataFrame) -> Path:
    """Unit ``unit``'s rows as one parquet file, atomically."""
    return write_atomic(part_path(folder, unit), lambda p: rows.to_parquet(p, index=False))


def done_units(folder: Path) -> set[int]:
    """The units whose rows are on disk."""
    return {int(p.stem.removeprefix("part-")) for p in (folder / RESULTS).glob("part-*.parquet")}


def read_rows(folder: Path) -> pd.DataFrame:
    """Every finished unit's rows, in unit order (an empty table when none has finished)."""
    import pandas as pd

    parts = sorted((folder / RESULTS).glob("part-*.parquet"))
    if not parts:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
