"""The FMI 2.0 co-simulation units (`flexarm fmu`, docs/fmi.md) checked with FMPy,
an FMI client flexarm did not write: the model descriptions validate; the plant
unit driven by the paper case's recorded torques gives `flexarm run`'s trajectory
to the bit; a plant and a controller unit stepped together by a small master
reproduce the paper case's closed loop to the bit; a wrong step size and a NaN
input are refused with fmi2Error and a logged message."""

from __future__ import annotations

import csv
import functools
import math
import re
import subprocess
from pathlib import Path

import pytest

from conftest import flexarm_bin

fmpy = pytest.importorskip("fmpy", reason="FMPy is not installed (pip install -r tests/python/requirements.txt)")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "examples" / "choi1998.toml"


def flexarm(*args: str, cwd: Path) -> str:
    done = subprocess.run([str(flexarm_bin()), *args], cwd=cwd, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"flexarm {' '.join(args)}: {done.stderr}"
    return done.stderr


@functools.cache
def work() -> Path:
    """One folder for the module's FMUs and runs (built once: the paper case's
    runs take seconds), removed when the tests end."""
    import atexit
    import shutil
    import tempfile

    path = Path(tempfile.mkdtemp(prefix="flexarm-fmi-"))
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


def edited(text: str, **keys: str) -> str:
    """The scenario text with `key = value` lines of the same name replaced."""
    for key, value in keys.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    return text


@functools.cache
def fmu(part: str, scenario: Path = PAPER) -> Path:
    out = work() / f"{scenario.stem}-{part}.fmu"
    flexarm("fmu", str(scenario), "--part", part, "-o", str(out), cwd=work())
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@functools.cache
def paper_run() -> tuple[list[dict[str, str]], Path]:
    """The paper case logged at every control period (1 kHz: the units'
    communication points), its CSV rows and its recorded torques."""
    w = work()
    (w / "paper.toml").write_text(edited(PAPER.read_text(), log_rate_hz="1000.0"))
    flexarm("run", "paper.toml", "-o", "paper.mcap", "--force", "--record-torques", "torques.csv", cwd=w)
    flexarm("export", "paper.mcap", "--csv", "paper.csv", cwd=w)
    return read_csv(w / "paper.csv"), w / "torques.csv"


#: The signals both the units and the CSV export carry (in_contact: see
#: docs/fmi.md: the unit's flag is the law's, the log's also asks for a force).
SIGNALS = ["theta_1", "theta_2", "theta_dot_1", "theta_dot_2", "q_1", "q_2", "q_dot_1", "q_dot_2", "tip_x", "tip_y",
           "tip_deflection", "strain_gauge_angle", "normal_force"]


def differences(rows: list[dict[str, str]], values: dict[str, list[float]], times: list[float]) -> dict[str, float]:
    """The largest |difference| per signal where the values are not the CSV's
    bits (empty: bit for bit), after checking the times match row for row."""
    assert len(rows) == len(times), (len(rows), len(times))
    worst: dict[str, float] = {}
    for i, row in enumerate(rows):
        assert float(row["t"]) == times[i], (row["t"], times[i])
        for name in SIGNALS:
            x, y = float(row[name]), values[name][i]
            if x != y:
                worst[name] = max(worst.get(name, 0.0), abs(x - y))
    return worst


def test_both_units_validate():
    for part in ("plant", "controller"):
        assert validate_fmu(str(fmu(part))) == [], part
        md = read_model_description(str(fmu(part)))
        assert md.fmiVersion == "2.0" and md.coSimulation is not None
        assert md.coSimulation.modelIdentifier == f"flexarm_{part}"
        assert (float(md.defaultExperiment.startTime), float(md.defaultExperiment.stopTime),
                float(md.defaultExperiment.stepSize)) == (0.0, 15.0, 0.001)
        names = {v.name: v for v in md.modelVariables}
        want = "output" if part == "plant" else "input"
        for name in [*SIGNALS, "in_contact"]:
            assert names[name].causality == want, (part, name)
        assert names["tau_1"].unit == "N.m" and names["normal_force"].unit == "N"
        assert names["arm.link2.youngs_modulus"].causality == "parameter"


def test_plant_replays_the_recorded_torques_to_the_bit():
    """simulate_fmu of the plant with the paper case's recorded torques
    (`flexarm run --record-torques`) against `flexarm run` of the external law
    playing the same file (`--torques`): the same trajectory bit for bit, and
    the paper case's own."""
    rows, torques = paper_run()
    w = work()
    (w / "external.toml").write_text(edited((w / "paper.toml").read_text(), kind='"external"'))
    flexarm("run", "external.toml", "-o", "external.mcap", "--force", "--torques", str(torques), cwd=w)
    flexarm("export", "external.mcap", "--csv", "external.csv", cwd=w)
    external = read_csv(w / "external.csv")
    import numpy as np

    table = read_csv(torques)
    signals = np.array([(float(r["t"]), float(r["tau_1"]), float(r["tau_2"])) for r in table],
                       dtype=[("time", np.float64), ("tau_1", np.float64), ("tau_2", np.float64)])
    result = simulate_fmu(str(fmu("plant")), stop_time=15.0, output_interval=0.001, input=signals,
                          output=SIGNALS + ["in_contact"])
    times = [float(t) for t in result["time"]]
    values = {name: [float(x) for x in result[name]] for name in SIGNALS}
    assert differences(external, values, times) == {}
    assert differences(rows, values, times) == {}
    # The run presses on the surface: the comparison covers the contact.
    assert max(values["normal_force"]) > 0.5 and bool(result["in_contact"][-1])


def slave(path: Path, name: str, messages: list[str]) -> tuple[FMU2Slave, dict[str, int], object]:
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, inst, status, category, message: messages.append(message.decode()))
    s.instantiate(callbacks=callbacks)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    # The callbacks must outlive the instance.
    return s, {v.name: v.valueReference for v in md.modelVariables}, callbacks


