"""Parameter sweeps: ``report rmspe`` over every combination of a grid of ``--set``
values and every weld (docs/calibration.md).

Each (combination, weld) is one :func:`fswlog.report.report_file` call with the
combination's assignments after the calibration's, so every value is exactly what
``fswlog report rmspe WELD --calibration CAL.toml --set …`` gives for it alone (raw logs
read with the same MAP file). The files run on :func:`fswlog.parallel.map_files`, on local
processes or a Dask cluster (:func:`fswlog.parallel.open_workers`).

A combination that sets ``controller.*`` keys on a closed-loop weld that fswlog's
simulator wrote (``[experiment] simulated`` with a ``[plant]`` section) is simulated
again in closed loop with the plant (:func:`fswlog.simulate.simulate`, same seed) and the
new log reported: a replay of the logged inputs could not show how the plant responds to
another controller. On any other closed-loop weld (a measured log), kind ``control``
replays the controller in shadow mode (computed from the logged inputs, not applied) and
scores its T̂ − T_set and n_set. Each row says which (``method``).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import tempfile
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from . import params as params_mod
from . import plots, simulate
from .dataset import load
from .errors import ParameterError
from .io import load_mapping
from .parallel import Jobs, Progress, map_files
from .replay import controller_mode
from .report.compute import report_file
from .report.records import FileError, FileReport, ReportOptions, Skipped

FORMATS = ("table", "csv", "json")
#: Report kinds a sweep evaluates.
KINDS = ("rmspe", "control")
#: How a row was computed: a replay of the logged inputs, a closed-loop simulation with
#: the weld's plant, or a shadow replay of the controller (not applied).
METHODS = ("replay", "simulated with the plant", "shadow replay: not applied")
REPLAY, SIMULATED, SHADOW = METHODS


def parse_grid(specs: tuple[str, ...] | list[str]) -> list[tuple[str, list[Any]]]:
    """``section.key=v1,v2,…`` per axis → [(name, [values])] (values as TOML literals,
    checked against the experiment file's keys).

    Raises
    ------
    ParameterError
        A malformed axis, an unknown key or a repeated one.
    """
    axes: list[tuple[str, list[Any]]] = []
    for spec in specs:
        if "=" not in spec:
            raise ParameterError(f"--grid {spec!r}: expected section.key=v1,v2,…")
        name, rhs = (x.strip() for x in spec.split("=", 1))
        values = [params_mod.parse_assignment(f"{name}={v.strip()}")[2]
                  for v in rhs.split(",") if v.strip()]
        if not values:
            raise ParameterError(f"--grid {spec!r}: no values")
        if any(n == name for n, _ in axes):
            raise ParameterError(f"--grid {name}: given twice")
        params_mod.with_overrides(params_mod.Experiment(),
                                  [f"{name}={params_mod.toml_literal(values[0])}"])
        axes.append((name, values))
    if not axes:
        raise ParameterError("a sweep needs at least one --grid section.key=v1,v2,…")
    return axes


def combinations(axes: list[tuple[str, list[Any]]]) -> list[dict[str, Any]]:
    """Every combination of the axes, the last axis varying fastest."""
    names = [n for n, _ in axes]
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(v for _, v in axes))]


def assignments(combo: dict[str, Any]) -> tuple[str, ...]:
    """A combination as ``--set`` assignments."""
    return tuple(f"{k}={params_mod.toml_literal(v)}" for k, v in combo.items())


@dataclass(frozen=True, slots=True)
class SweepRow:
    """One (combination, weld): the overrides, how it was computed (:data:`METHODS`),
    the ``report rmspe`` figures [%], [K] or, for kind ``control``, the deviations
    T − T_set and T̂ − T_set after settling [K] and the median n_set [1/min] (NaN and
    *error* set when the weld could not be reported). A ``shadow replay: not applied``
    row is scored by T̂ − T_set: the plant did not respond to its n_set, so its
    T − T_set is the logged controller's."""

    overrides: dict[str, Any]
    id: str
    path: str
    method: str
    rmspe_percent: float
    bias_k: float
    std_k: float
    mae_k: float
    n_used: int
    deviation_T_mean_k: float = math.nan
    deviation_T_max_abs_k: float = math.nan
    deviation_T_hat_mean_k: float = math.nan
    deviation_T_hat_max_abs_k: float = math.nan
    n_set_steady_rpm: float = math.nan
    error: str | None = None


@dataclass(frozen=True, slots=True)
class SweepSummary:
    """One combination over every weld: mean and worst RMSPE [%], mean bias [K] (kind
    ``control``: mean and worst |T − T_set| mean deviation [K] in the RMSPE fields)."""

    overrides: dict[str, Any]
    mean_rmspe_percent: float
    worst_rmspe_percent: float
    mean_bias_k: float
    n_welds: int


@dataclass(frozen=True)
class SweepResult:
    """Rows per (combination, weld), one summary per combination, and the best one
    (lowest mean RMSPE; None if no combination has a figure)."""

    rows: list[SweepRow]
    summaries: list[SweepSummary]
    best: SweepSummary | None
    axes: list[tuple[str, list[Any]]]


def _method(path: str, sets: tuple[str, ...], combo: dict[str, Any], kind: str,
            mapping: str | None) -> tuple[str, params_mod.Experiment | None]:
    """How to evaluate *combo* on the weld (:data:`METHODS`) and, for a closed-loop
    simulation, the weld's experiment with *sets* applied. Only combinations that set
    ``controller.*`` keys on a closed-loop weld are not replayed as logged."""
    if not any(k.startswith("controller.") for k in combo):
        return REPLAY, None
    log = load(path, mapping=mapping)
    exp = log.experiment
    if exp is None or controller_mode(log, exp) != "closed_loop":
        return REPLAY, None
    if exp.controller.enabled and exp.experiment.simulated and exp.plant:
        return SIMULATED, params_mod.with_overrides(exp, list(sets))
    return (SHADOW, None) if kind == "control" else (REPLAY, None)


def _figures(path: str, kind: str, sets: tuple[str, ...], mapping: str | None,
             mode: str | None = None) -> FileReport | FileError | Skipped:
    return report_file(path, ReportOptions(kind=kind, overrides=sets, mapping=mapping,
                                           mode=mode))


def _job(item: tuple[str, tuple[str, ...], dict[str, Any], str], *,
         mapping: str | None = None) -> SweepRow:
    """One (weld, assignments, combination, kind) item; a raw log read with *mapping*
    (None: its own, :func:`fswlog.io.mapping.find_mapping`)."""
    path, sets, combo, kind = item
    method, exp = _method(path, sets, combo, kind, mapping)
    if exp is not None:
        res = simulate.simulate(exp, sample_period_s=exp.experiment.sample_period_s
                                or simulate.DEFAULT_SAMPLE_PERIOD_S)
        with tempfile.TemporaryDirectory(prefix="fswlog-sweep-") as tmp:
            csv, _toml = simulate.write_raw(res, tmp, stem="weld")
            r = _figures(os.fspath(csv), kind, (), None)  # canonical headers: no mapping
            if isinstance(r, FileReport):
                r = dataclasses.replace(r, path=path)
    else:
        r = _figures(path, kind, sets, mapping, "shadow" if method == SHADOW else None)
    nan = math.nan
    if isinstance(r, FileReport) and (r.error_stats is not None or r.control is not None):
        es, cs, cs0 = r.error_stats, r.control, r.control_T_hat
        return SweepRow(combo, r.id, path, method,
                        nan if es is None else float(es.rmspe_percent),
                        nan if es is None else float(es.bias_k),
                        nan if es is None else float(es.std_k),
                        nan if es is None else float(es.mae_k),
                        int(es.n_used) if es is not None else int(cs.n_used_T if cs else 0),
                        nan if cs is None else float(cs.deviation_T_mean_k),
                        nan if cs is None else float(cs.deviation_T_max_abs_k),
                        nan if cs0 is None else float(cs0.deviation_controlled_mean_k),
                        nan if cs0 is None else float(cs0.deviation_controlled_max_abs_k),
                        nan if cs is None else float(cs.n_set_steady_rpm))
    msg = r.message if isinstance(r, FileError) else (
        r.reason if isinstance(r, Skipped) else "no statistics")
    return SweepRow(combo, path, path, method, nan, nan, nan, nan, 0, error=msg)


def _score(row: SweepRow, kind: str) -> float:
    """RMSPE [%]; kind ``control``: |T − T_set| mean [K], |T̂ − T_set| for a shadow row."""
    if kind == "rmspe":
        return row.rmspe_percent
    return abs(row.deviation_T_hat_mean_k if row.method == SHADOW else row.deviation_T_mean_k)


def sweep(paths: list[str], grid: tuple[str, ...] | list[str], *,
          base: tuple[str, ...] = (), jobs: Jobs = None, kind: str = "rmspe",
          progress: Progress | None = None, mapping: str | None = None) -> SweepResult:
    """Run ``report rmspe`` for every combination of *grid* over every weld of *paths*.

    Parameters
    ----------
    paths
        Weld files (MCAP or raw logs with their experiment file).
    grid
        Axes ``section.key=v1,v2,…`` (:func:`parse_grid`).
    base
        Assignments applied before each combination (a calibration, other ``--set``).
    jobs
        Where the items run (:data:`fswlog.parallel.Jobs`): a process count (0 or None:
        one per core; 1: serial) or an open :class:`fswlog.parallel.Workers`, such as a
        Dask cluster's from :func:`fswlog.parallel.open_workers`.
    kind
        ``rmspe`` (the soft sensor) or ``control`` (closed-loop welds: T − T_set).
    mapping
        MAP file of the raw logs (default: each log's own, see ``docs/mapping.md``).
    """
    if kind not in KINDS:
        raise ParameterError(f"unknown sweep kind {kind!r}; expected one of {', '.join(KINDS)}")
    axes = parse_grid(grid)
    if mapping:  # a bad MAP file: one error before any work
        load_mapping(mapping)
    combos = combinations(axes)
    items = [(p, tuple(base) + assignments(c), c, kind) for c in combos for p in paths]
    rows = map_files(partial(_job, mapping=mapping), items, jobs, progress,
                     name=lambda item, _r: item[0])
    summaries = []
    for c in combos:
        mine = [r for r in rows if r.overrides == c and math.isfinite(_score(r, kind))]
        rm = [_score(r, kind) for r in mine]
        summaries.append(SweepSummary(
            c, float(np.mean(rm)) if rm else math.nan, float(np.max(rm)) if rm else math.nan,
            float(np.mean([r.bias_k for r in mine])) if mine else math.nan, len(mine)))
    finite = [s for s in summaries if math.isfinite(s.mean_rmspe_percent)]
    best = min(finite, key=lambda s: s.mean_rmspe_percent) if finite else None
    return SweepResult(rows, summaries, best, axes)


def _num(v: float, spec: str = ".2f") -> str:
    return "-" if not math.isfinite(v) else format(v, spec)


def format_sweep(result: SweepResult, fmt: str = "table", kind: str = "rmspe") -> str:
    """The sweep as ``table`` (rows, summaries, best), ``csv`` (rows) or ``json``."""
    if fmt == "json":
        def clean(d: dict[str, Any]) -> dict[str, Any]:
            return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in d.items()}
        doc = {"grid": {n: v for n, v in result.axes},
               "rows": [clean({f: getattr(r, f) for f in SweepRow.__slots__})
                        for r in result.rows],
               "summary": [clean({f: getattr(s, f) for f in SweepSummary.__slots__})
                           for s in result.summaries],
               "best": None if result.best is None else clean(
                   {f: getattr(result.best, f) for f in SweepSummary.__slots__})}
        return json.dumps(doc, indent=2, ensure_ascii=False)
    names = [n for n, _ in result.axes]
    if fmt == "csv":
        lines = [",".join(names + ["id", "method", "rmspe_percent", "bias_k", "std_k",
                                   "mae_k", "n_used", "deviation_T_mean_k",
                                   "deviation_T_max_abs_k", "deviation_T_hat_mean_k",
                                   "deviation_T_hat_max_abs_k", "n_set_steady_rpm", "error"])]
        for r in result.rows:
            lines.append(",".join([repr(r.overrides[n]) for n in names] + [
                r.id, r.method, repr(r.rmspe_percent), repr(r.bias_k), repr(r.std_k),
                repr(r.mae_k), str(r.n_used), repr(r.deviation_T_mean_k),
                repr(r.deviation_T_max_abs_k), repr(r.deviation_T_hat_mean_k),
                repr(r.deviation_T_hat_max_abs_k), repr(r.n_set_steady_rpm),
                json.dumps(r.error or "")]))
        return "\n".join(lines)
    if fmt != "table":
        raise ParameterError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    control = kind == "control"
    extra = " T̂ − T_set mean [K] | n_set [1/min] |" if control else ""
    out = ["| " + " | ".join(names) + " | weld | method | RMSPE [%] | mean error [K] | "
           "T − T_set mean [K] |" + extra,
           "|" + "---|" * (len(names) + 5 + 2 * control)]
    for r in result.rows:
        more = (f" {_num(r.deviation_T_hat_mean_k, '+.1f')} | {_num(r.n_set_steady_rpm, '.0f')} |"
                if control else "")
        out.append("| " + " | ".join(str(r.overrides[n]) for n in names)
                   + f" | {r.id} | {r.method} | {_num(r.rmspe_percent)} | "
                     f"{_num(r.bias_k, '+.1f')} | {_num(r.deviation_T_mean_k, '+.1f')} |"
                   + more)
    score = "RMSPE [%]" if kind == "rmspe" else "|T − T_set| [K]"
    out += ["", "| " + " | ".join(names) + f" | mean {score} | worst {score} | "
            "mean error [K] | welds |", "|" + "---|" * (len(names) + 4)]
    for s in result.summaries:
        out.append("| " + " | ".join(str(s.overrides[n]) for n in names)
                   + f" | {_num(s.mean_rmspe_percent)} | {_num(s.worst_rmspe_percent)} | "
                     f"{_num(s.mean_bias_k, '+.1f')} | {s.n_welds} |")
    if result.best is not None:
        b = result.best
        out += ["", "best: " + ", ".join(f"{k} = {v}" for k, v in b.overrides.items())
                + f" (mean {score} {_num(b.mean_rmspe_percent)})"]
    if control and any(r.method == SHADOW for r in result.rows):
        out += ["", f"{SHADOW}: the controller replayed on the logged inputs, its n_set not "
                "applied; those rows are scored by |T̂ − T_set| (their T − T_set is the "
                "logged controller's)"]
    return "\n".join(out)


