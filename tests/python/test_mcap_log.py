"""The MCAP log of `flexarm run`, read back with the PyPI `mcap` reader (the validator
named in the design's toolchain notes): every message valid against its channel's
JSON Schema, the summary's channels and message counts, the `scenario` metadata and
the scenario file as an attachment.

The binary is conftest.flexarm_bin()'s: `$FLEXARM_BIN`, else the workspace's debug
build brought up to date by cargo.
"""

import json
import subprocess
from pathlib import Path

import pytest

from conftest import flexarm_bin

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "free-vibration.toml"

reader = pytest.importorskip("mcap.reader")
jsonschema = pytest.importorskip("jsonschema")


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """The free-vibration example's log in the JSON encoding and the run's JSON
    summary (the protobuf encoding: test_read_log.py)."""
    out = tmp_path_factory.mktemp("mcap") / "free-vibration.mcap"
    done = subprocess.run(
        [str(flexarm_bin()), "run", str(EXAMPLE), "-o", str(out), "--json", "--encoding", "json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert not Path(str(out) + ".partial").exists()
    return out, json.loads(done.stdout)


def test_every_message_matches_its_channel_schema(log: tuple[Path, dict]) -> None:
    path, _ = log
    with path.open("rb") as f:
        r = reader.make_reader(f)
        summary = r.get_summary()
        assert summary is not None
        validators = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            assert b"$ref" not in schema.data, "Foxglove does not follow $ref"
            doc = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(doc)
            validators[channel.id] = jsonschema.Draft202012Validator(doc)
        counts: dict[str, int] = {}
        last_time: dict[str, int] = {}
        for _schema, channel, message in r.iter_messages(log_time_order=False):
            data = json.loads(message.data)
            validators[channel.id].validate(data)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            # Log time is simulation time in ns, increasing per topic.
            assert message.log_time >= last_time.get(channel.topic, -1)
            last_time[channel.topic] = message.log_time
            if channel.topic in ("/arm/state", "/arm/control"):
                assert abs(message.log_time - data["t"] * 1e9) <= 1
            if channel.topic == "/arm/scene":
                (entity,) = data["entities"]
                assert entity["frame_id"] == "base" and entity["id"] == "arm"
                stamp = entity["timestamp"]
                assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == message.log_time
                (line,) = entity["lines"]
                assert line["type"] == 0 and len(line["points"]) == 21
                assert line["points"][0] == {"x": 0.0, "y": 0.0, "z": 0.0}
    assert counts == {"/arm/state": 2501, "/arm/control": 2501, "/arm/scene": 251, "/arm/energy": 2501}
    assert last_time["/arm/state"] == 5_000_000_000


def test_summary_has_channels_counts_metadata_and_attachment(log: tuple[Path, dict]) -> None:
    path, run_summary = log
    with path.open("rb") as f:
        r = reader.make_reader(f)
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {c.id: c.topic for c in summary.channels.values()}
        assert sorted(topics.values()) == ["/arm/control", "/arm/energy", "/arm/scene", "/arm/state"]
        schema_names = {topics[c.id]: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert schema_names == {
            "/arm/state": "flexarm.State",
            "/arm/control": "flexarm.Control",
            "/arm/scene": "foxglove.SceneUpdate",
            "/arm/energy": "flexarm.Energy",
        }
        counts = {topics[i]: n for i, n in summary.statistics.channel_message_counts.items()}
        assert counts == run_summary["messages"]
        assert summary.statistics.message_end_time == 5_000_000_000
        assert summary.chunk_indexes, "chunk indexes written"

        text = EXAMPLE.read_text()
        (meta,) = list(r.iter_metadata())
        assert meta.name == "scenario"
        assert meta.metadata["text"] == text and meta.metadata["name"] == "free-vibration"
        (att,) = list(r.iter_attachments())
        assert att.name == "free-vibration.toml" and att.media_type == "application/toml"
        assert att.data.decode() == text


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_reads_with_every_crc_checked(tmp_path: Path, compression: str) -> None:
    """flexarm writes its own MCAP chunks (one compression call a chunk): the PyPI
    reader takes them with every CRC checked (chunks, attachment, data and
    summary sections), by its seeking reader through the indexes and by its
    streaming reader, and both give the same messages."""
    out = tmp_path / f"{compression}.mcap"
    done = subprocess.run(
        [str(flexarm_bin()), "run", str(EXAMPLE), "-o", str(out), "--json", "--compression", compression],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    counts = json.loads(done.stdout)["messages"]
    with out.open("rb") as f:
        r = reader.make_reader(f, validate_crcs=True)
        assert type(r).__name__ == "SeekingReader"
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None
        assert {c.compression for c in summary.chunk_indexes if c.message_index_offsets} == {"" if compression == "none" else compression}
        seeking = [(ch.topic, m.log_time, m.sequence, m.data) for _s, ch, m in r.iter_messages(log_time_order=False)]
    with out.open("rb") as f:
        streaming = [(ch.topic, m.log_time, m.sequence, m.data) for _s, ch, m in reader.NonSeekingReader(f, validate_crcs=True).iter_messages()]
    assert seeking == streaming
    assert sum(counts.values()) == len(seeking) == summary.statistics.message_count
    # Each chunk spans at most 1 s of simulated time (docs/reliability.md).
    for c in summary.chunk_indexes:
        assert c.message_end_time - c.message_start_time <= 1_000_000_000


def test_the_impacts_on_the_wall_match_their_schema_and_read_back(tmp_path: Path) -> None:
    """A rigid wall's log (JSON): one `/arm/impact` message per event, valid against
    its schema, log time the event's time, read back by `flexarm.read_log` to the
    same values; the free vibration's log has no such channel (`log` above)."""
    import flexarm
    import numpy as np

    out = tmp_path / "wall.mcap"
    done = subprocess.run(
        [str(flexarm_bin()), "run", str(ROOT / "examples" / "wall.toml"), "-o", str(out), "--json", "--encoding", "json"],
        capture_output=True, text=True, check=False,
    )
    assert done.returncode == 0, done.stderr
    run_summary = json.loads(done.stdout)
    events = []
    with out.open("rb") as f:
        for schema, channel, message in reader.make_reader(f).iter_messages(topics=["/arm/impact"]):
            assert schema.name == "flexarm.Impact" and channel.message_encoding == "json"
            data = json.loads(message.data)
            jsonschema.validate(data, json.loads(schema.data))
            assert abs(message.log_time - data["t"] * 1e9) <= 1
            events.append(data)
    assert len(events) == run_summary["messages"]["/arm/impact"] > 0
    assert events[0]["normal_impulse"] == run_summary["impact_impulse_ns"]
    assert sum((e["normal_impulse"] for e in events), 0.0) == run_summary["impact_impulse_total_ns"]
    back = flexarm.read_log(out).impacts
    assert back is not None and back["kind"] == [e["kind"] for e in events]
    for key in ("t", "normal_impulse", "tangential_impulse", "energy_loss"):
        assert np.array_equal(back[key], np.array([e[key] for e in events])), key


def test_a_log_without_a_rigid_surface_has_no_impacts(log: tuple[Path, dict]) -> None:
    import flexarm

    path, run_summary = log
    assert "/arm/impact" not in run_summary["messages"]
    assert flexarm.read_log(path).impacts is None
