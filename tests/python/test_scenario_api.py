"""flexarm.Scenario editing and pickling: replace(), to_dict(), to_toml(), ==, and
pickle of Scenario and Model (docs/python-scenario-section.md)."""

import math
import pickle
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexarm
from conftest import paper_toml

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
CHOI = ROOT / "examples" / "choi1998.toml"
FREE = ROOT / "examples" / "free-vibration.toml"


def bits(a: np.ndarray) -> np.ndarray:
    """The f64 bits of an array (tells -0.0 from 0.0, NaN from NaN)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same_log(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray) and a[k].dtype == np.float64:
            np.testing.assert_array_equal(bits(a[k]), bits(b[k]), err_msg=k)
        else:
            assert list(a[k]) == list(b[k]), k


@pytest.fixture(scope="module")
def choi() -> flexarm.Scenario:
    return flexarm.Scenario.load(CHOI)


# --- replace: valid edits --------------------------------------------------------


def test_replace_returns_a_new_scenario_and_leaves_the_original(choi):
    text, before = choi.text, choi.to_dict()
    new = choi.replace({"surface.radius": 0.6, "controller.kind": "hamiltonian-literal"})
    assert isinstance(new, flexarm.Scenario) and new is not choi
    assert choi.text == text and choi.to_dict() == before
    d = new.to_dict()
    assert d["surface"]["radius"] == 0.6
    assert d["controller"]["kind"] == "hamiltonian-literal"
    # Nothing else changed.
    before["surface"]["radius"] = 0.6
    before["controller"]["kind"] = "hamiltonian-literal"
    assert d == before
    assert new != choi
    # The path stays; the text is the edited scenario's.
    assert new.path == choi.path
    assert flexarm.Scenario.from_toml(new.text) == new
    assert "0.6" in new.text and new.text != text


def test_replace_with_no_edits_is_an_equal_scenario(choi):
    same = choi.replace({})
    assert same == choi and same.text == choi.text and same.path == choi.path


def test_replace_accepts_an_int_for_a_float_key():
    sc = flexarm.Scenario.load(FREE)
    new = sc.replace({"surface.radius": 1, "sim.duration": 2})
    d = new.to_dict()
    assert d["surface"]["radius"] == 1.0 and isinstance(d["surface"]["radius"], float)
    assert d["sim"]["duration"] == 2.0 and isinstance(d["sim"]["duration"], float)
    # An int key stays an int; a float for it is refused, as in a file.
    new = sc.replace({"arm.link2.modes": 3, "initial.q": [0, 0, 0], "initial.q_dot": (0.0, 0.0, 0.0)})
    assert new.modes == 3 and new.to_dict()["initial"]["q"] == [0.0, 0.0, 0.0]
    with pytest.raises(flexarm.ScenarioError, match=r"key `arm.link2.modes`: must be an integer in 1..=20, "
                       r"found the number 2.0"):
        sc.replace({"arm.link2.modes": 2.0})


def test_replace_accepts_numpy_values(choi):
    new = choi.replace({
        "controller.ki": np.arange(4),                      # int array -> floats
        "controller.kp": np.array([1.0, 2.0, 3.0, 4.0])[::1],
        "controller.lambda_desired": np.array([[2.0, 0.5]])[0],
        "surface.radius": np.float32(0.625),
        "sim.duration": np.int64(3),
        "controller.rate_hz": np.float64(500.0),
    })
    c = new.to_dict()["controller"]
    assert c["ki"] == [0.0, 1.0, 2.0, 3.0]
    assert c["kp"] == [1.0, 2.0, 3.0, 4.0]
    assert c["lambda_desired"] == [2.0, 0.5]
    assert c["rate_hz"] == 500.0
    assert new.to_dict()["surface"]["radius"] == 0.625
    assert new.to_dict()["sim"]["duration"] == 3.0
    # A strided view.
    new = choi.replace({"controller.ki": np.arange(8.0)[::2]})
    assert new.to_dict()["controller"]["ki"] == [0.0, 2.0, 4.0, 6.0]


def test_replace_a_whole_table_with_a_dict(choi):
    new = choi.replace({"controller.theta1_desired": {"offset": 0.0, "rate": 0.2}})
    assert new.to_dict()["controller"]["theta1_desired"] == {"offset": 0.0, "rate": 0.2}
    # The dict replaces the table: keys left out take their defaults (offset 0,
    # rate 0.5), they are not merged with the old table.
    new = new.replace({"controller.theta1_desired": {"offset": 0.1}})
    assert new.to_dict()["controller"]["theta1_desired"] == {"offset": 0.1, "rate": 0.5}
    # A table the file does not write.
    free = flexarm.Scenario.load(FREE)
    assert "[contact]" not in free.text
    new = free.replace({"contact": {"model": "compliant", "stiffness": 2.0e5}})
    assert new.to_dict()["contact"] == {"model": "compliant", "stiffness": 2.0e5, "damping": 100.0,
                                        "restitution": 0.0, "friction_speed": 1.0e-3}


def test_edits_apply_in_order(choi):
    new = choi.replace({"controller.theta1_desired": {"rate": 0.3}, "controller.theta1_desired.offset": 0.2})
    assert new.to_dict()["controller"]["theta1_desired"] == {"offset": 0.2, "rate": 0.3}


# --- replace: errors -------------------------------------------------------------


def file_error(sc: flexarm.Scenario, old: str, new: str) -> str:
    """The error the same edit gives when written in the file's text."""
    text = sc.text.replace(old, new, 1)
    assert text != sc.text
    with pytest.raises(flexarm.ScenarioError) as e:
        flexarm.Scenario.from_toml(text)
    return str(e.value)


