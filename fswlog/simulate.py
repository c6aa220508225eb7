"""Simulated weld logs: the paper's 14 experiments as data, the simulation driver and the
writers of the sample campaign.

Everything this module writes is SIMULATED, not measured: every CSV starts with ``#``
lines that say so, and every experiment file has ``[experiment] simulated = true``.

The plant (:mod:`fswlog.plant`) is a "truth" FSW process. On the closed-loop welds
(experiments 11–14) the real-time system is :func:`fswlog.engine.run` itself — the
compiled twin and L1 controller, one step per call with the state carried over — so that
replaying a simulated log reproduces its logged ``spindle_speed_set_rpm`` and
``temperature_hat_c`` bit for bit. Every measurement is quantised to the precision
written to the file before the loop uses it (an A/D converter); controller outputs are
written with ``repr`` (full float64 precision).

Library API (the ``fswlog simulate`` command wraps it)::

    simulate(11)                      -> SimResult
    paper_experiment(3)               -> Experiment
    write_raw(result, "out")          -> [out/exp11_simulated.csv.gz, out/exp11_simulated.toml]
    write_sample_logs("sample_logs")  -> all 14 experiments + README.md
    evaluate(result)                  -> dict of RMSPE, mean error, control deviation

Regenerate the sample campaign::

    .venv/bin/fswlog simulate --paper all -o sample_logs --force
"""

from __future__ import annotations

import gzip
import io
import math
import os
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from . import params as params_mod
from . import plant as pl
from .errors import FswlogError, OutputExistsError, ParameterError
from .ingest import ingest
from .model.parameters import ReplayParameters
from .model.spindle import idle_table_arrays, idle_table_slopes
from .params import Experiment

DEFAULT_SAMPLE_PERIOD_S = 0.001

# --- the paper's experiments as data ------------------------------------------------------

#: Table 1 of the paper: step-response welds (bead-on-plate).
#: number → (alloy, v [mm/min], n_set from, to [1/min], Δn_set [1/min], F_z [kN]).
TABLE_1: dict[int, tuple[str, float, float, float, float, float]] = {
    1: ("EN AW-6082-T6", 100.0, 400.0, 800.0, 100.0, 8.3),
    2: ("EN AW-6082-T6", 200.0, 600.0, 1000.0, 100.0, 8.3),
    3: ("EN AW-6082-T6", 400.0, 800.0, 1600.0, 400.0, 8.3),
    4: ("EN AW-6082-T6", 600.0, 1200.0, 2400.0, 600.0, 8.3),
    5: ("EN AW-5083-H111", 100.0, 800.0, 1200.0, 100.0, 7.8),
    6: ("EN AW-5083-H111", 200.0, 800.0, 1200.0, 100.0, 7.8),
    7: ("EN AW-5083-H111", 400.0, 1200.0, 1800.0, 200.0, 7.8),
    8: ("EN AW-5083-H111", 600.0, 2000.0, 2400.0, 200.0, 7.8),
    9: ("EN AW-6082-T6", 100.0, 400.0, 800.0, 100.0, 7.8),
    10: ("EN AW-6082-T6", 100.0, 400.0, 800.0, 100.0, 7.3),
}

#: Table 2 of the paper: closed-loop welds (EN AW-6082-T6).
#: number → (v [mm/min], F_z [kN], T_set [°C], T_corr [K], joint).
TABLE_2: dict[int, tuple[float, float, float, float, str]] = {
    11: (100.0, 7.3, 500.0, 0.0, "bead-on-plate"),
    12: (400.0, 8.3, 530.0, -31.0, "bead-on-plate"),
    13: (200.0, 8.3, 530.0, -30.0, "lap weld"),
    14: (200.0, 7.3, 530.0, 0.0, "bead-on-plate, narrow 40 mm strip (heat accumulation)"),
}

#: Experiments that plunged at 1000 1/min and then dropped to the nominal n_set (paper §2).
LOW_RPM_PLUNGE = frozenset({1, 2, 3, 5, 6, 9, 10})

#: The paper's reported figures, for the comparison tables (its mean errors as quoted,
#: labelled T̂ − T; see docs/simulator.md on the sign of the closed-loop figures).
PAPER_RESULTS: dict[int, str] = {
    1: "mean error +15 K", 2: "RMSPE 6.55 %", 3: "mean error −31 K", 4: "RMSPE < 8 %",
    5: "RMSPE < 8 %", 6: "RMSPE 6.04 %", 7: "RMSPE < 8 %", 8: "RMSPE < 8 %",
    9: "mean error −17 K", 10: "mean error +5 K",
    11: "deviation < 10 K; n_set 1000 → ~670, brief undershoot (n_min 400)",
    12: "deviation ~20 K; n_set → ~1350; T̂ error \"−10 K\" (†)",
    13: "deviation ~45 K; no undershoot; \"unexpected positive error\" (†)",
    14: "T̂ held at 530 °C; deviation → 0; n_set falls on the strip, rises after 89 s",
}

#: Per-experiment plant settings beyond the tables (documented in docs/simulator.md).
#: ``torque_offset_nm`` here replaces the value of :func:`fswlog.plant.torque_mismatch_nm`.
_PLANT_OVERRIDES: dict[int, dict[str, Any]] = {
    # exp. 11: the controller on 3 s after the weld start; 60 s of weld.
    11: {"weld_s": 45.0},
    # exp. 12: another plate batch than exp. 3 (same setting, table: +27.9 N·m, T̂ − T ≈
    # −31 K): the reported deviation of ~20 K with T_corr = −31 K means T̂ − T ≈ +10 K.
    12: {"torque_offset_nm": -10.5, "weld_s": 40.0},
    # exp. 13: a lap weld: two sheets conduct less heat (+12 K) and the interface changes
    # the torque (table +25.8 N·m): the reported deviation of ~45 K with T_corr = −30 K
    # means T̂ − T ≈ −15 K.
    13: {"torque_offset_nm": 14.0, "joint_temperature_offset_k": 12.0, "weld_s": 45.0},
    # exp. 14: narrow 40 mm strip until 89 s, long dwell (the motion starts at 18 s).
    14: {"plunge_s": 7.0, "dwell_s": 10.0, "weld_s": 85.0, "narrow_until_s": 89.0,
         "accumulation_max_k": 38.0, "tau_accumulation_s": 30.0, "tau_release_s": 6.0},
}


