"""``fswlog repair``."""

from __future__ import annotations

import click

from ._common import echo, force_option, handle_errors


@click.command()
@click.argument("file", type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="OUT.mcap", help="Repaired MCAP file to write.")
@force_option
@handle_errors
def repair(file, output, force):
    """Write a valid copy of a truncated or damaged MCAP FILE: every complete,
    CRC-valid chunk, message, metadata and attachment record is kept (byte for byte), a
    fresh summary is written, and what was lost is reported."""
    from fswlog.repair import repair as run

    for line in run(file, output, force=force).lines():
        echo(line)
