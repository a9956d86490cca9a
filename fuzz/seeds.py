#!/usr/bin/env python3
"""Builds the seed corpora of the fuzz targets in fuzz/corpus/NAME/ (not committed):
the small seeds of fuzz/seeds/NAME/, the example files, and the text literals of
the tests that exercise each parser (torque and angle files, sweep files), so
that the fuzzer starts from every error class the tests name. Run by
fuzz/run_all.sh; stdlib only. Usage: python3 fuzz/seeds.py [CORPUS_DIR]"""

import hashlib
import os
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
CORPUS = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "fuzz" / "corpus"

# A Rust string literal, b"..." or "..." (raw strings are not used by these tests).
LITERAL = re.compile(rb'b?"((?:[^"\\]|\\.)*)"', re.S)


def unescape(body: bytes) -> bytes:
    """The bytes of a Rust literal's body: \\n \\r \\t \\0 \\\\ \\" \\xNN \\u{...}, and a
    backslash before a newline (line continuation) drops the following blanks."""
    out = bytearray()
    i = 0
    while i < len(body):
        c = body[i : i + 1]
        if c != b"\\":
            out += c
            i += 1
            continue
        e = body[i + 1 : i + 2]
        i += 2
        simple = {b"n": b"\n", b"r": b"\r", b"t": b"\t", b"0": b"\0", b"\\": b"\\", b'"': b'"', b"'": b"'"}
        if e in simple:
            out += simple[e]
        elif e == b"x":
            out.append(int(body[i : i + 2], 16))
            i += 2
        elif e == b"u":
            end = body.index(b"}", i)
            out += chr(int(body[i + 1 : end], 16)).encode()
            i = end + 1
        elif e == b"\n":
            while i < len(body) and body[i : i + 1] in b" \t\n":
                i += 1
        else:
            out += b"\\" + e
    return bytes(out)


def literals(path: pathlib.Path) -> list[bytes]:
    return [unescape(m.group(1)) for m in LITERAL.finditer(path.read_bytes())]


def write(target: str, seeds: list[bytes]) -> int:
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    n = 0
    for s in seeds:
        name = d / hashlib.sha1(s).hexdigest()
        if not name.exists():
            name.write_bytes(s)
            n += 1
    return n


def committed(target: str) -> list[bytes]:
    return [p.read_bytes() for p in sorted((ROOT / "fuzz" / "seeds" / target).glob("*"))]


