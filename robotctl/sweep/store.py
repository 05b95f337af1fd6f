"""A sweep folder on disk: its plan, one results file per finished unit, and reading them back.

``sweep.parquet/`` is a folder of ``part-<unit>.parquet`` files (a parquet dataset): each unit's
rows are written atomically (a hidden temporary, then a rename) as soon as the unit finishes, so an
interrupted or crashed sweep keeps every finished unit and ``--resume`` runs only the missing ones.
``plan.json`` records what the folder's sweep is (its fingerprint, the parameters, the units), so a
resumed sweep can be checked to be the same one. Rows are read back in unit order, which is
sample order: the table does not depend on which unit finished first.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robotctl.errors import first_line
from robotctl.results import OutputError, prepare_folder, write_atomic
from robotctl.resume import MANIFEST, read_manifest, write_manifest
from robotctl.sweep.plan import SweepFolderError, SweepPlan

if TYPE_CHECKING:
    import pandas as pd

RESULTS = "sweep.parquet"
PLAN = MANIFEST

SAMPLE, UNIT = "sample", "unit"
"""The columns that name a row's sample and unit (then ``controller``, ``segment``, the parameters, the metrics)."""

PART = re.compile(r"^part-(\d{5})\.parquet$")
"""A unit's file in :data:`RESULTS`: ``part-<unit, 5 digits>.parquet`` (a sweep has at most 100,000 samples)."""

PLAN_FIELDS = {"fingerprint": str, "name": str, "samples": int, "units": int, "controllers": list, "parameters": list}
"""What ``plan.json`` holds, by key and type (more keys may follow)."""

PARAMETER_FIELDS = {"key": str, "grid": bool, "scale": bool, "columns": list}
"""What each of its ``parameters`` holds."""


def part_path(folder: Path, unit: int) -> Path:
    """Where unit ``unit``'s rows go."""
    return folder / RESULTS / f"part-{unit:05d}.parquet"


def write_plan(folder: Path, info: dict[str, Any]) -> None:
    """``plan.json``: the fingerprint and what was planned (:func:`robotctl.resume.write_manifest`)."""
    (folder / RESULTS).mkdir(parents=True, exist_ok=True)
    write_manifest(folder, info)


def read_plan(folder: Path) -> dict[str, Any]:
    """The folder's ``plan.json``, checked against :data:`PLAN_FIELDS`; :class:`~robotctl.sweep.plan.SweepFolderError`
    when it is not a sweep folder (:func:`robotctl.resume.read_manifest`) or the file is damaged (not JSON, a field
    missing or of another type)."""
    info = read_manifest(folder, what="sweep", error=SweepFolderError)
    problem = _schema_problem(info)
    if problem is not None:
        raise SweepFolderError(folder, f"{PLAN} is damaged: {problem}", damaged=True)
    return info


def _schema_problem(info: Any) -> str | None:
    """What is wrong with a parsed ``plan.json`` (:data:`PLAN_FIELDS`, :data:`PARAMETER_FIELDS`), or None."""
    problem = _fields_problem(info, PLAN_FIELDS, "")
    for i, parameter in enumerate(info["parameters"] if problem is None else ()):
        problem = problem or _fields_problem(parameter, PARAMETER_FIELDS, f"parameters[{i}].")
    return problem


def _fields_problem(entry: Any, fields: dict[str, type], where: str) -> str | None:
    if not isinstance(entry, dict):
        return f"{where.rstrip('.') or '(top level)'}: expected a JSON object, got {json.dumps(entry)[:40]}"
    for key, kind in fields.items():
        value = entry.get(key)
        if key not in entry or not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            return f"{where}{key}: expected {kind.__name__}, got {json.dumps(value)[:40]}"
    return None


def write_unit(folder: Path, unit: int, rows: pd.DataFrame) -> Path:
    """Unit ``unit``'s rows as one parquet file, atomically."""
    return write_atomic(part_path(folder, unit), lambda p: rows.to_parquet(p, index=False))


