"""The plant simulator: a "truth" friction-stir-welding process for simulated weld logs.

Everything here is SIMULATED. The plant is deliberately *not* the digital twin of spec
§3–§4, so that the twin, replayed over the plant's measurements, shows realistic errors:

- the weld temperature comes from a pseudo-heat-index law with thermal dynamics (a fast
  and a slow first-order lag, heat accumulation in a narrow workpiece), not from the
  torque;
- the measured spindle torque is the paper's process-torque model (spec §3, eqs. 1–8)
  evaluated at the plant's TRUE temperature, scaled by a torque factor and shifted by a
  mismatch torque that depends on welding speed and axial force (what the twin's model
  leaves out: the probe ploughing through cold material ahead of the tool, the contact
  pressure), plus idle torque, acceleration torque, robot vibration and noise;
- the thermocouple lags, is noisy, is sent at 10 Hz and drops samples.

The physics is a set of plain scalar functions (array versions loop over them) plus one
time-stepping loop :func:`advance`, compiled with the twin's own equations inlined
(:func:`fswlog.model.jit.compiled`), that the simulation driver (:mod:`fswlog.simulate`)
calls over the whole weld (open loop) or one step at a time (closed loop, the spindle
receiving the command n_set,k from step k+1 on, spec §6). The process torque and the idle
torque are the twin's functions (:mod:`fswlog.model.torque`, :mod:`fswlog.model.spindle`),
evaluated with the twin's per-run constants (:class:`fswlog.model.parameters.ReplayParameters`).

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh: Torque-Based Temperature Control in Friction
Stir Welding by Using a Digital Twin. Metals 10(7):914, 2020. doi:10.3390/met10070914
(torque model, Tables A1/A2, the experiments reproduced here).

T. J. Arbegast, P. J. Hartley: Friction stir weld technology development at Lockheed
Martin Michoud Space Systems (pseudo-heat index T/T_m = K·(ω²/(v·10⁴))^α, ω in 1/min,
v in in/min).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from .errors import ParameterError
from .model import spindle, torque
from .model.jit import compiled, scalar
from .model.parameters import ReplayParameters
from .model.spindle import idle_torque_at
from .model.torque import process_torque_at
from .params import Experiment, Tool

#: 1 in/min in mm/min.
MM_PER_IN = 25.4

# --- parameters -------------------------------------------------------------------------


@dataclass(frozen=True)
class PlantParams:
    """``[plant]``: settings of the simulated process (all SIMULATED, none measured).

    Every field can be given in an experiment file's ``[plant]`` section. Units are in
    the field names' suffixes (``_s`` seconds, ``_k`` kelvin, ``_nm`` N·m, ``_n`` N,
    ``_rpm`` 1/min, ``_mm_min`` mm/min, ``_hz`` Hz).
    """

    # schedule (phases) ------------------------------------------------------------------
    approach_s: float = 1.0  #: tool above the plate, spindle turning [s]
    plunge_s: float = 6.0  #: plunge: depth and force set ramp up [s]
    dwell_s: float = 5.0  #: dwell: full depth, no welding motion [s]
    retract_s: float = 2.0  #: retract: force set ramps down, tool leaves the plate [s]
    post_s: float = 2.0  #: tool in air after the retract [s]
    motion_ramp_s: float = 0.5  #: robot acceleration to the welding speed [s]
    n_plunge_rpm: float = 1000.0  #: spindle command during approach, plunge and dwell
    # staircase (open-loop step welds)
    n_first_rpm: float = 1000.0  #: first level of the n_set staircase [1/min]
    n_last_rpm: float = 1000.0  #: highest level of the staircase [1/min]
    n_step_rpm: float = 100.0  #: step Δn_set [1/min]
    first_level_s: float = 10.0  #: duration of the first level (incl. recovery) [s]
    level_s: float = 10.0  #: duration of every further level [s]
    pyramid: bool = True  #: staircase up, then back down
    # closed loop
    weld_s: float = 60.0  #: weld-phase duration of a closed-loop weld [s]
    controller_delay_s: float = 3.0  #: controller switched on this long after weld start
    # heat (pseudo-heat index) -------------------------------------------------------------
    heat_index_k: float = 0.80  #: K in T/T_m = K·(F/F_ref)^γ·(n²/(v·10⁴))^α
    heat_index_alpha: float = 0.07  #: α
    force_exponent: float = 0.7  #: γ: heat input rises with the axial force
    force_ref_n: float = 8300.0  #: F_ref [N]
    dwell_speed_mm_min: float = 150.0  #: speed equivalent of the heat loss at rest [mm/min]
    saturation_start: float = 0.85  #: T/T_m above which the law saturates softly
    saturation_max: float = 0.975  #: T/T_m the law approaches but never reaches
    fast_fraction: float = 0.35  #: share of a step that the shear layer follows at once
    tau_fast_s: float = 0.03  #: shear-layer time constant [s]
    tau_slow_s: float = 3.5  #: workpiece (bulk) time constant [s]
    tau_air_s: float = 25.0  #: probe cooling in air [s]
    plunge_heat_exponent: float = 0.3  #: heat input during the plunge ∝ depth^this
    heating_boost_max: float = 4.0  #: cold material heats faster (∝ flow stress), at most ×this
    joint_temperature_offset_k: float = 0.0  #: e.g. a lap joint conducts less [K]
    # heat accumulation in a narrow workpiece
    narrow_until_s: float = -1.0  #: time the tool leaves the narrow strip; < 0: wide plate
    accumulation_max_k: float = 0.0  #: temperature rise the strip accumulates [K]
    tau_accumulation_s: float = 25.0  #: build-up time constant on the strip [s]
    tau_release_s: float = 8.0  #: decay after leaving the strip [s]
    # torque mismatch (the plant is not the twin)
    torque_factor: float = 1.0  #: factor on the process torque of spec §3 [-]
    torque_offset_nm: float = 0.0  #: mismatch torque ΔM(v, F, joint) [N·m]
    idle_torque_factor: float = 1.03  #: real idle torque vs Table A2 [-]
    inertia_kg_m2: float = 0.0245  #: real rotating inertia [kg·m²]
    # spindle and force control
    tau_spindle_s: float = 0.06  #: spindle speed lag behind n_set [s]
    tau_force_s: float = 0.3  #: robot force controller lag [s]
    # robot vibration (structural mode excited by the spindle's once-per-revolution force)
    vibration_freq_hz: float = 14.17  #: robot eigenfrequency (850 1/min) [Hz]
    vibration_damping: float = 0.02  #: damping ratio ζ [-]
    vibration_torque_rel: float = 0.01  #: relative process-torque change per unit displacement
    vibration_torque_quad_rel: float = 1.6e-4  #: the same per unit displacement² (rectifies)
    vibration_force_n: float = 12.0  #: axial force per unit displacement [N]
    # noise (standard deviations)
    torque_noise_nm: float = 0.35  #: white torque noise [N·m]
    torque_process_noise_nm: float = 0.8  #: slow process-torque fluctuation [N·m]
    torque_process_tau_s: float = 0.4  #: its correlation time [s]
    speed_noise_rpm: float = 0.3  #: [1/min]
    force_noise_n: float = 15.0  #: white force-measurement noise [N]
    force_disturbance_n: float = 40.0  #: slow force-controller error [N]
    force_disturbance_tau_s: float = 0.5  #: its correlation time [s]
    welding_speed_noise_mm_min: float = 0.3  #: [mm/min]
    position_noise_mm: float = 0.005  #: [mm]
    # thermocouple (type K in the probe, rotating transmitter, WLAN)
    tc_tau_s: float = 0.15  #: thermocouple lag [s]
    tc_noise_k: float = 0.3  #: [K]
    tc_rate_hz: float = 10.0  #: transmission rate [Hz]
    tc_loss_prob: float = 0.02  #: probability that one sample is lost [-]
    tc_dropout_prob: float = 0.004  #: probability that a dropout burst starts [-]
    tc_dropout_mean_s: float = 0.6  #: mean burst length [s]
    seed: int = 0  #: numpy Generator seed


_FIELD_TYPES = {f.name: f.type for f in fields(PlantParams)}


def plant_params(plant: dict[str, Any], *, path: str | None = None) -> PlantParams:
    """Validate an experiment's ``[plant]`` dict and fill in the defaults.

    Raises
    ------
    ParameterError
        On an unknown key or a wrong type.
    """
    values: dict[str, Any] = {}
    for key, value in plant.items():
        kind = _FIELD_TYPES.get(key)
        if kind is None:
            raise ParameterError(f"unknown key; known keys are {', '.join(_FIELD_TYPES)}",
                                 path=path, where=f"[plant] {key}")
        if kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"expected true or false, got {value!r}", path=path,
                                     where=f"[plant] {key}")
        elif kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(f"expected an integer, got {value!r}", path=path,
                                     where=f"[plant] {key}")
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"expected a number, got {value!r}", path=path,
                                     where=f"[plant] {key}")
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(f"must be finite, got {value!r}", path=path,
                                     where=f"[plant] {key}")
        values[key] = value
    p = PlantParams(**values)
    positive = ("tau_fast_s", "tau_slow_s", "tau_air_s", "tau_spindle_s", "tau_force_s",
                "tc_tau_s", "tc_rate_hz", "vibration_freq_hz", "force_ref_n",
                "dwell_speed_mm_min", "torque_process_tau_s", "force_disturbance_tau_s",
                "tau_accumulation_s", "tau_release_s", "plunge_s", "heat_index_k",
                "tc_dropout_mean_s", "level_s", "first_level_s", "weld_s", "n_step_rpm")
    for key in positive:
        if not getattr(p, key) > 0:
            raise ParameterError(f"must be > 0, got {getattr(p, key)!r}", path=path,
                                 where=f"[plant] {key}")
    if not 0 < p.saturation_start < p.saturation_max <= 1:
        raise ParameterError("needs 0 < saturation_start < saturation_max <= 1", path=path,
                             where="[plant] saturation_max")
    if not 0 <= p.fast_fraction <= 1:
        raise ParameterError(f"must lie in [0, 1], got {p.fast_fraction!r}", path=path,
                             where="[plant] fast_fraction")
    for key in ("tc_loss_prob", "tc_dropout_prob"):
        if not 0 <= getattr(p, key) < 1:
            raise ParameterError(f"must lie in [0, 1), got {getattr(p, key)!r}", path=path,
                                 where=f"[plant] {key}")
    if p.n_last_rpm < p.n_first_rpm:
        raise ParameterError("must be ≥ n_first_rpm", path=path, where="[plant] n_last_rpm")
    return p


def plant_dict(p: PlantParams) -> dict[str, Any]:
    """All plant settings as a TOML-able dict (for ``Experiment.plant``)."""
    return asdict(p)


# --- the physics (plain functions) ------------------------------------------------------

#: K of the pseudo-heat index per alloy, calibrated for the probe thermocouple (which sits
#: at the hottest place, hence above the literature range 0.65–0.75 for workpiece
#: thermocouples).
HEAT_INDEX_K: dict[str, float] = {"EN AW-6082-T6": 0.80, "EN AW-5083-H111": 0.72}


@scalar
def pseudo_heat_index_at(n_rpm: float, v_mm_min: float) -> float:
    """Pseudo-heat index n²/(v·10⁴) with n in 1/min and v in in/min. [-]"""
    return n_rpm * n_rpm / (v_mm_min / MM_PER_IN * 1.0e4)


@scalar
def effective_speed_at(v_mm_min: float, dwell_speed_mm_min: float) -> float:
    """Welding speed seen by the heat balance: (v⁴ + v_d⁴)^(1/4) [mm/min].

    At rest (dwell) the heat still flows away as if the tool moved at v_d; fast welds are
    colder than their dwell, which is why they show a temperature drop when the welding
    motion starts.
    """
    return (v_mm_min ** 4 + dwell_speed_mm_min ** 4) ** 0.25


@scalar
def soft_saturation_at(u: float, start: float, maximum: float) -> float:
    """u below *start*, then a tanh knee that approaches *maximum*. [-]"""
    if u > start:
        return start + (maximum - start) * math.tanh((u - start) / (maximum - start))
    return u


@scalar
def steady_state_at(n_rpm: float, v_mm_min: float, F_z_n: float, heat_index_k: float,
                    alpha: float, gamma: float, force_ref_n: float, dwell_speed_mm_min: float,
                    saturation_start: float, saturation_max: float, T_m_c: float) -> float:
    """Steady weld temperature of the plant [°C] at the probe thermocouple.

    T/T_m = h(K·(F_z/F_ref)^γ·(n²/(v_eff·10⁴))^α) with h the soft saturation and v_eff
    from :func:`effective_speed_at`; rises with n and F_z, falls with v.
    """
    x = pseudo_heat_index_at(n_rpm, effective_speed_at(v_mm_min, dwell_speed_mm_min))
    u = heat_index_k * (max(F_z_n, 0.0) / force_ref_n) ** gamma * x ** alpha
    return T_m_c * soft_saturation_at(u, saturation_start, saturation_max)


def _looped(func: Any, *args: Any) -> np.ndarray:
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    flat = [a.ravel().tolist() for a in arrays]
    out = np.array([func(*v) for v in zip(*flat, strict=True)], dtype=np.float64)
    return out.reshape(arrays[0].shape)


def pseudo_heat_index(n_rpm: Any, v_mm_min: Any) -> np.ndarray:
    """:func:`pseudo_heat_index_at` over arrays. [-]"""
    return _looped(pseudo_heat_index_at, n_rpm, v_mm_min)


def effective_speed(v_mm_min: Any, dwell_speed_mm_min: float) -> np.ndarray:
    """:func:`effective_speed_at` over an array. [mm/min]"""
    return _looped(lambda v: effective_speed_at(v, dwell_speed_mm_min), v_mm_min)


def soft_saturation(u: Any, start: float, maximum: float) -> np.ndarray:
    """:func:`soft_saturation_at` over an array. [-]"""
    return _looped(lambda x: soft_saturation_at(x, start, maximum), u)


def steady_state_temperature(n_rpm: Any, v_mm_min: Any, F_z_n: Any, *, T_m_c: float,
                             p: PlantParams) -> np.ndarray:
    """:func:`steady_state_at` over arrays, with the settings of *p*. [°C]"""
    return _looped(lambda n, v, F: steady_state_at(
        n, v, F, p.heat_index_k, p.heat_index_alpha, p.force_exponent, p.force_ref_n,
        p.dwell_speed_mm_min, p.saturation_start, p.saturation_max, T_m_c),
        n_rpm, v_mm_min, F_z_n)


def probe_geometry_mm3(r_s_mm: float, r_p_mm: float, l_p_mm: float, alpha_p_deg: float) -> float:
    """Geometry integral G of spec §3 step 8 (:func:`fswlog.model.torque.geometry_factor_mm3`)
    [mm³]."""
    return torque.geometry_factor_mm3(Tool(r_s_mm=r_s_mm, r_p_mm=r_p_mm, l_p_mm=l_p_mm,
                                           alpha_p_deg=alpha_p_deg))


def process_torque(T_c: Any, n_rpm: Any, F_z_n: Any, exp: Experiment) -> np.ndarray:
    """The paper's process torque M_p(T, n, F_z) (spec §3, eqs. 1–8) [N·m]
    (:func:`fswlog.model.torque.process_torque_nm`).

    The plant evaluates it at the TRUE temperature; the twin at its estimate.
    """
    return np.asarray(torque.process_torque_nm(T_c, n_rpm, F_z_n, exp.material, exp.tool,
                                               exp.twin.friction), dtype=np.float64)


def idle_torque(n_rpm: Any, table: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Idle torque from a table of (n [1/min], M_I [N·m]), linear, end values held
    (:func:`fswlog.model.spindle.idle_torque_nm`)."""
    return np.asarray(spindle.idle_torque_nm(n_rpm, table), dtype=np.float64)


