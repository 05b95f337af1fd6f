"""Folders a long job continues in: a sweep's, an optimiser study's.

Such a folder holds a manifest, ``plan.json``, written before the first piece of work: what the
job is, and its fingerprint (a SHA-256 of everything that decides its numbers). A resumed job
reads the manifest back (:func:`read_manifest`) and goes on only when its own fingerprint is the
recorded one (:func:`check_fingerprint`); anything else is one :class:`ResumeError` naming the
folder and why, before any work. The jobs keep their own error type (a subclass), so that the
command line can name its flag.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from robotctl.errors import RobotctlError, first_line
from robotctl.results import write_json

MANIFEST = "plan.json"


class ResumeError(RobotctlError):
    """``folder`` cannot be continued as this job: ``reason`` says why (not such a folder, another job, a damaged
    file). ``damaged``: the folder is this job's but a file of it is damaged (starting over there is the way on)."""

    def __init__(self, folder: object, reason: str, *, damaged: bool = False) -> None:
        self.folder, self.reason, self.damaged = folder, reason, damaged
        super().__init__(f"{folder}: {reason}")


def write_manifest(folder: Path, info: dict[str, Any]) -> None:
    """``folder/plan.json``: ``info`` (with the job's ``fingerprint``), atomically."""
    write_json(folder / MANIFEST, info)


def read_manifest(folder: str | Path, *, what: str, error: type[ResumeError] = ResumeError) -> dict[str, Any]:
    """The manifest of ``folder``, a ``what`` folder ("sweep", "study"); an ``error`` when the folder is missing,
    is not a folder, has no manifest, or one that cannot be read (``damaged``)."""
    folder = Path(folder)
    if not folder.exists():
        raise error(folder, "no such folder")
    if not folder.is_dir():
        raise error(folder, f"not a folder (a {what} folder holds {MANIFEST})")
    path = folder / MANIFEST
    if not path.is_file():
        raise error(folder, f"not a {what} folder (no {MANIFEST})")
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise error(folder, f"{MANIFEST} is damaged: {type(exc).__name__}: {first_line(exc)}", damaged=True) from None
    if not isinstance(info, dict):
        raise error(folder, f"{MANIFEST} is damaged: not a {what}'s manifest (a JSON object)", damaged=True)
    return info


def check_fingerprint(
    folder: object, info: dict[str, Any], fingerprint: str, *, changed: str, error: type[ResumeError] = ResumeError
) -> None:
    """An ``error`` unless the manifest ``info`` records ``fingerprint``; ``changed`` says what differs then
    ("the folder holds another sweep (the spec or its samples changed since)")."""
    if info.get("fingerprint") != fingerprint:
        raise error(folder, f"{changed}; resume with the command it was started with, or start a new folder")