def after_location(msg: str) -> str:
    """`key ...: message`, without the `file:line:col: ` before it."""
    return msg[msg.index("key `"):]


def test_a_bad_value_is_named_with_the_file_wording(choi):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({"surface.radius": -1})
    msg = str(e.value)
    assert msg == (f"{choi.path} (replaced: surface.radius): key `surface.radius`: "
                   "must be a finite number > 0, found -1")
    # A ValueError, as the file's errors.
    assert isinstance(e.value, ValueError)
    # The same words as the file path gives, which also has a line and column.
    in_file = file_error(choi, "radius = 0.5", "radius = -1")
    assert re.match(r"<scenario>:\d+:\d+: key `surface.radius`", in_file), in_file
    assert after_location(msg) == after_location(in_file)


def test_errors_carry_no_line_or_column_of_the_generated_text(choi):
    # Both the edited key's and another key's error caused by the edit.
    for edits in [{"surface.radius": -1}, {"controller.rate_hz": 10.0, "sim.dt": 0.5},
                  {"surface.radius": 1.2}]:
        with pytest.raises(flexarm.ScenarioError) as e:
            choi.replace(edits)
        prefix = f"{choi.path} (replaced: {', '.join(edits)}): key `"
        assert str(e.value).startswith(prefix), str(e.value)


def test_from_toml_scenarios_are_named_scenario():
    sc = flexarm.Scenario.from_toml(paper_toml())
    with pytest.raises(flexarm.ScenarioError, match=r"^<scenario> \(replaced: sim.dt\): key `sim.dt`: must be in"):
        sc.replace({"sim.dt": 0.0})


@pytest.mark.parametrize(("key", "named", "valid"), [
    ("surface.radus", "surface.radus", "unknown key `radus`: did you mean `radius`? The valid keys here are `shape`, `radius`, `center`, `point`, `normal`, `side`"),
    ("arm.link9.mass", "arm.link9", "unknown key `link9`: did you mean `link1`? The valid keys here are `link1`, `link2`, `gravity`"),
    ("controller.kindd", "controller.kindd", "unknown key `kindd`: did you mean `kind`? The valid keys here are `kind`,"),
    ("colour", "colour", "unknown key `colour`: the valid keys here are `name`, `arm`,"),
])
def test_an_unknown_key_is_refused_naming_it_and_the_valid_keys(choi, key, named, valid):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({key: 1.0})
    msg = str(e.value)
    assert msg.startswith(f"{choi.path} (replaced: {key}): key `{named}`: {valid}"), msg


