"""The ``fswlog`` command group. Subcommands live one per module and are imported only
when they run, so ``fswlog --help`` stays instant."""

from __future__ import annotations

import importlib

import click

from fswlog import __version__

# name -> (module, function, one-line help)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "ingest": ("ingest", "ingest", "Convert a raw weld log (CSV, Parquet, MAT, MF4, TDMS) to MCAP."),
    "info": ("info", "info", "Show channels, sample counts, rates, gaps and metadata."),
    "inspect": ("inspect", "inspect", "Preview what fswlog detects in a raw log (for a MAP file)."),
    "export": ("export", "export", "Export every channel on the base clock to CSV/Parquet."),
    "repair": ("repair", "repair", "Write a valid copy of a truncated or damaged MCAP file."),
    "replay": ("replay", "replay", "Replay the twin and the controller step-exact over a log."),
    "report": ("report", "report", "RMSPE, error statistics, step responses, control."),
    "view": ("view", "view", "Show logs and replays on Rerun timelines with a ready layout."),
    "campaign": ("campaign", "campaign", "Ingest, replay, report and view a folder of welds."),
    "simulate": ("simulate", "simulate", "Simulate welds (the paper's 14 experiments)."),
    "calibrate": ("calibrate", "calibrate", "Fit a torque correction or the spindle (CAL.toml)."),
    "sweep": ("sweep", "sweep", "RMSPE over a grid of parameter values and welds."),
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module, attr, _help = COMMANDS[name]
        mod = importlib.import_module(f"{__package__}.{module}")
        return getattr(mod, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, help_) for name, (_m, _a, help_) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fswlog")
def main() -> None:
    """fswlog — friction stir welding logs, the digital-twin temperature soft sensor and
    the L1 temperature controller, replayed offline.

    \b
    Typical flow:
      fswlog ingest weld.csv -o weld.mcap --meta weld.toml
      fswlog replay weld.mcap -o weld.replay.mcap
      fswlog report rmspe weld.replay.mcap
      fswlog view weld.replay.mcap --save weld.rrd

    Run `fswlog COMMAND --help` for the options of one command.
    """
