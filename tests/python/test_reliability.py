"""Bad input, failed and interrupted runs from Python (docs/reliability.md).

- The scenario checks raise `flexarm.ScenarioError` (a ValueError) with the same
  text as `flexarm check` prints after `error: `.
- Wrong shapes, dtypes and types given to Model methods raise ValueError,
  TypeError or IndexError, never a panic (pyo3 would raise PanicException).
- A failing simulation raises `flexarm.SimulationError` saying when, and keeps its
  log; the CLI's logs of a failed and of an interrupted run are complete MCAP files
  that the PyPI reader iterates with their summary.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexarm
from conftest import paper_toml
from test_mcap_log import flexarm_bin

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
reader = pytest.importorskip("mcap.reader")


def edited(name: str, edits: dict[str, str]) -> str:
    """The example's text, each line starting with a key of `edits` replaced."""
    lines = (EXAMPLES / name).read_text().splitlines()
    for old, new in edits.items():
        hits = [i for i, line in enumerate(lines) if line.lstrip().startswith(old)]
        assert len(hits) == 1, old
        lines[hits[0]] = new
    return "\n".join(lines) + "\n"


# --- scenario errors: the CLI's text --------------------------------------------

BAD = [
    ("choi1998.toml", {"inertia =": "inertia = = 1.6"}, None),
    ("choi1998.toml", {"mass = 10.0": 'mass = "heavy"'}, "arm.link1.mass"),
    ("choi1998.toml", {"inertia =": ""}, "arm.link1.inertia"),
    ("free-vibration.toml", {"youngs_modulus =": "youngs_modulus = nan"}, "arm.link2.youngs_modulus"),
    ("choi1998.toml", {"density =": "density = -1.0"}, "arm.link2.density"),
    ("choi1998.toml", {"q = [": "q = [0.0]"}, "initial.q"),
    ("free-vibration.toml", {"modes =": "modes = 21"}, "arm.link2.modes"),
    ("choi1998.toml", {"radius =": "radius = 1.2"}, "surface.radius"),
    ("choi1998.toml", {"radius =": "radius = 1.0"}, "surface.radius"),
    ("choi1998.toml", {"side =": 'side = "inside"', "radius =": "radius = 0.6"}, "initial.theta"),
    ("choi1998.toml", {"rtol =": "rtol = 1.0"}, "sim.rtol"),
    ("choi1998.toml", {"dt =": "dt = 0.01"}, "sim.dt"),
    ("free-vibration.toml", {"log_rate_hz =": "log_rate_hz = 0.1"}, "sim.log_rate_hz"),
]


@pytest.mark.parametrize(("base", "edits", "key"), BAD)
def test_scenario_errors_match_the_cli_text(tmp_path: Path, base: str, edits: dict[str, str], key: str | None):
    path = tmp_path / "bad.toml"
    path.write_text(edited(base, edits))
    with pytest.raises(flexarm.ScenarioError) as info:
        flexarm.Scenario.load(path)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    # FILE:LINE:COL: key `KEY`: ...
    assert message.startswith(f"{path}:")
    line, col = message[len(str(path)) + 1 :].split(":")[:2]
    assert int(line) >= 1 and int(col) >= 1, message
    if key is not None:
        assert f"key `{key}`: " in message
    # from_toml: the same text, with <scenario> for the file.
    with pytest.raises(flexarm.ScenarioError) as from_text:
        flexarm.Scenario.from_toml(path.read_text())
    assert str(from_text.value) == message.replace(str(path), "<scenario>", 1)
    # The command line prints the same line.
    done = subprocess.run([str(flexarm_bin()), "check", str(path)], capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert done.stderr == f"error: {message}\n"


def test_unreachable_surface_names_the_reach(make_scenario):
    extra = '[surface]\nshape = "circle"\nradius = 1.5\n[initial]\ntheta = [0.0, 0.0]\n'
    with pytest.raises(flexarm.ScenarioError, match=r"key `surface\.radius`: the arm cannot reach .* 1 m"):
        make_scenario(extra=extra)


# --- Model arguments: ValueError / TypeError / IndexError, never a panic ---------


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(4, dtype=complex),
        np.array(["a", "b", "c", "d"]),
        np.array([object(), None, 1, 2], dtype=object),
        [[0.0, 0.0], [0.0, 0.0]],
        [[0.0], 0.0, 0.0, 0.0],
        np.zeros((4, 1)),
        np.zeros((0,)),
        np.float64(1.0),
        {"theta": 1.0},
        [1e400, 0.0, 0.0, 0.0],
        [True, 0, 0, 0.0] * 2,
    ],
    ids=lambda v: type(v).__name__ + str(getattr(v, "dtype", "")),
)
def test_bad_state_arguments_raise_value_or_type_errors(model, bad):
    calls = [
        model.mass_matrix,
        model.tip_position,
        lambda a: model.hamiltonian(a, np.zeros(4)),
        lambda p: model.hamiltonian(np.zeros(4), p),
    ]
    for call in calls:
        with pytest.raises((ValueError, TypeError)):
            call(bad)


