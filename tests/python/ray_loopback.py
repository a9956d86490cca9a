"""Run by tests/python/test_sweeps.py inside a network namespace of its own
(`unshare -rn`): only a loopback interface exists there, so Ray's servers, which
bind the node address they detect rather than `_node_ip_address` (Ray 2.61, see
docs/sweeps.md), can listen on 127.0.0.1 alone. Prints one JSON object: the rows of
a serial sweep and of a Ray sweep, and every listening TCP socket's local address
seen while Ray ran."""

import json
import pathlib
import subprocess
import sys

import flexarm
import ray

EXAMPLE = pathlib.Path(sys.argv[1])


def listening():
    """Local addresses of the sockets in LISTEN state (state 0A) in /proc/net/tcp{,6}."""
    out = []
    for name in ("tcp", "tcp6"):
        path = pathlib.Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A":
                out.append(fields[1])
    return out


def main():
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    sc = flexarm.Scenario.load(EXAMPLE).replace({"sim.duration": 4.0})
    params = flexarm.grid({"surface.radius": [0.5, 0.55], "arm.link2.tip_mass": [0.01, 0.02, 0.03]})
    serial = flexarm.sweep(sc, params, threads=1)
    try:
        res = flexarm.sweep(sc, params, executor="ray", chunksize=2)
        sockets = listening()
    finally:
        ray.shutdown()
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]  # noqa: E731
    print(json.dumps({"serial": strip(serial.rows), "ray": strip(res.rows), "listening": sockets}))


if __name__ == "__main__":
    main()
