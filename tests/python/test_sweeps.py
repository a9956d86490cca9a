"""flexarm.grid / sample / sweep (docs/sweeps.md): parameter sets, the rows and
their metrics against single runs, bit-identical results on every backend
(threads, a process pool, a local Dask cluster, Ray where installed), failures as
rows, panics as SimulationError, a worker killed mid-chunk, Parquet out= and
resume. The runs are the paper case shortened to 4 s (the tip touches the
surface at about 3.6 s), a few milliseconds each."""

import concurrent.futures as cf
import json
import math
import os
import pathlib
import pickle
import sys

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")


def short(duration: float = 4.0) -> flexarm.Scenario:
    return PAPER.replace({"sim.duration": duration})


def small_grid() -> flexarm.Params:
    return flexarm.grid({"surface.radius": [0.5, 0.55], "arm.link2.tip_mass": [0.01, 0.02, 0.03]})


def without_wall_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


# -- parameter sets --------------------------------------------------------------


def test_grid_is_every_combination_first_axis_slowest():
    g = flexarm.grid({"surface.radius": [0.5, 0.55]}, arm__link2__tip_mass=[0.01, 0.02, 0.03])
    assert len(g) == 6
    assert g[0] == {"surface.radius": 0.5, "arm.link2.tip_mass": 0.01}
    assert g[2] == {"surface.radius": 0.5, "arm.link2.tip_mass": 0.03}
    assert g[3] == {"surface.radius": 0.55, "arm.link2.tip_mass": 0.01}
    assert g.spec["kind"] == "grid" and g.seed is None
    # numpy values become Python values (exactly).
    h = flexarm.grid({"surface.radius": np.linspace(0.5, 0.6, 3)})
    assert [type(r["surface.radius"]) for r in h] == [float] * 3
    with pytest.raises(ValueError, match="no values"):
        flexarm.grid({"surface.radius": []})
    with pytest.raises(ValueError, match="twice"):
        flexarm.grid({"surface.radius": [0.5]}, surface__radius=[0.6])


def test_sample_draws_from_one_seed_on_the_callers_side():
    dists = {
        "surface.radius": flexarm.uniform(0.45, 0.55),
        "arm.link2.tip_mass": flexarm.normal(0.02, 0.002),
        "controller.lambda_desired": lambda rng: [float(rng.uniform(0.5, 1.5)), 0.0],
    }
    a = flexarm.sample(50, dists, seed=7)
    b = flexarm.sample(50, dists, seed=7)
    c = flexarm.sample(50, dists, seed=8)
    assert a.rows == b.rows and a.rows != c.rows
    assert a.seed == 7 and a.spec["distributions"]["surface.radius"] == {"uniform": [0.45, 0.55]}
    # The draws are numpy's default_rng(seed), key after key.
    rng = np.random.default_rng(7)
    assert [r["surface.radius"] for r in a] == rng.uniform(0.45, 0.55, 50).tolist()
    assert [r["arm.link2.tip_mass"] for r in a] == rng.normal(0.02, 0.002, 50).tolist()
    assert all(0.45 <= r["surface.radius"] < 0.55 for r in a)
    with pytest.raises(TypeError, match="distribution"):
        flexarm.sample(3, {"surface.radius": 0.5}, seed=1)
    with pytest.raises(ValueError, match="low <= high"):
        flexarm.uniform(1.0, 0.0)


# -- the rows ----------------------------------------------------------------------


def test_rows_are_in_input_order_and_their_metrics_are_those_of_single_runs():
    params = small_grid()
    res = flexarm.sweep(short(), params, threads=2)
    assert len(res) == 6 and [r["run"] for r in res] == list(range(6))
    assert res.columns[:3] == ["run", "surface.radius", "arm.link2.tip_mass"]
    assert set(flexarm.metric_names()) <= set(res.columns)
    for p, row in zip(params, res):
        assert row["ok"] and row["error"] is None, row["error"]
        assert {k: row[k] for k in p} == p
        # The same run alone, measured independently from its log and counters.
        sim = flexarm.Simulator(short().replace(p))
        log = sim.run()
        stats = sim.stats()
        assert row["steps"] == stats["steps"] and row["rhs_evals"] == stats["rhs_evals"]
        assert row["rejected_steps"] == stats["rejected"]
        assert row["first_touch_s"] == stats["first_touch"]
        assert row["radius_error_max_m"] == stats["max_contact_radius_error"]
        assert row["t_end_s"] == pytest.approx(4.0, abs=1e-9)
        assert row["tip_deflection_peak_mm"] == np.max(np.abs(1e3 * log["tip_deflection"]))
        assert row["tau1_peak_nm"] == np.max(np.abs(log["tau"][:, 0]))
        touching = log["normal_force"][log["in_contact"]]
        if touching.size:
            assert row["normal_force_mean_n"] == pytest.approx(touching.mean(), rel=1e-12)
    # A larger circle is reached sooner (the arm starts stretched out, |tip| = 1 m).
    assert res[3]["first_touch_s"] < res[0]["first_touch_s"]