def _weld_times(p: pl.PlantParams, closed_loop: bool) -> tuple[float, float]:
    start = p.approach_s + p.plunge_s + p.dwell_s
    if closed_loop:
        return start, start + p.weld_s
    return start, start + sum(_level_durations(p))


def _levels(p: pl.PlantParams) -> list[float]:
    count = int(round((p.n_last_rpm - p.n_first_rpm) / p.n_step_rpm)) + 1
    up = [p.n_first_rpm + i * p.n_step_rpm for i in range(count)]
    return up + up[-2::-1] if p.pyramid else up


def _level_durations(p: pl.PlantParams) -> list[float]:
    levels = _levels(p)
    return [p.first_level_s] + [p.level_s] * (len(levels) - 1)


def paper_experiment(number: int, mismatch: str = "table") -> Experiment:
    """The paper's experiment *number* (1–14, Tables 1 and 2) with every parameter the
    simulator needs: ``[experiment]`` (``simulated = true``), ``[controller]`` for the
    closed-loop welds 11–14 and a fully resolved ``[plant]`` section.

    *mismatch* ``smooth`` takes the plant's torque mismatch from
    :func:`fswlog.plant.smooth_torque_mismatch_nm` (linear in v and F_z, for calibration)
    instead of the table, and leaves out the per-experiment offsets of exp. 12–13.

    Raises
    ------
    ParameterError
        If *number* is not 1–14.
    """
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or not (
            1 <= int(number) <= 14):
        raise ParameterError(f"the paper has experiments 1 to 14, got {number!r}")
    number = int(number)
    plant: dict[str, Any] = {"seed": 1000 + number}
    controller: dict[str, Any] = {}
    if number in TABLE_1:
        alloy, v, n0, n1, dn, fz = TABLE_1[number]
        joint = "bead-on-plate"
        low = number in LOW_RPM_PLUNGE
        plant.update(n_first_rpm=n0, n_last_rpm=n1, n_step_rpm=dn,
                     n_plunge_rpm=1000.0 if low else n0,
                     first_level_s=15.0 if low else 10.0, level_s=10.0, pyramid=True)
        title = (f"Table 1 step weld {number}: {alloy}, v = {v:g} mm/min, n_set "
                 f"{n0:g}–{n1:g} 1/min in steps of {dn:g}, F_z = {fz:g} kN")
    else:
        v, fz, t_set, t_corr, joint = TABLE_2[number]
        alloy = "EN AW-6082-T6"
        plant.update(n_plunge_rpm=1000.0)
        title = (f"Table 2 closed-loop weld {number}: {alloy}, v = {v:g} mm/min, "
                 f"F_z = {fz:g} kN, T_set = {t_set:g} °C, T_corr = {t_corr:g} K, {joint}")
    plant["heat_index_k"] = pl.HEAT_INDEX_K[alloy]
    plant["torque_offset_nm"] = pl.mismatch_nm(v, fz * 1000.0, alloy, mismatch)
    extra = dict(_PLANT_OVERRIDES.get(number, {}))
    if mismatch != "table":
        extra.pop("torque_offset_nm", None)
    plant.update(extra)
    p = pl.plant_params({**plant})
    closed = number in TABLE_2
    w0, w1 = _weld_times(p, closed)
    if closed:
        v, fz, t_set, t_corr, joint = TABLE_2[number]
        controller = dict(enabled=True, t_on_s=w0 + p.controller_delay_s, t_off_s=w1,
                          T_set_c=t_set, T_corr_k=t_corr)
    notes = (f"SIMULATED, not measured: written by the fswlog plant simulator "
             f"(fswlog.simulate, fswlog {__version__}) after {title} of Sigl et al., "
             f"Metals 10(7):914, 2020. The plant model is described in docs/simulator.md.")
    data = {
        "experiment": dict(id=f"paper-exp-{number:02d}-simulated", alloy=alloy,
                           joint_type=joint, welding_speed_mm_min=v,
                           axial_force_n=round(fz * 1000.0, 6),
                           sample_period_s=DEFAULT_SAMPLE_PERIOD_S,
                           weld_start_s=w0, weld_end_s=w1, notes=notes, simulated=True),
        "controller": controller,
        "plant": pl.plant_dict(p),
    }
    return params_mod.from_dict(data)


# --- schedule -------------------------------------------------------------------------------


@dataclass
class Schedule:
    """Per-step set points and the phase times of one simulated weld."""

    time_s: np.ndarray
    engagement: np.ndarray  #: depth fraction [-]
    welding_speed_mm_min: np.ndarray  #: true welding speed
    force_set_n: np.ndarray
    on_strip: np.ndarray  #: 1.0 on a narrow strip
    n_set_operator_rpm: np.ndarray  #: operator's command (staircase or plunge speed)
    active: np.ndarray | None  #: controller on (closed loop)
    phases: dict[str, tuple[float, float]] = field(default_factory=dict)


