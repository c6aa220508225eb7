"""``fswlog inspect``."""

from __future__ import annotations

import json

import click

from fswlog.io.preview import inspect_raw

from ._common import echo, encoding_option, handle_errors, map_option


@click.command()
@click.argument("raw", type=click.Path(dir_okay=False))
@map_option
@encoding_option
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table",
              show_default=True, help="Output format.")
@handle_errors
def inspect(raw, mapping, encoding, fmt):
    """Show what fswlog detects in a raw log RAW before ingesting it: encoding, delimiter,
    decimal mark, header line, time format, each column with its unit and the canonical
    signal it maps to (or "extra"), rates, row count, and which signals a twin replay
    needs but no column gives. Write the mapping file (docs/mapping.md) from it."""
    p = inspect_raw(raw, mapping=mapping, encoding=encoding)
    if fmt == "json":
        echo(json.dumps(p.to_dict(), indent=2, ensure_ascii=False))
    else:
        for line in p.table_lines():
            echo(line)