def test_failures_are_rows_naming_the_key_and_the_others_run():
    params = [
        {"arm.link2.tip_mass": 0.02},
        {"arm.link2.tip_mass": -1.0},
        {"arm.link2.no_such_key": 1.0},
        {"surface.radius": None},
        {"sim.duration": 0.5},
    ]
    res = flexarm.sweep(short(), params, threads=2)
    assert [r["ok"] for r in res] == [True, False, False, False, True]
    assert "arm.link2.tip_mass" in res[1]["error"]
    assert "no_such_key" in res[2]["error"]
    assert "surface.radius" in res[3]["error"]
    assert res[1]["steps"] is None and res[4]["t_end_s"] == pytest.approx(0.5)
    assert len(res.failed) == 3


def test_a_diverged_run_is_a_row_saying_when():
    # An explicit fixed step far too long for the beam's second mode (224 rad/s).
    res = flexarm.sweep(short(), [{"sim.integrator": "rk4", "sim.dt": 0.05, "controller.rate_hz": 20.0}, {}])
    bad, good = res
    assert not bad["ok"] and "t = " in bad["error"], bad["error"]
    assert good["ok"]


def test_user_metrics_are_callables_of_the_log_run_where_the_chunk_runs():
    def final_theta1(log):
        return float(log["theta"][-1, 0])

    def broken(log):
        raise ValueError("no such figure")

    res = flexarm.sweep(short(1.0), small_grid()[:2], metrics=["steps", final_theta1])
    assert res.metrics == ["steps", "final_theta1"]
    for p, row in zip(small_grid()[:2], res):
        log = flexarm.Simulator(short(1.0).replace(p)).run()
        assert row["final_theta1"] == log["theta"][-1, 0]
        assert "log" not in row and "tip_deflection_peak_mm" not in row
    res = flexarm.sweep(short(1.0), small_grid()[:1], metrics={"f": broken}, keep_logs=True)
    assert not res[0]["ok"] and "metric 'f' raised ValueError: no such figure" in res[0]["error"]
    assert res[0]["log"]["t"][-1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no built-in metric 'nope'"):
        flexarm.sweep(short(), [], metrics=["nope"])


# -- backends ----------------------------------------------------------------------


def test_serial_threads_and_a_process_pool_give_the_same_bits():
    params = small_grid()
    serial = flexarm.sweep(short(), params, threads=1)
    threads = flexarm.sweep(short(), params, threads=2, chunksize=4)
    with cf.ProcessPoolExecutor(2) as pool:
        procs = flexarm.sweep(short(), params, executor=pool, chunksize=1)
    with cf.ThreadPoolExecutor(2) as pool:
        tpool = flexarm.sweep(short(), params, executor=pool, chunksize=2)
    ref = without_wall_time(serial.rows)
    assert without_wall_time(threads.rows) == ref
    assert without_wall_time(procs.rows) == ref
    assert without_wall_time(tpool.rows) == ref


def test_a_dask_cluster_gives_the_same_bits(dask_client):
    params = small_grid()
    serial = flexarm.sweep(short(), params, threads=1)
    dask = flexarm.sweep(short(), params, executor=dask_client, chunksize=2)
    assert without_wall_time(dask.rows) == without_wall_time(serial.rows)


def test_a_simulation_error_reaches_a_dask_client_as_itself(dask_client):
    fut = dask_client.submit(flexarm._flexarm._panic_for_test, "deliberate", pure=False)
    with pytest.raises(flexarm.SimulationError, match="internal error: deliberate"):
        fut.result(timeout=60)


def _kill_once(marker):
    """A user metric that kills its worker process the first time it runs."""

    def metric(log):
        if not os.path.exists(marker):
            pathlib.Path(marker).write_text("killed once")
            os._exit(1)
        return float(log["t"][-1])

    return metric


def test_a_worker_killed_mid_chunk_is_retried_and_the_result_is_complete(dask_client, tmp_path):
    params = small_grid()
    marker = str(tmp_path / "killed")
    res = flexarm.sweep(short(1.0), params, metrics={"t_last": _kill_once(marker), "steps": "steps"}, executor=dask_client, chunksize=2)
    assert os.path.exists(marker)
    ref = flexarm.sweep(short(1.0), params, metrics=["steps"], threads=1)
    assert [r["steps"] for r in res] == [r["steps"] for r in ref]
    assert all(r["ok"] for r in res) and [r["run"] for r in res] == list(range(6))
    assert all(r["t_last"] == pytest.approx(1.0) for r in res)


LOOPBACK = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}