def done_units(folder: Path) -> set[int]:
    """The units whose part file is on disk (by name only: :func:`checked_units` checks them)."""
    results = folder / RESULTS
    names = (PART.match(p.name) for p in results.iterdir()) if results.is_dir() else ()
    return {int(m.group(1)) for m in names if m}


def checked_units(folder: Path, plan: SweepPlan) -> set[int]:
    """The finished units of the sweep folder ``folder`` of ``plan``, every file of :data:`RESULTS` checked first.

    A :class:`~robotctl.sweep.plan.SweepFolderError` naming the file when one is not a part file
    (:data:`PART`; hidden temporaries of an interrupted write aside), names a unit the plan lacks, cannot
    be read, or holds rows other than its unit's (another unit's, another sample's, a row twice): a
    damaged or foreign part is never counted, and nothing is written before this check passes.
    Also refused: a folder whose :data:`RESULTS` cannot be written.
    """
    import pandas as pd

    results = folder / RESULTS
    try:
        prepare_folder(results, force=True)
    except OutputError as exc:
        raise SweepFolderError(folder, f"{RESULTS}: {exc.reason}") from None
    controllers = {c.get("label") or c["kind"] for c in plan.base["controllers"]}  # as the rows name them
    done = set()
    for path in sorted(results.iterdir()):
        name = f"{RESULTS}/{path.name}"
        if path.name.startswith("."):
            continue  # the temporary of a write that was interrupted: never read
        match = PART.match(path.name)
        if match is None or not path.is_file():
            raise SweepFolderError(folder, f"{name}: not a part file of a sweep (part-NNNNN.parquet)", damaged=True)
        unit = int(match.group(1))
        if unit >= len(plan.units):
            last = len(plan.units) - 1
            raise SweepFolderError(folder, f"{name}: unit {unit}, but the plan has units 0 to {last}", damaged=True)
        try:
            rows = pd.read_parquet(path, columns=[SAMPLE, UNIT, "controller", "segment"])
        except Exception as exc:  # pyarrow's errors for a truncated or foreign file
            why = f"cannot be read ({type(exc).__name__}: {first_line(exc)})"
            raise SweepFolderError(folder, f"{name}: {why}; remove it to run unit {unit} again", damaged=True) from None
        problem = _rows_problem(rows, unit, set(plan.units[unit].samples), controllers)
        if problem is not None:
            raise SweepFolderError(folder, f"{name}: {problem}; remove it to run unit {unit} again", damaged=True)
        done.add(unit)
    return done


def _rows_problem(rows: pd.DataFrame, unit: int, samples: set[int], controllers: set[str]) -> str | None:
    """What is wrong with the rows of unit ``unit``'s file (of ``samples`` and ``controllers``), or None."""
    units = set(rows[UNIT].tolist())
    if units != {unit}:
        return (
            f"holds rows of unit {', '.join(map(str, sorted(units))) or 'none'}, not {unit} (a copied or foreign file)"
        )
    found, ran = set(rows[SAMPLE].tolist()), set(rows["controller"].astype(str).tolist())
    if found != samples or ran != controllers:
        return f"holds samples {sorted(found)} of controllers {sorted(ran)}, not unit {unit}'s {sorted(samples)}"
    if rows.duplicated([SAMPLE, "controller", "segment"]).any():
        return "holds a row twice"
    return None


def read_rows(folder: Path) -> pd.DataFrame:
    """Every finished unit's rows, in unit order (an empty table when none has finished)."""
    import pandas as pd

    units = sorted(done_units(folder))
    if not units:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(part_path(folder, u)) for u in units], ignore_index=True)


def clear_parts(folder: Path) -> None:
    """Remove the part files of a sweep folder that a new sweep (``--force``) is written into."""
    for unit in done_units(folder):
        part_path(folder, unit).unlink()