@scalar
def _process_torque_nm(T_c: float, n_rpm: float, F_z_n: float, c: ReplayParameters) -> float:
    """M_p (spec §3) with the twin's per-run constants *c*. [N·m]"""
    return process_torque_at(T_c, n_rpm, F_z_n, c.T_inf_c, c.T_m_c, c.m, c.strength_mpa, c.C,
                             c.eps0_per_s, c.rate_coef, c.friction_coef, c.j, c.q_sat,
                             c.torque_per_stress)[0]


# --- torque mismatch --------------------------------------------------------------------

#: Mismatch torque ΔM [N·m] the plant adds to the process torque, over welding speed
#: v [mm/min] (columns) and axial force F_z [kN] (rows), per alloy. Not a law: the table
#: emulates the pattern the paper measured (the twin's mean error grows with v and changes
#: sign with F_z). A positive ΔM means more torque than the twin's model, hence a cold
#: estimate (T̂ < T); 1 N·m is worth about 1 K for EN AW-6082-T6 and 3 K for
#: EN AW-5083-H111 near 500 °C. What it stands for: the probe ploughing through colder
#: material ahead of the tool (the model has no welding-speed term) and the contact
#: pressure (the model's friction term saturates, F_z drops out).
MISMATCH_SPEEDS_MM_MIN: tuple[float, ...] = (100.0, 200.0, 400.0, 600.0)
MISMATCH_TABLE_NM: dict[str, dict[float, tuple[float, ...]]] = {
    "EN AW-6082-T6": {
        7.3: (-5.4, 0.0, 18.4, 23.0),
        7.8: (15.5, 23.0, 30.4, 33.0),
        8.3: (-14.2, 25.8, 27.9, 32.0),
    },
    "EN AW-5083-H111": {
        7.8: (1.0, 7.0, 8.8, 9.6),
    },
}


