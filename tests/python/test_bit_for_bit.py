"""The command line and the Python module simulate alike, bit for bit: `flexarm run`
of a scenario, its MCAP log read back with the PyPI `mcap` reader (`json.loads` of
each message of a `--encoding json` log), `flexarm export --csv` of it, and
`flexarm.read_log` of the log in each encoding (protobuf and JSON), against
`flexarm.Simulator(sc).run()` of the same scenario text: free vibration with each
integrator, and the paper case (controller, surface, contact) once the simulator
runs it.

Both paths are lossless: the CLI writes JSON and CSV numbers in the shortest form
that reads back to the same f64 (serde_json's ryu, Rust's `{:?}`), and Python's
`float()` / `json.loads` parse correctly rounded. So equality here is equality of
the f64 bits (compared as uint64 views, which also tells -0.0 from 0.0).
"""

import csv
import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexarm
from conftest import flexarm_bin
from test_mcap_log import ROOT

reader = pytest.importorskip("mcap.reader")

EIGHT = "[0.002, -0.0003, 1.0e-5, 3.0e-6, -2.0e-7, 1.0e-7, 5.0e-8, -1.0e-8]"
# (integrator, modes): each integrator's own code path; 8 modes with rk45 for many
# digits in many columns, 2 with the implicit one (each of its steps is a Newton
# solve with a finite-difference Jacobian: with 8 undamped modes it is the slow one).
CASES = [("rk45", 8), ("implicit", 2), ("symplectic", 2)]


def scenario_text(integrator: str, modes: int) -> str:
    """The free-vibration example for 0.2 s at rtol 1e-6, atol 1e-9 (a second or less
    with a debug build), with `integrator`; with 8 modes, all of them excited."""
    text = (ROOT / "examples" / "free-vibration.toml").read_text()
    edits = {
        "duration = ": "duration = 0.2",
        "integrator = ": f'integrator = "{integrator}"',
        "rtol = ": "rtol = 1.0e-6",
        "atol = ": "atol = 1.0e-9",
    }
    if modes == 8:
        edits.update({"modes = 2": "modes = 8", "q = [": f"q = {EIGHT}", "q_dot = [": f"q_dot = {EIGHT}"})
    lines = []
    for line in text.splitlines():
        for start, new in edits.items():
            if line.startswith(start):
                line = new
        lines.append(line)
    return "\n".join(lines) + "\n"


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.uint64)


def assert_same_bits(got, want, what: str) -> None:
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, f"{what}: shape {got.shape} vs {want.shape}"
    differ = bits(got) != bits(want)
    if differ.any():
        i = np.argwhere(differ)[0]
        pytest.fail(f"{what}: {differ.sum()} values differ, first at {tuple(i)}: {got[tuple(i)]!r} vs {want[tuple(i)]!r}")


def mcap_log(path: Path) -> dict[str, list]:
    """The /arm/state, /arm/control, /arm/energy (and /arm/contact) messages, by field, in order."""
    fields: dict[str, list] = {}
    with path.open("rb") as f:
        for _schema, channel, message in reader.make_reader(f).iter_messages(log_time_order=True):
            if channel.topic not in ("/arm/state", "/arm/control", "/arm/contact", "/arm/energy"):
                continue
            for key, value in json.loads(message.data).items():
                if key == "t" and channel.topic != "/arm/state":
                    continue  # the same instant, checked by the log times
                fields.setdefault(key, []).append(value)
    return fields