@pytest.mark.parametrize(
    ("j", "error"),
    [(2**70, IndexError), (-(2**70), IndexError), (np.int64(5), IndexError), (1.0, TypeError), ("0", TypeError), (None, TypeError)],
)
def test_mode_index_of_any_type(model, j, error):
    with pytest.raises(error, match=r"\bj\b"):
        model.mode_shape(j, 0.1)


def test_mode_index_accepts_numpy_integers(model):
    assert model.mode_shape(np.int32(1), 0.25) == model.mode_shape(1, 0.25)


@pytest.mark.parametrize(
    "x", [np.array(["0.1"]), np.zeros(3, dtype=complex), np.complex128(0.1), [[0.1], [0.1, 0.2]], object()]
)
def test_mode_shape_positions_of_the_wrong_dtype(model, x):
    with pytest.raises((ValueError, TypeError)):
        model.mode_shape(0, x)


def test_modes_and_dof_in_messages(make_scenario):
    m = flexarm.Model(make_scenario(modes=3))
    with pytest.raises(ValueError, match=r"length 5 \(theta1, theta2, q1\.\.q3\)"):
        m.mass_matrix([0.0] * 4)


# --- failed runs -------------------------------------------------------------------


def stiff_beam() -> flexarm.Scenario:
    """Free vibration with Young's modulus 1e30 times the paper's: the adaptive step
    would have to fall below h_min = 1e-14 s."""
    return flexarm.Scenario.from_toml(edited("free-vibration.toml", {"youngs_modulus =": "youngs_modulus = 7.0e40"}))


def test_a_failed_run_raises_simulation_error_and_keeps_its_log():
    sim = flexarm.Simulator(stiff_beam())
    with pytest.raises(flexarm.SimulationError, match=r"fell below the minimum 1e-14 s at t = 0 s"):
        sim.run()
    assert isinstance(flexarm.SimulationError("x"), RuntimeError)
    log = sim.log()
    assert len(log["t"]) == 1 and log["t"][0] == 0.0
    assert np.all(np.isfinite(log["energy"]))


def test_a_failure_mid_run_says_when():
    # The tip deflection passes the link length at t = 0.011 s (Error::Diverged).
    text = edited("free-vibration.toml", {"integrator =": 'integrator = "symplectic"', "q_dot =": "q_dot = [30.0, 0.0]"})
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(text))
    with pytest.raises(flexarm.SimulationError, match=r"at t = [0-9.]+ s") as info:
        sim.run()
    t = float(str(info.value).split("at t = ")[1].split(" ")[0])
    assert 0.0 < t < 5.0
    assert sim.t == pytest.approx(t, abs=1e-3)
    log = sim.log()
    assert log["t"][-1] <= t and len(log["t"]) > 1


def read_mcap(path: Path) -> tuple[Any, list[float]]:
    """Summary and message times (s) with the PyPI reader, which seeks to the summary."""
    with path.open("rb") as f:
        r = reader.make_reader(f)
        summary = r.get_summary()
        times = [msg.log_time * 1e-9 for _, _, msg in r.iter_messages()]
    return summary, times