def torque_mismatch_nm(v_mm_min: float, F_z_n: float, alloy: str) -> float:
    """Mismatch torque ΔM(v, F_z) of :data:`MISMATCH_TABLE_NM` [N·m].

    Bilinear interpolation in v and F_z, end values held; an alloy without a table gets
    the EN AW-6082-T6 table.
    """
    table = MISMATCH_TABLE_NM.get(alloy, MISMATCH_TABLE_NM["EN AW-6082-T6"])
    forces = sorted(table)
    per_force = [float(np.interp(v_mm_min, MISMATCH_SPEEDS_MM_MIN, table[f])) for f in forces]
    return float(np.interp(F_z_n / 1000.0, forces, per_force))


#: Coefficients (ΔM at v = 300 mm/min and F_z = 7.8 kN [N·m], per 100 mm/min, per kN) of
#: :func:`smooth_torque_mismatch_nm`, per alloy.
SMOOTH_MISMATCH: dict[str, tuple[float, float, float]] = {
    "EN AW-6082-T6": (20.0, 2.0, -6.0),
    "EN AW-5083-H111": (6.5, 0.7, -2.0),
}
MISMATCH_VARIANTS = ("table", "smooth")


def smooth_torque_mismatch_nm(v_mm_min: float, F_z_n: float, alloy: str) -> float:
    """A mismatch torque that is linear in v and F_z [N·m] (the ``smooth`` plant variant,
    for calibration tests: a submodel smooth in v and F_z can capture it, unlike
    :data:`MISMATCH_TABLE_NM`). ΔM = a + b·(v − 300)/100 + c·(F_z/1000 − 7.8) with
    (a, b, c) from :data:`SMOOTH_MISMATCH` (EN AW-6082-T6 for an unknown alloy)."""
    a, b, c = SMOOTH_MISMATCH.get(alloy, SMOOTH_MISMATCH["EN AW-6082-T6"])
    return a + b * (v_mm_min - 300.0) / 100.0 + c * (F_z_n / 1000.0 - 7.8)