def logs() -> list[bytes]:
    """Small flexarm logs (0.02 s of two examples, both encodings), each whole and
    cut at a quarter, a half and three quarters (the recovery path), made with
    $FLEXARM_BIN or target/release/flexarm; none when neither exists."""
    exe = os.environ.get("FLEXARM_BIN") or str(ROOT / "target" / "release" / "flexarm")
    if not pathlib.Path(exe).is_file():
        print(f"mcap_log: no flexarm binary at {exe} (set FLEXARM_BIN): only the committed seeds")
        return []
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for example in ["free-vibration.toml", "choi1998.toml"]:
            text = (ROOT / "examples" / example).read_text()
            text = re.sub(r"(?m)^duration = .*$", "duration = 0.02", text)
            text = re.sub(r"(?m)^log_rate_hz = .*$", "log_rate_hz = 200.0", text)
            scenario = pathlib.Path(tmp) / example
            scenario.write_text(text)
            for encoding in ["protobuf", "json"]:
                log = pathlib.Path(tmp) / f"{example}.{encoding}.mcap"
                subprocess.run([exe, "run", str(scenario), "-o", str(log), "--force", "--encoding", encoding],
                               check=True, capture_output=True)
                whole = log.read_bytes()
                out += [whole] + [whole[: len(whole) * k // 4] for k in (1, 2, 3)]
    return out


def c_interface() -> list[bytes]:
    """The c_interface target's inputs: each example scenario cut to 0.05 s (a
    little-endian u16 length, then the text), followed by a few operation
    sequences: the closed loop, torques of edge bits, a corrupted sample, resets,
    reads, another law."""
    nan = (0x7FF8000000000000).to_bytes(8, "little")
    one = (0x3FF0000000000000).to_bytes(8, "little")
    ops = [
        b"\x02\x3f\x05\x07",                                   # 63 loop periods, state, true sensors
        b"\x00" + one + one + b"\x00" + nan + one + b"\x05",     # torques 1 N m, then NaN
        b"\x01\x05" + nan + b"\x01\x01" + b"\x00" * 8 + b"\x02\x10",  # a NaN word, a bad header, then the loop
        b"\x02\x20\x03\x04\x02\x20\x08\x02\x02\x20",             # loop, resets, loop, another law, loop
        b"\x06" + b"\x07" * 8 + b"\x09" + b"\x10" * 8 + b"\x02\x08",  # a seed, a header of any bits
    ]
    out = []
    for p in sorted((ROOT / "examples").glob("*.toml")):
        text = re.sub(rb"(?m)^duration = .*$", b"duration = 0.05", p.read_bytes())
        if len(text) >= 1 << 16:
            continue
        head = len(text).to_bytes(2, "little") + text
        out += [head + o for o in ops]
    return out


def packets() -> list[bytes]:
    """One network-loop packet of each kind (docs/network.md), for a model of d = 4
    coordinates: hello, welcome, sensors, torque, report request, report (its
    force set point NaN), end; and a sensor packet cut short."""
    import struct

    def packet(kind: int, seq: int, t: float, values: list[float]) -> bytes:
        return b"FXNL" + struct.pack("<HHQdII", 1, kind, seq, t, len(values), 0) + struct.pack(f"<{len(values)}d", *values)

    d = 4
    sensors = [0.001] + [0.1 * i for i in range(2 * d)] + [0.3, 0.1, 1e-3, 2e-3, 0.0, 4.5, 1.0]
    out = [
        packet(1, 1, 0.0, [d, 0.001]),
        packet(2, 1, 0.0, [d, 0.001]),
        packet(3, 2, 0.5, sensors),
        packet(4, 2, 0.5, [1.25, -0.5]),
        packet(5, 3, 0.5, sensors[1 : 1 + d]),
        packet(6, 3, 0.5, [0.1, 0.2, 0.0, 0.0, 0.0, 1.0, float("nan")]),
        packet(7, 4, 0.0, []),
    ]
    return out + [out[2][:-3]]


def main() -> None:
    tables = []
    for p in [
        ROOT / "crates/flexarm-core/src/torque_file/tests.rs",
        ROOT / "crates/flexarm-core/src/torque_file/schedule.rs",
        ROOT / "crates/flexarm-cli/tests/torques.rs",
        ROOT / "crates/flexarm-core/src/angle_file.rs",
    ]:
        tables += [s for s in literals(p) if b"\n" in s or b"," in s]
    torque = committed("torque_file") + [s for s in tables if b"tau_" in s]
    swap = lambda s: s.replace(b"tau_1", b"theta1").replace(b"tau_2", b"theta2")
    angle = committed("angle_file") + [s for s in tables if b"theta" in s] + [swap(s) for s in torque]
    sweeps = committed("sweep_file") + [p.read_bytes() for p in sorted((ROOT / "examples/sweeps").glob("*.toml"))]
    sweeps += [b'scenario = "short.toml"\n' + s for s in literals(ROOT / "crates/flexarm-cli/tests/sweep.rs") if b"[" in s or b"=" in s]
    scenarios = [p.read_bytes() for p in sorted((ROOT / "examples").glob("*.toml"))]
    mcap = committed("mcap_log") + logs()
    targets = [("torque_file", torque), ("angle_file", angle), ("sweep_file", sweeps), ("scenario", scenarios), ("mcap_log", mcap)]
    for target, seeds in targets + [("c_interface", c_interface()), ("net_packet", packets())]:
        print(f"{target}: {write(target, seeds)} new seeds ({len(seeds)} in all) in {CORPUS / target}")


if __name__ == "__main__":
    main()