def test_the_log_of_a_failed_run_reads_with_its_summary(tmp_path: Path):
    scenario = tmp_path / "fail.toml"
    scenario.write_text(
        edited("free-vibration.toml", {"integrator =": 'integrator = "symplectic"', "q_dot =": "q_dot = [30.0, 0.0]"})
    )
    out = tmp_path / "fail.mcap"
    done = subprocess.run([str(flexarm_bin()), "run", str(scenario), "-o", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode == 1, done.stderr
    assert "the simulation failed" in done.stderr and "at t = " in done.stderr
    summary, times = read_mcap(out)
    assert summary is not None and summary.statistics.message_count == len(times) > 2
    t_fail = float(done.stderr.split("at t = ")[1].split(" ")[0])
    assert 0.0 < max(times) <= t_fail


@pytest.mark.skipif(os.name != "posix", reason="signals")
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_run_leaves_a_complete_log(tmp_path: Path, sig: int, code: int):
    scenario = tmp_path / "long.toml"
    scenario.write_text(edited("free-vibration.toml", {"duration =": "duration = 1000.0", "log_rate_hz =": "log_rate_hz = 100.0"}))
    out = tmp_path / "long.mcap"
    proc = subprocess.Popen(
        [str(flexarm_bin()), "run", str(scenario), "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    partial = Path(str(out) + ".partial")
    deadline = time.monotonic() + 60
    while not partial.exists():
        assert time.monotonic() < deadline and proc.poll() is None, "the run never started its log"
        time.sleep(0.01)
    time.sleep(0.5)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert f"interrupted by {signal.Signals(sig).name} at t = " in stderr
    assert "INTERRUPTED" in stdout
    assert out.exists() and not partial.exists()
    summary, times = read_mcap(out)
    assert summary.statistics.message_count == len(times)
    assert 0.0 < max(times) < 1000.0
    assert not math.isnan(max(times))


def test_scenario_text_from_paper_still_valid():
    # The shared paper scenario of conftest passes the stricter validation.
    assert flexarm.Scenario.from_toml(paper_toml()).modes == 2


CTRL_C_CHILD = r"""
import json, os, signal, sys, threading, time
import flexarm
# The disposition this test relies on, whatever the shell left: a shell that starts
# jobs in the background (`nohup ... &`) ignores SIGINT, and Python keeps an ignored
# SIGINT ignored at startup instead of raising KeyboardInterrupt.
signal.signal(signal.SIGINT, signal.default_int_handler)
sc = flexarm.Scenario.from_toml(sys.stdin.read())
sim = flexarm.Simulator(sc)
threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.monotonic()
try:
    sim.run()
    out = {"interrupted": False}
except KeyboardInterrupt:
    out = {"interrupted": True}
out["after_signal_s"] = time.monotonic() - t0 - 0.3
out["t"] = sim.t
log = sim.log()
out["rows"] = len(log["t"])
out["last_row_t"] = float(log["t"][-1])
steps = sim.stats()["steps"]
for _ in range(10):
    sim.step()
out["t_after_steps"] = sim.t
out["steps_after"] = sim.stats()["steps"] - steps
print(json.dumps(out))
"""


@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_ctrl_c_interrupts_run_and_the_simulator_goes_on():
    # 1000 s of free vibration: about 10 s of wall time; SIGINT after 0.3 s.
    text = edited("free-vibration.toml", {"duration =": "duration = 1000.0", "log_rate_hz =": "log_rate_hz = 100.0"})
    done = subprocess.run(
        [sys.executable, "-c", CTRL_C_CHILD], input=text, capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["interrupted"], out
    # Checked every 50 ms of wall time: well within a second on a loaded machine.
    assert out["after_signal_s"] < 1.0, out
    assert 0.0 < out["t"] < 1000.0
    # The log holds the rows up to the interruption, at 100 Hz from t = 0.
    assert out["last_row_t"] <= out["t"] and out["rows"] == int(round(out["last_row_t"] * 100.0)) + 1
    # Without a law (kind = "none") a step() is one integrator step (issue 14).
    assert out["steps_after"] == 10 and out["t"] < out["t_after_steps"] <= out["t"] + 10 * 1e-3 + 1e-12