def test_ray_gives_the_same_bits_listening_on_loopback_only():
    """Ray 2.61 binds its servers to the node address it detects, whatever
    `_node_ip_address` says (docs/sweeps.md), so on a networked machine they listen on
    every interface. The test therefore runs Ray in a network namespace of its own,
    where the only interface is loopback, and checks there that every listening socket
    is bound to 127.0.0.1 (or ::1) and that the Ray sweep equals the serial one."""
    pytest.importorskip("ray", reason="Ray is not installed (pip install './crates/flexarm-py[ray]')")
    import shutil
    import subprocess

    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("needs unshare (util-linux) and ip (iproute2) to give Ray a loopback-only network namespace")
    probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"unprivileged network namespaces are not allowed here (unshare -rn: {probe.stderr.strip()})")
    script = pathlib.Path(__file__).with_name("ray_loopback.py")
    done = subprocess.run(["unshare", "-rn", sys.executable, str(script), str(ROOT / "examples" / "choi1998.toml")],
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(out["ray"]) == 6 and all(r["ok"] for r in out["ray"])
    assert json.dumps(out["ray"]) == json.dumps(out["serial"])  # bit for bit (floats print exactly)
    assert out["listening"], "Ray started no listening socket?"
    for addr in out["listening"]:
        assert addr.split(":")[0] in LOOPBACK, f"a socket listens on {addr} (not loopback)"


# -- panics ------------------------------------------------------------------------


def test_a_panic_is_a_simulation_error_and_pickles():
    with pytest.raises(flexarm.SimulationError, match=r"internal error: boom \(a bug in flexarm\)"):
        flexarm._flexarm._panic_for_test("boom")
    try:
        flexarm._flexarm._panic_for_test("boom")
    except flexarm.SimulationError as e:
        again = pickle.loads(pickle.dumps(e))
        assert type(again) is flexarm.SimulationError and "boom" in str(again)


# -- Parquet -----------------------------------------------------------------------


def test_out_writes_parquet_with_the_metadata(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    params = flexarm.sample(5, {"arm.link2.tip_mass": flexarm.uniform(0.01, 0.03)}, seed=3)
    out = tmp_path / "r.parquet"
    res = flexarm.sweep(short(1.0), params, out=out, chunksize=2)
    assert out.exists() and not (tmp_path / "r.parquet.parts").exists()
    table = pq.read_table(out)
    meta = table.schema.metadata
    assert meta[b"flexarm.scenario"].decode() == short(1.0).text
    assert meta[b"flexarm.seed"] == b"3" and meta[b"flexarm.version"].decode() == flexarm.__version__
    assert b'"uniform": [0.01, 0.03]' in meta[b"flexarm.params"]
    assert table.column_names == res.columns
    assert table.schema.field("steps").type == "int64" and table.schema.field("settling_time_s").type == "double"
    back = flexarm.read_sweep(out)
    assert back.rows == res.rows and back.seed == 3 and back.scenario == res.scenario
    with pytest.raises(FileExistsError, match="resume=True"):
        flexarm.sweep(short(1.0), params, out=out)
    # A finished file: resume runs nothing and returns it.
    assert flexarm.sweep(short(1.0), params, out=out, resume=True).rows == res.rows


class _Interrupt:
    """A user metric that raises KeyboardInterrupt (as Ctrl-C would) once armed
    and after `after` calls; counts its calls."""

    __name__ = "t_last"

    def __init__(self, after):
        self.after, self.calls = after, 0

    def __call__(self, log):
        self.calls += 1
        if self.after is not None and self.calls > self.after:
            raise KeyboardInterrupt
        return float(log["t"][-1])


def test_an_interrupted_sweep_keeps_its_chunks_and_resume_finishes_it(tmp_path):
    pytest.importorskip("pyarrow")
    params = small_grid()
    sc = short(1.0)
    full = flexarm.sweep(sc, params, metrics=["steps", "tip_deflection_peak_mm", _Interrupt(None)], chunksize=2)
    out = tmp_path / "r.parquet"
    first = _Interrupt(after=4)
    with pytest.raises(KeyboardInterrupt):
        flexarm.sweep(sc, params, metrics=["steps", "tip_deflection_peak_mm", first], chunksize=2, out=out)
    parts = sorted(os.listdir(tmp_path / "r.parquet.parts"))
    assert parts == ["runs-000000000-000000001.parquet", "runs-000000002-000000003.parquet"]
    assert not out.exists()
    second = _Interrupt(None)
    res = flexarm.sweep(sc, params, metrics=["steps", "tip_deflection_peak_mm", second], chunksize=2, out=out, resume=True)
    assert second.calls == 2  # only the last chunk ran
    assert without_wall_time(res.rows) == without_wall_time(full.rows)
    assert without_wall_time(flexarm.read_sweep(out).rows) == without_wall_time(full.rows)
    # Other parameters under the same out=: refused.
    with pytest.raises(ValueError, match="other parameters"):
        other = flexarm.grid({"surface.radius": [0.6, 0.65], "arm.link2.tip_mass": [0.01, 0.02, 0.03]})
        flexarm.sweep(sc, other, metrics=["steps", "tip_deflection_peak_mm", second], out=out, resume=True)


def test_dataframes():
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    res = flexarm.sweep(short(1.0), small_grid()[:3], metrics=["steps", "first_touch_s"])
    df = res.to_pandas()
    assert list(df.columns) == res.columns and len(df) == 3
    assert df["steps"].tolist() == res.column("steps")
    assert df.attrs["flexarm.version"] == flexarm.__version__
    t = res.to_arrow()
    assert t.num_rows == 3 and t.column("first_touch_s").null_count == 3
    assert t.to_pandas()["steps"].tolist() == df["steps"].tolist()
    assert pd.isna(df["first_touch_s"]).all()
    assert math.isfinite(float(res[0]["steps"]))


def test_polars_dataframe():
    pytest.importorskip("polars", reason="to_polars() needs polars (an optional dependency, not a test requirement)")
    res = flexarm.sweep(short(1.0), small_grid()[:3], metrics=["steps", "first_touch_s"])
    pl = res.to_polars()
    assert pl.shape == (3, len(res.columns)) and pl.columns == res.columns
    assert pl["steps"].to_list() == res.column("steps")


# -- the command line's Parquet ------------------------------------------------


def test_the_cli_parquet_file_reads_as_the_python_api_writes_it(tmp_path):
    """`flexarm sweep -o r.parquet` writes the columns and the flexarm.* metadata of
    SweepResult.write_parquet: read back by flexarm.read_sweep, its rows equal the
    CSV of the same sweep and the Python API's sweep of the same grid, to the bit
    (one Rust engine); counts are int64, a failed run's error a string."""
    from test_mcap_log import flexarm_bin

    pq = pytest.importorskip("pyarrow.parquet")
    import csv
    import subprocess

    (tmp_path / "short.toml").write_text(short(0.5).text)
    (tmp_path / "s.toml").write_text(
        'scenario = "short.toml"\nmetrics = ["steps", "settling_time_s", "normal_force_mean_n"]\n'
        '[grid]\n"arm.link2.tip_mass" = [0.01, 0.03]\n"surface.radius" = [0.5, 0.55]\n'
        '"controller.rate_hz" = [1000, -5]\n'  # -5: an invalid value, a failed row naming the key
    )
    for out in ("r.parquet", "r.csv"):
        done = subprocess.run([str(flexarm_bin()), "sweep", "s.toml", "-o", out, "-j", "2"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    res = flexarm.read_sweep(tmp_path / "r.parquet")
    assert res.param_keys == ["arm.link2.tip_mass", "controller.rate_hz", "surface.radius"]
    assert res.metrics == ["steps", "settling_time_s", "normal_force_mean_n"]
    assert res.version == flexarm.__version__ and res.seed is None and res.spec["kind"] == "cli"
    assert flexarm.Scenario.from_toml(res.scenario).to_dict() == short(0.5).to_dict()
    schema = pq.read_schema(tmp_path / "r.parquet")
    assert str(schema.field("steps").type) == "int64" and str(schema.field("run").type) == "int64"
    assert str(schema.field("error").type) == "string" and str(schema.field("ok").type) == "bool"
    with open(tmp_path / "r.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(res) == 8
    for got, want in zip(res.rows, rows):
        assert list(want) == res.columns
        for k, v in got.items():
            if k == "wall_time_s":
                continue
            if v is None:
                assert want[k] == "", (k, want[k])
            elif isinstance(v, bool):
                assert want[k] == str(v).lower()
            elif isinstance(v, float):
                assert float(want[k]) == v or (math.isnan(v) and want[k].lower() == "nan"), (k, v, want[k])
            else:
                assert str(v) == want[k], (k, v, want[k])
    assert not all(r["ok"] for r in res) and all(r["error"] for r in res if not r["ok"])
    # The Python API on the same grid (its order: the CLI's keys are sorted).
    grid = flexarm.grid({k: sorted({r[k] for r in res.rows}, key=[r[k] for r in res.rows].index) for k in res.param_keys})
    py = flexarm.sweep(short(0.5), grid, metrics=res.metrics, threads=2)
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("wall_time_s", "error")} for r in rows]  # noqa: E731
    assert json.dumps(strip(py.rows)) == json.dumps(strip(res.rows))