def _ramp(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    if t1 <= t0:
        return (t >= t0).astype(float)
    return np.clip((t - t0) / (t1 - t0), 0.0, 1.0)


#: Most samples one simulated weld may have (about 5.5 h at 1 kHz; memory grows with it).
MAX_SAMPLES = 20_000_000


def schedule(exp: Experiment, p: pl.PlantParams, sample_period_s: float,
             duration_s: float | None = None) -> Schedule:
    """Phases and set points of a simulated weld (approach, plunge, dwell, weld,
    retract, tool in air)."""
    closed = exp.controller.enabled
    v_nom = float(exp.experiment.welding_speed_mm_min or 0.0)
    F_nom = float(exp.experiment.axial_force_n or 0.0)
    w0, w1 = _weld_times(p, closed)
    t_plunge = p.approach_s
    t_dwell = t_plunge + p.plunge_s
    t_retract_end = w1 + p.retract_s
    total = t_retract_end + p.post_s
    if duration_s is not None:
        if float(duration_s) > total + 0.5 * sample_period_s:
            raise ParameterError(f"duration_s {float(duration_s):g} s is longer than this "
                                 f"experiment's schedule ({total:g} s, approach to tool in "
                                 f"air): give at most {total:g} s, or lengthen the schedule "
                                 "in [plant] (e.g. post_s, the tool in air)")
        total = float(duration_s)
    n = round(total / sample_period_s)
    if n > MAX_SAMPLES:
        raise ParameterError(f"{total:g} s at the sample period {sample_period_s:g} s would be "
                             f"{n:.3g} samples, more than {MAX_SAMPLES:.3g}: give a longer "
                             "sample period or a shorter duration")
    n = int(n)
    t = np.arange(n) * sample_period_s
    eng = _ramp(t, t_plunge, t_dwell) * (1.0 - _ramp(t, w1, t_retract_end))
    force_set = F_nom * eng
    v = v_nom * _ramp(t, w0, w0 + p.motion_ramp_s) * (1.0 - _ramp(t, w1 - p.motion_ramp_s, w1))
    on_strip = (t < p.narrow_until_s).astype(float) if p.narrow_until_s >= 0 else np.zeros(n)
    n_op = np.full(n, p.n_plunge_rpm)
    active = None
    if closed:
        t_on = exp.controller.t_on_s if exp.controller.t_on_s is not None else w0
        t_off = exp.controller.t_off_s if exp.controller.t_off_s is not None else math.inf
        k = np.arange(n)
        active = (k * sample_period_s >= t_on) & (k * sample_period_s < t_off)
    else:
        edges = np.cumsum([w0] + _level_durations(p))
        for level, a, b in zip(_levels(p), edges[:-1], edges[1:], strict=True):
            n_op[(t >= a) & (t < b)] = level
        n_op[t >= edges[-1]] = _levels(p)[-1]
    phases = {"approach": (0.0, t_plunge), "plunge": (t_plunge, t_dwell),
              "dwell": (t_dwell, w0), "weld": (w0, w1), "retract": (w1, t_retract_end),
              "air": (t_retract_end, t_retract_end + p.post_s)}
    return Schedule(t, eng, v, force_set, on_strip, n_op, active, phases)


# --- the simulation ------------------------------------------------------------------------


@dataclass
class SimResult:
    """One simulated weld.

    Attributes
    ----------
    columns
        Canonical log signals (:data:`fswlog.signals.LOG_SIGNALS` names) as written to
        the CSV; ``temperature_c`` is NaN between its 10 Hz samples and in dropouts.
    experiment
        Every parameter, including ``[plant]``, with ``[experiment] simulated = true``.
    notes
        Human-readable notes (what is simulated, seed, phases).
    truth
        Plant-internal signals that no log holds (true temperature, true speed, true
        force, process torque), for tests and evaluation.
    number
        The paper's experiment number, or None.
    seed
        The seed of the numpy Generator.
    """

    columns: dict[str, np.ndarray]
    experiment: Experiment
    notes: list[str]
    truth: dict[str, np.ndarray] = field(default_factory=dict)
    number: int | None = None
    seed: int = 0
    phases: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def closed_loop(self) -> bool:
        return "controller_active" in self.columns


def _noise(rng: np.random.Generator, n: int, p: pl.PlantParams, ts: float) -> np.ndarray:
    out = np.zeros((n, 6))
    out[:, 0] = rng.standard_normal(n) * p.torque_noise_nm
    out[:, 1] = pl.ar1(rng, n, p.torque_process_noise_nm, p.torque_process_tau_s, ts)
    out[:, 2] = rng.standard_normal(n) * p.speed_noise_rpm
    out[:, 3] = rng.standard_normal(n) * p.force_noise_n
    out[:, 4] = pl.ar1(rng, n, p.force_disturbance_n, p.force_disturbance_tau_s, ts)
    return out


def _quantise(x: np.ndarray, decimals: int) -> np.ndarray:
    s = 10.0 ** decimals
    return np.rint(x * s) / s


def simulate(experiment: int | Experiment, *, duration_s: float | None = None,
             sample_period_s: float = DEFAULT_SAMPLE_PERIOD_S,
             seed: int | None = None, path: str | os.PathLike[str] | None = None) -> SimResult:
    """Simulate one weld.

    Parameters
    ----------
    experiment
        The paper's experiment number (1–14) or an :class:`Experiment` whose ``[plant]``
        section holds the plant settings (missing keys take the defaults of
        :class:`fswlog.plant.PlantParams`; a missing ``torque_offset_nm`` is taken from
        :func:`fswlog.plant.torque_mismatch_nm`).
    duration_s
        Stop after this many seconds (default: the whole weld, retract included). [s]
    sample_period_s
        Period of the simulated real-time system (the observer gains are tuned for
        0.001 s). [s]
    seed
        Seed of the numpy Generator (default ``[plant] seed``).
    path
        The experiment file *experiment* was read from, named in errors about it.

    Returns
    -------
    SimResult
    """
    from . import engine

    number = None
    if isinstance(experiment, Experiment):
        exp = experiment
    else:
        exp = paper_experiment(experiment)
        number = int(experiment)
    if not sample_period_s > 0:
        raise ParameterError(f"sample_period_s must be > 0, got {sample_period_s!r}")
    if duration_s is not None and not duration_s > 0:
        raise ParameterError(f"duration_s must be > 0, got {duration_s!r}")
    if exp.controller.enabled and exp.controller.T_set_c is None:
        raise ParameterError("a closed-loop simulation needs a set point", path=path,
                             where="[controller] T_set_c")
    plant = dict(exp.plant)
    if "heat_index_k" not in plant and exp.experiment.alloy in pl.HEAT_INDEX_K:
        plant["heat_index_k"] = pl.HEAT_INDEX_K[exp.experiment.alloy]
    if "torque_offset_nm" not in plant:
        plant["torque_offset_nm"] = pl.torque_mismatch_nm(
            float(exp.experiment.welding_speed_mm_min or 0.0),
            float(exp.experiment.axial_force_n or 0.0), exp.experiment.alloy)
    if seed is not None:
        plant["seed"] = int(seed)
    p = pl.plant_params(plant, path=os.fspath(path) if path is not None else None)
    info = replace(exp.experiment, simulated=True, sample_period_s=sample_period_s)
    exp = replace(exp, experiment=info, plant={**pl.plant_dict(p)})
    ts = sample_period_s
    sch = schedule(exp, p, ts, duration_s)
    n = len(sch.time_s)
    rng = np.random.default_rng(p.seed)
    noise = _noise(rng, n, p, ts)
    par = pl.parameter_vector(p, exp, ts)
    twin = ReplayParameters.from_experiment(exp, ts)
    idle_x, idle_y = (a.copy() for a in idle_table_arrays(exp.twin.idle_torque_table))
    idle_s = idle_table_slopes(exp.twin.idle_torque_table).copy()
    state = pl.initial_state(float(sch.n_set_operator_rpm[0]), exp.material.T_inf_c)
    out = {k: np.zeros(n) for k in ("M", "n", "F", "T", "n_true", "F_true", "M_proc")}
    n_set = sch.n_set_operator_rpm.copy()
    args = (sch.engagement, sch.welding_speed_mm_min, sch.force_set_n, sch.on_strip, noise,
            state, par, twin, idle_x, idle_y, idle_s, out["M"], out["n"], out["F"], out["T"],
            out["n_true"], out["F_true"], out["M_proc"])
    T_hat = None
    if sch.active is None:
        pl.advance(0, n, n_set, *args)
    else:
        T_hat, n_set = _closed_loop(exp, sch, n_set, args, engine, ts)
    rng_tc = np.random.default_rng([p.seed, 1])
    T_tc = pl.thermocouple(out["T"], p, ts, rng_tc)
    moving = sch.welding_speed_mm_min > 0
    v_meas = np.where(moving, _quantise(sch.welding_speed_mm_min + moving
                                        * rng_tc.standard_normal(n)
                                        * p.welding_speed_noise_mm_min, 1), 0.0)
    v_meas = np.maximum(v_meas, 0.0)
    pos_true = np.cumsum(sch.welding_speed_mm_min) * ts / 60.0
    pos = _quantise(pos_true + rng_tc.standard_normal(n) * p.position_noise_mm, 2)
    pos = np.where(pos == 0.0, 0.0, pos)  # no "-0"
    cols: dict[str, np.ndarray] = {
        "time_s": _quantise(sch.time_s, 6),
        "spindle_torque_nm": out["M"],
        "spindle_speed_rpm": out["n"],
        "spindle_speed_set_rpm": n_set,
        "axial_force_n": out["F"],
        "axial_force_set_n": _quantise(sch.force_set_n, 1),
        "temperature_c": T_tc,
    }
    if T_hat is not None:
        assert sch.active is not None
        cols["temperature_hat_c"] = T_hat
        cols["temperature_set_c"] = np.full(n, _set_point(exp))
        cols["controller_active"] = sch.active.astype(np.float64)
    cols["welding_speed_mm_min"] = v_meas
    cols["tool_position_mm"] = pos
    notes = [
        "SIMULATED weld log, not measured: fswlog plant simulator "
        f"(fswlog.simulate, fswlog {__version__}).",
        f"seed {p.seed}; sample period {ts:g} s; {n} samples.",
        "phases [s]: " + ", ".join(f"{k} {a:g}–{b:g}" for k, (a, b) in sch.phases.items()),
    ]
    if duration_s is not None and sch.time_s[-1] + ts < sch.phases["air"][1] - 1e-9:
        notes.append(f"truncated after {n * ts:g} s (duration_s).")
    if number is not None:
        notes.insert(1, f"paper experiment {number} (Sigl et al., Metals 10(7):914, 2020).")
    truth = {"temperature_true_c": out["T"], "spindle_speed_true_rpm": out["n_true"],
             "axial_force_true_n": out["F_true"], "process_torque_true_nm": out["M_proc"]}
    return SimResult(cols, exp, notes, truth, number, p.seed, sch.phases)


#: Speed ramp rate between the levels of an air run, up and down. [1/(min·s)]
AIR_RUN_RAMP_RPM_PER_S = 2000.0
AIR_RUN_DOWN_RPM_PER_S = 100.0


def air_run(*, level_s: float = 3.0, sample_period_s: float = DEFAULT_SAMPLE_PERIOD_S,
            seed: int = 2000, plant: dict[str, Any] | None = None) -> SimResult:
    """A simulated air run: the spindle turning in air (no contact, no force) through
    every speed of the idle-torque table, up in alternate steps and ramps of
    :data:`AIR_RUN_RAMP_RPM_PER_S`, each level held *level_s* [s], then down in one ramp
    of :data:`AIR_RUN_DOWN_RPM_PER_S`. The plant's idle torque
    (``idle_torque_factor`` × Table A2) and inertia (``inertia_kg_m2``) differ from the
    twin's defaults; ``fswlog calibrate spindle`` recovers them.

    Parameters
    ----------
    level_s
        Time at each table speed. [s]
    sample_period_s
        Period of the simulated real-time system. [s]
    seed
        Seed of the numpy Generator.
    plant
        ``[plant]`` settings (defaults of :class:`fswlog.plant.PlantParams`).
    """
    if not level_s > 0 or not sample_period_s > 0:
        raise ParameterError("level_s and sample_period_s must be > 0")
    p = pl.plant_params({"force_noise_n": 0.0, "force_disturbance_n": 0.0, **(plant or {}),
                         "seed": int(seed)})
    exp0 = Experiment()
    speeds = [r[0] for r in exp0.twin.idle_torque_table]
    ts = sample_period_s
    # up: alternately a step and a ramp to each level, held level_s; down: one slow ramp
    # (a fast deceleration would need a negative torque, which a log cannot tell from 0)
    segs: list[np.ndarray] = [np.full(int(round(level_s / ts)), speeds[0])]
    per_level = int(round(level_s / ts))
    for i, (a, b) in enumerate(zip(speeds, speeds[1:], strict=False)):
        if i % 2:
            k = max(1, int(round((b - a) / AIR_RUN_RAMP_RPM_PER_S / ts)))
            segs.append(np.linspace(a, b, k + 1)[1:])
        segs.append(np.full(per_level, b))
    k = max(1, int(round((speeds[-1] - speeds[0]) / AIR_RUN_DOWN_RPM_PER_S / ts)))
    segs.append(np.linspace(speeds[-1], speeds[0], k + 1)[1:])
    n_set = np.concatenate(segs)
    count = n_set.size
    zeros = np.zeros(count)
    info = replace(exp0.experiment, id="air-run", simulated=True,
                               sample_period_s=ts, joint_type=None,
                               notes="SIMULATED air run (spindle in air, no weld): fswlog "
                                     "plant simulator.")
    exp = replace(exp0, experiment=info, plant=pl.plant_dict(p))
    rng = np.random.default_rng(p.seed)
    noise = _noise(rng, count, p, ts)
    par = pl.parameter_vector(p, exp, ts)
    twin = ReplayParameters.from_experiment(exp, ts)
    idle_x, idle_y = (a.copy() for a in idle_table_arrays(exp.twin.idle_torque_table))
    idle_s = idle_table_slopes(exp.twin.idle_torque_table).copy()
    state = pl.initial_state(float(n_set[0]), exp.material.T_inf_c)
    out = {k: np.zeros(count) for k in ("M", "n", "F", "T", "n_true", "F_true", "M_proc")}
    pl.advance(0, count, n_set, zeros, zeros, zeros, zeros, noise, state, par, twin, idle_x,
               idle_y, idle_s, out["M"], out["n"], out["F"], out["T"], out["n_true"],
               out["F_true"], out["M_proc"])
    cols = {"time_s": _quantise(np.arange(count) * ts, 6), "spindle_torque_nm": out["M"],
            "spindle_speed_rpm": out["n"], "spindle_speed_set_rpm": _quantise(n_set, 2),
            "axial_force_n": out["F"]}
    notes = ["SIMULATED air run, not measured: fswlog plant simulator "
             f"(fswlog.simulate, fswlog {__version__}).",
             f"seed {p.seed}; sample period {ts:g} s; {count} samples; plant idle torque "
             f"{p.idle_torque_factor:g} × Table A2, inertia {p.inertia_kg_m2:g} kg·m²."]
    truth = {"spindle_speed_true_rpm": out["n_true"]}
    return SimResult(cols, exp, notes, truth, None, p.seed, {})


def _set_point(exp: Experiment) -> float:
    """The closed loop's set point T_set [°C] (checked by :func:`simulate`)."""
    t_set = exp.controller.T_set_c
    if t_set is None:
        raise ParameterError("a closed-loop simulation needs a set point",
                             where="[controller] T_set_c")
    return float(t_set)


def _closed_loop(exp: Experiment, sch: Schedule, n_set: np.ndarray, args: tuple,
                 engine: Any, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The real-time loop: plant step k, then engine.run on step k's measurements, whose
    command n_set,k the spindle receives from step k+1 on (spec §6)."""
    assert sch.active is not None
    n = len(n_set)
    M, n_meas, F = args[11], args[12], args[13]
    active = sch.active
    T_set = np.full(n, _set_point(exp))
    T_hat = np.full(n, np.nan)
    state = engine.ReplayState.initial(exp)
    on = np.flatnonzero(active)
    k_on = int(on[0]) if on.size else n
    # before the controller is on the plant does not depend on it: one chunk
    chunks = [(0, k_on)] if k_on > 0 else []
    chunks += [(k, k + 1) for k in range(k_on, n)]
    for k0, k1 in chunks:
        if k0 >= n:
            break
        if k0 > 0 and active[k0 - 1] and not active[k0]:
            # after switch-off the operator holds the last command
            n_set[k0:] = n_set[k0 - 1]
        pl.advance(k0, k1, n_set, *args)
        # the command of an active step is what the step computes: not known before
        cmd = np.where(active[k0:k1], np.nan, n_set[k0:k1])
        inputs = engine.ReplayInputs(
            spindle_torque_nm=M[k0:k1], spindle_speed_rpm=n_meas[k0:k1],
            axial_force_n=F[k0:k1], spindle_speed_set_rpm=cmd,
            controller_active=active[k0:k1], temperature_set_c=T_set[k0:k1])
        res = engine.run(inputs, exp, ts, controller=True, engine="compiled", state=state)
        state = res.state
        T_hat[k0:k1] = res.outputs["temperature_hat_replay_c"]
        n_set[k0:k1] = res.outputs["spindle_speed_set_replay_rpm"]
    return T_hat, n_set


# --- writers ------------------------------------------------------------------------------

#: Decimals written per signal; controller outputs (None) are written with repr().
_DECIMALS: dict[str, int | None] = {
    "time_s": 3, "spindle_torque_nm": 2, "spindle_speed_rpm": 1,
    "spindle_speed_set_rpm": 2, "axial_force_n": 0, "axial_force_set_n": 1,
    "temperature_c": 1, "temperature_hat_c": None, "temperature_set_c": 3,
    "controller_active": 0, "welding_speed_mm_min": 1, "tool_position_mm": 2,
}


def _format_column(x: np.ndarray, decimals: int | None) -> list[str]:
    if decimals is None:
        return ["" if v != v else repr(v) for v in x.tolist()]
    out = []
    for v in x.tolist():
        if v != v:
            out.append("")
            continue
        s = f"{v:.{decimals}f}"
        if decimals:
            s = s.rstrip("0").rstrip(".")
        out.append("0" if s == "-0" else s)
    return out


def csv_header(result: SimResult) -> list[str]:
    """The ``#`` comment lines that open a simulated CSV."""
    lines = list(result.notes)
    if "temperature_c" in result.columns:
        lines.append("temperature_c: thermocouple sent at 10 Hz over WLAN: empty cells between "
                     "its samples and during dropouts.")
    if result.closed_loop:
        lines.append("spindle_speed_set_rpm and temperature_hat_c are the online outputs of "
                     "fswlog.engine (full float64 precision): a replay reproduces them bit "
                     "for bit.")
    lines.append("Units: canonical fswlog names (fswlog.signals); parameters in the "
                 "experiment file beside this one.")
    return lines


def csv_text(result: SimResult) -> str:
    """The CSV as text: ``#`` lines, a header row of canonical names, one row per step."""
    from .signals import LOG_SIGNALS

    names = [s.name for s in LOG_SIGNALS if s.name in result.columns]
    cols = []
    for name in names:
        decimals = _DECIMALS.get(name, 6)
        if name == "spindle_speed_set_rpm" and result.closed_loop:
            decimals = None
        cols.append(_format_column(np.asarray(result.columns[name], dtype=np.float64),
                                   decimals))
    buf = io.StringIO()
    for line in csv_header(result):
        buf.write(f"# {line}\n")
    buf.write(",".join(names) + "\n")
    buf.write("\n".join(",".join(row) for row in zip(*cols, strict=True)))
    buf.write("\n")
    return buf.getvalue()


def _atomic_write(path: Path, data: bytes) -> None:
    """Write *data* to *path* atomically (:func:`fswlog.outputs.atomic_path`), creating
    its folder if needed; an OSError becomes a :class:`FswlogError` naming *path*."""
    from .outputs import atomic_path

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FswlogError(f"cannot write: {err.strerror or err}", path=path) from err
    with atomic_path(path, force=True) as tmp, open(tmp, "xb") as f:
        f.write(data)


def paper_stem(number: int) -> str:
    """The file stem of paper experiment *number*: ``expNN_simulated``."""
    return f"exp{int(number):02d}_simulated"


def default_stem(result: SimResult) -> str:
    """:func:`paper_stem` for a paper experiment, else the experiment id made a file
    name, with ``_simulated`` appended unless it already ends so."""
    if result.number is not None:
        return paper_stem(result.number)
    ident = result.experiment.experiment.id or "weld"
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in ident)
    return stem if stem.endswith(("_simulated", "-simulated")) else stem + "_simulated"


def write_raw(result: SimResult, out_dir: str | os.PathLike[str], *,
              stem: str | None = None, force: bool = True) -> list[Path]:
    """Write ``<stem>.csv.gz`` and ``<stem>.toml`` into *out_dir* (atomic, deterministic
    bytes: gzip level 9 with mtime 0 and no file name). Returns the two paths.

    *stem* defaults to ``expNN_simulated`` (paper experiments) or the experiment id.

    Raises
    ------
    OutputExistsError
        If *force* is false and one of the two files exists.
    """
    out = Path(out_dir)
    stem = stem or default_stem(result)
    csv_path = out / f"{stem}.csv.gz"
    toml_path = out / f"{stem}.toml"
    if not force:
        for path in (csv_path, toml_path):
            if path.exists():
                raise OutputExistsError("exists; use --force to overwrite it", path=path)
    raw = csv_text(result).encode("utf-8")
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, compresslevel=9, mtime=0) as gz:
        gz.write(raw)
    header = "\n".join([
        "SIMULATED experiment file (not a measured weld): written by the fswlog plant "
        "simulator.",
        f"Data: {csv_path.name}. Plant model: docs/simulator.md.",
    ])
    toml = params_mod.to_toml(result.experiment, header=header)
    _atomic_write(csv_path, buf.getvalue())
    _atomic_write(toml_path, toml.encode("utf-8"))
    return [csv_path, toml_path]


