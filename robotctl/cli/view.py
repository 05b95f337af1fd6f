"""``robotctl view PATH``: open a run's rerun recording in the viewer that ships with rerun-sdk."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotctl.cli.app import QUIET, app, fail, print_whole, worded
from robotctl.errors import RobotctlError


@app.command()
def view(
    path: Annotated[Path, typer.Argument(help="a .rrd recording, or a run folder holding run.rrd")],
    web: Annotated[
        bool,
        typer.Option("--web", help="serve the web viewer over HTTP and print its address (no window, no browser)"),
    ] = False,
    port: Annotated[
        int | None,
        typer.Option(
            "--port", help="HTTP port of the web viewer (with --web)", min=1, max=65535, show_default="a free port"
        ),
    ] = None,
    grpc_port: Annotated[
        int | None,
        typer.Option(
            "--grpc-port",
            help="gRPC port the viewer loads the recording from",
            min=1,
            max=65535,
            show_default="a free port",
        ),
    ] = None,
    bind: Annotated[
        str, typer.Option("--bind", help="IP address the viewer's servers listen on (0.0.0.0: every interface)")
    ] = "127.0.0.1",
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Replay a recording in the rerun viewer: a native window, or the web viewer with --web.

    The viewer ends with robotctl (Ctrl-C, SIGTERM, or robotctl dying). With --web the address is
    printed once the server answers (-q: the address alone).
    """
    from robotctl import recording

    if port is not None and not web:
        fail("--port is the web viewer's HTTP port: use it with --web")
    if port is not None and port == grpc_port:
        fail(f"--port and --grpc-port are both {port}: they must differ")
    try:
        rrd = recording.resolve_recording(path)

        def announce(address: str) -> None:
            if quiet:
                print(address, flush=True)
            else:
                print_whole(f"web viewer: {address} (serving {rrd}; Ctrl-C to stop)")

        code = recording.open_viewer(rrd, web=web, bind=bind, port=port, grpc_port=grpc_port, on_ready=announce)
    except recording.NoDisplayError as exc:
        fail(f"{exc}: use --web to serve the web viewer instead")
        return
    except RobotctlError as exc:
        fail(worded(exc))
        return
    if code:
        fail(f"the rerun viewer exited with code {code}")
