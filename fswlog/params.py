"""Experiment file (TOML): parameters of the weld, the tool, the material, the twin and
the controller, with the defaults of spec §2.

Every number the twin, the observer or the controller uses comes from here: the
experiment file, a ``--set section.key=value`` override, or the defaults table below.
Nothing is buried in the algorithms.

The file is a public contract. An unknown section or key, a wrong type or an
out-of-range value raises :class:`~fswlog.errors.ParameterError` naming the file and the
key. The resolved parameters travel with the data into MCAP as metadata records whose
values are TOML literals (see :func:`to_metadata` / :func:`from_metadata`).
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .errors import ParameterError, warn

# --- defaults (spec §2) ---------------------------------------------------------------

#: Table A1 of the paper: material parameters per alloy.
ALLOY_TABLE: dict[str, dict[str, float]] = {
    "EN AW-6082-T6": dict(mu=0.4, j=2.0, A_mpa=285.0, B_mpa=94.0, C=0.002, m=1.34, k=0.41,
                          eps0_per_s=1.0, T_inf_c=25.0, T_m_c=588.0, w_mm=1.2, E_mpa=70000.0),
    "EN AW-5083-H111": dict(mu=0.4, j=2.0, A_mpa=143.0, B_mpa=554.0, C=0.001, m=0.895,
                            k=0.526, eps0_per_s=1.0, T_inf_c=25.0, T_m_c=620.0, w_mm=1.2,
                            E_mpa=70000.0),
}
DEFAULT_ALLOY = "EN AW-6082-T6"

#: Table A2 of the paper: idle torque M_I [N·m] over n_set [1/min] (no 2100 point).
IDLE_TORQUE_TABLE: tuple[tuple[float, float], ...] = (
    (100.0, 1.4278), (200.0, 1.3145), (300.0, 1.3475), (400.0, 1.3948), (500.0, 1.4701),
    (600.0, 1.6040), (700.0, 1.7380), (800.0, 1.8544), (900.0, 1.9620), (1000.0, 2.0696),
    (1100.0, 2.1775), (1200.0, 2.2284), (1300.0, 2.2496), (1400.0, 2.2703), (1500.0, 2.2905),
    (1600.0, 2.2788), (1700.0, 2.2490), (1800.0, 2.2191), (1900.0, 2.1893), (2000.0, 2.1603),
    (2200.0, 2.2487), (2300.0, 2.3296), (2400.0, 2.4098), (2500.0, 2.4902), (2600.0, 2.5914),
    (2700.0, 2.8822), (2800.0, 3.1876), (2900.0, 3.4932), (3000.0, 3.8079), (3100.0, 4.2209),
    (3200.0, 4.6394), (3300.0, 5.0105), (3400.0, 5.3163), (3500.0, 5.6205), (3600.0, 5.6981),
)

FRICTION_VARIANTS = ("seed", "coulomb")

#: Largest tool dimension accepted [mm] (FSW shoulders are some 5–40 mm in radius).
MAX_TOOL_MM = 1000.0

SPEC_ID = "twin-and-controller v1.2"

#: A nominal axial force below this looks like kN in an N key [N] (the data's threshold,
#: :data:`fswlog.io.checks.FORCE_KN_SUSPECT_N`).
FORCE_KN_SUSPECT_N = 100.0
#: A welding speed below this looks like m/min or mm/s in an mm/min key [mm/min].
SPEED_SUSPECT_MM_MIN = 1.0
#: A sample period above this looks like milliseconds in a seconds key [s].
SAMPLE_PERIOD_SUSPECT_S = 1.0
#: A tool dimension below this looks like metres or centimetres in an mm key [mm].
TOOL_SUSPECT_MM = 1.0

#: Parameters with (practically) no effect under a model choice: (section, key) ->
#: (section, key, value of the choice, why).
NO_EFFECT: dict[tuple[str, str], tuple[str, str, Any, str]] = {
    ("material", "mu"): (
        "twin", "friction", "seed",
        "eq. (4) as printed gives τ_f ≈ 1000 MPa ≫ τ_s: full sticking, τ_c = τ_s whatever "
        "μ is; --set twin.friction=coulomb selects a model in which μ matters"),
}


# --- the parameter sections ----------------------------------------------------------


@dataclass(frozen=True)
class ExperimentInfo:
    """``[experiment]``: what was welded and how the log was recorded."""

    id: str | None = None
    alloy: str = DEFAULT_ALLOY
    joint_type: str | None = None
    welding_speed_mm_min: float | None = None  #: [mm/min]
    axial_force_n: float | None = None  #: nominal F_z [N]
    sample_period_s: float | None = None  #: nominal T_s [s]; median step if absent
    weld_start_s: float | None = None  #: [s] fallback weld-phase start
    weld_end_s: float | None = None  #: [s] fallback weld-phase end
    notes: str | None = None
    simulated: bool = False  #: True for logs written by ``fswlog simulate``


@dataclass(frozen=True)
class Tool:
    """``[tool]``: tool geometry (paper §2, Fig. 2)."""

    r_s_mm: float = 10.0  #: shoulder radius [mm]
    r_p_mm: float = 2.35  #: probe tip radius [mm]
    l_p_mm: float = 6.0  #: probe length [mm]
    alpha_p_deg: float = 11.0  #: probe cone angle [deg]


@dataclass(frozen=True)
class Material:
    """``[material]``: Table A1 values (alloy defaults, each overridable)."""

    mu: float  #: friction coefficient [-]
    j: float  #: contact-condition exponent [-]
    A_mpa: float  #: Johnson–Cook yield stress A [MPa]
    B_mpa: float  #: Johnson–Cook hardening modulus B [MPa]
    C: float  #: strain-rate coefficient [-]
    m: float  #: thermal-softening exponent [-]
    k: float  #: hardening exponent [-]
    eps0_per_s: float  #: reference strain rate ε̇₀ [1/s]
    T_inf_c: float  #: ambient temperature T_∞ [°C]
    T_m_c: float  #: melting temperature T_m [°C]
    w_mm: float  #: shear-layer width w [mm]
    E_mpa: float  #: Young's modulus E [MPa]


@dataclass(frozen=True)
class Twin:
    """``[twin]``: torque model variant and PI observer (spec §2, §4)."""

    friction: str = "seed"  #: "seed" (default) or "coulomb", spec §3 step 6
    K_p: float = 0.15  #: proportional gain [K/(N·m)]
    K_i: float = 1000.0  #: integral gain [K/(N·m·s)]
    tau_d_s: float = 0.05  #: speed-derivative filter time constant [s]
    T_init_c: float | None = None  #: observer start value [°C]; None means T_∞
    inertia_kg_m2: float = 0.02285  #: spindle inertia I [kg·m²]
    idle_torque_table: tuple[tuple[float, float], ...] = IDLE_TORQUE_TABLE  #: [(1/min, N·m)]
    sensitivity_threshold_nm_per_k: float = 0.05  #: ill-conditioned below this [N·m/K]
    #: observer sub-steps per logged sample: an integer ≥ 1 or "auto" (spec §9; docs/model.md)
    substeps: int | str = "auto"


#: Torque-correction submodels of ``[calibration] model`` (docs/calibration.md).
CORRECTION_MODELS = ("constant", "linear")


@dataclass(frozen=True)
class Calibration:
    """``[calibration]``: a fitted torque correction ΔM(v, F_z) of the twin (spec §9:
    an extension outside §1–§8; absent means none). Written by ``fswlog calibrate``.

    ``coefficients_nm`` holds one row per entry of ``alloys`` ("*" for every alloy):
    ``[c0]`` (model ``constant``) or ``[c0, c_v, c_F]`` (``linear``:
    ΔM = c0 + c_v·(v − v_ref) + c_F·(F_z − F_ref), units N·m, N·m/(mm/min), N·m/N).
    """

    model: str = "constant"
    alloys: tuple[str, ...] = ("*",)
    coefficients_nm: tuple[tuple[float, ...], ...] = ((0.0,),)
    v_ref_mm_min: float = 0.0  #: reference welding speed [mm/min]
    F_ref_n: float = 0.0  #: reference axial force [N]
    v_range_mm_min: tuple[float, ...] = ()  #: fitted range (lo, hi) [mm/min]
    F_range_n: tuple[float, ...] = ()  #: fitted range (lo, hi) [N]
    welds: tuple[str, ...] = ()  #: ids of the welds it was fitted on
    source: str | None = None  #: the CAL.toml it came from (name and sha256)


@dataclass(frozen=True)
class Controller:
    """``[controller]``: L1 adaptive temperature controller (spec §5, §6)."""

    enabled: bool = False
    t_on_s: float | None = None  #: switch-on time [s] (if no controller_active signal)
    t_off_s: float | None = None  #: switch-off time [s]; None means never
    T_set_c: float | None = None  #: set point r [°C] (if no temperature_set_c signal)
    T_corr_k: float = 0.0  #: offset added to T̂ [K]
    K_m: float = 0.08  #: reference-model gain [K·min]
    tau_m_s: float = 3.0  #: reference-model time constant [s]
    omega_c_rad_s: float = 3.0  #: Butterworth cut-off [rad/s]
    n_min_rpm: float = 400.0  #: lower command limit [1/min]
    n_max_rpm: float = 3000.0  #: upper command limit [1/min]


@dataclass(frozen=True)
class Experiment:
    """All parameters of one weld: the resolved content of an experiment file."""

    experiment: ExperimentInfo = field(default_factory=ExperimentInfo)
    tool: Tool = field(default_factory=Tool)
    material: Material = field(default_factory=lambda: Material(**ALLOY_TABLE[DEFAULT_ALLOY]))
    twin: Twin = field(default_factory=Twin)
    controller: Controller = field(default_factory=Controller)
    #: ``[calibration]``: a fitted torque correction (None: none, spec §1–§8 exactly).
    calibration: Calibration | None = None
    #: ``[plant]``: simulator settings (free-form scalars, validated by fswlog.simulate).
    plant: dict[str, Any] = field(default_factory=dict)

    @property
    def T_init_c(self) -> float:
        """Observer start value [°C] (T_∞ unless set)."""
        t = self.twin.T_init_c
        return self.material.T_inf_c if t is None else t


SECTIONS: dict[str, type] = {
    "experiment": ExperimentInfo,
    "tool": Tool,
    "material": Material,
    "twin": Twin,
    "controller": Controller,
    "calibration": Calibration,
}

#: Keys written only when they differ from their default (spec §9 extensions), so that a
#: file or MCAP without extensions is byte for byte what it was before them.
_OMIT_DEFAULT: dict[str, dict[str, Any]] = {"twin": {"substeps": "auto"}}

# Types per key: "float", "float?", "str", "str?", "bool", "table".
_TYPES: dict[str, dict[str, str]] = {
    "experiment": dict(id="str?", alloy="str", joint_type="str?",
                       welding_speed_mm_min="float?", axial_force_n="float?",
                       sample_period_s="float?", weld_start_s="float?", weld_end_s="float?",
                       notes="str?", simulated="bool"),
    "tool": dict(r_s_mm="float", r_p_mm="float", l_p_mm="float", alpha_p_deg="float"),
    "material": {k: "float" for k in ALLOY_TABLE[DEFAULT_ALLOY]},
    "twin": dict(friction="str", K_p="float", K_i="float", tau_d_s="float", T_init_c="float?",
                 inertia_kg_m2="float", idle_torque_table="table",
                 sensitivity_threshold_nm_per_k="float", substeps="substeps"),
    "controller": dict(enabled="bool", t_on_s="float?", t_off_s="float?", T_set_c="float?",
                       T_corr_k="float", K_m="float", tau_m_s="float", omega_c_rad_s="float",
                       n_min_rpm="float", n_max_rpm="float"),
    "calibration": dict(model="str", alloys="strs", coefficients_nm="rows",
                        v_ref_mm_min="float", F_ref_n="float", v_range_mm_min="floats",
                        F_range_n="floats", welds="strs", source="str?"),
}


# --- parsing ---------------------------------------------------------------------------


def _where(section: str, key: str | None = None) -> str:
    return f"[{section}] {key}" if key else f"[{section}]"


def _coerce(value: Any, kind: str, section: str, key: str, path: str | None) -> Any:
    def bad(expected: str) -> ParameterError:
        return ParameterError(
            f"expected {expected}, got {type(value).__name__} {value!r}",
            path=path, where=_where(section, key),
        )

    optional = kind.endswith("?")
    base = kind.rstrip("?")
    if value is None:
        if optional:
            return None
        raise bad(base)
    if base == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad("a number")
        try:
            v = float(value)
        except OverflowError:
            v = math.inf
        if not math.isfinite(v):
            raise ParameterError(f"must be finite, got {value!r}", path=path,
                                 where=_where(section, key))
        return v
    if base == "str":
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if base == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if base == "substeps":
        if value == "auto":
            return value
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise bad('an integer ≥ 1 or "auto"')
        return value
    if base == "strs":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise bad("a list of strings")
        return tuple(value)
    if base in ("floats", "rows"):
        items = value if isinstance(value, (list, tuple)) else None
        if items is None:
            raise bad("a list of numbers" if base == "floats" else "a list of lists of numbers")
        if base == "rows":
            return tuple(_coerce(row, "floats", section, key, path) for row in items)
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
            raise bad("a list of numbers")
        out_f = tuple(float(v) for v in items)
        if not all(math.isfinite(v) for v in out_f):
            raise ParameterError("values must be finite", path=path, where=_where(section, key))
        return out_f
    if base == "table":
        if not isinstance(value, (list, tuple)) or not value:
            raise bad("a non-empty list of [rpm, N·m] pairs")
        rows = []
        for i, row in enumerate(value):
            if (not isinstance(row, (list, tuple)) or len(row) != 2
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in row)):
                raise ParameterError(
                    f"entry {i} must be a pair of numbers [rpm, N·m], got {row!r}",
                    path=path, where=_where(section, key))
            try:
                pair = (float(row[0]), float(row[1]))
            except OverflowError:
                raise ParameterError("values must be finite", path=path,
                                     where=_where(section, key)) from None
            rows.append(pair)
        return tuple(rows)
    raise AssertionError(kind)  # pragma: no cover


def from_dict(data: dict[str, Any], *, path: str | os.PathLike[str] | None = None) -> Experiment:
    """Build and validate an :class:`Experiment` from parsed TOML content.

    Raises
    ------
    ParameterError
        On an unknown section or key, a wrong type, an out-of-range value or an unknown
        alloy without a complete ``[material]`` section.
    """
    p = os.fspath(path) if path is not None else None
    if not isinstance(data, dict):
        raise ParameterError("an experiment file must be a TOML table", path=p)
    known = set(SECTIONS) | {"plant"}
    for section, content in data.items():
        if section not in known:
            raise ParameterError(
                f"unknown section; known sections are {', '.join(sorted(known))}",
                path=p, where=_where(section))
        if not isinstance(content, dict):
            raise ParameterError("must be a table of key = value lines", path=p,
                                 where=_where(section))
    values: dict[str, dict[str, Any]] = {}
    for section, types in _TYPES.items():
        content = data.get(section, {})
        out: dict[str, Any] = {}
        for key, val in content.items():
            if key not in types:
                raise ParameterError(
                    f"unknown key; known keys are {', '.join(types)}", path=p,
                    where=_where(section, key))
            out[key] = _coerce(val, types[key], section, key, p)
        values[section] = out

    info = ExperimentInfo(**values["experiment"])
    mat_over = values["material"]
    if info.alloy in ALLOY_TABLE:
        material = Material(**{**ALLOY_TABLE[info.alloy], **mat_over})
    else:
        missing = [k for k in _TYPES["material"] if k not in mat_over]
        if missing:
            raise ParameterError(
                f"unknown alloy {info.alloy!r}; known alloys are "
                f"{', '.join(repr(a) for a in ALLOY_TABLE)} (or give every [material] value; "
                f"missing: {', '.join(missing)})",
                path=p, where=_where("experiment", "alloy"))
        material = Material(**mat_over)
    plant = dict(data.get("plant", {}))
    for key, value in plant.items():
        items = value if isinstance(value, list) else [value]
        if not all(isinstance(v, bool | int | float | str) for v in items):
            raise ParameterError(f"expected a number, a string, true/false or a list of them, "
                                 f"got {type(value).__name__} {str(value)[:40]!r}", path=p,
                                 where=_where("plant", key))
    exp = Experiment(
        experiment=info,
        tool=Tool(**values["tool"]),
        material=material,
        twin=Twin(**values["twin"]),
        controller=Controller(**values["controller"]),
        calibration=Calibration(**values["calibration"]) if values["calibration"] else None,
        plant=plant,
    )
    validate(exp, path=p)
    return exp


def load(path: str | os.PathLike[str]) -> Experiment:
    """Read and validate an experiment file; warn about implausible values
    (:func:`warn_implausible`).

    Raises
    ------
    ParameterError
        If the file cannot be read, is not TOML, or fails validation.
    """
    p = os.fspath(path)
    exp = from_dict(read_toml_file(p, kind="experiment file"), path=p)
    warn_implausible(exp, path=p)
    return exp


def warn_implausible(exp: Experiment, *, path: str | None = None,
                     keys: set[tuple[str, str]] | None = None) -> None:
    """Warn (:class:`~fswlog.errors.FswlogWarning`) about values that are valid but
    look like a unit slip, as the data's plausibility checks do: a nominal force below
    :data:`FORCE_KN_SUSPECT_N` (kN in an N key), a welding speed below
    :data:`SPEED_SUSPECT_MM_MIN`, a sample period above :data:`SAMPLE_PERIOD_SUSPECT_S`,
    a tool dimension below :data:`TOOL_SUSPECT_MM`, a set point at or above T_m.
    Only *keys* ``(section, key)`` are checked when given (the ``--set`` ones)."""
    def check(section: str, key: str, bad: bool, why: str) -> None:
        if bad and (keys is None or (section, key) in keys):
            value = getattr(getattr(exp, section), key)
            warn(f"{value!r} {why}", path=path, where=_where(section, key))

    e, t, c, m = exp.experiment, exp.tool, exp.controller, exp.material
    f = e.axial_force_n
    check("experiment", "axial_force_n", f is not None and 0 < f < FORCE_KN_SUSPECT_N,
          f"N is below {FORCE_KN_SUSPECT_N:g} N: looks like kN (write {f or 0:g} kN as "
          f"{(f or 0) * 1000:g})")
    v = e.welding_speed_mm_min
    check("experiment", "welding_speed_mm_min", v is not None and 0 < v < SPEED_SUSPECT_MM_MIN,
          f"mm/min is below {SPEED_SUSPECT_MM_MIN:g} mm/min: looks like m/min or mm/s")
    ts = e.sample_period_s
    check("experiment", "sample_period_s", ts is not None and ts > SAMPLE_PERIOD_SUSPECT_S,
          f"s is above {SAMPLE_PERIOD_SUSPECT_S:g} s: looks like milliseconds")
    for key in ("r_s_mm", "r_p_mm"):
        check("tool", key, getattr(t, key) < TOOL_SUSPECT_MM,
              f"mm is below {TOOL_SUSPECT_MM:g} mm: looks like metres or centimetres")
    check("controller", "T_set_c", c.T_set_c is not None and c.T_set_c >= m.T_m_c,
          f"°C is at or above the melting temperature T_m_c = {m.T_m_c:g} °C")


def warn_no_effect(exp: Experiment, keys: list[tuple[str, str]], *,
                   where: str = "--set") -> None:
    """Warn about each ``(section, key)`` of *keys* that has (practically) no effect
    under *exp*'s model choices (:data:`NO_EFFECT`)."""
    for section, key in keys:
        rule = NO_EFFECT.get((section, key))
        if rule is None:
            continue
        sec, choice, value, why = rule
        if getattr(getattr(exp, sec), choice) == value:
            warn(f"{section}.{key} has practically no effect under [{sec}] {choice} = "
                 f"{toml_literal(value)}: {why}", where=where)


