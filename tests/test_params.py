"""Tests of fswlog.params: the experiment file (spec §2 defaults, TOML load, validation,
--set overrides, TOML and MCAP-metadata round trips)."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fswlog import params as P
from fswlog.errors import FswlogError, FswlogWarning, ParameterError

DATA = Path(__file__).parent / "data" / "params"
FULL = DATA / "full.toml"

# --- spec §2, typed from /work/shared/spec/twin-and-controller.md (not from the code) ----

SPEC_6082 = dict(mu=0.4, j=2.0, A_mpa=285.0, B_mpa=94.0, C=0.002, m=1.34, k=0.41,
                 eps0_per_s=1.0, T_inf_c=25.0, T_m_c=588.0, w_mm=1.2, E_mpa=70000.0)
SPEC_5083 = dict(mu=0.4, j=2.0, A_mpa=143.0, B_mpa=554.0, C=0.001, m=0.895, k=0.526,
                 eps0_per_s=1.0, T_inf_c=25.0, T_m_c=620.0, w_mm=1.2, E_mpa=70000.0)
SPEC_IDLE = (
    (100, 1.4278), (200, 1.3145), (300, 1.3475), (400, 1.3948), (500, 1.4701),
    (600, 1.6040), (700, 1.7380), (800, 1.8544), (900, 1.9620), (1000, 2.0696),
    (1100, 2.1775), (1200, 2.2284), (1300, 2.2496), (1400, 2.2703), (1500, 2.2905),
    (1600, 2.2788), (1700, 2.2490), (1800, 2.2191), (1900, 2.1893), (2000, 2.1603),
    (2200, 2.2487), (2300, 2.3296), (2400, 2.4098), (2500, 2.4902), (2600, 2.5914),
    (2700, 2.8822), (2800, 3.1876), (2900, 3.4932), (3000, 3.8079), (3100, 4.2209),
    (3200, 4.6394), (3300, 5.0105), (3400, 5.3163), (3500, 5.6205), (3600, 5.6981),
)


def write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def located(path: Path | str, where: str) -> str:
    """Regex for the start of a message naming the file and the key."""
    return "^" + re.escape(f"{path}: {where}: ")


# --- defaults -----------------------------------------------------------------------------


class TestDefaults:
    def test_alloy_table_equals_table_a1(self):
        assert set(P.ALLOY_TABLE) == {"EN AW-6082-T6", "EN AW-5083-H111"}
        assert P.ALLOY_TABLE["EN AW-6082-T6"] == SPEC_6082
        assert P.ALLOY_TABLE["EN AW-5083-H111"] == SPEC_5083

    def test_default_material_is_6082(self):
        exp = P.Experiment()
        assert exp.experiment.alloy == "EN AW-6082-T6"
        assert exp.material == P.Material(**SPEC_6082)

    def test_tool(self):
        assert P.Tool() == P.Tool(r_s_mm=10.0, r_p_mm=2.35, l_p_mm=6.0, alpha_p_deg=11.0)

    def test_idle_table_35_points_without_2100(self):
        table = P.Twin().idle_torque_table
        assert len(table) == 35
        assert 2100.0 not in [r for r, _ in table]
        assert table == tuple((float(n), m) for n, m in SPEC_IDLE)
        assert all(isinstance(x, float) for row in table for x in row)

    def test_observer(self):
        tw = P.Twin()
        assert tw.K_p == 0.15
        assert tw.K_i == 1000.0
        assert tw.tau_d_s == 0.05
        assert tw.inertia_kg_m2 == 0.02285
        assert tw.friction == "seed"
        assert tw.T_init_c is None

    def test_T_init_defaults_to_T_inf(self):
        assert P.Experiment().T_init_c == 25.0
        exp = P.from_dict({"material": {"T_inf_c": 20.0}})
        assert exp.T_init_c == 20.0
        exp = P.from_dict({"twin": {"T_init_c": 100}})
        assert exp.T_init_c == 100.0

    def test_controller(self):
        c = P.Controller()
        assert (c.K_m, c.tau_m_s, c.omega_c_rad_s) == (0.08, 3.0, 3.0)
        assert (c.n_min_rpm, c.n_max_rpm) == (400.0, 3000.0)
        assert c.T_corr_k == 0.0
        assert c.enabled is False
        assert (c.t_on_s, c.t_off_s, c.T_set_c) == (None, None, None)

    def test_spec_id(self):
        assert P.SPEC_ID == "twin-and-controller v1.2"

    def test_empty_file_gives_defaults(self, tmp_path):
        assert P.load(write(tmp_path, "")) == P.Experiment()
        assert P.from_dict({}) == P.Experiment()

    def test_defaults_pass_validation(self):
        P.validate(P.Experiment())

    def test_other_alloy_resolves_its_table(self):
        exp = P.from_dict({"experiment": {"alloy": "EN AW-5083-H111"}})
        assert exp.material == P.Material(**SPEC_5083)


# --- loading a full file ------------------------------------------------------------------


@pytest.fixture(scope="module")
def exp():
    return P.load(FULL)


class TestLoadFull:
    def test_experiment(self, exp):
        e = exp.experiment
        assert e == P.ExperimentInfo(
            id="W-017", alloy="EN AW-5083-H111", joint_type="butt",
            welding_speed_mm_min=300.0, axial_force_n=8300.0, sample_period_s=0.001,
            weld_start_s=2.5, weld_end_s=61.25,
            notes="Plunge with a new tool; °C logged by the probe", simulated=True)
        assert isinstance(e.welding_speed_mm_min, float)  # TOML integer → float

    def test_tool(self, exp):
        assert exp.tool == P.Tool(r_s_mm=9.5, r_p_mm=2.5, l_p_mm=5.8, alpha_p_deg=10.0)

    def test_material_override_on_top_of_alloy(self, exp):
        assert exp.material == P.Material(**{**SPEC_5083, "mu": 0.35})

    def test_twin(self, exp):
        assert exp.twin == P.Twin(
            friction="coulomb", K_p=0.2, K_i=800.0, tau_d_s=0.02, T_init_c=30.5,
            inertia_kg_m2=0.025,
            idle_torque_table=((100.0, 1.5), (1000.0, 2.0), (3000.0, 4.0)),
            sensitivity_threshold_nm_per_k=0.01)
        assert isinstance(exp.twin.K_i, float)
        assert isinstance(exp.twin.idle_torque_table, tuple)
        assert all(isinstance(r, tuple) for r in exp.twin.idle_torque_table)
        assert exp.T_init_c == 30.5

    def test_controller(self, exp):
        assert exp.controller == P.Controller(
            enabled=True, t_on_s=10.0, t_off_s=55.0, T_set_c=450.0, T_corr_k=-12.5,
            K_m=0.1, tau_m_s=2.5, omega_c_rad_s=4.0, n_min_rpm=500.0, n_max_rpm=2800.0)

    def test_plant_free_form(self, exp):
        assert exp.plant == {"noise_torque_nm": 0.05, "seed": 7}

    def test_load_accepts_str_path(self):
        assert P.load(str(FULL)) == P.load(FULL)


# --- errors -------------------------------------------------------------------------------

# (file content, "[section] key" named in the message, regex for the rest of the message)
FILE_ERRORS = [
    ("[foo]\nx = 1\n", "[foo]",
     r"unknown section; known sections are calibration, controller, experiment"),
    ("[twin]\nK_x = 1.0\n", "[twin] K_x", r"unknown key; known keys are friction, K_p, K_i"),
    ("[material]\nrho = 2.7\n", "[material] rho", r"unknown key"),
    ('[twin]\nK_i = "1000"\n', "[twin] K_i", r"expected a number, got str '1000'$"),
    ("[twin]\nK_p = true\n", "[twin] K_p", r"expected a number, got bool True$"),
    ("[controller]\nenabled = 1.0\n", "[controller] enabled",
     r"expected true or false, got float 1\.0$"),
    ("[experiment]\nsimulated = 1\n", "[experiment] simulated",
     r"expected true or false, got int 1$"),
    ("[experiment]\nid = 17\n", "[experiment] id", r"expected a string, got int 17$"),
    ("[twin]\nK_i = nan\n", "[twin] K_i", r"must be finite, got nan$"),
    ("[twin]\nK_p = inf\n", "[twin] K_p", r"must be finite, got inf$"),
    ("[twin]\nK_i = -5.0\n", "[twin] K_i",
     r"must be ≥ 0 \(a negative gain is not allowed\), got -5\.0$"),
    ("[twin]\nK_p = -0.1\n", "[twin] K_p", r"must be ≥ 0 \(a negative gain is not allowed\)"),
    ("[twin]\ntau_d_s = -0.01\n", "[twin] tau_d_s", r"must be ≥ 0"),
    ("[twin]\nfriction = \"viscous\"\n", "[twin] friction",
     r"must be one of 'seed', 'coulomb', got 'viscous'$"),
    ("[controller]\nn_min_rpm = 3500\n", "[controller] n_max_rpm",
     r"must be ≥ n_min_rpm \(3500\), got 3000\.0$"),
    ("[controller]\nn_min_rpm = 900\nn_max_rpm = 800\n", "[controller] n_max_rpm",
     r"must be ≥ n_min_rpm \(900\), got 800\.0$"),
    ("[controller]\nn_min_rpm = -1\n", "[controller] n_min_rpm", r"must be ≥ 0, got -1\.0$"),
    ("[controller]\nK_m = 0\n", "[controller] K_m", r"must be > 0, got 0\.0$"),
    ("[controller]\nt_on_s = 5\nt_off_s = 5\n", "[controller] t_off_s",
     r"must be after t_on_s, got 5\.0$"),
    ("[controller]\nT_set_c = 20\n", "[controller] T_set_c", r"must be above T_inf_c, got 20\.0$"),
    ("[experiment]\nsample_period_s = 0\n", "[experiment] sample_period_s",
     r"must be > 0, got 0\.0$"),
    ("[experiment]\nsample_period_s = -0.001\n", "[experiment] sample_period_s",
     r"must be > 0, got -0\.001$"),
    ("[experiment]\nweld_start_s = 5\nweld_end_s = 1\n", "[experiment] weld_end_s",
     r"must be after weld_start_s, got 1\.0$"),
    ("[experiment]\naxial_force_n = -1\n", "[experiment] axial_force_n", r"must be ≥ 0"),
    ("[twin]\nT_init_c = 600\n", "[twin] T_init_c",
     r"must lie in \[T_inf_c, T_m_c\] = \[25, 588\] °C, got 600\.0$"),
    ("[twin]\nT_init_c = 10\n", "[twin] T_init_c", r"must lie in \[T_inf_c, T_m_c\]"),
    ("[experiment]\nalloy = \"AA2024-T3\"\n", "[experiment] alloy",
     r"unknown alloy 'AA2024-T3'; known alloys are 'EN AW-6082-T6', 'EN AW-5083-H111' "
     r"\(or give every \[material\] value; missing: mu, j, A_mpa,"),
    ("[experiment]\nalloy = \"AA2024-T3\"\n[material]\nmu = 0.3\nj = 2\n", "[experiment] alloy",
     r"unknown alloy .*; missing: A_mpa, B_mpa, C, m, k, eps0_per_s, T_inf_c, T_m_c, w_mm, "
     r"E_mpa\)$"),
    ("[material]\nT_m_c = 20\n", "[material] T_m_c", r"must be above T_inf_c, got 20\.0$"),
    ("[material]\nA_mpa = 0\n", "[material] A_mpa", r"must be > 0"),
    ("[material]\nmu = -0.1\n", "[material] mu", r"must be ≥ 0"),
    ("[tool]\nalpha_p_deg = 90\n", "[tool] alpha_p_deg", r"must be in \[0, 90\) degrees"),
    ("[tool]\nr_s_mm = 3\n", "[tool] r_s_mm", r"must exceed the probe's top radius"),
    ("[twin]\nidle_torque_table = [[100, 1.0], [300, 1.2], [200, 1.1]]\n",
     "[twin] idle_torque_table", r"speeds must be strictly increasing"),
    ("[twin]\nidle_torque_table = [[100, 1.0], [100, 1.2]]\n",
     "[twin] idle_torque_table", r"speeds must be strictly increasing"),
    ("[twin]\nidle_torque_table = [[100, 1.0], [200]]\n", "[twin] idle_torque_table",
     r"entry 1 must be a pair of numbers \[rpm, N·m\], got \[200\]$"),
    ("[twin]\nidle_torque_table = [[100, 1.0], [200, nan]]\n", "[twin] idle_torque_table",
     r"values must be finite"),
    ("[twin]\nidle_torque_table = []\n", "[twin] idle_torque_table",
     r"expected a non-empty list of \[rpm, N·m\] pairs"),
    ("twin = 3\n", "[twin]", r"must be a table of key = value lines$"),
]


@pytest.mark.parametrize("text, where, rest", FILE_ERRORS,
                         ids=[f"{i}-{w}" for i, (_t, w, _r) in enumerate(FILE_ERRORS)])
def test_file_error_names_file_and_key(tmp_path, text, where, rest):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError, match=located(path, where) + rest) as info:
        P.load(path)
    err = info.value
    assert isinstance(err, FswlogError)
    assert err.path == str(path)
    assert err.where == where


def test_huge_integer_is_a_parameter_error(tmp_path):
    """TOML integers are 64-bit, but tomllib accepts any length: a 400-digit gain must be
    a ParameterError naming the key, not an OverflowError from float()."""
    path = write(tmp_path, "[twin]\nK_i = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match=located(path, "[twin] K_i")):
        P.load(path)


def test_huge_integer_in_idle_table_is_a_parameter_error(tmp_path):
    path = write(tmp_path, "[twin]\nidle_torque_table = [[1" + "0" * 400 + ", 1.0]]\n")
    with pytest.raises(ParameterError, match=located(path, "[twin] idle_torque_table")):
        P.load(path)


def test_unknown_alloy_with_full_material_is_accepted(tmp_path):
    mat = dict(SPEC_6082, A_mpa=320.0, T_m_c=640.0)
    lines = ["[experiment]", 'alloy = "AA2024-T3"', "[material]"]
    lines += [f"{k} = {v!r}" for k, v in mat.items()]
    exp = P.load(write(tmp_path, "\n".join(lines) + "\n"))
    assert exp.experiment.alloy == "AA2024-T3"
    assert exp.material == P.Material(**mat)


def test_T_init_within_the_other_alloys_range(tmp_path):
    # 600 °C is above T_m of 6082 (588) but below that of 5083 (620)
    exp = P.load(write(tmp_path, '[experiment]\nalloy = "EN AW-5083-H111"\n'
                                 "[twin]\nT_init_c = 600\n"))
    assert exp.T_init_c == 600.0


def test_T_init_at_the_bounds_is_accepted():
    assert P.from_dict({"twin": {"T_init_c": 588}}).T_init_c == 588.0
    assert P.from_dict({"twin": {"T_init_c": 25}}).T_init_c == 25.0


def test_zero_gains_are_accepted():
    exp = P.from_dict({"twin": {"K_p": 0, "K_i": 0}})
    assert (exp.twin.K_p, exp.twin.K_i) == (0.0, 0.0)


def test_not_toml(tmp_path):
    path = write(tmp_path, "[twin\nK_i = \n")
    with pytest.raises(ParameterError, match="^" + re.escape(f"{path}: invalid TOML: ")):
        P.load(path)


def test_duplicate_key_is_invalid_toml(tmp_path):
    path = write(tmp_path, "[twin]\nK_i = 1.0\nK_i = 2.0\n")
    with pytest.raises(ParameterError, match=re.escape(f"{path}: invalid TOML")):
        P.load(path)


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"# \xb0C\n[twin]\nK_i = 1.0\n")
    with pytest.raises(ParameterError,
                       match="^" + re.escape(f"{path}: not UTF-8 text (byte 2)") + "$"):
        P.load(path)


def test_directory(tmp_path):
    d = tmp_path / "exp.toml"
    d.mkdir()
    with pytest.raises(ParameterError,
                       match="^" + re.escape(f"{d}: is a directory, not an experiment file")):
        P.load(d)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ParameterError,
                       match="^" + re.escape(f"{path}: cannot read: No such file or directory")):
        P.load(path)


def test_from_dict_without_path_names_the_key_only():
    with pytest.raises(ParameterError, match=r"^\[twin\] K_i: must be ≥ 0"):
        P.from_dict({"twin": {"K_i": -1.0}})


def test_from_dict_refuses_non_table():
    with pytest.raises(ParameterError, match="must be a TOML table"):
        P.from_dict([1, 2])  # type: ignore[arg-type]


def test_validate_on_a_replaced_experiment():
    exp = P.Experiment()
    bad = replace(exp, controller=replace(exp.controller, n_min_rpm=3100.0))
    with pytest.raises(ParameterError, match=r"^x\.toml: \[controller\] n_max_rpm: "):
        P.validate(bad, path="x.toml")


def test_error_pickles_with_location():
    import pickle

    err = ParameterError("must be ≥ 0", path="a.toml", where="[twin] K_i")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is ParameterError
    assert str(back) == "a.toml: [twin] K_i: must be ≥ 0"


# --- overrides ----------------------------------------------------------------------------


class TestOverrides:
    def test_float(self):
        exp = P.with_overrides(P.Experiment(), ["twin.K_i=800", "twin.K_p = 0.2"])
        assert exp.twin.K_i == 800.0 and isinstance(exp.twin.K_i, float)
        assert exp.twin.K_p == 0.2
        assert exp.twin.tau_d_s == 0.05  # untouched

    def test_bare_word_string(self):
        exp = P.with_overrides(P.Experiment(), ["twin.friction=coulomb"])
        assert exp.twin.friction == "coulomb"

    def test_quoted_string_and_spaces(self):
        exp = P.with_overrides(P.Experiment(),
                               ['experiment.notes="a = b"', "experiment.joint_type=lap joint"])
        assert exp.experiment.notes == "a = b"
        assert exp.experiment.joint_type == "lap joint"

    def test_bool_and_table(self):
        exp = P.with_overrides(P.Experiment(), [
            "controller.enabled=true", "twin.idle_torque_table=[[100, 1.0], [200, 2.5]]"])
        assert exp.controller.enabled is True
        assert exp.twin.idle_torque_table == ((100.0, 1.0), (200.0, 2.5))

    def test_alloy_change_re_resolves_material(self):
        exp = P.with_overrides(P.Experiment(), ["experiment.alloy=EN AW-5083-H111"])
        assert exp.experiment.alloy == "EN AW-5083-H111"
        assert exp.material == P.Material(**SPEC_5083)

    @pytest.mark.parametrize("order", [0, 1])
    def test_alloy_change_keeps_material_override(self, order):
        sets = ["experiment.alloy=EN AW-5083-H111", "material.mu=0.3"]
        if order:
            sets.reverse()
        with pytest.warns(FswlogWarning, match="material.mu has practically no effect"):
            exp = P.with_overrides(P.Experiment(), sets)
        assert exp.material == P.Material(**{**SPEC_5083, "mu": 0.3})

    def test_material_override_kept(self):
        with pytest.warns(FswlogWarning, match="material.mu has practically no effect"):
            exp = P.with_overrides(P.Experiment(), ["material.mu=0.25"])
        assert exp.material == P.Material(**{**SPEC_6082, "mu": 0.25})
        assert exp.experiment.alloy == "EN AW-6082-T6"

    def test_material_override_of_a_loaded_file_is_kept_when_alloy_untouched(self):
        exp = P.with_overrides(P.load(FULL), ["twin.K_i=900"])
        assert exp.material.mu == 0.35
        assert exp.twin.K_i == 900.0
        assert exp.twin.friction == "coulomb"

    def test_original_unchanged(self):
        base = P.Experiment()
        P.with_overrides(base, ["twin.K_i=1"])
        assert base.twin.K_i == 1000.0

    def test_no_assignments_returns_input(self):
        base = P.Experiment()
        assert P.with_overrides(base, []) is base

    def test_plant_keys_are_free(self):
        exp = P.with_overrides(P.Experiment(), ["plant.noise_torque_nm=0.1"])
        assert exp.plant == {"noise_torque_nm": 0.1}

    def test_unknown_key(self):
        with pytest.raises(ParameterError, match=re.escape(
                "--set 'twin.K_x=1': unknown key 'K_x' in [twin]; known keys are friction")):
            P.with_overrides(P.Experiment(), ["twin.K_x=1"])

    def test_unknown_section(self):
        with pytest.raises(ParameterError,
                           match=re.escape("--set 'observer.K_i=1': unknown section 'observer'")):
            P.with_overrides(P.Experiment(), ["observer.K_i=1"])

    @pytest.mark.parametrize("text, msg", [
        ("twin.K_i", r"^--set 'twin\.K_i': expected section\.key=value$"),
        ("K_i=800", r"^--set 'K_i=800': expected section\.key=value \(e\.g\. twin\.K_i=800\)$"),
        ("", r"^--set '': expected section\.key=value$"),
    ])
    def test_malformed(self, text, msg):
        with pytest.raises(ParameterError, match=msg):
            P.with_overrides(P.Experiment(), [text])

    def test_value_is_validated(self):
        with pytest.raises(ParameterError, match=r"^--set: \[twin\] K_i: must be ≥ 0"):
            P.with_overrides(P.Experiment(), ["twin.K_i=-1"])

    def test_wrong_type(self):
        with pytest.raises(ParameterError,
                           match=r"^--set: \[controller\] enabled: expected true or false"):
            P.with_overrides(P.Experiment(), ["controller.enabled=1.5"])

    def test_alloy_change_to_unknown_alloy(self):
        with pytest.raises(ParameterError, match=r"\[experiment\] alloy: unknown alloy 'X'"):
            P.with_overrides(P.Experiment(), ["experiment.alloy=X"])

    def test_parse_assignment(self):
        assert P.parse_assignment("twin.K_i=800") == ("twin", "K_i", 800)
        assert P.parse_assignment(" twin.friction = coulomb ") == ("twin", "friction", "coulomb")
        assert P.parse_assignment("experiment.alloy=EN AW-6082-T6") == (
            "experiment", "alloy", "EN AW-6082-T6")
        assert P.parse_assignment("a.b=x=y") == ("a", "b", "x=y")


# --- serialisation ------------------------------------------------------------------------


def unknown_alloy_experiment() -> P.Experiment:
    return P.from_dict({"experiment": {"alloy": "AA2024-T3"},
                        "material": dict(SPEC_5083, k=0.5)})


ROUND_TRIP = {
    "defaults": P.Experiment,
    "full": lambda: P.load(FULL),
    "unknown_alloy": unknown_alloy_experiment,
    "awkward_floats": lambda: P.from_dict({
        "twin": {"K_p": 0.1 + 0.2, "K_i": 1e-300, "tau_d_s": 5e-324},
        "experiment": {"axial_force_n": 1.7976931348623157e308, "notes": 'a "quoted"\n\tline'},
    }),
}


@pytest.mark.parametrize("make", ROUND_TRIP.values(), ids=ROUND_TRIP.keys())
def test_to_toml_load_round_trip(tmp_path, make):
    exp = make()
    path = write(tmp_path, P.to_toml(exp, header="written by a test\n\nsecond line"))
    assert P.load(path) == exp


@pytest.mark.parametrize("make", ROUND_TRIP.values(), ids=ROUND_TRIP.keys())
def test_metadata_round_trip(make):
    exp = make()
    md = P.to_metadata(exp)
    assert all(isinstance(v, str) for rec in md.values() for v in rec.values())
    assert all(isinstance(k, str) for rec in md.values() for k in rec)
    assert P.from_metadata(md) == exp


def test_to_toml_header_is_commented():
    text = P.to_toml(P.Experiment(), header="line one\n\nline three")
    assert text.startswith("# line one\n#\n# line three\n\n[experiment]\n")


def test_to_toml_is_self_contained():
    text = P.to_toml(P.Experiment())
    assert "[material]\nmu = 0.4\nj = 2.0\nA_mpa = 285.0\n" in text
    assert "K_i = 1000.0\n" in text
    assert "T_init_c" not in text  # None is left out
    assert "idle_torque_table = [[100.0, 1.4278], [200.0, 1.3145]," in text


def test_to_metadata_values_are_toml_literals():
    md = P.to_metadata(P.Experiment())
    assert set(md) == {"experiment", "tool", "material", "twin", "controller"}
    assert md["twin"]["K_i"] == "1000.0"
    assert md["twin"]["friction"] == '"seed"'
    assert md["experiment"]["alloy"] == '"EN AW-6082-T6"'
    assert md["controller"]["enabled"] == "false"
    assert md["twin"]["idle_torque_table"].startswith("[[100.0, 1.4278], [200.0, 1.3145]")
    assert "T_init_c" not in md["twin"]


def test_metadata_with_plant_and_foreign_records():
    exp = P.load(FULL)
    md = P.to_metadata(exp)
    assert md["plant"] == {"noise_torque_nm": "0.05", "seed": "7"}
    md["fswlog.provenance"] = {"tool": "x"}  # not a section: ignored
    assert P.from_metadata(md) == exp


def test_from_metadata_bad_literal():
    md = P.to_metadata(P.Experiment())
    md["twin"]["K_i"] = "1000 K"
    with pytest.raises(ParameterError,
                       match=r"^run\.mcap: \[twin\] K_i: metadata value '1000 K' is not a TOML"):
        P.from_metadata(md, path="run.mcap")


def test_from_metadata_validates():
    md = P.to_metadata(P.Experiment())
    md["twin"]["K_i"] = "-3.0"
    with pytest.raises(ParameterError, match=r"^run\.mcap: \[twin\] K_i: must be ≥ 0"):
        P.from_metadata(md, path="run.mcap")


def test_flat():
    f = P.flat(P.Experiment())
    assert f["twin.K_i"] == 1000.0
    assert f["twin.K_p"] == 0.15
    assert f["experiment.alloy"] == "EN AW-6082-T6"
    assert f["material.T_m_c"] == 588.0
    assert f["controller.n_max_rpm"] == 3000.0
    assert f["tool.alpha_p_deg"] == 11.0
    assert "twin.T_init_c" not in f
    assert "experiment.id" not in f
    assert len(f["twin.idle_torque_table"]) == 35
    # the spec §9 extensions are written only when set: none by default
    expected = {f"{s}.{k}" for s, kinds in P._TYPES.items() for k in kinds
                if s != "calibration" and f"{s}.{k}" != "twin.substeps"}
    assert set(f) == expected - {"twin.T_init_c", "experiment.id", "experiment.joint_type",
                                 "experiment.welding_speed_mm_min", "experiment.axial_force_n",
                                 "experiment.sample_period_s", "experiment.weld_start_s",
                                 "experiment.weld_end_s", "experiment.notes",
                                 "controller.t_on_s", "controller.t_off_s",
                                 "controller.T_set_c"}


def test_flat_names_are_valid_set_names():
    exp = P.load(FULL)
    sets = [f"{k}={P.toml_literal(v)}" for k, v in P.flat(exp).items()]
    assert P.with_overrides(P.Experiment(), sets) == exp


# a notes text with any printable or control character survives both round trips
@settings(max_examples=60, deadline=None)
@given(notes=st.text(max_size=20), k_i=st.floats(min_value=0, max_value=1e12))
@example(notes="delete \x7f char", k_i=1.0)  # U+007F: JSON leaves it bare, TOML forbids it
def test_round_trip_property(notes, k_i):
    import tomllib

    exp = P.from_dict({"experiment": {"notes": notes}, "twin": {"K_i": k_i}})
    assert P.from_dict(tomllib.loads(P.to_toml(exp))) == exp
    assert P.from_metadata(P.to_metadata(exp)) == exp
    assert math.isfinite(exp.twin.K_i)


# --- plausibility and no-effect warnings (issue #12) ---------------------------------------

@pytest.mark.parametrize("toml, where, text", [
    ("[experiment]\naxial_force_n = 8.3\n", "[experiment] axial_force_n",
     "8.3 N is below 100 N: looks like kN (write 8.3 kN as 8300)"),
    ("[experiment]\nwelding_speed_mm_min = 0.1\n", "[experiment] welding_speed_mm_min",
     "looks like m/min or mm/s"),
    ("[experiment]\nsample_period_s = 1.5\n", "[experiment] sample_period_s",
     "looks like milliseconds"),
    ("[tool]\nr_s_mm = 0.01\nr_p_mm = 0.002\nl_p_mm = 0.0\n", "[tool] r_s_mm",
     "looks like metres or centimetres"),
    ("[controller]\nT_set_c = 600.0\n", "[controller] T_set_c",
     "at or above the melting temperature"),
])
def test_an_implausible_experiment_file_is_a_warning_naming_file_and_key(tmp_path, toml,
                                                                        where, text):

    f = tmp_path / "e.toml"
    f.write_text(toml)
    with pytest.warns(FswlogWarning) as got:
        P.load(f)
    msgs = [str(w.message) for w in got]
    assert any(m.startswith(f"{f}: {where}: ") and text in m for m in msgs), msgs


def test_a_plausible_experiment_file_warns_nothing(tmp_path):
    import warnings

    f = tmp_path / "e.toml"
    f.write_text("[experiment]\naxial_force_n = 8300.0\nwelding_speed_mm_min = 100.0\n"
                 "sample_period_s = 0.001\n[controller]\nT_set_c = 530.0\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P.load(f)
        P.load(FULL)


def test_set_warns_only_about_the_keys_it_sets():

    with pytest.warns(FswlogWarning, match=r"--set: \[experiment\] axial_force_n: 8.3 N"):
        exp = P.with_overrides(P.Experiment(), ["experiment.axial_force_n=8.3"])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P.with_overrides(exp, ["twin.K_i=800"])  # the 8.3 is not this call's


def test_mu_under_seed_friction_warns_and_indeed_changes_nothing():
    import warnings

    import numpy as np

    from fswlog.model import torque

    with pytest.warns(FswlogWarning, match="material.mu has practically no effect under "
                                           r'\[twin\] friction = "seed"'):
        exp = P.with_overrides(P.Experiment(), ["material.mu=0.45"])
    base = P.Experiment()
    assert exp.material.mu == 0.45
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # under coulomb μ matters: no warning
        coul = P.with_overrides(base, ["twin.friction=coulomb", "material.mu=0.45"])
    T = np.linspace(20.0, 560.0, 200)

    def M_p(e):
        return [torque.process_torque_nm(float(t), 800.0, 8300.0, e.material, e.tool,
                                         e.twin.friction) for t in T]

    assert M_p(exp) == M_p(base)  # bit for bit: full sticking
    assert M_p(coul) != M_p(P.with_overrides(base, ["twin.friction=coulomb"]))


# --- spec §9 extensions: twin.substeps and [calibration] ---------------------------------


def test_substeps_accepts_integers_and_auto():
    assert P.Experiment().twin.substeps == "auto"
    assert P.with_overrides(P.Experiment(), ["twin.substeps=8"]).twin.substeps == 8
    for bad in ("0", "2.5", '"fast"', "true"):
        with pytest.raises(ParameterError, match=r"\[twin\] substeps"):
            P.with_overrides(P.Experiment(), [f"twin.substeps={bad}"])


def test_extensions_are_written_only_when_set():
    assert "substeps" not in P.to_metadata(P.Experiment())["twin"]
    assert "calibration" not in P.to_metadata(P.Experiment())
    exp = P.with_overrides(P.Experiment(), ["twin.substeps=3", 'calibration.model="constant"',
                                            "calibration.coefficients_nm=[[2.5]]"])
    meta = P.to_metadata(exp)
    assert meta["twin"]["substeps"] == "3"
    assert P.from_metadata(meta) == exp


def test_calibration_rows_must_fit_the_model():
    with pytest.raises(ParameterError, match=r"\[calibration\] coefficients_nm"):
        P.with_overrides(P.Experiment(), ['calibration.model="linear"',
                                          "calibration.coefficients_nm=[[1.0]]"])
    with pytest.raises(ParameterError, match=r"\[calibration\] model"):
        P.with_overrides(P.Experiment(), ['calibration.model="cubic"'])


def test_calibration_assignments_record_the_source(tmp_path):
    cal = tmp_path / "cal.toml"
    cal.write_text('[calibration]\nmodel = "constant"\ncoefficients_nm = [[3.0]]\n'
                   "[twin]\ninertia_kg_m2 = 0.03\n")
    sets = P.calibration_assignments(cal)
    exp = P.with_overrides(P.Experiment(), sets)
    assert exp.calibration.coefficients_nm == ((3.0,),)
    assert exp.twin.inertia_kg_m2 == 0.03
    assert exp.calibration.source.startswith("cal.toml sha256:")
    bad = tmp_path / "bad.toml"
    bad.write_text("[calibration]\nmodel = 3\n")
    with pytest.raises(ParameterError, match="bad.toml"):
        P.calibration_assignments(bad)