def test_an_unknown_key_gets_the_file_wording(choi):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({"surface.radus": 0.6})
    assert after_location(str(e.value)) == after_location(
        file_error(choi, "radius = 0.5", "radus = 0.6"))


@pytest.mark.parametrize(("key", "value", "message"), [
    ("surface.radius", "big", "must be a number (like 0.5 or 2), found the text \"big\""),
    ("surface.radius", True, "must be a number (like 0.5 or 2), found true"),
    ("surface.radius", [0.5], "must be a number (like 0.5 or 2), found an array"),
    ("surface.shape", 3, "must be text in quotes (like \"circle\"), found the number 3"),
    ("controller.kind", "pid", "must be one of \"none\", \"hamiltonian\", \"hamiltonian-literal\", \"external\", \"hybrid\", \"composite\", \"impedance\", \"force-pi\", \"pd\", \"servo\", \"state-space\", found \"pid\""),
    ("controller.ki", [1.0, 2.0], "must have 4 values (one gain per constraint function), found 2"),
    ("controller.ki", np.zeros((2, 2)), "must be a number (like 0.5 or 2), found an array"),
    ("contact.restitution", 1.5, "must be in 0..=1, found 1.5"),
    ("arm.link2.modes", 30, "must be an integer in 1..=20, found 30"),
    ("sim", [0.001], "must be a table ([sim] or { ... }), found array"),
    ("controller.theta1_desired", 0.5, "must be a table ([controller.theta1_desired] or { ... }), found float"),
])
def test_a_wrong_type_or_range_is_refused(choi, key, value, message):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({key: value})
    assert str(e.value) == f"{choi.path} (replaced: {key}): key `{key}`: {message}"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
@pytest.mark.parametrize(("key", "wrap"), [
    ("surface.radius", None),
    ("arm.link1.mass", None),
    ("arm.link1.com", None),
    ("arm.gravity", None),
    ("contact.restitution", None),
    ("controller.theta1_desired.rate", None),
    ("sim.dt", None),
    ("sim.rtol", None),
    ("controller.ki", 4),
    ("initial.theta", 2),
    ("initial.q", 2),
])
def test_non_finite_values_are_refused_naming_the_key(choi, key, wrap, bad):
    value = bad if wrap is None else np.array([bad] + [0.0] * (wrap - 1))
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({key: value})
    msg = str(e.value)
    assert msg.startswith(f"{choi.path} (replaced: {key}): key `{key}`: "), msg
    assert ("NaN" if math.isnan(bad) else "inf") in msg


def test_a_non_finite_value_inside_a_table_is_refused(choi):
    with pytest.raises(flexarm.ScenarioError, match=r"key `controller.theta1_desired.offset`: must be a finite "
                       r"number in -1e3..=1e3 rad, found NaN"):
        choi.replace({"controller.theta1_desired": {"offset": math.nan, "rate": 0.5}})


@pytest.mark.parametrize(("key", "parent", "kind"), [
    ("name.x", "name", "a string"),
    ("surface.radius.value", "surface.radius", "a float"),
    ("controller.ki.first", "controller.ki", "an array"),
    ("arm.link2.modes.x.y", "arm.link2.modes", "an integer"),
])
def test_a_key_inside_a_value_that_is_not_a_table_is_refused(choi, key, parent, kind):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({key: 1.0})
    assert str(e.value) == (f"{choi.path} (replaced: {key}): key `{key}`: `{parent}` holds {kind}, not a table, "
                            f"so no key can be set inside it; replace `{parent}` itself")


@pytest.mark.parametrize("key", ["", "surface..radius", ".radius", "surface."])
def test_a_malformed_key_is_refused(choi, key):
    with pytest.raises(flexarm.ScenarioError, match="is not a dotted key"):
        choi.replace({key: 1.0})