def read_toml_file(path: str, *, kind: str, missing: str | None = None,
                   cannot_read: str = "cannot read", encoding: str = "utf-8") -> dict[str, Any]:
    """Parse a TOML file; every failure is a :class:`ParameterError` naming the file.

    *kind* names the file in messages ("experiment file", "MAP file"); *missing* is the
    message for a file that does not exist (default: the system's).
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError as err:
        if missing:
            raise ParameterError(missing, path=path) from None
        raise ParameterError(f"{cannot_read}: {err.strerror or err}", path=path) from err
    except IsADirectoryError:
        raise ParameterError(f"is a directory, not an {kind}" if kind[0] in "aeiou"
                             else f"is a directory, not a {kind}", path=path) from None
    except OSError as err:
        raise ParameterError(f"{cannot_read}: {err.strerror or err}", path=path) from err
    try:
        text = raw.decode(encoding)
    except UnicodeDecodeError as err:
        raise ParameterError(f"not UTF-8 text (byte {err.start})", path=path) from err
    return toml_loads(text, path=path)


def toml_loads(text: str, *, path: str | os.PathLike[str] | None = None,
               where: str | None = None) -> dict[str, Any]:
    """:func:`tomllib.loads` that turns every way TOML text can fail — invalid syntax,
    an integer of more digits than Python converts (4300), brackets nested deeper than
    the recursion limit — into one :class:`ParameterError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(f"invalid TOML: {err}", path=path, where=where) from err
    except ValueError as err:  # int(<5000 digits>)
        raise ParameterError("invalid TOML: an integer of more than 4300 digits", path=path,
                             where=where) from err
    except RecursionError as err:
        raise ParameterError("invalid TOML: arrays or tables nested too deeply", path=path,
                             where=where) from err


def validate(exp: Experiment, *, path: str | None = None) -> None:
    """Check value ranges; raise :class:`ParameterError` naming the first bad key."""

    def need(ok: bool, section: str, key: str, msg: str) -> None:
        if not ok:
            value = getattr(getattr(exp, section), key)
            raise ParameterError(f"{msg}, got {value!r}", path=path, where=_where(section, key))

    e, t, m, tw, c = exp.experiment, exp.tool, exp.material, exp.twin, exp.controller
    if e.sample_period_s is not None:
        need(e.sample_period_s > 0, "experiment", "sample_period_s", "must be > 0")
    for key in ("welding_speed_mm_min", "axial_force_n"):
        v = getattr(e, key)
        need(v is None or v >= 0, "experiment", key, "must be ≥ 0")
    if e.weld_start_s is not None and e.weld_end_s is not None:
        need(e.weld_end_s > e.weld_start_s, "experiment", "weld_end_s",
             "must be after weld_start_s")
    for key in ("r_s_mm", "r_p_mm", "l_p_mm"):  # a unit slip (m as mm, µm): not a tool
        need(getattr(t, key) <= MAX_TOOL_MM, "tool", key,
             f"must be ≤ {MAX_TOOL_MM:g} mm (tool dimensions are in mm)")
    need(t.r_s_mm > 0, "tool", "r_s_mm", "must be > 0")
    need(t.r_p_mm > 0, "tool", "r_p_mm", "must be > 0")
    need(t.l_p_mm >= 0, "tool", "l_p_mm", "must be ≥ 0")
    need(0 <= t.alpha_p_deg < 90, "tool", "alpha_p_deg", "must be in [0, 90) degrees")
    probe_top = t.r_p_mm + math.tan(math.radians(t.alpha_p_deg)) * t.l_p_mm
    need(t.r_s_mm > probe_top, "tool", "r_s_mm",
         f"must exceed the probe's top radius r_p + tan(α_p)·l_p = {probe_top:.4g} mm")
    for key in ("mu", "C"):
        need(getattr(m, key) >= 0, "material", key, "must be ≥ 0")
    for key in ("j", "A_mpa", "m", "k", "eps0_per_s", "w_mm", "E_mpa"):
        need(getattr(m, key) > 0, "material", key, "must be > 0")
    need(m.B_mpa >= 0, "material", "B_mpa", "must be ≥ 0")
    need(m.T_m_c > m.T_inf_c, "material", "T_m_c", "must be above T_inf_c")
    need(tw.friction in FRICTION_VARIANTS, "twin", "friction",
         f"must be one of {', '.join(repr(v) for v in FRICTION_VARIANTS)}")
    for key in ("K_p", "K_i"):
        need(getattr(tw, key) >= 0, "twin", key, "must be ≥ 0 (a negative gain is not allowed)")
    for key in ("tau_d_s", "inertia_kg_m2", "sensitivity_threshold_nm_per_k"):
        need(getattr(tw, key) >= 0, "twin", key, "must be ≥ 0")
    if tw.T_init_c is not None:
        need(m.T_inf_c <= tw.T_init_c <= m.T_m_c, "twin", "T_init_c",
             f"must lie in [T_inf_c, T_m_c] = [{m.T_inf_c:g}, {m.T_m_c:g}] °C")
    rpm = [r for r, _ in tw.idle_torque_table]
    need(all(b > a for a, b in zip(rpm, rpm[1:], strict=False)), "twin", "idle_torque_table",
         "speeds must be strictly increasing")
    need(all(math.isfinite(x) for row in tw.idle_torque_table for x in row), "twin",
         "idle_torque_table", "values must be finite")
    for key in ("K_m", "tau_m_s", "omega_c_rad_s"):
        need(getattr(c, key) > 0, "controller", key, "must be > 0")
    need(c.n_min_rpm >= 0, "controller", "n_min_rpm", "must be ≥ 0")
    need(c.n_max_rpm >= c.n_min_rpm, "controller", "n_max_rpm",
         f"must be ≥ n_min_rpm ({c.n_min_rpm:g})")
    if c.t_on_s is not None and c.t_off_s is not None:
        need(c.t_off_s > c.t_on_s, "controller", "t_off_s", "must be after t_on_s")
    if c.T_set_c is not None:
        need(c.T_set_c > m.T_inf_c, "controller", "T_set_c", "must be above T_inf_c")
    cal = exp.calibration
    if cal is not None:
        width = 1 if cal.model == "constant" else 3
        need(cal.model in CORRECTION_MODELS, "calibration", "model",
             f"must be one of {', '.join(repr(v) for v in CORRECTION_MODELS)}")
        need(len(cal.coefficients_nm) == len(cal.alloys) and all(
            len(row) == width for row in cal.coefficients_nm), "calibration", "coefficients_nm",
            f"must hold one row of {width} number(s) per entry of alloys")
        for key in ("v_range_mm_min", "F_range_n"):
            r = getattr(cal, key)
            need(len(r) in (0, 2) and (not r or r[0] <= r[1]), "calibration", key,
                 "must be empty or [lo, hi] with lo ≤ hi")


# --- overrides ------------------------------------------------------------------------


def parse_assignment(text: str) -> tuple[str, str, Any]:
    """Split ``section.key=value`` (value as a TOML literal, bare words taken as strings)."""
    if "=" not in text:
        raise ParameterError(f"--set {text!r}: expected section.key=value")
    lhs, rhs = text.split("=", 1)
    lhs, rhs = lhs.strip(), rhs.strip()
    if "." not in lhs:
        raise ParameterError(f"--set {text!r}: expected section.key=value (e.g. twin.K_i=800)")
    section, key = lhs.split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs  # a bare word such as coulomb or EN AW-6082-T6
    except (ValueError, RecursionError):
        value = toml_loads(f"v = {rhs}", where=f"--set {lhs}")["v"]  # raises
    return section, key, value


def with_overrides(exp: Experiment, assignments: list[str] | tuple[str, ...]) -> Experiment:
    """Apply ``--set section.key=value`` overrides and re-validate.

    A changed ``experiment.alloy`` re-resolves the material from Table A1, keeping
    explicit ``material.*`` overrides given in the same call.
    """
    if not assignments:
        return exp
    data = to_dict(exp)
    alloy_changed = False
    mat_overrides: dict[str, Any] = {}
    for text in assignments:
        section, key, value = parse_assignment(text)
        if section not in SECTIONS and section != "plant":
            raise ParameterError(
                f"--set {text!r}: unknown section {section!r}; known sections are "
                f"{', '.join(list(SECTIONS) + ['plant'])}")
        if section != "plant" and key not in _TYPES[section]:
            raise ParameterError(
                f"--set {text!r}: unknown key {key!r} in [{section}]; known keys are "
                f"{', '.join(_TYPES[section])}")
        if (section != "plant" and _TYPES[section][key].rstrip("?") == "str"
                and not isinstance(value, str)):
            value = text.split("=", 1)[1].strip()  # e.g. --set experiment.id=42
        data.setdefault(section, {})[key] = value
        if section == "experiment" and key == "alloy":
            alloy_changed = True
        if section == "material":
            mat_overrides[key] = value
    if alloy_changed:
        data["material"] = mat_overrides
    out = from_dict(data, path="--set")
    given = [parse_assignment(text)[:2] for text in assignments]
    warn_implausible(out, path="--set", keys=set(given))
    warn_no_effect(out, given)
    return out


# --- serialisation ----------------------------------------------------------------------


def to_dict(exp: Experiment) -> dict[str, dict[str, Any]]:
    """The experiment as plain TOML-able data (None values left out)."""
    out: dict[str, dict[str, Any]] = {}
    for section in SECTIONS:
        obj = getattr(exp, section)
        if obj is None:
            continue
        omit = _OMIT_DEFAULT.get(section, {})
        d = {}
        for f in fields(obj):
            v = getattr(obj, f.name)
            if v is None or (f.name in omit and v == omit[f.name]):
                continue
            if f.name in ("idle_torque_table", "coefficients_nm"):
                v = [list(r) for r in v]
            elif isinstance(v, tuple):
                v = list(v)
            d[f.name] = v
        out[section] = d
    if exp.plant:
        out["plant"] = dict(exp.plant)
    return out


def toml_literal(value: Any) -> str:
    """Render one value as a TOML literal (floats round-trip exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        import json

        # JSON string escapes are valid TOML basic-string escapes; DEL must be escaped too
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def to_toml(exp: Experiment, *, header: str | None = None) -> str:
    """Render an experiment file (every resolved value, so the file is self-contained)."""
    lines: list[str] = []
    if header:
        lines += [f"# {line}" if line else "#" for line in header.splitlines()]
        lines.append("")
    for section, content in to_dict(exp).items():
        lines.append(f"[{section}]")
        for key, value in content.items():
            lines.append(f"{key} = {toml_literal(value)}")
        lines.append("")
    return "\n".join(lines)


def to_metadata(exp: Experiment) -> dict[str, dict[str, str]]:
    """One MCAP metadata record per section, values as TOML literals (str → str)."""
    return {section: {k: toml_literal(v) for k, v in content.items()}
            for section, content in to_dict(exp).items()}


def from_metadata(records: dict[str, dict[str, str]], *, path: str | None = None) -> Experiment:
    """Inverse of :func:`to_metadata`; records not naming a section are ignored."""
    data: dict[str, dict[str, Any]] = {}
    for section in list(SECTIONS) + ["plant"]:
        if section not in records:
            continue
        content: dict[str, Any] = {}
        for key, text in records[section].items():
            try:
                content[key] = tomllib.loads(f"v = {text}")["v"]
            except tomllib.TOMLDecodeError as err:
                raise ParameterError(f"metadata value {text[:40]!r} is not a TOML literal: "
                                     f"{err}", path=path, where=_where(section, key)) from err
            except (ValueError, RecursionError):
                content[key] = toml_loads(f"v = {text}", path=path,
                                          where=_where(section, key))["v"]  # raises
        data[section] = content
    return from_dict(data, path=path)


def calibration_assignments(path: str | os.PathLike[str]) -> tuple[str, ...]:
    """A calibration file (an experiment-file fragment, e.g. from ``fswlog calibrate``)
    as ``--set`` assignments, with ``calibration.source`` naming the file (its name and
    the sha256 of its bytes), so applying it is an override like any other and the
    replay's metadata records it.

    Raises
    ------
    ParameterError
        If the file cannot be read, is not TOML, or is not a valid fragment.
    """
    p = os.fspath(path)
    data = read_toml_file(p, kind="calibration file")
    from_dict(data, path=p)  # validate the fragment on its own
    with open(p, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    out = [f"{section}.{key}={toml_literal(_as_toml(value))}"
           for section, content in data.items() for key, value in content.items()
           if not (section == "calibration" and key == "source")]
    if "calibration" in data:
        out.append(f"calibration.source={toml_literal(f'{os.path.basename(p)} sha256:{digest}')}")
    return tuple(out)


def _as_toml(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return [_as_toml(v) for v in value]
    return value


def flat(exp: Experiment) -> dict[str, Any]:
    """``{"twin.K_i": 1000.0, ...}``: every parameter under its ``--set`` name."""
    return {f"{s}.{k}": v for s, content in to_dict(exp).items() for k, v in content.items()}


__all__ = [
    "ALLOY_TABLE",
    "IDLE_TORQUE_TABLE",
    "SPEC_ID",
    "ExperimentInfo",
    "Tool",
    "Material",
    "Twin",
    "Controller",
    "Calibration",
    "CORRECTION_MODELS",
    "Experiment",
    "calibration_assignments",
    "load",
    "from_dict",
    "validate",
    "with_overrides",
    "parse_assignment",
    "to_dict",
    "to_toml",
    "to_metadata",
    "from_metadata",
    "flat",
    "replace",
]