def mismatch_nm(v_mm_min: float, F_z_n: float, alloy: str, variant: str = "table") -> float:
    """The plant's mismatch torque of *variant* (``table``: :func:`torque_mismatch_nm`,
    ``smooth``: :func:`smooth_torque_mismatch_nm`). [N·m]

    Raises
    ------
    ParameterError
        Unknown *variant*.
    """
    if variant == "table":
        return torque_mismatch_nm(v_mm_min, F_z_n, alloy)
    if variant == "smooth":
        return smooth_torque_mismatch_nm(v_mm_min, F_z_n, alloy)
    raise ParameterError(f"unknown mismatch variant {variant!r}; expected one of "
                         f"{', '.join(MISMATCH_VARIANTS)}")


# --- the time-stepping kernel -----------------------------------------------------------

#: State vector layout of :func:`advance`.
(S_N, S_T_FAST, S_T_SLOW, S_ACC, S_PHI, S_Z, S_ZD, S_F, S_N_PREV) = range(9)
N_STATE = 9

#: Parameter vector layout of :func:`advance`.
(P_TS, P_TAU_N, P_TAU_FAST, P_TAU_SLOW, P_TAU_AIR, P_FAST_FRAC, P_K, P_ALPHA, P_GAMMA,
 P_FREF, P_VD, P_SAT0, P_SAT1, P_TM, P_TINF, P_PLUNGE_EXP, P_JOINT_DT, P_ACC_MAX, P_TAU_ACC,
 P_TAU_REL, P_TORQ_F, P_TORQ_OFF, P_IDLE_F, P_INERTIA, P_TAU_F, P_VIB_W, P_VIB_Z,
 P_VIB_M1, P_VIB_M2, P_VIB_F, P_N_REF, P_BOOST) = range(32)
