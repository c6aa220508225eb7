"""``fswlog view``."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import click

from ._common import (
    ProgressBar,
    calibration_option,
    echo,
    force_option,
    handle_errors,
    jobs_option,
    map_option,
    meta_option,
    note,
    set_option,
    with_calibration,
)

if TYPE_CHECKING:  # pragma: no cover
    from fswlog.view import PreparedLog


def _describe(prepared: list[PreparedLog]) -> None:
    """One line per log on stdout; what a long log's recording left out on stderr."""
    for p in prepared:
        echo(p.describe())
        for line in p.reduced:
            note(f"/{p.root}: {line}")


@click.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path(),
                metavar="FILE...")
@click.option("--save", "save_path", type=click.Path(dir_okay=False), metavar="OUT.rrd",
              help="Write the recording to OUT.rrd (headless; open it with `rerun OUT.rrd`).")
@click.option("--spawn", is_flag=True, help="Start a Rerun viewer and send the recording to it.")
@click.option("--serve", is_flag=True,
              help="Serve the recording over gRPC until Ctrl-C (connect with `rerun URI`).")
@click.option("--web", is_flag=True,
              help="With --serve: also host the web viewer, connected to the gRPC server.")
@click.option("--port", type=int, default=None,
              help="gRPC port for --serve or --spawn (default 9876).")
@click.option("--web-port", type=int, default=None, help="HTTP port of --web (default 9090).")
@meta_option
@map_option
@calibration_option
@set_option
@click.option("--compare", multiple=True, metavar="SECTION.KEY=V1,V2,...",
              help="Overlay replays with these values of one parameter, e.g. "
                   "--compare twin.K_i=800,1200 (entities …/temperature/twin_K_i_800, ...). "
                   "Repeatable: each sweeps one parameter.")
@click.option("--mode", type=click.Choice(["auto", "off", "closed_loop", "shadow"]),
              default="auto", show_default=True,
              help="Controller replay mode; a mode other than auto always replays.")
@click.option("--signals", multiple=True, metavar="NAME[,NAME]",
              help="In a long log: also record these signals at full rate (canonical names "
                   "or entities, e.g. l1_sigma_hat_rpm or controller/sigma_hat). "
                   "Repeatable.")
@click.option("--window", metavar="START:END",
              help="In a long log: record every sample of every signal between these "
                   "times [s], e.g. 120:180.")
@click.option("--all", "everything", is_flag=True,
              help="Record every sample of every signal, also of a long log.")
@jobs_option
@force_option
@handle_errors
def view(paths: tuple[str, ...], save_path: str | None, spawn: bool, serve: bool, web: bool,
         port: int | None, web_port: int | None, meta: str | None, mapping: str | None,
         calibration: str | None,
         overrides: tuple[str, ...], compare: tuple[str, ...], mode: str,
         signals: tuple[str, ...], window: str | None, everything: bool, jobs: int,
         force: bool) -> None:
    """Show weld logs and their replays on Rerun timelines with a ready layout.

    FILE... are MCAP weld logs (replayed or not) or raw logs. A log without replay
    outputs is replayed on the fly; with --set a stored replay is recomputed. Several
    files make one recording with a tab per experiment. Choose one of --save, --spawn
    or --serve. Step series (set points, flags) are recorded at their changes (the same
    staircase). A log longer than 600 000 rows records its main signals at full rate
    and the rest as min/max envelopes (the output says which); --signals, --window and
    --all record more.
    """
    chosen = [name for name, on in (("--save", save_path), ("--spawn", spawn),
                                     ("--serve", serve)) if on]
    if not chosen:
        raise click.UsageError(
            "choose where the recording goes: --save OUT.rrd (a file, headless), --spawn "
            "(start a viewer) or --serve (serve it over gRPC)")
    if len(chosen) > 1:
        raise click.UsageError(f"{' and '.join(chosen)} exclude each other: choose one")
    if web and not serve:
        raise click.UsageError("--web needs --serve")

    from fswlog import view as lib

    overrides = with_calibration(calibration, overrides)
    replay_mode = None if mode == "auto" else mode
    detail = lib.Detail(signals=lib.parse_signals(signals),
                        window=lib.parse_window(window) if window else None,
                        everything=everything)
    if save_path:
        prepared = lib.save(paths, save_path, meta=meta, overrides=overrides,
                            compare=compare or None, mode=replay_mode, force=force, jobs=jobs,
                            progress=ProgressBar(), mapping=mapping, detail=detail)
        _describe(prepared)
        echo(f"wrote {save_path}")
    elif spawn:
        prepared = lib.spawn(paths, meta=meta, overrides=overrides, compare=compare or None,
                             mode=replay_mode, port=port or 9876, mapping=mapping,
                             detail=detail)
        _describe(prepared)
        echo("sent to the viewer")
    else:
        rec, uri, prepared = lib.serve(paths, meta=meta, overrides=overrides,
                                       compare=compare or None, mode=replay_mode,
                                       grpc_port=port, web=web, web_port=web_port,
                                       mapping=mapping, detail=detail)
        _describe(prepared)
        echo(f"serving on {uri}; connect a viewer with: rerun {uri}")
        if web:
            echo(f"web viewer on http://localhost:{web_port or 9090}")
        note("press Ctrl-C to stop")
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            rec.disconnect()
            note("stopped")