#: The paper's RMSPE bound, drawn on a line sweep of RMSPE. [%]
RMSPE_BOUND_PERCENT = 8.0


def write_figure(result: SweepResult, out_dir: str | os.PathLike[str], *, kind: str = "rmspe",
                 formats: tuple[str, ...] = ("png",)) -> list[str]:
    """The sweep's figure (:func:`fswlog.plots.sweep_figure`) in *out_dir*: the mean
    score per combination as a line (one parameter) or a heat map (two), the best one
    marked; ``sweep.<format>``.

    Raises
    ------
    ParameterError
        More than two parameters, or a parameter with non-numeric values.
    """
    axes = result.axes
    if len(axes) > 2:
        raise ParameterError("--plot draws one or two swept parameters, not "
                             f"{len(axes)}")
    for name, values in axes:
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            raise ParameterError(f"--plot needs numeric values of {name}")
    score = {tuple(s.overrides.values()): s.mean_rmspe_percent for s in result.summaries}
    label = "mean RMSPE [%]" if kind == "rmspe" else "mean |T − T_set| [K]"
    (x_name, xs) = axes[0]
    os.makedirs(out_dir, exist_ok=True)
    base = os.path.join(os.fspath(out_dir), "sweep")
    best = None if result.best is None else tuple(result.best.overrides.values())
    if len(axes) == 1:
        vals = [score[(x,)] for x in xs]
        return list(plots.sweep_figure(
            base, xs, vals, x_label=x_name, value_label=label, formats=formats,
            best=None if best is None else float(best[0]),
            bound=RMSPE_BOUND_PERCENT if kind == "rmspe" else None, title="fswlog sweep"))
    (y_name, ys) = axes[1]
    grid = [[score[(x, y)] for x in xs] for y in ys]
    return list(plots.sweep_figure(
        base, xs, grid, x_label=x_name, y_values=ys, y_label=y_name, value_label=label,
        formats=formats, best=None if best is None else (float(best[0]), float(best[1])),
        title="fswlog sweep", value_format="{:.2f}"))


__all__ = ["FORMATS", "KINDS", "METHODS", "RMSPE_BOUND_PERCENT", "write_figure", "parse_grid",
           "combinations", "assignments", "SweepRow", "SweepSummary", "SweepResult", "sweep",
           "format_sweep"]