N_PARAM = 32


def parameter_vector(p: PlantParams, exp: Experiment, sample_period_s: float) -> np.ndarray:
    """Pack the plant settings for :func:`advance`."""
    out = np.zeros(N_PARAM)
    out[P_TS] = sample_period_s
    out[P_TAU_N] = p.tau_spindle_s
    out[P_TAU_FAST] = p.tau_fast_s
    out[P_TAU_SLOW] = p.tau_slow_s
    out[P_TAU_AIR] = p.tau_air_s
    out[P_FAST_FRAC] = p.fast_fraction
    out[P_K] = p.heat_index_k
    out[P_ALPHA] = p.heat_index_alpha
    out[P_GAMMA] = p.force_exponent
    out[P_FREF] = p.force_ref_n
    out[P_VD] = p.dwell_speed_mm_min
    out[P_SAT0] = p.saturation_start
    out[P_SAT1] = p.saturation_max
    out[P_TM] = exp.material.T_m_c
    out[P_TINF] = exp.material.T_inf_c
    out[P_PLUNGE_EXP] = p.plunge_heat_exponent
    out[P_JOINT_DT] = p.joint_temperature_offset_k
    out[P_ACC_MAX] = p.accumulation_max_k
    out[P_TAU_ACC] = p.tau_accumulation_s
    out[P_TAU_REL] = p.tau_release_s
    out[P_TORQ_F] = p.torque_factor
    out[P_TORQ_OFF] = p.torque_offset_nm
    out[P_IDLE_F] = p.idle_torque_factor
    out[P_INERTIA] = p.inertia_kg_m2
    out[P_TAU_F] = p.tau_force_s
    out[P_VIB_W] = 2.0 * math.pi * p.vibration_freq_hz
    out[P_VIB_Z] = p.vibration_damping
    out[P_VIB_M1] = p.vibration_torque_rel
    out[P_VIB_M2] = p.vibration_torque_quad_rel
    out[P_VIB_F] = p.vibration_force_n
    out[P_N_REF] = 60.0 * p.vibration_freq_hz
    out[P_BOOST] = p.heating_boost_max
    return out