def check_sample_outputs(out_dir: str | os.PathLike[str],
                         numbers: Iterable[int] = range(1, 15)) -> None:
    """Refuse to overwrite: raise :class:`OutputExistsError` if one of the files
    :func:`write_sample_logs` would write exists."""
    out = Path(out_dir)
    for path in [out / f"exp{int(n):02d}_simulated{ext}" for n in numbers
                 for ext in (".csv.gz", ".toml")] + [out / "README.md"]:
        if path.exists():
            raise OutputExistsError("exists; use --force to overwrite it", path=path)


def write_sample_logs(out_dir: str | os.PathLike[str], *,
                      numbers: Iterable[int] = range(1, 15), force: bool = True) -> list[Path]:
    """Simulate the paper's experiments *numbers*, write them and a ``README.md`` with the
    figures :func:`evaluate` achieves. Returns every written path.

    Raises
    ------
    OutputExistsError
        If *force* is false and one of the files exists (checked before any is written).
    """
    out = Path(out_dir)
    numbers = list(numbers)
    if not force:
        check_sample_outputs(out, numbers)
    paths: list[Path] = []
    rows: list[tuple[int, dict[str, Any], list[Path]]] = []
    for number in numbers:
        result = simulate(int(number))
        written = write_raw(result, out)
        paths += written
        rows.append((int(number), evaluate(result), written))
    readme = out / "README.md"
    _atomic_write(readme, sample_readme(rows).encode("utf-8"))
    paths.append(readme)
    return paths