def closed_loop(plant_fmu: Path, ctrl_fmu: Path, stop: float) -> tuple[list[float], dict[str, list[float]], list[list[float]]]:
    """The two units stepped together by a small master: it reads the plant,
    sets the controller, reads its torques (direct feedthrough: the law's sample
    at this point), sets them on the plant and steps both, flexarm's own sampled
    loop. The times, the plant's signals at each point and the torques."""
    messages: list[str] = []
    plant, pv, _keep1 = slave(plant_fmu, "plant", messages)
    ctrl, cv, _keep2 = slave(ctrl_fmu, "controller", messages)
    h = 0.001
    n = round(stop / h)
    values: dict[str, list[float]] = {name: [] for name in SIGNALS}
    taus, times = [], []
    for k in range(n + 1):
        t = k * h
        y = plant.getReal([pv[x] for x in SIGNALS])
        contact = plant.getBoolean([pv["in_contact"]])
        times.append(t)
        for name, x in zip(SIGNALS, y):
            values[name].append(x)
        if k == n:
            break
        ctrl.setReal([cv[x] for x in SIGNALS], y)
        ctrl.setBoolean([cv["in_contact"]], contact)
        tau = ctrl.getReal([cv["tau_1"], cv["tau_2"]])
        taus.append(tau)
        plant.setReal([pv["tau_1"], pv["tau_2"]], tau)
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    for s in (plant, ctrl):
        s.terminate()
        s.freeInstance()
    assert messages == []
    return times, values, taus


def test_a_plant_and_a_controller_unit_reproduce_the_paper_case_to_the_bit():
    rows, torques = paper_run()
    times, values, taus = closed_loop(fmu("plant"), fmu("controller"), 15.0)
    assert differences(rows, values, times) == {}
    recorded = [(float(r["tau_1"]), float(r["tau_2"])) for r in read_csv(torques)]
    assert [tuple(t) for t in taus] == recorded[: len(taus)]


