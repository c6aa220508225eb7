"""``fswlog replay``."""

from __future__ import annotations

import json
import os
import sys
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
    scheduler_option,
    set_option,
    with_calibration,
)

if TYPE_CHECKING:
    from fswlog.replay import ReplayOutcome


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", type=click.Path(), metavar="OUT.mcap|DIR",
              help="MCAP file to write (the input channels plus /replay); with several "
                   "FILES a folder for <stem>.replay.mcap. Optional with --verify.")
@meta_option
@map_option
@calibration_option
@set_option
@click.option("--resample", is_flag=True,
              help="Put a log with non-uniform timestamps on a uniform clock at its nominal "
                   "period by zero-order hold (instead of refusing it).")
@click.option("--mode", type=click.Choice(["auto", "off", "closed_loop", "shadow"]),
              default="auto", show_default=True,
              help="Controller replay: auto = closed loop if the log holds controller_active "
                   "or the experiment enables the controller, shadow if it only has a set "
                   "point, else twin only.")
@click.option("--verify", "do_verify", is_flag=True,
              help="Compare the replayed n_set (and T̂, if logged) with the logged values; "
                   "exit 3 if they differ beyond --tolerance.")
@click.option("--tolerance", type=float, default=0.0, show_default=True,
              help="Largest allowed absolute deviation for --verify (0 = bit-exact).")
@click.option("--engine", type=click.Choice(["compiled", "reference"]), default="compiled",
              show_default=True, help="Compiled kernel (numba) or the plain reference path.")
@click.option("--outputs", default="main", show_default=True, metavar="main|all|NAMES",
              help="Replay outputs written to /replay: main (what report, export and the "
                   "test vectors read: T̂, the observer error, M_a, |∂M_p/∂T|, the four "
                   "flags, the replayed n_set and controller state), all (also M_p, M_I, "
                   "M̂_s and the L1 internals), or comma-separated output names.")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="Report format on stdout.")
@jobs_option
@scheduler_option
@force_option
@handle_errors
def replay(files, output, meta, mapping, calibration, overrides, resample, mode, do_verify,
           tolerance, engine, outputs, fmt, jobs, scheduler, force):
    """Replay the digital twin (and the L1 controller) step-exact over FILES.

    Each FILE is an MCAP weld log (or a raw log with its experiment file). Parameters
    come from the stored experiment, --meta, and --set overrides, in that order. Writes
    the input channels plus the replay outputs chosen by --outputs (by default
    temperature_hat_replay_c, torque_error_nm, acceleration_torque_nm, the sensitivity,
    the observer flags and, with the controller, spindle_speed_set_replay_rpm and
    controller_active_replay) and a metadata record with every parameter used. An MCAP
    file is replayed block by block, so memory does not grow with the log.
    """
    from fswlog.errors import FswlogError
    from fswlog.parallel import open_workers
    from fswlog.replay import replay_file, replay_files, select_outputs

    if not output and not do_verify:
        raise click.UsageError("give -o OUT.mcap (or --verify to only compare)")
    select_outputs(outputs)  # an unknown name: one line, before any work
    kwargs = dict(meta=meta, mapping=mapping, overrides=with_calibration(calibration, overrides),
                  engine=engine, outputs=outputs,
                  mode=None if mode == "auto" else mode, resample=resample,
                  do_verify=do_verify, tolerance=tolerance, force=force)
    outcomes: list[ReplayOutcome | FswlogError]
    if len(files) == 1:
        outcomes = [replay_file(files[0], output, **kwargs)]
    else:
        if output:
            os.makedirs(output, exist_ok=True)
        with open_workers(jobs, scheduler=scheduler) as workers:
            outcomes = replay_files(list(files), output, jobs=workers,
                                    progress=ProgressBar(), **kwargs)
    failed = 0
    verify_failed = None
    infos = []
    for o in outcomes:
        if isinstance(o, FswlogError):
            click.echo(f"error: {o}", err=True)
            failed += 1
            continue
        infos.append(o.info())
        if fmt == "text":
            _print(o)
        if o.verify_error is not None:
            verify_failed = o.verify_error
    if fmt == "json":
        echo(json.dumps(infos[0] if len(files) == 1 and infos else infos, indent=2,
                        ensure_ascii=False))
    if verify_failed is not None:
        if len(files) == 1:
            raise verify_failed
        click.echo(f"error: {verify_failed}", err=True)
        sys.exit(verify_failed.exit_code)
    if failed:
        sys.exit(1)


def _print(o: ReplayOutcome) -> None:
    rep = o.report
    mode_txt = {"off": "twin only", "closed_loop": "twin + controller (closed loop)",
                "shadow": "twin + controller in SHADOW mode (not applied to the plant)"}
    echo(f"replayed {o.file}: {rep.n_steps} steps at T_s = {rep.timebase.sample_period_s:g} s "
         f"({rep.timebase.source}), {mode_txt[rep.mode]}")
    if rep.timebase.resampled:
        echo(f"  resampled onto a uniform clock by zero-order hold: "
             f"{rep.timebase.resampled_rows} rows")
    echo(f"  non-finite inputs: {rep.held_steps} step(s) used a held input, "
         f"{rep.skipped_steps} step(s) skipped")
    for k, v in rep.zoh_held.items():
        echo(f"  {k}: {v} rows held on the base clock (multi-rate signal)")
    if rep.online_max_abs_diff_c is not None:
        echo(f"  online temperature_hat_c vs replay: largest difference "
             f"{rep.online_max_abs_diff_c:.6g} K")
    if rep.loop_gain_max is not None:
        echo(f"  observer: {rep.substeps} sub-step(s) per sample, largest loop gain "
             f"{rep.loop_gain_max:.3g} over the weld phase (limit 2)")
    for w in rep.warnings:
        echo(f"  note: {w}")
    if o.verify:
        for name, c in o.verify.signals.items():
            status = "OK" if c.first_step is None else (
                f"DIFFERS from step {c.first_step} (t = {c.first_time_s:.6g} s), "
                f"{c.steps_differing} step(s)")
            echo(f"  verify {name}: largest deviation {c.max_abs_diff:.6g}, {status}")
    if o.output:
        echo(f"wrote {o.output}")
