"""palp-host flash: precompile the firmware, copy it to the board, reset, wait for it to talk."""
from __future__ import annotations

from pathlib import Path

import click


@click.command("flash")
@click.option("--port", default=None, help="Board's serial port (e.g. /dev/ttyACM0); default: mpremote's auto.")
@click.option("--board", default="stm32", show_default=True, help="Board family (sets mpy-cross -march).")
@click.option("--dry-run", is_flag=True, help="Print every step without touching a board.")
@click.option("--build-dir", type=click.Path(path_type=Path), default=None,
              help="Where the .mpy files go (default: build/palp-fw-BOARD).")
@click.option("--can-interface", default=None,
              help="Wait for the first heartbeat on this python-can interface (e.g. socketcan, pcan) "
                   "instead of the REPL banner.")
@click.option("--can-channel", default=None, help="python-can channel (e.g. can0).")
@click.option("--node", default=1, show_default=True, type=click.IntRange(1, 254), help="Board's CAN node id.")
@click.option("--classic", is_flag=True, help="Classic CAN instead of CAN FD for the heartbeat wait.")
@click.option("--timeout", "timeout_s", default=10.0, show_default=True, type=click.FloatRange(0.1, 600),
              help="Seconds to wait for the heartbeat or banner.")
def command(port, board, dry_run, build_dir, can_interface, can_channel, node, classic, timeout_s) -> None:
    """Flash the firmware onto a board and wait for its first heartbeat.

    \b
    Steps: mpy-cross (right -march for the board) -> mpremote cp -> reset ->
    wait for PALP_HEARTBEAT on CAN (--can-interface) or the banner on the REPL.
    Wiring and bring-up: firmware/README.md.
    """
    from palp_tools import flash

    try:
        steps = flash.plan(port=port, board=board, build_dir=build_dir, can_interface=can_interface,
                           can_channel=can_channel, node=node, fd=not classic, timeout_s=timeout_s)
        if dry_run:
            click.echo(f"dry run: flashing {board} ({flash.BOARDS[board]['about']}); nothing is executed")
            for s in steps:
                click.echo(s.describe())
            return
        flash.execute(steps, echo=click.echo)
    except flash.FlashError as exc:
        raise click.ClickException(str(exc)) from None
    click.echo("flash: done, the board is running")