def test_with_sensors_and_actuators_the_units_reproduce_the_rig_loop_to_the_bit():
    """examples/rig-loop.toml ([sensors] with noise, quantisation and filters;
    [actuator] with current limits): the plant's outputs are the measured sample
    the law reads inside flexarm, and the loop of the two units is `flexarm run`'s
    to the bit. The log's `_measured` columns at row t_k+1 hold the sample read at
    t_k (written at the period's end, before the next sample is taken)."""
    w = work()
    rig = w / "rig.toml"
    rig.write_text(edited((ROOT / "examples" / "rig-loop.toml").read_text(), log_rate_hz="1000.0", duration="2.0"))
    flexarm("run", str(rig), "-o", "rig.mcap", "--force", cwd=w)
    flexarm("export", "rig.mcap", "--csv", "rig.csv", cwd=w)
    rows = read_csv(w / "rig.csv")
    times, values, _ = closed_loop(fmu("plant", rig), fmu("controller", rig), 2.0)
    measured = ["theta_1", "theta_2", "theta_dot_1", "theta_dot_2", "strain_gauge_angle", "normal_force"]
    worst: dict[str, float] = {}
    for k in range(len(times) - 1):
        for name in measured:
            x, y = values[name][k], float(rows[k + 1][f"{name}_measured"])
            if x != y:
                worst[name] = max(worst.get(name, 0.0), abs(x - y))
    assert worst == {}
    # The sensors are not ideal: the measured angle is not the true one.
    assert any(float(r["theta_1"]) != float(r["theta_1_measured"]) for r in rows)


def test_a_wrong_step_size_is_an_error_with_a_message():
    messages: list[str] = []
    for part in ("plant", "controller"):
        s, _, _keep = slave(fmu(part), part, messages)
        with pytest.raises(FMICallException) as e:
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.002)
        assert e.value.status == 3
        assert any("must be the control period 0.001 s" in m and "0.002" in m for m in messages), messages
        # In its error state the instance refuses to go on, and fmi2Reset brings it back.
        with pytest.raises(FMICallException):
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
        s.reset()
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
        s.freeInstance()
        messages.clear()


def test_a_nan_input_is_an_error_with_a_message():
    messages: list[str] = []
    plant, pv, _keep = slave(fmu("plant"), "plant", messages)
    with pytest.raises(FMICallException) as e:
        plant.setReal([pv["tau_1"]], [math.nan])
    assert e.value.status == 3
    assert any("tau_1 must be finite" in m for m in messages), messages
    plant.freeInstance()
    messages.clear()
    ctrl, cv, _keep2 = slave(fmu("controller"), "controller", messages)
    with pytest.raises(FMICallException):
        ctrl.setReal([cv["normal_force"]], [math.inf])
    assert any("normal_force must be finite" in m for m in messages), messages
    ctrl.freeInstance()


def test_the_controllers_torques_are_those_of_the_inputs_set_at_the_point():
    """Direct feedthrough without side effects: the law is sampled from its state
    at the point for the inputs as last set, however often they are set."""
    messages: list[str] = []
    ctrl, cv, _keep = slave(fmu("controller"), "controller", messages)
    a = {"theta_1": 1.5, "theta_2": 0.0}
    b = {"theta_1": 1.4, "theta_2": 0.1}

    def torques(inputs: dict[str, float]) -> list[float]:
        ctrl.setReal([cv[k] for k in inputs], list(inputs.values()))
        return ctrl.getReal([cv["tau_1"], cv["tau_2"]])

    ta = torques(a)
    tb = torques(b)
    assert ta != tb
    assert torques(a) == ta
    ctrl.freeInstance()


def test_a_parameter_set_by_the_master_is_the_scenarios_key():
    """The plant's parameter arm.link2.youngs_modulus set through FMI gives the
    run of the scenario with that key: the recorded torques played on a stiffer
    link, against flexarm run of the same edit."""
    _, torques = paper_run()
    w = work()
    text = edited((w / "paper.toml").read_text(), kind='"external"', youngs_modulus="80.0e9", duration="1.0")
    (w / "stiff.toml").write_text(text)
    flexarm("run", "stiff.toml", "-o", "stiff.mcap", "--force", "--torques", str(torques), cwd=w)
    flexarm("export", "stiff.mcap", "--csv", "stiff.csv", cwd=w)
    import numpy as np

    table = read_csv(torques)
    signals = np.array([(float(r["t"]), float(r["tau_1"]), float(r["tau_2"])) for r in table],
                       dtype=[("time", np.float64), ("tau_1", np.float64), ("tau_2", np.float64)])
    result = simulate_fmu(str(fmu("plant")), stop_time=1.0, output_interval=0.001, input=signals, output=SIGNALS,
                          start_values={"arm.link2.youngs_modulus": 80.0e9})
    values = {name: [float(x) for x in result[name]] for name in SIGNALS}
    assert differences(read_csv(w / "stiff.csv"), values, [float(t) for t in result["time"]]) == {}
