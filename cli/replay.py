"""``fswlog replay``."""

from __future__ import annotations

import json

import click

from ._common import echo, force_option, handle_errors, meta_option, set_option


@click.command()
@click.argument("file", type=click.Path())
@click.option("-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.mcap",
              help="MCAP file to write: the input channels plus /replay. Optional with "
                   "--verify.")
@meta_option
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
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="Report format on stdout.")
@force_option
@handle_errors
def replay(file, output, meta, overrides, resample, mode, do_verify, tolerance, engine, fmt,
           force):
    """Replay the digital twin (and the L1 controller) step-exact over FILE.

    FILE is an MCAP weld log (or a raw log with its experiment file). Parameters come
    from the stored experiment, --meta, and --set overrides, in that order. Writes the
    input channels plus the replay outputs (temperature_hat_replay_c, the torque terms,
    the observer flags and, with the controller, spindle_speed_set_replay_rpm and the
    L1 internals) and a metadata record with every parameter used.
    """
    from fswlog import params
    from fswlog.dataset import load
    from fswlog.errors import VerificationError
    from fswlog.replay import replay_log, stream_replay, verify, write_replay

    if not output and not do_verify:
        raise click.UsageError("give -o OUT.mcap (or --verify to only compare)")
    res = None
    if str(file).lower().endswith(".mcap") and not resample:
        # constant memory: block by block, bit-identical to the in-memory replay
        res = stream_replay(file, output, meta=meta, overrides=overrides, engine=engine,
                            mode=None if mode == "auto" else mode, do_verify=do_verify,
                            tolerance=tolerance, force=force)
    if res is not None:
        rep, exp, ver, ver_err = res
    else:
        log = load(file, meta=meta, overrides=overrides)
        log, rep = replay_log(log, engine=engine, resample=resample,
                              mode=None if mode == "auto" else mode)
        exp = log.experiment
        ver = None
        ver_err = None
        if do_verify:
            try:
                ver = verify(log, tolerance)
            except VerificationError as err:
                ver_err = err
                ver = getattr(err, "result", None)
            rep.verify = ver
        if output:
            write_replay(log, rep, output, force=force)
    info = {
        "file": file, "output": output, "mode": rep.mode,
        "controller_applied": rep.mode == "closed_loop",
        "sample_period_s": rep.timebase.sample_period_s,
        "sample_period_source": rep.timebase.source,
        "resampled": rep.timebase.resampled, "steps": rep.n_steps,
        "held_input_steps": rep.held_steps, "skipped_steps": rep.skipped_steps,
        "zero_order_hold_rows": rep.zoh_held,
        "online_temperature_hat_max_abs_diff_c": rep.online_max_abs_diff_c,
        "verify": ver, "parameters": params.flat(exp),
    }
    if fmt == "json":
        echo(json.dumps(info, indent=2, ensure_ascii=False))
    else:
        mode_txt = {"off": "twin only", "closed_loop": "twin + controller (closed loop)",
                    "shadow": "twin + controller in SHADOW mode (not applied to the plant)"}
        echo(f"replayed {file}: {rep.n_steps} steps at T_s = {rep.timebase.sample_period_s:g} s "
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
        for w in rep.warnings:
            echo(f"  note: {w}")
        if ver:
            for name, e in ver["signals"].items():
                status = "OK" if e["first_step"] is None else (
                    f"DIFFERS from step {e['first_step']} (t = {e['first_time_s']:.6g} s), "
                    f"{e['steps_differing']} step(s)")
                echo(f"  verify {name}: largest deviation {e['max_abs_diff']:.6g}, {status}")
        if output:
            echo(f"wrote {output}")
    if ver_err is not None:
        raise ver_err