def advance(k0: int, k1: int, n_set: np.ndarray, engagement: np.ndarray,
            v_true: np.ndarray, F_set: np.ndarray, on_strip: np.ndarray, noise: np.ndarray,
            state: np.ndarray, par: np.ndarray, twin: ReplayParameters, idle_x: np.ndarray,
            idle_y: np.ndarray, idle_s: np.ndarray, out_torque: np.ndarray,
            out_speed: np.ndarray, out_force: np.ndarray, out_T: np.ndarray,
            out_n_true: np.ndarray, out_F_true: np.ndarray, out_M_proc: np.ndarray) -> None:
    """Advance the plant over steps k0 ≤ k < k1 (in place; the loop :func:`_advance`,
    compiled). Arguments as for :func:`_advance`."""
    compiled(_advance)(k0, k1, n_set, engagement, v_true, F_set, on_strip, noise, state, par,
                       tuple(twin), idle_x, idle_y, idle_s, out_torque, out_speed, out_force, out_T,
                       out_n_true, out_F_true, out_M_proc)


def _advance(k0: int, k1: int, n_set: Any, engagement: Any, v_true: Any, F_set: Any,
             on_strip: Any, noise: Any, state: Any, par: Any, constants: tuple[float, ...],
             idle_x: Any, idle_y: Any, idle_s: Any, out_torque: Any, out_speed: Any,
             out_force: Any, out_T: Any, out_n_true: Any, out_F_true: Any,
             out_M_proc: Any) -> None:
    """Advance the plant over steps k0 ≤ k < k1 (in place).

    Parameters
    ----------
    n_set
        Commands n_set,k [1/min]; the spindle uses n_set,k−1 at step k (spec §6), and
        n_set,0 at step 0 (the spindle was turning at that speed when the log started).
    engagement, v_true, F_set, on_strip
        Per-step schedule: depth fraction [-], welding speed [mm/min], force set point [N],
        1.0 while the tool is on a narrow strip.
    noise
        (k, 6) standard-normal-derived noise already scaled: torque white, torque process,
        speed, force white, force disturbance, spare.
    state, par
        State vector (updated), :func:`parameter_vector`.
    constants
        ``tuple(ReplayParameters)``: the twin's per-run constants (material, tool,
        friction variant) for M_p, as a plain tuple (fast numba dispatch).
    idle_x, idle_y, idle_s
        Idle-torque table: speeds [1/min], torques [N·m], segment slopes [N·m·min].
    out_*
        Quantised measurements (torque 0.01 N·m, speed 0.1 1/min, force 1 N) and the
        true temperature, speed, force and process torque, written at rows k0..k1−1.
    """
    twin = ReplayParameters(*constants)
    ts = par[P_TS]
    a_n = ts / (par[P_TAU_N] + ts)
    a_f = ts / (par[P_TAU_FAST] + ts)
    a_F = ts / (par[P_TAU_F] + ts)
    w = par[P_VIB_W]
    zeta = par[P_VIB_Z]
    T_inf = par[P_TINF]
    for k in range(k0, k1):
        cmd = n_set[k - 1] if k > 0 else n_set[0]
        # spindle: first-order lag behind the command it received
        n_prev = state[S_N]
        n = n_prev + a_n * (cmd - n_prev)
        state[S_N] = n
        ndot = (n - n_prev) / ts
        # force controller
        F = state[S_F] + a_F * (F_set[k] - state[S_F])
        state[S_F] = F
        # robot mode driven by the once-per-revolution excitation of the spindle
        state[S_PHI] = (state[S_PHI] + 2.0 * math.pi * n / 60.0 * ts) % (2.0 * math.pi)
        u = math.sin(state[S_PHI])
        zd = state[S_ZD] + ts * (-2.0 * zeta * w * state[S_ZD] - w * w * (state[S_Z] - u))
        z = state[S_Z] + ts * zd
        state[S_ZD] = zd
        state[S_Z] = z
        # heat
        eng = engagement[k]
        v = v_true[k]
        if eng > 0.0:
            T_ss = steady_state_at(n, v, F, par[P_K], par[P_ALPHA], par[P_GAMMA], par[P_FREF],
                                   par[P_VD], par[P_SAT0], par[P_SAT1],
                                   par[P_TM]) + par[P_JOINT_DT]
            target = T_inf + (T_ss - T_inf) * eng ** par[P_PLUNGE_EXP]
        else:
            target = T_inf
        if on_strip[k] > 0.5:
            acc_target = par[P_ACC_MAX] * eng
            a_acc = ts / (par[P_TAU_ACC] + ts)
        else:
            acc_target = 0.0
            a_acc = ts / (par[P_TAU_REL] + ts)
        state[S_ACC] += a_acc * (acc_target - state[S_ACC])
        target += state[S_ACC] * (1.0 if eng > 0.0 else 0.0)
        inv_tau = eng / par[P_TAU_SLOW] + (1.0 - eng) / par[P_TAU_AIR]
        if eng > 0.0 and state[S_T_SLOW] < target:
            # heat generation ∝ flow stress: cold material heats up faster
            m_target = _process_torque_nm(target, n, F, twin)
            if m_target > 0.0:
                boost = _process_torque_nm(state[S_T_SLOW], n, F, twin) / m_target
                inv_tau *= min(max(boost, 1.0), par[P_BOOST])
        a_s = ts * inv_tau / (1.0 + ts * inv_tau)
        state[S_T_SLOW] += a_s * (target - state[S_T_SLOW])
        state[S_T_FAST] += a_f * (target - state[S_T_FAST])
        phi = par[P_FAST_FRAC] * eng
        T = phi * state[S_T_FAST] + (1.0 - phi) * state[S_T_SLOW]
        # torque: process (true T) × factor + mismatch, idle, acceleration, vibration
        M_proc = eng * (par[P_TORQ_F] * _process_torque_nm(T, n, F, twin) + par[P_TORQ_OFF])
        M_proc = max(M_proc, 0.0)
        M = (M_proc * (1.0 + par[P_VIB_M1] * z + par[P_VIB_M2] * z * z)
             + par[P_IDLE_F] * idle_torque_at(n, idle_x, idle_y, idle_s, 0)[0]
             + par[P_INERTIA] * ndot * 2.0 * math.pi / 60.0
             + eng * noise[k, 1] + noise[k, 0])
        Fm = F + eng * par[P_VIB_F] * z + noise[k, 4] * (F_set[k] > 0.0) + noise[k, 3]
        nm = n + noise[k, 2]
        # A/D converter: the precision written to the log
        out_torque[k] = np.rint(max(M, 0.0) * 100.0) / 100.0
        out_speed[k] = np.rint(max(nm, 0.0) * 10.0) / 10.0
        out_force[k] = np.rint(max(Fm, 0.0))
        out_T[k] = T
        out_n_true[k] = n
        out_F_true[k] = F
        out_M_proc[k] = M_proc


