"""The canonical data model: every signal fswlog reads, writes, replays or reports.

One set of names, each with its unit as a suffix, is used everywhere: CSV columns, MCAP
protobuf fields, exported tables, Rerun entity paths and report keys. Raw units are
converted once, at the reader, into the unit named here.

The field numbers are the protobuf field numbers of the MCAP schemas
(``fswlog.WeldSample`` for logged signals, ``fswlog.ReplaySample`` for replay outputs);
they are part of the file format and never change meaning.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    """One canonical signal.

    Attributes
    ----------
    name
        Canonical name, with the unit as suffix.
    unit
        Unit of the stored values (``"1"`` for flags and dimensionless values).
    quantity
        Physical quantity, used to pick a unit conversion for raw headers.
    group
        Rerun entity group (``temperature``, ``torque``, ``speed``, ``force``, ...).
    label
        Entity leaf under the group, e.g. ``measured``, ``set``.
    field_number
        Protobuf field number in the schema the signal belongs to.
    description
        Meaning, in one line.
    """

    name: str
    unit: str
    quantity: str
    group: str
    label: str
    field_number: int
    description: str


#: Signals of a weld log (``fswlog.WeldSample``), in file order.
LOG_SIGNALS: tuple[Signal, ...] = (
    Signal("time_s", "s", "time", "time", "time", 1,
           "Time of the sample, counted by the logging system."),
    Signal("spindle_torque_nm", "N·m", "torque", "torque", "measured", 2,
           "Measured spindle torque M_s, magnitude (positive resists the tool's rotation)."),
    Signal("spindle_speed_rpm", "1/min", "rotational_speed", "speed", "actual", 3,
           "Measured spindle speed n, magnitude."),
    Signal("spindle_speed_set_rpm", "1/min", "rotational_speed", "speed", "set", 4,
           "Spindle speed command n_set written at this step (operator or controller)."),
    Signal("axial_force_n", "N", "force", "force", "actual", 5,
           "Measured axial force F_z, magnitude."),
    Signal("axial_force_set_n", "N", "force", "force", "set", 6,
           "Axial force set point of the force controller."),
    Signal("temperature_c", "°C", "temperature", "temperature", "measured", 7,
           "Thermocouple temperature T in the tool probe (evaluation only)."),
    Signal("temperature_hat_c", "°C", "temperature", "temperature", "online_twin", 8,
           "Soft-sensor estimate T̂ as logged by the real-time system, if it logged it."),
    Signal("temperature_set_c", "°C", "temperature", "temperature", "set", 9,
           "Temperature set point r of the controller."),
    Signal("controller_active", "1", "flag", "controller", "active", 10,
           "1 while the temperature controller drives n_set, else 0."),
    Signal("welding_speed_mm_min", "mm/min", "linear_speed", "motion", "welding_speed", 11,
           "Welding (traverse) speed v of the tool."),
    Signal("tool_position_mm", "mm", "length", "motion", "tool_position", 12,
           "Tool position along the weld path (or plunge depth, as the log defines it)."),
)

#: Replay outputs (``fswlog.ReplaySample``), one value per base-clock sample.
REPLAY_SIGNALS: tuple[Signal, ...] = (
    Signal("time_s", "s", "time", "time", "time", 1,
           "Time of the sample (copied from the log's base clock)."),
    Signal("temperature_hat_replay_c", "°C", "temperature", "temperature", "twin", 2,
           "Replayed soft-sensor estimate T̂_k (spec §4 step 9)."),
    Signal("process_torque_model_nm", "N·m", "torque", "torque", "process_model", 3,
           "Process torque model M_p(T̂_{k-1}, n_k, F_z,k) (spec §3, eq. 1-8)."),
    Signal("acceleration_torque_nm", "N·m", "torque", "torque", "acceleration", 4,
           "Acceleration torque M_a,k = I·ṅ_k·2π/60 (eq. 10)."),
    Signal("idle_torque_nm", "N·m", "torque", "torque", "idle", 5,
           "Idle torque M_I(n_k) from Table A2."),
    Signal("spindle_torque_model_nm", "N·m", "torque", "torque", "model", 6,
           "Modelled spindle torque M̂_s,k = M_p + M_a + M_I (eq. 9)."),
    Signal("torque_error_nm", "N·m", "torque", "torque", "error", 7,
           "Observer error e_k = M̂_s,k − M_s,k."),
    Signal("torque_sensitivity_nm_per_k", "N·m/K", "torque_per_temperature", "soft_sensor",
           "sensitivity", 8,
           "|∂M_p/∂T| at the estimate the step's model used (T̂_{k-1})."),
    Signal("soft_sensor_ill_conditioned", "1", "flag", "soft_sensor", "ill_conditioned", 9,
           "1 where the sensitivity is below the threshold: T̂ cannot be resolved there."),
    Signal("observer_saturated", "1", "flag", "soft_sensor", "saturated", 10,
           "1 where T̂_k sits at T_∞ or T_m (the observer's clamps)."),
    Signal("input_held", "1", "flag", "soft_sensor", "input_held", 11,
           "1 where the step used at least one held (non-finite) input (spec §4)."),
    Signal("step_skipped", "1", "flag", "soft_sensor", "step_skipped", 12,
           "1 where the step was skipped: some input had no finite value yet (spec §4)."),
    Signal("spindle_speed_set_replay_rpm", "1/min", "rotational_speed", "speed", "replay_set", 13,
           "Spindle speed command of the replayed controller (spec §5 step 3)."),
    Signal("l1_sigma_hat_rpm", "1/min", "rotational_speed", "controller", "sigma_hat", 14,
           "L1 adaptive estimate σ̂_k (spec §5)."),
    Signal("l1_predictor_c", "°C", "temperature", "controller", "predictor", 15,
           "L1 state predictor ŷ_k (spec §5)."),
    Signal("l1_filter_output_rpm", "1/min", "rotational_speed", "controller", "filter_output", 16,
           "Butterworth filter output u_k before saturation (spec §5 step 2)."),
    Signal("controller_active_replay", "1", "flag", "controller", "active_replay", 17,
           "1 where the replayed controller was on at this step."),
)

LOG_BY_NAME: dict[str, Signal] = {s.name: s for s in LOG_SIGNALS}
REPLAY_BY_NAME: dict[str, Signal] = {s.name: s for s in REPLAY_SIGNALS}

#: What a twin replay needs.
TWIN_REQUIRED: tuple[str, ...] = (
    "time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"
)
#: What a controller replay needs in addition.
CONTROLLER_REQUIRED: tuple[str, ...] = ("spindle_speed_set_rpm",)

#: Signals stored as magnitudes (spec §1): a negative sign convention is folded at ingest.
MAGNITUDE_SIGNALS: frozenset[str] = frozenset({
    "spindle_torque_nm", "spindle_speed_rpm", "spindle_speed_set_rpm",
    "axial_force_n", "axial_force_set_n",
})

#: Replay outputs that belong to the controller; absent on a twin-only replay.
CONTROLLER_OUTPUTS: tuple[str, ...] = (
    "spindle_speed_set_replay_rpm", "l1_sigma_hat_rpm", "l1_predictor_c",
    "l1_filter_output_rpm", "controller_active_replay",
)


#: Replay outputs written by default (``fswlog replay --outputs main``): every field that
#: something downstream reads back from a replay file — T̂, the observer error and M_a
#: (the spec's test vectors after ``export``), |∂M_p/∂T| and the four flags (``report``:
#: held-input exclusion, ill-conditioned and saturated samples, the loop gain), the
#: replayed n_set and controller state (``report control``). The rest (M_p, M_I, M̂_s,
#: the L1 internals σ̂, ŷ, u) is written with ``--outputs all``; a consumer that shows
#: them (``view``) replays the log when the stored replay lacks them.
MAIN_REPLAY_OUTPUTS: tuple[str, ...] = (
    "temperature_hat_replay_c", "acceleration_torque_nm", "torque_error_nm",
    "torque_sensitivity_nm_per_k", "soft_sensor_ill_conditioned", "observer_saturated",
    "input_held", "step_skipped", "spindle_speed_set_replay_rpm", "controller_active_replay",
)


def is_canonical(name: str) -> bool:
    """True if *name* is a canonical log signal."""
    return name in LOG_BY_NAME


__all__ = [
    "Signal",
    "LOG_SIGNALS",
    "REPLAY_SIGNALS",
    "LOG_BY_NAME",
    "REPLAY_BY_NAME",
    "TWIN_REQUIRED",
    "CONTROLLER_REQUIRED",
    "MAGNITUDE_SIGNALS",
    "CONTROLLER_OUTPUTS",
    "MAIN_REPLAY_OUTPUTS",
    "is_canonical",
]
