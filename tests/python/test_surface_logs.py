"""The log of a run on a surface other than the circle about joint 1: the Python log's
`gap`, `tangential_force`, `slip_speed` and `stick`, and the CLI's MCAP log of the same
scenario (every message valid against its schema, `gap` on every `/arm/contact`
message, no `radius_error` on a line, the wall drawn in the scene) equal to it bit for
bit.

The scenario: the paper's arm with zero torque, turning at theta1_dot = -0.5 rad/s
from theta = [0.3, 1.2] rad towards the wall X = 0.7 m (free side X <= 0.7), which
the tip reaches at about 0.58 s.
"""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import flexarm
from test_bit_for_bit import assert_same_bits
from test_mcap_log import ROOT, flexarm_bin

WALL = '[surface]\nshape = "line"\npoint = [0.7, 0.0]\nnormal = [1.0, 0.0]\nside = "inside"\n'


def wall_text() -> str:
    """choi1998.toml with the wall for its surface, no controller, 2 s."""
    out, table = [], ""
    for line in (ROOT / "examples" / "choi1998.toml").read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            table = s
            out.append(WALL if s.startswith("[surface]") else line)
            continue
        if table.startswith("[surface]"):
            continue
        if table.startswith("[controller]") and s.startswith("kind ="):
            line = 'kind = "none"'
        elif table.startswith("[initial]") and s.startswith("theta ="):
            line = "theta = [0.3, 1.2]"
        elif table.startswith("[initial]") and s.startswith("theta_dot ="):
            line = "theta_dot = [-0.5, 0.0]"
        elif table.startswith("[sim]") and s.startswith("duration ="):
            line = "duration = 2.0"
        out.append(line)
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def wall_log() -> dict:
    return dict(flexarm.Simulator(flexarm.Scenario.from_toml(wall_text())).run())


def test_python_log_has_the_gap_and_friction_keys(wall_log: dict) -> None:
    rows = len(wall_log["t"])
    for key in ("gap", "tangential_force", "slip_speed"):
        assert wall_log[key].shape == (rows,) and wall_log[key].dtype == np.float64, key
    assert wall_log["stick"].shape == (rows,) and wall_log["stick"].dtype == np.bool_
    # The gap is the signed distance 0.7 - X; no radius on a line.
    np.testing.assert_allclose(wall_log["gap"], 0.7 - wall_log["tip"][:, 0], rtol=0, atol=1e-12)
    assert np.isnan(wall_log["radius_error"]).all()
    touching = wall_log["in_contact"]
    assert 0 < touching.sum() < rows, "the tip reaches the wall"
    assert np.abs(wall_log["gap"][touching]).max() <= 1e-9
    assert wall_log["gap"].min() >= -1e-9
    # Frictionless: no tangential force, never sticking.
    assert not wall_log["tangential_force"].any() and not wall_log["stick"].any()


def test_cli_log_of_the_wall_matches_python_and_its_schemas(tmp_path: Path, wall_log: dict) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    reader = pytest.importorskip("mcap.reader")
    (tmp_path / "wall.toml").write_text(wall_text())
    done = subprocess.run([str(flexarm_bin()), "run", "wall.toml", "-o", "wall.mcap", "--encoding", "json"],
                          cwd=tmp_path, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    contact: dict[str, list] = {}
    scenes = 0
    with (tmp_path / "wall.mcap").open("rb") as f:
        r = reader.make_reader(f)
        summary = r.get_summary()
        assert summary is not None
        validators = {c.id: jsonschema.Draft202012Validator(json.loads(summary.schemas[c.schema_id].data))
                      for c in summary.channels.values()}
        for _schema, channel, message in r.iter_messages(log_time_order=True):
            data = json.loads(message.data)
            validators[channel.id].validate(data)
            if channel.topic == "/arm/contact":
                assert "radius_error" not in data and "gap" in data, data
                for key, value in data.items():
                    contact.setdefault(key, []).append(value)
            elif channel.topic == "/arm/scene":
                assert [e["id"] for e in data["entities"]] == ["arm"], "the arm alone"
            elif channel.topic == "/arm/surface":
                scenes += 1
                (surface,) = data["entities"]
                assert surface["id"] == "surface"
                (line,) = surface["lines"]
                assert line["type"] == 0 and [p["x"] for p in line["points"]] == [0.7, 0.7]
    assert scenes > 0
    for key in ("gap", "tangential_force", "slip_speed", "normal_force"):
        assert_same_bits(contact[key], wall_log[key], f"MCAP {key}")
    for key in ("in_contact", "stick"):
        np.testing.assert_array_equal(np.array(contact[key], dtype=bool), wall_log[key])
