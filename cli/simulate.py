"""``fswlog simulate``."""

from __future__ import annotations

import click

from fswlog import simulate as sim

from ._common import echo, handle_errors, note, set_option


def _numbers(spec: str) -> list[int]:
    if spec == "all":
        return list(range(1, 15))
    out: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    bad = [n for n in out if not 1 <= n <= 14]
    if bad:
        raise click.BadParameter(f"the paper has experiments 1–14, not {bad}", param_hint="--paper")
    return out


@click.command()
@click.option("--paper", "paper", metavar="N|N-M|all",
              help="Experiment number(s) of the paper: 1–10 step-response welds (Table 1), "
                   "11–14 closed-loop welds (Table 2), e.g. --paper 11 or --paper all.")
@click.option("--experiment", "exp_file", type=click.Path(dir_okay=False), metavar="EXP.toml",
              help="A custom experiment file instead of a paper experiment.")
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              metavar="DIR", help="Output folder (created if missing).")
@click.option("--duration", type=float,
              help="Duration of the weld [s], at most the experiment's schedule (default: "
                   "the whole schedule).")
@click.option("--sample-period", type=float, default=0.001, show_default=True,
              help="Sample period of the simulated real-time system [s].")
@click.option("--seed", type=int, help="Random seed (default: per experiment, so the sample "
                                       "logs are reproducible).")
@click.option("--mcap", "write_mcap", is_flag=True, help="Also write an MCAP file per weld.")
@click.option("--mismatch", type=click.Choice(["table", "smooth"]), default="table",
              show_default=True, help="Plant torque mismatch of --paper welds: the shipped "
                                      "table, or smooth (linear in v and F_z) for calibration.")
@click.option("--air-run", "air", is_flag=True,
              help="Simulate an air run (spindle in air through every idle-table speed) "
                   "for `fswlog calibrate spindle`, instead of welds.")
@set_option
@click.option("--force", is_flag=True, help="Overwrite existing files in the output folder.")
@handle_errors
def simulate(paper, exp_file, out_dir, duration, sample_period, seed, write_mcap, mismatch, air,
             overrides, force):
    """Simulate friction stir welds with a plant model that is NOT the twin, so the twin
    shows realistic errors; closed-loop welds run the same twin and controller code as
    replay, so `fswlog replay --verify` of them is bit-exact.

    Writes per weld a raw CSV (.csv.gz, marked as simulated) and its experiment file
    (.toml), and with --mcap an ingested .mcap. `fswlog simulate --paper all -o
    sample_logs --force` regenerates the shipped sample campaign.
    """
    if air:
        if paper or exp_file:
            raise click.UsageError("--air-run takes neither --paper nor --experiment")
        res = sim.air_run(sample_period_s=sample_period,
                          **({} if seed is None else {"seed": seed}))
        for written in sim.write_raw(res, out_dir, force=force):
            echo(f"wrote {written}")
        return
    if bool(paper) == bool(exp_file):
        raise click.UsageError("give exactly one of --paper N or --experiment EXP.toml")
    custom = (duration is not None or seed is not None or sample_period != 0.001 or overrides
              or mismatch != "table")
    if paper == "all" and not custom and not write_mcap:
        # the shipped sample campaign, with its README of achieved figures
        if not force:
            sim.check_sample_outputs(out_dir)
        note("simulating the paper's 14 experiments (about half a minute) …")
        for written in sim.write_sample_logs(out_dir, force=force):
            echo(f"wrote {written}")
        return
    for p in sim.simulate_files(out_dir, numbers=_numbers(paper) if paper else (),
                                exp_file=exp_file, overrides=tuple(overrides),
                                mismatch=mismatch, duration_s=duration,
                                sample_period_s=sample_period, seed=seed,
                                write_mcap=write_mcap, force=force, progress=note):
        echo(f"wrote {p}")
