"""``fswlog info``."""

from __future__ import annotations

import json

import click

from ._common import echo, handle_errors


@click.command()
@click.argument("file", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="Output format.")
@handle_errors
def info(file, fmt):
    """Show what FILE.mcap holds: channels, sample counts, rates, duration, gaps and the
    metadata records (parameters, provenance, replay settings)."""
    from fswlog.info import describe, format_text

    d = describe(file)
    echo(json.dumps(d, indent=2, ensure_ascii=False) if fmt == "json" else format_text(d))