@pytest.mark.parametrize(("value", "what"), [
    (None, "NoneType"),
    (1 + 2j, "complex"),
    (object(), "object"),
    ({1: 2.0}, "a table's keys must be str, found int"),
    (2**70, "does not fit in 64 bits"),
    (np.array([1 + 1j]), "complex"),
])
def test_a_value_with_no_toml_form_is_a_scenario_error(choi, value, what):
    with pytest.raises(flexarm.ScenarioError) as e:
        choi.replace({"surface.radius": value})
    msg = str(e.value)
    assert msg.startswith(f"{choi.path} (replaced: surface.radius): key `surface.radius`: "), msg
    assert what in msg


def test_a_self_containing_list_is_refused_not_overflowing(choi):
    loop: list = []
    loop.append(loop)
    with pytest.raises(flexarm.ScenarioError, match="nested more than 32 deep"):
        choi.replace({"controller.ki": loop})


def test_edits_that_are_not_a_mapping_with_str_keys_are_a_type_error(choi):
    with pytest.raises(TypeError, match="edits must be a mapping"):
        choi.replace([("surface.radius", 0.6)])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="keys of edits must be str"):
        choi.replace({1: 0.6})  # type: ignore[dict-item]


def test_a_failed_replace_leaves_the_original(choi):
    text, d = choi.text, choi.to_dict()
    for edits in [{"surface.radius": -1}, {"name.x": 1}, {"surface.radius": None}]:
        with pytest.raises(flexarm.ScenarioError):
            choi.replace(edits)
    assert choi.text == text and choi.to_dict() == d


def test_later_errors_of_an_edited_scenario_are_named_as_edited():
    # An angle file that does not exist passes validation and is refused by the
    # simulator (which reads it): named after the edit, not at a line of the
    # generated text.
    servo = {"controller.kind": "servo",
             "controller.servo": {"reference": "missing.csv", "stiffness": [1.0, 1.0], "damping": [0.1, 0.1]}}
    sc = flexarm.Scenario.load(FREE).replace(servo)
    with pytest.raises(flexarm.ScenarioError) as e:
        flexarm.Simulator(sc)
    prefix = f"{sc.path} (replaced: controller.kind, controller.servo): key `controller.servo.reference`: "
    assert str(e.value).startswith(prefix), str(e.value)
    # Chained edits list every key edited since the file was read.
    sc2 = sc.replace({"sim.duration": 0.5})
    with pytest.raises(flexarm.ScenarioError, match=re.escape("(replaced: controller.kind, controller.servo, sim.duration)")):
        flexarm.Simulator(sc2)
    # A law that needs a surface is refused at the edit itself, named after it.
    with pytest.raises(flexarm.ScenarioError) as e:
        flexarm.Scenario.load(FREE).replace({"controller.kind": "hamiltonian"})
    assert str(e.value).startswith(f"{sc.path} (replaced: controller.kind): key `controller.kind`: "), str(e.value)


# --- to_dict, to_toml --------------------------------------------------------------


def documented_keys() -> set[str]:
    """Dotted keys of the tables of docs/scenario.md."""
    keys = set()
    section = None
    for line in (ROOT / "docs" / "scenario.md").read_text().splitlines():
        if line.startswith("## "):
            m = re.match(r"## `\[([\w.]+)\]`", line)
            section = m.group(1) if m else ("" if line == "## Top level" else None)
        elif line.startswith("### "):
            # A subsection (e.g. the torque files' columns) holds no keys of the table.
            section = None
        elif section is not None and (m := re.match(r"\| `([\w.]+)` \|", line)):
            keys.add(f"{section}.{m.group(1)}" if section else m.group(1))
    return keys