def compare(tmp_path: Path, text: str, modes: int, rows: int) -> None:
    """Runs `text` through the CLI and through Python; asserts identical logs: the
    JSON log read by the PyPI reader, its CSV, and `flexarm.read_log` of the log in
    each encoding."""
    (tmp_path / "s.toml").write_text(text)
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(text))
    py: dict[str, Any] = dict(sim.run())

    # flexarm.read_log of either encoding: the very dict of run(), to the bit.
    for encoding in ("protobuf", "json"):
        done = subprocess.run(
            [str(flexarm_bin()), "run", "s.toml", "-o", f"{encoding}.mcap", "--encoding", encoding],
            cwd=tmp_path, capture_output=True, text=True, check=False,
        )
        assert done.returncode == 0, done.stderr
        back = flexarm.read_log(tmp_path / f"{encoding}.mcap")
        assert list(back) == list(py), encoding
        for key, want in py.items():
            if key == "phase":
                assert back[key] == want, encoding
                continue
            got = back[key]
            assert got.dtype == want.dtype and got.shape == want.shape, f"{encoding} {key}"
            # NaN where a row has none (the set force of a law without one).
            assert np.array_equal(got, want, equal_nan=want.dtype == np.float64), f"{encoding} {key}"
            if want.dtype == np.float64:
                assert_same_bits(got, want, f"read_log {encoding} {key}")

    done = subprocess.run(
        [str(flexarm_bin()), "run", "s.toml", "-o", "s.mcap", "--json", "--encoding", "json"],
        cwd=tmp_path, capture_output=True, text=True, check=False,
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert len(py["t"]) == summary["samples"] == rows
    # Same work: the same steps, the same right-hand-side evaluations.
    stats = sim.stats()
    assert (stats["steps"], stats["rejected"], stats["rhs_evals"]) == (
        summary["steps"], summary["rejected_steps"], summary["rhs_evals"])

    # The MCAP log, message by message (/arm/contact only with a surface).
    log = mcap_log(tmp_path / "s.mcap")
    surface = "/arm/contact" in summary["messages"]
    contact_fields = ("in_contact", "normal_force", "radius_error", "gap", "tangential_force", "slip_speed", "stick")
    for key in py:
        if key == "phase":
            assert log[key] == py[key]
        elif key in contact_fields and not surface:
            assert key not in log, "no surface: no /arm/contact messages"
        elif key == "link1_strain_gauge_angle" and key not in log:
            # A rigid link 1's state messages leave it out; it reads 0.
            assert np.all(py[key] == 0.0)
        elif key == "tau_cmd" and key not in log:
            # Written only where the command differs from the applied torque
            # (actuator delay, clip, lag): without an actuator, never.
            assert_same_bits(py[key], py["tau"], "tau_cmd = tau")
        elif key == "force_desired" and key not in log:
            # A law with no set force leaves it out of its control messages.
            assert np.all(np.isnan(py[key]))
        elif key in ("in_contact", "stick"):
            np.testing.assert_array_equal(np.array(log[key], dtype=bool), py[key])
        else:
            assert_same_bits(log[key], py[key], f"MCAP {key}")

    # The CSV of export.
    out = tmp_path / "s.csv"
    done = subprocess.run([str(flexarm_bin()), "export", "s.mcap", "--csv", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    with out.open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == rows

    def column(name: str) -> np.ndarray:
        return np.array([float(r[name]) for r in table])

    def columns(prefix: str, width: int) -> np.ndarray:
        return np.stack([column(f"{prefix}_{j}") for j in range(1, width + 1)], axis=1)

    assert_same_bits(column("t"), py["t"], "CSV t")
    for key in ("theta", "theta_dot", "tau", "theta_desired", "lambda", "lambda_desired"):
        assert_same_bits(columns(key, 2), py[key], f"CSV {key}")
    for key in ("q", "q_dot"):
        assert_same_bits(columns(key, modes), py[key], f"CSV {key}")
    assert_same_bits(np.stack([column("tip_x"), column("tip_y")], axis=1), py["tip"], "CSV tip")
    for key in ("tip_deflection", "energy", "work_torque", "dissipation_modal", "dissipation_friction",
                "dissipation_impact", "contact_potential", "dissipation_contact", "residual"):
        assert_same_bits(column(key), py[key], f"CSV {key}")
    assert [r["phase"] for r in table] == py["phase"]
    # The law's set force: empty for a law with none (NaN in run()).
    set_force = np.array([float(r["force_desired"]) if r["force_desired"] else np.nan for r in table])
    assert_same_bits(set_force, py["force_desired"], "CSV force_desired")
    if surface:
        for key in ("normal_force", "radius_error", "gap", "tangential_force", "slip_speed"):
            assert_same_bits(column(key), py[key], f"CSV {key}")
        for key in ("in_contact", "stick"):
            assert [r[key] == "true" for r in table] == list(py[key]), f"CSV {key}"
    else:
        assert "normal_force" not in table[0]


@pytest.mark.parametrize(("integrator", "modes"), CASES)
def test_cli_log_and_python_run_are_identical(tmp_path: Path, integrator: str, modes: int) -> None:
    compare(tmp_path, scenario_text(integrator, modes), modes, rows=101)


def test_paper_case_in_contact_is_identical(tmp_path: Path) -> None:
    """The paper case for 5 s (the tip touches the circle at about 3.6 s): controller,
    surface and contact signals too."""
    text = (ROOT / "examples" / "choi1998.toml").read_text()
    assert "duration = 15.0" in text
    text = text.replace("duration = 15.0", "duration = 5.0")
    compare(tmp_path, text, modes=2, rows=2501)
