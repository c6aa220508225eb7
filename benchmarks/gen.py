"""Deterministic synthetic weld logs for the benchmarks (numpy only, seeded).

A log looks like the closed-loop sample logs (sample_logs/exp11_simulated.csv.gz): 1 kHz
base clock, the canonical columns, a 10 Hz thermocouple with empty cells between its
samples and ~3 % dropouts, a welding speed that moves only in the weld phase (so the
report finds the phases by welding speed), and a controller_active flag that is on in
the weld phase (so ``fswlog replay`` runs twin + observer + L1 controller, closed loop).

The signals are not a physical simulation (that is ``fswlog simulate``, far too slow for
3.6 M samples): torque follows a power law of the speed fitted to the sample logs
(≈ 64 N·m at 400 1/min, ≈ 29 N·m at 800 1/min at 8.3 kN), so the twin's estimate stays
in a realistic range (~400–560 °C) and the observer neither saturates nor runs
ill-conditioned for long: the kernel runs its normal branches.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SAMPLE_PERIOD_S = 0.001
#: Columns of the generated CSV, in file order (canonical names: no mapping needed).
CSV_COLUMNS = (
    "time_s", "spindle_torque_nm", "spindle_speed_rpm", "spindle_speed_set_rpm",
    "axial_force_n", "axial_force_set_n", "temperature_c", "temperature_hat_c",
    "temperature_set_c", "controller_active", "welding_speed_mm_min", "tool_position_mm",
)
#: The 8 dense float64 fields of the /weld channel used by the MCAP benchmark.
WELD_FIELDS = (
    "time_s", "spindle_torque_nm", "spindle_speed_rpm", "spindle_speed_set_rpm",
    "axial_force_n", "axial_force_set_n", "welding_speed_mm_min", "tool_position_mm",
)

# phases [s] from the start; the weld lasts until RETRACT_S before the end
APPROACH_S, PLUNGE_S, DWELL_S, RETRACT_S, AIR_S = 1.0, 6.0, 5.0, 2.0, 2.0
CONTROLLER_DELAY_S = 3.0  # controller switches on this long after the weld starts
F_Z_N = 8300.0
V_MM_MIN = 100.0
T_SET_C = 500.0


def _lowpass(x: np.ndarray, alpha: float) -> np.ndarray:
    """First-order low-pass y_k = y_{k-1} + alpha (x_k - y_{k-1}), vectorised (scipy)."""
    from scipy.signal import lfilter

    y, _ = lfilter([alpha], [1.0, alpha - 1.0], x, zi=[x[0] * (1.0 - alpha)])
    return y


def make_log(n: int, seed: int = 20261213) -> dict[str, np.ndarray]:
    """A weld log of *n* samples at 1 kHz as canonical float64 columns.

    ``temperature_c`` holds NaN where the CSV cell is empty (10 Hz thermocouple with
    dropouts). Deterministic: the same (n, seed) gives the same arrays.
    """
    rng = np.random.default_rng([seed, n])
    k = np.arange(n)
    t = np.round(k * SAMPLE_PERIOD_S, 3)
    dur = n * SAMPLE_PERIOD_S
    # phase boundaries (shrink proportionally for very short logs)
    scale = min(1.0, dur / 40.0)
    t_plunge = APPROACH_S * scale
    t_dwell = t_plunge + PLUNGE_S * scale
    t_weld = t_dwell + DWELL_S * scale
    t_retract = dur - (RETRACT_S + AIR_S) * scale
    t_air = dur - AIR_S * scale
    in_weld = (t >= t_weld) & (t < t_retract)

    # spindle speed command: 1000 1/min before the weld, then an operator staircase
    # 400..800 in steps of 100, one level every 60 s (every 1/8 of the weld if shorter)
    level_s = min(60.0, max((t_retract - t_weld) / 8.0, 1e-3))
    levels = np.array([400.0, 500.0, 600.0, 700.0, 800.0, 700.0, 600.0, 500.0])
    idx = np.floor(np.clip(t - t_weld, 0.0, None) / level_s).astype(np.int64) % len(levels)
    n_set = np.where(t < t_weld, 1000.0, levels[idx])
    n_set = np.where(t >= t_retract, 1000.0, n_set)
    n_act = _lowpass(n_set, 1.0 - np.exp(-SAMPLE_PERIOD_S / 0.15))
    n_meas = np.round(n_act + rng.normal(0.0, 0.25, n), 1)

    # axial force: 0 in the air, ramp in the plunge, plateau, ramp down in the retract
    f_set = np.interp(t, [0.0, t_plunge, t_dwell, t_retract, t_air, dur + 1.0],
                      [0.0, 0.0, F_Z_N, F_Z_N, 0.0, 0.0])
    f_meas = np.round(np.clip(f_set + rng.normal(0.0, 12.0, n), 0.0, None), 0)
    f_set = np.round(f_set, 0)

    # torque: power law in the speed, proportional to the force; idle torque in the air
    load = f_set / F_Z_N
    m_proc = 64.0 * (400.0 / np.maximum(n_act, 1.0)) ** 1.14 * load
    torque = np.round(np.abs(m_proc + 1.6 + rng.normal(0.0, 0.4, n)), 2)

    # welding speed: moves only in the weld (ramped over 0.5 s at both ends)
    ramp = 0.5 * scale
    v = V_MM_MIN * np.clip(np.minimum((t - t_weld) / ramp, (t_retract - t) / ramp), 0.0, 1.0)
    v_meas = np.round(np.where(v > 0, v + rng.normal(0.0, 0.4, n), 0.0), 1)
    pos = np.round(np.cumsum(v) * SAMPLE_PERIOD_S / 60.0 + 0.01, 2)

    # temperature: heats in plunge/dwell, ~ 450 + 0.12·(n − 400) in the weld, lagging
    t_target = np.where(t < t_plunge, 25.0, 300.0)
    t_target = np.where((t >= t_dwell) & (t < t_retract), 450.0 + 0.12 * (n_act - 400.0),
                        t_target)
    t_target = np.where(t >= t_retract, 200.0, t_target)
    temp = _lowpass(t_target, 1.0 - np.exp(-SAMPLE_PERIOD_S / 4.0))
    temp_meas = np.round(temp + rng.normal(0.0, 1.5, n), 1)
    tc = np.full(n, np.nan)
    every = int(round(0.1 / SAMPLE_PERIOD_S))  # 10 Hz
    at = np.arange(3, n, every)
    keep = rng.random(at.size) >= 0.03  # WLAN dropouts
    tc[at[keep]] = temp_meas[at[keep]]
    t_hat = np.round(temp + 15.0 * np.sin(t / 7.0) + rng.normal(0.0, 2.0, n), 6)

    active = (t >= t_weld + CONTROLLER_DELAY_S * scale) & in_weld
    return {
        "time_s": t,
        "spindle_torque_nm": torque,
        "spindle_speed_rpm": n_meas,
        "spindle_speed_set_rpm": n_set,
        "axial_force_n": f_meas,
        "axial_force_set_n": f_set,
        "temperature_c": tc,
        "temperature_hat_c": t_hat,
        "temperature_set_c": np.full(n, T_SET_C),
        "controller_active": active.astype(np.float64),
        "welding_speed_mm_min": v_meas,
        "tool_position_mm": pos,
    }


def experiment_toml(n: int) -> str:
    """The experiment file of a generated log (fswlog's own TOML writer)."""
    from fswlog import params

    exp = params.with_overrides(params.Experiment(), [
        f"experiment.id=bench-{n}",
        "experiment.sample_period_s=0.001",
        f"experiment.welding_speed_mm_min={V_MM_MIN}",
        f"experiment.axial_force_n={F_Z_N}",
        "controller.enabled=true",
        f"controller.T_set_c={T_SET_C}",
    ])
    return params.to_toml(exp, header="SYNTHETIC benchmark log (benchmarks/gen.py), not a weld.")


def write_csv(cols: dict[str, np.ndarray], path: Path) -> None:
    """Write the columns as a canonical CSV with pyarrow (empty cell where NaN)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    arrays = []
    for name in CSV_COLUMNS:
        v = cols[name]
        if name == "controller_active":
            arrays.append(pa.array(v.astype(np.int8)))
        else:
            arrays.append(pa.array(v, mask=np.isnan(v)))
    table = pa.table(arrays, names=list(CSV_COLUMNS))
    with pa.OSFile(str(path), "wb") as f:
        f.write(b"# SYNTHETIC benchmark log generated by benchmarks/gen.py (seeded numpy), "
                b"not a weld.\n")
        f.write((",".join(CSV_COLUMNS) + "\n").encode())  # unquoted header
        pacsv.write_csv(table, f, write_options=pacsv.WriteOptions(
            include_header=False, quoting_style="none", batch_size=1 << 16))


def write_weld_files(n: int, directory: Path, stem: str | None = None,
                     cols: dict[str, np.ndarray] | None = None) -> tuple[Path, Path]:
    """CSV + experiment file (same stem, so ``fswlog ingest`` finds it) in *directory*;
    *cols* is ``make_log(n)`` if already made."""
    stem = stem or f"bench_{n}"
    csv_path = directory / f"{stem}.csv"
    toml_path = directory / f"{stem}.toml"
    write_csv(make_log(n) if cols is None else cols, csv_path)
    toml_path.write_text(experiment_toml(n), encoding="utf-8")
    return csv_path, toml_path