def flatten(d: dict, prefix: str = "") -> dict:
    """Dotted key -> value, tables included."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out[key] = v
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
    return out


def test_to_dict_has_every_documented_key(choi):
    keys = documented_keys()
    assert len(keys) > 40 and "controller.theta1_desired.rate" in keys and "name" in keys
    flat = flatten(choi.to_dict())
    tables = {k for k, v in flat.items() if isinstance(v, dict)}
    subtables = {"controller.theta1_desired", "controller.arc_length_desired", "controller.hybrid", "controller.impedance", "controller.force_pi",
                 "controller.pd"}
    assert tables == {"arm", "arm.link1", "arm.link2", "surface", "contact", "controller", "initial", "sim"} | subtables
    # Keys without a default are absent from the dict until written.
    optional = {"surface.point", "surface.normal", "contact.friction_static", "contact.friction_kinetic",
                "controller.arc_length_desired.offset", "sim.max_step"}
    # Written only when set, so that a scenario without it (and the scenario every
    # log carries) reads as before the key; its default, 0.1, is documented.
    optional |= {"sim.deflection_warn"}
    # The composite law's table, likewise written only when not its defaults.
    optional |= {"controller.composite.fast_gain"}
    # The optional [sensors] table (absent: ideal sensors).
    optional |= {"sensors.seed"}
    # A flexible link 1's keys (absent: the rigid link 1).
    optional |= {f"arm.link1.{k}" for k in ["modes", "density", "area", "area_moment", "youngs_modulus",
                                             "boundary", "damping_ratio", "gauge_position", "axial_shortening"]}
    assert set(flat) - tables == keys - subtables - optional


def test_to_dict_fills_in_the_defaults(make_scenario):
    # The paper's arm alone, and without com.
    sc = flexarm.Scenario.from_toml(paper_toml().replace("com = 0.25\n", ""))
    d = sc.to_dict()
    assert d["name"] == "paper-arm"
    assert d["arm"]["link1"] == {"mass": 10.0, "length": 0.5, "inertia": 1.6, "com": 0.25, "tip_inertia": 0.0}
    assert d["arm"]["gravity"] == 0.0
    assert d["arm"]["link2"]["modes"] == 2 and type(d["arm"]["link2"]["modes"]) is int
    assert d["arm"]["link2"]["damping_ratio"] == 0.0 and d["arm"]["link2"]["hub_mass"] == 0.0
    assert d["surface"] == {"shape": "none", "radius": 0.5, "center": [0.0, 0.0], "side": "outside"}
    assert d["contact"] == {"model": "rigid", "stiffness": 1.0e5, "damping": 100.0, "restitution": 0.0,
                            "friction_speed": 1.0e-3}
    assert d["controller"] == {
        # lambda_desired, the Hamiltonian laws' optional override of force_desired,
        # is absent unless written.
        "kind": "none", "rate_hz": 1000.0, "ki": [5.0] * 4, "kp": [5.0] * 4,
        "lambda_form": "joint", "theta1_desired": {"offset": 0.0, "rate": 0.5},
        "arc_length_desired": {"rate": 0.1}, "elbow": "auto",
        "approach_margin": 0.01, "force_integral_gain": 1.0, "joint2_damping": 0.1, "velocity_filter_hz": 50.0,
        "force_desired": 1.0, "surface_error": 0.0,
        "hybrid": {"position_gain": 5.0, "velocity_gain": 5.0, "force_gain": 0.0, "force_integral_gain": 2.0,
                   "normal_damping": 0.5, "modal_damping_gain": 0.0, "force_ramp_time": 0.5},
        "impedance": {"tangential_stiffness": 45.0, "normal_stiffness": 20.0, "damping": 5.0, "compensate_beam": True},
        "force_pi": {"force_gain": 0.0, "force_integral_gain": 2.0, "normal_damping": 0.5,
                     "tangential_stiffness": 11.5, "tangential_damping": 11.5},
        "pd": {"stiffness": [11.5, 1.0], "damping": [11.5, 0.1], "press": True},
    }
    assert d["initial"] == {"theta": [0.0, 0.0], "theta_dot": [0.0, 0.0], "q": [0.0, 0.0], "q_dot": [0.0, 0.0]}
    # sim.dt and sim.max_step are absent unless set (their defaults depend on the
    # integrator and the controller: docs/scenario.md).
    assert d["sim"] == {"duration": 15.0, "integrator": "rk45", "rtol": 1e-8, "atol": 1e-10,
                        "log_rate_hz": 500.0}
    # Modal defaults follow the mode count.
    assert make_scenario(modes=5).to_dict()["initial"]["q_dot"] == [0.0] * 5


def test_to_dict_holds_plain_python_values(choi):
    def check(v):
        if isinstance(v, dict):
            assert all(type(k) is str for k in v)
            for x in v.values():
                check(x)
        elif isinstance(v, list):
            for x in v:
                check(x)
        else:
            assert type(v) in (float, int, str, bool), (v, type(v))

    d = choi.to_dict()
    assert type(d) is dict
    check(d)
    # A copy: changing it changes nothing.
    d["surface"]["radius"] = 9.0
    assert choi.to_dict()["surface"]["radius"] == 0.5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_to_toml_round_trips_every_example(path):
    sc = flexarm.Scenario.load(path)
    text = sc.to_toml()
    back = flexarm.Scenario.from_toml(text)
    assert back == sc
    assert back.to_dict() == sc.to_dict()
    assert back.to_toml() == text
    # Float for float: the models agree in every bit.
    m, mb = flexarm.Model(sc), flexarm.Model(back)
    np.testing.assert_array_equal(bits(mb.natural_frequencies()), bits(m.natural_frequencies()))
    a = [0.3, -0.7] + [1e-3] * sc.modes
    np.testing.assert_array_equal(bits(mb.mass_matrix(a)), bits(m.mass_matrix(a)))
    # Every section written out.
    for table in ["[arm.link1]", "[arm.link2]", "[surface]", "[contact]", "[controller]",
                  "[controller.theta1_desired]", "[initial]", "[sim]"]:
        assert table in text


def test_to_toml_writes_omitted_keys_with_the_values_used():
    sc = flexarm.Scenario.from_toml(paper_toml().replace("com = 0.25\n", ""))
    text = sc.to_toml()
    assert "com = 0.25" in text and "theta = [0.0, 0.0]" in text and "q_dot = [0.0, 0.0]" in text
    assert flexarm.Scenario.from_toml(text) == sc


# --- equality ----------------------------------------------------------------------


def test_equality_is_the_experiment_not_the_path_or_text(choi):
    from_text = flexarm.Scenario.from_toml(choi.text)
    assert from_text.path is None and from_text == choi
    # com omitted is com = length / 2.
    assert flexarm.Scenario.from_toml(paper_toml().replace("com = 0.25\n", "")) == \
        flexarm.Scenario.from_toml(paper_toml())
    # An edit back to the old value is the same experiment again.
    assert choi.replace({"sim.duration": 1.0}).replace({"sim.duration": 15.0}) == choi
    assert choi.replace({"sim.duration": 14.0}) != choi
    assert (choi == "choi1998") is False and choi != 3


def test_scenarios_are_unhashable(choi):
    assert flexarm.Scenario.__hash__ is None
    with pytest.raises(TypeError, match="unhashable"):
        hash(choi)


# --- pickle ------------------------------------------------------------------------


def kinds(choi: flexarm.Scenario) -> dict[str, flexarm.Scenario]:
    return {
        "load": choi,
        "from_toml": flexarm.Scenario.from_toml(paper_toml()),
        "replace": choi.replace({"surface.radius": 0.6, "sim.duration": 0.5}),
        "replace of from_toml": flexarm.Scenario.from_toml(paper_toml()).replace({"arm.link2.modes": 3}),
    }


@pytest.mark.parametrize("protocol", [2, pickle.HIGHEST_PROTOCOL])
def test_scenarios_pickle(choi, protocol):
    for kind, sc in kinds(choi).items():
        back = pickle.loads(pickle.dumps(sc, protocol=protocol))
        assert isinstance(back, flexarm.Scenario), kind
        assert back == sc, kind
        assert (back.text, back.path, back.name, back.modes) == (sc.text, sc.path, sc.name, sc.modes), kind
        assert back.to_toml() == sc.to_toml(), kind


def test_a_replaced_scenario_keeps_its_error_naming_through_pickle():
    servo = {"reference": "missing.csv", "stiffness": [1.0, 1.0], "damping": [0.1, 0.1]}
    sc = flexarm.Scenario.load(FREE).replace({"controller.kind": "servo", "controller.servo": servo})
    back = pickle.loads(pickle.dumps(sc))
    errors = []
    for s in (sc, back):
        with pytest.raises(flexarm.ScenarioError) as e:
            flexarm.Simulator(s)
        errors.append(str(e.value))
    assert errors[0] == errors[1] and "(replaced: controller.kind, controller.servo)" in errors[0]


def test_unpickling_does_not_read_the_file(tmp_path):
    path = tmp_path / "choi.toml"
    shutil.copy(CHOI, path)
    sc = flexarm.Scenario.load(path)
    data = pickle.dumps(sc)
    path.unlink()
    back = pickle.loads(data)
    assert back == sc and back.path == str(path) and back.text == CHOI.read_text()


def test_unpickling_in_another_process(choi, tmp_path):
    # The worker has its own working directory, where the relative path the
    # scenario was loaded with names nothing.
    sc = choi.replace({"sim.duration": 0.5})
    model = flexarm.Model(sc)
    script = (
        "import pickle, sys; import flexarm\n"
        "sc, model = pickle.loads(sys.stdin.buffer.read())\n"
        "assert isinstance(model, flexarm.Model)\n"
        "sys.stdout.buffer.write(pickle.dumps((sc, model.natural_frequencies(), sc.to_toml())))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], input=pickle.dumps((sc, model)), cwd=tmp_path,
                         capture_output=True, check=True).stdout
    sc2, omega, text = pickle.loads(out)
    assert sc2 == sc and text == sc.to_toml()
    np.testing.assert_array_equal(bits(omega), bits(model.natural_frequencies()))


@pytest.mark.parametrize("kind", ["load", "from_toml", "replace", "replace of from_toml"])
def test_models_pickle_bit_for_bit(choi, kind):
    sc = kinds(choi)[kind]
    m = flexarm.Model(sc)
    m2 = pickle.loads(pickle.dumps(m))
    assert isinstance(m2, flexarm.Model) and m2 is not m
    assert (m2.dof, m2.modes) == (m.dof, m.modes)
    np.testing.assert_array_equal(bits(m2.natural_frequencies()), bits(m.natural_frequencies()))
    rng = np.random.default_rng(7)
    for _ in range(5):
        a = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-1e-3, 1e-3, m.modes)])
        p = rng.uniform(-1, 1, m.dof)
        np.testing.assert_array_equal(bits(m2.mass_matrix(a)), bits(m.mass_matrix(a)))
        np.testing.assert_array_equal(bits(m2.tip_position(a)), bits(m.tip_position(a)))
        assert m2.hamiltonian(a, p) == m.hamiltonian(a, p)
    np.testing.assert_array_equal(bits(m2.stiffness_matrix()), bits(m.stiffness_matrix()))
    x = np.linspace(0.0, 0.5, 11)
    np.testing.assert_array_equal(bits(m2.mode_shape(1, x)), bits(m.mode_shape(1, x)))


def test_a_simulator_of_an_unpickled_scenario_runs_bit_for_bit(choi):
    # The paper case (controller, rigid circle), shortened.
    sc = choi.replace({"sim.duration": 0.5})
    sc2 = pickle.loads(pickle.dumps(sc))
    log = flexarm.Simulator(sc).run()
    log2 = flexarm.Simulator(sc2).run()
    assert len(log["t"]) == 251
    # The controller ran: torques, and the approach phase at least.
    assert set(log["phase"]) <= {"approach", "contact"} and np.abs(log["tau"]).max() > 0.0
    assert_same_log(log, log2)
