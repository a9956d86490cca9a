"""`flexarm.read_log` and the protobuf log: errors that name the file (missing, not
MCAP, an MCAP file flexarm did not write), a truncated log recovered with a warning
and `flexarm recover`, the protobuf channels and
schemas as Foxglove reads them (each schema a FileDescriptorSet that the reference
protobuf implementation decodes the messages with, to the same fields and values
as `Simulator.run()`), and the in-memory cap of the Python simulator.

That the dict of `read_log` equals the one of `run()` bit for bit, in both
encodings, is in test_bit_for_bit.py."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

import flexarm
from test_mcap_log import ROOT, flexarm_bin



def mcap_reader():
    """The PyPI mcap reader (a test requirement), for the tests that read a log
    with it; the others need only flexarm's own reader."""
    return pytest.importorskip("mcap.reader")

EXAMPLE = ROOT / "examples" / "choi1998.toml"


def paper_text(duration: float) -> str:
    text = EXAMPLE.read_text()
    assert "duration = 15.0" in text
    return text.replace("duration = 15.0", f"duration = {duration}")


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The paper case for 4 s (the touch at about 3.6 s) in the default encoding."""
    d = tmp_path_factory.mktemp("pb")
    text = paper_text(4.0)
    (d / "p.toml").write_text(text)
    done = subprocess.run([str(flexarm_bin()), "run", "p.toml", "-o", "p.mcap"], cwd=d, capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    return d / "p.mcap", text


def test_the_default_encoding_is_protobuf_with_the_json_names(paper_log: tuple[Path, str]) -> None:
    reader = mcap_reader()
    path, _ = paper_log
    with path.open("rb") as f:
        summary = reader.make_reader(f).get_summary()
    names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert names == {"/arm/state": "flexarm.State", "/arm/control": "flexarm.Control",
                     "/arm/contact": "flexarm.Contact", "/arm/scene": "foxglove.SceneUpdate",
                     "/arm/surface": "foxglove.SceneUpdate", "/arm/energy": "flexarm.Energy",
                     "/arm/impact": "flexarm.Impact"}
    for c in summary.channels.values():
        assert c.message_encoding == "protobuf"
        assert summary.schemas[c.schema_id].encoding == "protobuf"


def test_the_reference_protobuf_decoder_reads_the_messages(paper_log: tuple[Path, str]) -> None:
    """Each channel's schema is a FileDescriptorSet that google.protobuf builds the
    message class from (as Foxglove does with its own decoder); the decoded fields
    are the JSON fields, their values those of `run()`."""
    reader = mcap_reader()
    descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
    descriptor_pool = pytest.importorskip("google.protobuf.descriptor_pool")
    message_factory = pytest.importorskip("google.protobuf.message_factory")
    path, text = paper_log
    sim = flexarm.Simulator(flexarm.Scenario.from_toml(text))
    py = sim.run()
    classes = {}
    decoded: dict[str, dict[str, list]] = {}
    with path.open("rb") as f:
        r = reader.make_reader(f)
        for schema, channel, message in r.iter_messages(log_time_order=False):
            if channel.topic not in classes:
                fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                pool = descriptor_pool.DescriptorPool()
                # Each file after the files it imports.
                pending, added = list(fds.file), set()
                while pending:
                    ready = [fd for fd in pending if set(fd.dependency) <= added]
                    assert ready, f"{schema.name}: unresolved imports"
                    for fd in ready:
                        pool.Add(fd)
                        added.add(fd.name)
                        pending.remove(fd)
                classes[channel.topic] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            msg = classes[channel.topic].FromString(message.data)
            if channel.topic in ("/arm/scene", "/arm/surface"):
                (entity,) = msg.entities
                points = {"/arm/scene": 21, "/arm/surface": 72}[channel.topic]
                assert entity.id == channel.topic.removeprefix("/arm/").replace("scene", "arm")
                assert entity.frame_id == "base" and len(entity.lines[0].points) == points
                assert entity.timestamp.seconds * 1_000_000_000 + entity.timestamp.nanos == message.log_time
                continue
            fields = decoded.setdefault(channel.topic, {})
            for field in msg.DESCRIPTOR.fields:
                fields.setdefault(field.name, []).append(getattr(msg, field.name))
    assert set(decoded["/arm/state"]) == {"t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "energy",
                                          "strain_gauge_angle", "link1_strain_gauge_angle"}
    assert set(decoded["/arm/control"]) == {"t", "tau", "theta_desired", "lambda", "lambda_desired", "phase",
                                            "force_desired", "tau_cmd", "saturated_1", "saturated_2"}
    assert set(decoded["/arm/contact"]) == {"t", "in_contact", "normal_force", "radius_error", "gap",
                                            "tangential_force", "slip_speed", "stick"}
    for key in ("t", "theta", "theta_dot", "q", "q_dot", "tip", "tip_deflection", "energy", "strain_gauge_angle",
                "link1_strain_gauge_angle"):
        assert np.array_equal(np.array(decoded["/arm/state"][key], dtype=float), py[key]), key
    for key in ("tau", "theta_desired", "lambda", "lambda_desired"):
        assert np.array_equal(np.array(decoded["/arm/control"][key], dtype=float), py[key]), key
    assert decoded["/arm/control"]["phase"] == py["phase"]
    # The law's set force, N (the Hamiltonian law's lambda1* as a force: about 2.31 N).
    assert np.array_equal(np.array(decoded["/arm/control"]["force_desired"], dtype=float), py["force_desired"])
    assert np.all((py["force_desired"] > 2.2) & (py["force_desired"] < 2.4))
    for key in ("normal_force", "radius_error", "gap", "tangential_force", "slip_speed"):
        assert np.array_equal(np.array(decoded["/arm/contact"][key], dtype=float), py[key]), key
    assert np.array_equal(np.array(decoded["/arm/contact"]["in_contact"]), py["in_contact"])
    balance = ("work_torque", "dissipation_modal", "dissipation_friction", "dissipation_impact",
               "contact_potential", "dissipation_contact", "residual")
    assert set(decoded["/arm/energy"]) == {"t", "energy_change", *balance}
    for key in balance:
        assert np.array_equal(np.array(decoded["/arm/energy"][key], dtype=float), py[key]), key
    assert np.array_equal(np.array(decoded["/arm/energy"]["t"], dtype=float), py["t"])
    # The impacts: the events the simulator's statistics sum, read back alike by
    # read_log (the first is the touch's impulse, the sum the run's).
    impact = decoded["/arm/impact"]
    assert set(impact) == {"t", "normal_impulse", "tangential_impulse", "kind", "energy_loss"}
    stats = sim.stats()
    assert impact["kind"] and set(impact["kind"]) == {"impact"}
    assert impact["normal_impulse"][0] == stats["impact_impulse"]
    assert len(impact["t"]) == stats["impacts"]
    assert sum(impact["normal_impulse"], 0.0) == stats["impulse_normal_sum"]
    assert all(3.5 < t < 4.0 for t in impact["t"]), impact["t"]
    back = flexarm.read_log(path).impacts
    assert back is not None and back["kind"] == impact["kind"]
    for key in ("t", "normal_impulse", "tangential_impulse", "energy_loss"):
        assert back[key].dtype == np.float64
        assert np.array_equal(back[key], np.array(impact[key], dtype=float)), key
    # Their energy losses are the balance's impact term (nothing else jumps H).
    assert abs(back["energy_loss"].sum() - py["dissipation_impact"][-1]) <= 1e-12 * py["dissipation_impact"][-1]
    assert np.array_equal(np.array(decoded["/arm/energy"]["energy_change"], dtype=float), py["energy"] - py["energy"][0])


def test_read_log_takes_a_str_or_a_path(paper_log: tuple[Path, str]) -> None:
    path, _ = paper_log
    a, b = flexarm.read_log(path), flexarm.read_log(str(path))
    assert list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a if k != "phase")


def test_read_log_of_a_missing_file_names_it(tmp_path: Path) -> None:
    missing = tmp_path / "missing.mcap"
    with pytest.raises(FileNotFoundError, match="missing.mcap"):
        flexarm.read_log(missing)


def test_read_log_of_a_file_that_is_not_mcap_names_it(tmp_path: Path) -> None:
    bad = tmp_path / "notes.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(flexarm.LogError, match="notes.mcap") as e:
        flexarm.read_log(bad)
    assert isinstance(e.value, ValueError)


def test_read_log_of_a_truncated_log_recovers_its_whole_chunks_and_warns(tmp_path: Path, paper_log: tuple[Path, str]) -> None:
    """A log cut short (as a killed run leaves its `.partial` file) reads up to its
    last whole chunk: the rows are the full log's first ones, to the bit; the
    result says how far (`recovery`), and a LogRecoveredWarning says so too."""
    path, _ = paper_log
    data = path.read_bytes()
    full = flexarm.read_log(path)
    assert isinstance(full, flexarm.Log) and full.closed and full.recovery is None
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(flexarm.LogRecoveredWarning, match=r"cut\.mcap: recovered .* of the 4 s the scenario asked for"):
        log = flexarm.read_log(cut)
    assert not log.closed
    r = log.recovery
    assert r is not None and r.duration == 4.0 and r.file_bytes == len(data) // 2
    assert 0 < r.rows == len(log["t"]) < len(full["t"]) and r.valid_bytes <= r.file_bytes
    assert r.t_last == log["t"][-1] and "the log was not closed" in r.message
    for key, value in log.items():
        want = full[key][: len(log["t"])]
        if isinstance(value, np.ndarray) and value.dtype == np.float64:
            assert np.array_equal(value.view(np.uint64), want.view(np.uint64)), key
        else:
            assert list(value) == list(want), key
    # Cut before its channels: nothing to read rows from.
    head = tmp_path / "head.mcap"
    head.write_bytes(data[:40])
    with pytest.raises(flexarm.LogError, match=r"head\.mcap.*not closed"):
        flexarm.read_log(head)


def test_flexarm_recover_writes_a_closed_log_the_seeking_reader_takes(tmp_path: Path, paper_log: tuple[Path, str]) -> None:
    """`flexarm recover` of a cut log: the PyPI reader's seeking reader takes it
    (summary, chunk indexes, statistics), with the scenario metadata and
    attachment, and read_log gives the recovered rows, now from a closed log."""
    reader = mcap_reader()
    path, text = paper_log
    data = path.read_bytes()
    partial = tmp_path / "p.mcap.partial"
    partial.write_bytes(data[: 2 * len(data) // 3])
    done = subprocess.run([str(flexarm_bin()), "recover", str(partial)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "p.mcap"
    assert "recovered" in done.stdout and str(out) in done.stdout
    with out.open("rb") as f:
        r = reader.make_reader(f, validate_crcs=True)
        assert type(r).__name__ == "SeekingReader"
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None and summary.chunk_indexes
        (meta, recovery) = list(r.iter_metadata())
        assert meta.name == "scenario" and meta.metadata["text"] == text
        assert recovery.name == "recovery" and recovery.metadata["from"] == str(partial)
        (att,) = list(r.iter_attachments())
        assert att.data.decode() == text
        n = sum(1 for _ in r.iter_messages())
        assert n == summary.statistics.message_count
    with pytest.warns(flexarm.LogRecoveredWarning):
        cut = flexarm.read_log(partial)
    closed = flexarm.read_log(out)
    assert closed.closed
    assert all(np.array_equal(np.asarray(closed[k]), np.asarray(cut[k])) for k in ("t", "theta", "q", "tau", "normal_force"))
    # A closed log has nothing to recover; an existing output is not overwritten.
    again = subprocess.run([str(flexarm_bin()), "recover", str(out), "-o", str(tmp_path / "x.mcap")], capture_output=True, text=True, check=False)
    assert again.returncode == 2 and "closed already" in again.stderr, again.stderr
    again = subprocess.run([str(flexarm_bin()), "recover", str(partial)], capture_output=True, text=True, check=False)
    assert again.returncode == 2 and "--force" in again.stderr, again.stderr


def test_read_log_of_a_foreign_mcap_file_says_it_is_no_flexarm_log(tmp_path: Path) -> None:
    writer = pytest.importorskip("mcap.writer")
    other = tmp_path / "other.mcap"
    with other.open("wb") as f:
        w = writer.Writer(f, compression=writer.CompressionType.NONE)
        w.start()
        schema = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        channel = w.register_channel(topic="/other", message_encoding="json", schema_id=schema)
        w.add_message(channel_id=channel, log_time=0, data=b"{}", publish_time=0)
        w.finish()
    with pytest.raises(flexarm.LogError, match=r"other.mcap.*/arm/state"):
        flexarm.read_log(other)


def test_the_python_simulator_keeps_the_in_memory_cap() -> None:
    """10 hours at 500 Hz, 1.8e7 samples: `flexarm run` streams it, the Python
    simulator (whose log is in memory) refuses it, naming the key."""
    sc = flexarm.Scenario.from_toml(paper_text(36000.0))
    with pytest.raises(flexarm.ScenarioError, match=r"sim.log_rate_hz.*1.8e7 log samples"):
        flexarm.Simulator(sc)
