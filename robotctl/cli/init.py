"""``robotctl init DIR``: a starter study in a folder of its own, a spec and a controller file beside it."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Annotated

import typer

from robotctl.cli.app import QUIET, app, console, prepare_out, print_whole


@app.command()
def init(
    folder: Annotated[Path, typer.Argument(help="the study's folder (created if missing)", file_okay=False)],
    force: Annotated[bool, typer.Option("--force", help="overwrite the starter's files where they exist")] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Write a starter study into FOLDER: a spec (my_controller.yaml) and the control law it names
    (my_controller.py, beside it), both commented, to run, check, tune and sweep from there.

    Other files in FOLDER are left alone; the starter's own are refused if they exist, unless
    --force. -q prints only the spec's path.
    """
    from robotctl.resources import EXAMPLES_DIR, STARTER_FILES

    targets = [prepare_out(folder / name, force=force, option="init", file=True) for name in STARTER_FILES]
    for name, target in zip(STARTER_FILES, targets, strict=True):
        shutil.copyfile(EXAMPLES_DIR / name, target)
    if quiet:
        print(targets[0])
        return
    for target in targets:
        print_whole(f"wrote {target}")
    spec = targets[0].name
    console.print(f"next, in {folder}:", highlight=False, markup=False)
    for line in (
        f"  robotctl check {spec}    # the gains against the arm, nothing simulated",
        f"  robotctl run {spec}      # both controllers: a table and a run folder",
        f"  robotctl tune {spec}     # the saturated PD's gains by PSO",
        f"  robotctl sweep {spec}    # over payloads the gravity compensation does not know",
    ):
        print_whole(line)
