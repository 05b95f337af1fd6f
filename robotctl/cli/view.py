"""``robotctl view PATH``: open a run's rerun recording in the viewer that ships with rerun-sdk."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotctl.cli import app, console, fail
from robotctl.errors import RobotctlError


@app.command()
def view(
    path: Annotated[Path, typer.Argument(help="a .rrd recording, or a run folder holding run.rrd")],
    web: Annotated[
        bool, typer.Option("--web", help="serve the web viewer over HTTP and print its address (no window needed)")
    ] = False,
    port: Annotated[
        int, typer.Option("--port", help="HTTP port of the web viewer (with --web)", min=1, max=65535)
    ] = 9090,
) -> None:
    """Replay a recording in the rerun viewer: a native window, or the web viewer with --web."""
    from robotctl import recording

    try:
        rrd = recording.resolve_recording(path)
        if not web:
            recording.require_display()
    except recording.NoDisplayError as exc:
        fail(f"{exc}: use --web to serve the web viewer instead")
        return
    except RobotctlError as exc:
        fail(str(exc))
        return
    if web:
        console.print(f"web viewer: {recording.web_address(port)} (serving {rrd}; Ctrl-C to stop)", highlight=False)
    try:
        code = recording.open_viewer(rrd, web=web, port=port)
    except KeyboardInterrupt:  # the way to stop the web viewer's server
        code = 0
    except RobotctlError as exc:
        fail(str(exc))
        return
    if code:
        fail(f"the rerun viewer exited with code {code}")
