"""``fswlog calibrate correction | spindle``: parse, call :mod:`fswlog.calibrate`, print."""

from __future__ import annotations

import dataclasses
import json
import math

import click

from fswlog import calibrate as lib
from fswlog.parallel import open_workers
from fswlog.params import CORRECTION_MODELS

from ._common import (
    calibration_option,
    echo,
    force_option,
    handle_errors,
    jobs_option,
    map_option,
    note,
    scheduler_option,
    set_option,
    with_calibration,
)


def _f(v: float, spec: str) -> str:
    return "-" if not math.isfinite(v) else format(v, spec)


def _table(fit: lib.CorrectionFit) -> str:
    head = ["weld", "alloy", "v [mm/min]", "F_z [kN]", "ΔM_w [N·m]", "RMSPE before [%]",
            "mean error before [K]", "RMSPE fitted [%]", "mean error fitted [K]"]
    if fit.cross_validated:
        head += ["ΔM held-out [N·m]", "RMSPE held-out [%]", "mean error held-out [K]",
                 "inside range", "generalises"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in fit.rows:
        cells = [r.id, r.alloy, f"{r.v_mm_min:g}", f"{r.F_z_n / 1000:g}",
                 f"{r.offset_nm:+.2f}", _f(r.rmspe_before_percent, ".2f"),
                 _f(r.bias_before_k, "+.1f"), _f(r.rmspe_fitted_percent, ".2f"),
                 _f(r.bias_fitted_k, "+.1f")]
        if fit.cross_validated:
            cells += [_f(r.predicted_nm, "+.2f"), _f(r.rmspe_held_out_percent, ".2f"),
                      _f(r.bias_held_out_k, "+.1f"), "yes" if r.inside_range else "no",
                      "yes" if r.generalises else "NO"]
        out.append("| " + " | ".join(cells) + " |")
    c = fit.campaign
    cells = ["campaign (mean)", "", "", "", "", _f(c["rmspe_before_percent"], ".2f"),
             _f(c["bias_before_k"], "+.1f"), _f(c["rmspe_fitted_percent"], ".2f"),
             _f(c["bias_fitted_k"], "+.1f")]
    if fit.cross_validated:
        cells += ["", _f(c["rmspe_held_out_percent"], ".2f"), _f(c["bias_held_out_k"], "+.1f"),
                  "", ""]
    out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


@click.group()
def calibrate() -> None:
    """Calibrate the twin to a machine and a process; writes an experiment-file fragment
    (CAL.toml) that --calibration applies in report and sweep."""


@calibrate.command("correction")
@click.argument("welds", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="CAL.toml", help="The calibration fragment to write.")
@click.option("--model", type=click.Choice(list(CORRECTION_MODELS)), default="linear",
              show_default=True, help="Torque-correction submodel ΔM(v, F_z).")
@click.option("--cross-validate", is_flag=True,
              help="Also fit leave-one-out and show each weld's held-out figures.")
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table",
              show_default=True, help="Output on stdout.")
@calibration_option
@set_option
@map_option
@jobs_option
@scheduler_option
@force_option
@handle_errors
def correction(welds, output, model, cross_validate, fmt, calibration, overrides, mapping,
               jobs, scheduler, force):
    """Fit a torque correction ΔM(v, F_z) of the twin on WELDS (thermocouple, weld phase
    only, as `report rmspe`), per alloy where the data allow."""
    base = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        fit = lib.fit_correction(list(welds), model=model, cross_validate=cross_validate,
                                 overrides=base, jobs=workers, mapping=mapping)
    lib.write_fragment(lib.correction_fragment(fit), output, force=force)
    note(f"wrote {output}")
    for text in fit.notes:
        note(f"note: {text}")
    if fmt == "json":
        doc = {"calibration": {k: v for k, v in vars_of(fit.calibration).items()},
               "rows": [vars_of(r) for r in fit.rows], "campaign": fit.campaign,
               "notes": fit.notes}
        echo(json.dumps(doc, indent=2, ensure_ascii=False, default=_nan_none))
    else:
        echo(_table(fit))


def vars_of(obj: object) -> dict[str, object]:
    return {f.name: _nan_none(getattr(obj, f.name)) for f in dataclasses.fields(obj)}  # type: ignore[arg-type]


def _nan_none(v: object) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


@calibrate.command("spindle")
@click.argument("air_runs", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="CAL.toml", help="The calibration fragment to write.")
@map_option
@force_option
@handle_errors
def spindle(air_runs, output, mapping, force):
    """Fit the idle-torque table and the rotating inertia from AIR_RUNS (the spindle
    turning in air through speed steps and ramps, e.g. `fswlog simulate --air-run`)."""
    fit = lib.fit_spindle(list(air_runs), mapping=mapping)
    lib.write_fragment(lib.spindle_fragment(fit, len(air_runs)), output, force=force)
    note(f"wrote {output}")
    echo(f"inertia_kg_m2 = {fit.inertia_kg_m2:.6g}; rms residual {fit.rms_residual_nm:.3f} N·m")
    echo("| n [1/min] | M_I [N·m] | samples |")
    echo("|---|---|---|")
    for (n, m), c in zip(fit.idle_torque_table, fit.samples_per_speed, strict=True):
        echo(f"| {n:g} | {m:.4f} | {c} |")