# --- evaluation -----------------------------------------------------------------------------


def _twin_replay(result: SimResult, controller: bool) -> dict[str, np.ndarray]:
    from . import engine

    c = result.columns
    inputs = engine.ReplayInputs(
        spindle_torque_nm=c["spindle_torque_nm"], spindle_speed_rpm=c["spindle_speed_rpm"],
        axial_force_n=c["axial_force_n"],
        spindle_speed_set_rpm=c["spindle_speed_set_rpm"] if controller else None,
        controller_active=c.get("controller_active") if controller else None,
        temperature_set_c=c.get("temperature_set_c") if controller else None)
    ts = result.experiment.experiment.sample_period_s or DEFAULT_SAMPLE_PERIOD_S
    return engine.run(inputs, result.experiment, ts, controller=controller,
                      engine="compiled").outputs


def evaluate(result: SimResult, *, settle_s: float = 10.0) -> dict[str, Any]:
    """Replay the twin (fswlog.engine, default twin parameters of the experiment) over
    the logged inputs and compare with the thermocouple over the weld phase.

    Statistics (spec §8): e = T̂ − T at the rows with a thermocouple sample inside
    ``[weld_start_s, weld_end_s]``; RMSPE = sqrt(mean((e/T)²))·100 % with T in °C. On a
    closed-loop weld also the control deviation T − T_set over the active weld rows from
    ``t_on + settle_s`` on, the controlled signal T̂ + T_corr − T_set, n_set figures and
    whether a controller replay reproduces the logged outputs bit for bit.
    """
    c = result.columns
    info = result.experiment.experiment
    t = c["time_s"]
    w0, w1 = result.phases["weld"]
    if info.weld_start_s is not None and info.weld_end_s is not None:
        w0, w1 = float(info.weld_start_s), float(info.weld_end_s)
    replay = _twin_replay(result, controller=result.closed_loop)
    T_hat = replay["temperature_hat_replay_c"]
    T = c["temperature_c"]
    mask = (t >= w0) & (t <= w1) & np.isfinite(T) & np.isfinite(T_hat)
    e = T_hat[mask] - T[mask]
    out: dict[str, Any] = {
        "window_s": (w0, min(w1, float(t[-1]))),
        "n_samples": int(mask.sum()),
        "rmspe_pct": float(np.sqrt(np.mean((e / T[mask]) ** 2)) * 100.0) if e.size else None,
        "mean_error_k": float(np.mean(e)) if e.size else None,
        "rms_error_k": float(np.sqrt(np.mean(e * e))) if e.size else None,
        "T_mean_c": float(np.mean(T[mask])) if e.size else None,
        "tc_samples": int(np.isfinite(T).sum()),
        "tc_dropout_pct": float(100.0 * (1.0 - np.isfinite(T).sum() / max(1, len(T) // 100))),
    }
    if result.closed_loop:
        ctl = result.experiment.controller
        act = c["controller_active"] > 0.5
        on = np.flatnonzero(act)
        t_on = float(t[on[0]]) if on.size else math.nan
        n_set = c["spindle_speed_set_rpm"]
        ev = act & (t >= t_on + settle_s) & (t >= w0) & (t <= w1)
        d = (T - c["temperature_set_c"])[ev & np.isfinite(T)]
        y = c["temperature_hat_c"] + ctl.T_corr_k - c["temperature_set_c"]
        tr = act & (t < t_on + settle_s)
        out.update({
            "t_on_s": t_on,
            "control_deviation_k": float(np.mean(d)) if d.size else None,
            "control_deviation_rms_k": float(np.sqrt(np.mean(d * d))) if d.size else None,
            "controlled_deviation_k": float(np.mean(y[ev])) if ev.any() else None,
            "T_hat_mean_c": float(np.mean(c["temperature_hat_c"][ev])) if ev.any() else None,
            "n_set_start_rpm": float(n_set[on[0] - 1]) if on.size and on[0] > 0 else None,
            "n_set_min_transient_rpm": float(n_set[tr].min()) if tr.any() else None,
            "n_set_steady_rpm": float(np.median(n_set[ev])) if ev.any() else None,
            "n_set_late_rpm": _late_median(t, n_set, act & (t <= w1), 10.0),
            "replay_bit_exact": bool(
                np.array_equal(replay["spindle_speed_set_replay_rpm"], n_set)
                and np.array_equal(T_hat, c["temperature_hat_c"])),
        })
    return out


def _late_median(t: np.ndarray, x: np.ndarray, mask: np.ndarray, span_s: float) -> float | None:
    """Median of *x* over the last *span_s* seconds of *mask*, the last second left out
    (the end of the welding motion)."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return None
    t_end = float(t[idx[-1]]) - 1.0
    sel = mask & (t <= t_end) & (t > t_end - span_s)
    return float(np.median(x[sel])) if sel.any() else None


def _fmt(v: Any, spec: str = ".1f") -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        text = format(v + 0.0, spec)  # no "-0.0"
        return "+0.0" if text == "-0.0" else text.replace("-", "−")
    return str(v)


def figures_table(rows: list[tuple[int, dict[str, Any], list[Path]]]) -> str:
    """Markdown tables of the achieved figures next to the paper's."""
    lines = ["| exp. | T mean [°C] | RMSPE [%] | mean error T̂ − T [K] | paper |",
             "|---|---|---|---|---|"]
    for number, ev, _ in rows:
        if number not in TABLE_1:
            continue
        lines.append(f"| {number} | {_fmt(ev['T_mean_c'], '.0f')} | {_fmt(ev['rmspe_pct'], '.2f')}"
                     f" | {_fmt(ev['mean_error_k'], '+.1f')} | {PAPER_RESULTS[number]} |")
    closed = [r for r in rows if r[0] in TABLE_2]
    if closed:
        lines += ["", "| exp. | RMSPE [%] | mean error T̂ − T [K] | T − T_set [K] | "
                  "T̂ + T_corr − T_set [K] | n_set: start → min (first 10 s) → median → "
                  "last 10 s [1/min] | replay bit-exact | paper |",
                  "|---|---|---|---|---|---|---|---|"]
        for number, ev, _ in closed:
            lines.append(
                f"| {number} | {_fmt(ev['rmspe_pct'], '.2f')} | {_fmt(ev['mean_error_k'], '+.1f')}"
                f" | {_fmt(ev['control_deviation_k'], '+.1f')} | "
                f"{_fmt(ev['controlled_deviation_k'], '+.1f')} | "
                f"{_fmt(ev['n_set_start_rpm'], '.0f')} → "
                f"{_fmt(ev['n_set_min_transient_rpm'], '.0f')} → "
                f"{_fmt(ev['n_set_steady_rpm'], '.0f')} → {_fmt(ev['n_set_late_rpm'], '.0f')}"
                f" | {'yes' if ev['replay_bit_exact'] else 'NO'} | {PAPER_RESULTS[number]} |")
    return "\n".join(lines) + "\n"


def sample_readme(rows: list[tuple[int, dict[str, Any], list[Path]]]) -> str:
    """The sample campaign's README.md."""
    files = ["| exp. | files | CSV.gz size |", "|---|---|---|"]
    for number, _, written in rows:
        size = written[0].stat().st_size
        files.append(f"| {number} | `{written[0].name}`, `{written[1].name}` | "
                     f"{size / 1e6:.2f} MB |")
    return f"""# Sample logs — SIMULATED, not measured

Every file in this folder was written by the fswlog plant simulator (`fswlog.simulate`,
fswlog {__version__}). None of it is measured data. The welds follow the paper's
experiments (Sigl et al., "Torque-Based Temperature Control in Friction Stir Welding by
Using a Digital Twin", Metals 10(7):914, 2020, Tables 1 and 2); the plant that produced
them is described in `docs/simulator.md`.

Regenerate (deterministic bytes: same seed, same files):

    .venv/bin/fswlog simulate --paper all -o sample_logs --force

Each experiment has a gzip-compressed CSV (`#` comment lines, then a header row of
canonical fswlog signal names, one row per 1 ms step) and an experiment file (TOML) with
`[experiment] simulated = true`, the weld-phase window, the controller settings of the
closed-loop welds and the full `[plant]` section (seed included).

- `temperature_c` (thermocouple) is sent at 10 Hz over WLAN: empty cells between its
  samples and during dropouts.
- Step welds 1–10 are open loop: `spindle_speed_set_rpm` is the operator's staircase;
  they log no `temperature_hat_c` (the paper replays the twin offline).
- Closed-loop welds 11–14 log `temperature_hat_c`, `temperature_set_c`,
  `controller_active` and the controller's `spindle_speed_set_rpm` at full float64
  precision: replaying them with `fswlog.engine.run` (default parameters) reproduces
  both bit for bit.

{chr(10).join(files)}

## Achieved figures (twin replayed with default parameters, weld phase only)

Error e = T̂ − T at the thermocouple samples inside `[weld_start_s, weld_end_s]`
(spec §8); the control deviation T − T_set is the mean over the active weld samples
from 10 s after switch-on.

{figures_table(rows)}
(†) With the spec's controlled signal y = T̂ + T_corr, the reported deviations (~20 K with
T_corr = −31 K, ~45 K with T_corr = −30 K) need T̂ − T ≈ +10 K and ≈ −15 K; the paper's
quoted closed-loop errors have the opposite sign (they read as T − T̂). The simulator
reproduces the deviations; see `docs/simulator.md`.
"""


def main(argv: list[str] | None = None) -> int:
    """``python -m fswlog.simulate OUT_DIR [NUMBER ...]``: write the sample campaign."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print("usage: python -m fswlog.simulate OUT_DIR [NUMBER ...]  (SIMULATED logs)")
        return 0 if args else 2
    numbers = [int(a) for a in args[1:]] or list(range(1, 15))
    for path in write_sample_logs(args[0], numbers=numbers):
        print(path)
    return 0


def simulate_files(out_dir: str | os.PathLike[str], *, numbers: Iterable[int] = (),
                   exp_file: str | None = None, overrides: tuple[str, ...] = (),
                   mismatch: str = "table", duration_s: float | None = None,
                   sample_period_s: float = 0.001, seed: int | None = None,
                   write_mcap: bool = False, force: bool = False,
                   progress: Callable[[str], None] | None = None) -> list[str]:
    """Simulate the paper's experiments *numbers* (with the *mismatch* plant), or the
    experiment file *exp_file*, with *overrides*, and write each weld's raw CSV and
    experiment file into *out_dir* (with *write_mcap* also an ingested ``.mcap``).
    Output names are the experiment's stem whatever the overrides
    (``exp03_simulated``). Returns the files written, in order; *progress* gets one line
    per weld when there are several."""
    jobs: list[tuple[str | None, int | Experiment]] = []
    for n in numbers:
        jobs.append((paper_stem(n), n))  # the same names with --set
    if exp_file is not None:
        jobs.append((os.path.splitext(os.path.basename(exp_file))[0], params_mod.load(exp_file)))
    written: list[str] = []
    for i, (stem, what) in enumerate(jobs, 1):
        if progress is not None and len(jobs) > 1:
            progress(f"[{i}/{len(jobs)}] simulating {stem or f'experiment {what}'} …")
        if isinstance(what, int) and mismatch != "table":
            what = paper_experiment(what, mismatch)
        if overrides:
            what = params_mod.with_overrides(
                paper_experiment(what) if isinstance(what, int) else what, list(overrides))
        res = simulate(what, duration_s=duration_s, sample_period_s=sample_period_s, seed=seed,
                       path=exp_file)
        paths = [str(p) for p in write_raw(res, out_dir, stem=stem, force=force)]
        if write_mcap:
            csv = next(p for p in paths if p.endswith(".csv.gz"))
            toml = next(p for p in paths if p.endswith(".toml"))
            mcap_path = os.path.join(os.fspath(out_dir),
                                     os.path.basename(csv)[: -len(".csv.gz")] + ".mcap")
            ingest(csv, mcap_path, meta=toml, force=force)
            paths.append(mcap_path)
        written += paths
    return written

__all__ = ["simulate_files",
    "TABLE_1",
    "TABLE_2",
    "PAPER_RESULTS",
    "SimResult",
    "Schedule",
    "paper_experiment",
    "schedule",
    "simulate",
    "write_raw",
    "write_sample_logs",
    "check_sample_outputs",
    "csv_text",
    "evaluate",
    "main",
]


if __name__ == "__main__":
    raise SystemExit(main())