def initial_state(n0_rpm: float, T_inf_c: float) -> np.ndarray:
    """Plant state at the start of a log: spindle turning at *n0*, everything cold."""
    s = np.zeros(N_STATE)
    s[S_N] = n0_rpm
    s[S_N_PREV] = n0_rpm
    s[S_T_FAST] = T_inf_c
    s[S_T_SLOW] = T_inf_c
    return s


def ar1(rng: np.random.Generator, n: int, sigma: float, tau_s: float, ts: float) -> np.ndarray:
    """Stationary first-order autoregressive noise with standard deviation *sigma*."""
    a = math.exp(-ts / tau_s)
    e = rng.standard_normal(n) * sigma * math.sqrt(1.0 - a * a)
    from scipy.signal import lfilter

    x0 = rng.standard_normal() * sigma
    y, _ = lfilter([1.0], [1.0, -a], e, zi=[a * x0])
    return y


def thermocouple(T_true: np.ndarray, p: PlantParams, ts: float,
                 rng: np.random.Generator) -> np.ndarray:
    """Thermocouple reading as logged [°C]: lag, noise, 0.1 °C, 10 Hz, dropouts.

    Returns an array on the base clock with NaN between the 10 Hz samples and during
    dropouts (an empty cell in the CSV).
    """
    from scipy.signal import lfilter

    a = ts / (p.tc_tau_s + ts)
    y, _ = lfilter([a], [1.0, -(1.0 - a)], T_true, zi=[(1.0 - a) * T_true[0]])
    n = len(T_true)
    every = max(1, int(round(1.0 / (p.tc_rate_hz * ts))))
    offset = int(rng.integers(0, every))
    idx = np.arange(offset, n, every)
    # Gilbert–Elliott dropouts over the 10 Hz samples, plus single lost samples
    m = len(idx)
    p_leave = min(1.0, 1.0 / max(p.tc_dropout_mean_s * p.tc_rate_hz, 1.0))
    u_start = rng.random(m)
    u_leave = rng.random(m)
    u_loss = rng.random(m)
    noise = rng.standard_normal(m) * p.tc_noise_k
    keep = np.ones(m, dtype=bool)
    bad = False
    for i in range(m):
        bad = (u_leave[i] >= p_leave) if bad else (u_start[i] < p.tc_dropout_prob)
        keep[i] = not bad and u_loss[i] >= p.tc_loss_prob
    out = np.full(n, np.nan)
    vals = np.rint((y[idx] + noise) * 10.0) / 10.0
    out[idx[keep]] = vals[keep]
    return out


__all__ = [
    "PlantParams",
    "plant_params",
    "plant_dict",
    "HEAT_INDEX_K",
    "MISMATCH_SPEEDS_MM_MIN",
    "MISMATCH_TABLE_NM",
    "pseudo_heat_index_at",
    "effective_speed_at",
    "soft_saturation_at",
    "steady_state_at",
    "pseudo_heat_index",
    "effective_speed",
    "soft_saturation",
    "steady_state_temperature",
    "probe_geometry_mm3",
    "process_torque",
    "idle_torque",
    "torque_mismatch_nm",
    "SMOOTH_MISMATCH",
    "MISMATCH_VARIANTS",
    "smooth_torque_mismatch_nm",
    "mismatch_nm",
    "advance",
    "parameter_vector",
    "initial_state",
    "ar1",
    "thermocouple",
]
