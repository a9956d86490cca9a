"""Property tests of the Python API (hypothesis): random valid and invalid values
through `Scenario.replace`, `Simulator.step(tau)`, `Simulator.reset`,
`Simulator.linearize`, `Model.linearize`, `flexarm.sweep`'s rows and the gym
environment's `step`.

Each call either returns a valid result or raises a Python exception of the
documented kinds; never a crash: a Rust panic surfacing as
`pyo3_runtime.PanicException`, or caught by the bindings' guard as
`SimulationError("internal error ... (a bug in flexarm)")`, fails the test, as
does any other exception type. A call that raised leaves the object as it was:
the simulator's time, state, torques, counters and log are compared, to the bit,
before and after (docs/reliability.md, "Property tests").

Deterministic: `derandomize=True` (the examples come from a fixed seed), no
example database, a bounded number of examples per test (the whole file runs in
well under a minute).
"""

from __future__ import annotations

import math
import pathlib
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[2]
FREE = (ROOT / "examples" / "free-vibration.toml").read_text()
PAPER = (ROOT / "examples" / "choi1998.toml").read_text()

# Fixed seed (derandomize), no database (nothing written), no deadline (a shared
# CI machine), bounded examples.
PROPERTY = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)

#: The exceptions a refusal may raise (ScenarioError and LogError are ValueErrors).
REFUSALS = (ValueError, TypeError, IndexError, OverflowError)


def edited(text: str, **edits: str) -> flexarm.Scenario:
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return flexarm.Scenario.from_toml(text)


def free(kind: str = "none", duration: float = 0.05) -> flexarm.Scenario:
    return edited(FREE, **{'kind = "none"': f'kind = "{kind}"', "duration = 5.0": f"duration = {duration}"})


def paper(duration: float = 0.05) -> flexarm.Scenario:
    return edited(PAPER, **{"duration = 15.0": f"duration = {duration}"})


def outcome(f: Any, *args: Any, allowed: tuple[type[BaseException], ...] = REFUSALS, **kwargs: Any) -> tuple[bool, Any]:
    """(True, result) or (False, the exception) of `f(*args, **kwargs)`; a crash
    (a panic, the guard's internal error, an exception outside `allowed`) fails."""
    try:
        return True, f(*args, **kwargs)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # noqa: BLE001 - PanicException is a BaseException
        name = type(e).__name__
        if name == "PanicException" or not isinstance(e, Exception) or "internal error" in str(e):
            pytest.fail(f"a crash: {name}: {e}")
        if not isinstance(e, allowed):
            pytest.fail(f"{name} is not a documented refusal ({', '.join(a.__name__ for a in allowed)}): {e}")
        assert str(e), f"{name} without a message"
        return False, e


def all_real(x: Any) -> bool:
    """True when `x` holds real numbers only (no complex, string, bytes, date)."""
    try:
        items = np.asarray(x, dtype=object).ravel()
    except Exception:  # noqa: BLE001 - ragged or odd input: not a plain numeric array
        return False
    if isinstance(x, np.ndarray) and x.dtype.kind not in "biufO":
        return False
    return all(isinstance(v, (bool, int, float, np.bool_, np.integer, np.floating)) for v in items)


def snapshot(sim: flexarm.Simulator) -> tuple[Any, ...]:
    """Everything a call may change: time, state, torques, counters, log (bits)."""
    log = sim.log()
    arrays = tuple(np.asarray(log[k]).tobytes() for k in sorted(log) if k != "phase")
    stats = tuple(sorted((k, repr(v)) for k, v in sim.stats().items()))
    return (sim.t, sim.finished, sim.a.tobytes(), sim.p.tobytes(), sim.tau.tobytes(), stats, tuple(log["phase"]), arrays)


# ---------------------------------------------------------------- strategies

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
huge_ints = st.sampled_from([2**63, -(2**63) - 1, 10**400, -(10**30)])
# What numpy would quietly turn into numbers: numeric text, bytes, complex numbers
# with no imaginary part, dates, numpy string scalars.
numberlike = st.sampled_from(
    ["1", "-2.5", " 3 ", "nan", "1e3", b"7", bytearray(b"1"), 1 + 0j, np.complex128(2), np.datetime64(1, "s"),
     np.timedelta64(2, "s"), np.str_("4"), np.bytes_(b"5")]
)
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), huge_ints, any_float, st.text(max_size=12),
    st.binary(max_size=6), st.complex_numbers(allow_nan=True, allow_infinity=True), numberlike,
)
array_dtypes = st.sampled_from(["f8", "f4", "i8", "u1", "c16", "U3", "S3", "M8[s]", "m8[s]", "b1", "O"])


@st.composite
def arrays(draw: st.DrawFn, bounded: bool = False) -> np.ndarray:
    """A numpy array of any dtype and shape (0 to 3 dimensions); `bounded`: its
    numbers within 1e6 in magnitude, or not finite."""
    dtype = np.dtype(draw(array_dtypes))
    shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5))
    if dtype.kind == "O":
        leaf = st.one_of(st.floats(-1e6, 1e6), numberlike) if bounded else st.one_of(st.floats(-1e6, 1e6), numberlike, scalars)
        items = draw(st.lists(leaf, min_size=0, max_size=4))
        arr = np.empty(len(items) + 1, dtype=object)
        arr[:-1] = items
        arr[-1] = draw(st.sampled_from([object(), 1.0, "2"]))
        return arr
    elements = None
    if bounded and dtype.kind == "f":
        elements = st.one_of(st.floats(-1e6, 1e6, width=dtype.itemsize * 8), st.sampled_from([math.nan, math.inf]))
    elif bounded and dtype.kind == "c":
        elements = st.complex_numbers(max_magnitude=1e6, width=dtype.itemsize * 8)
    elif bounded and dtype.kind == "i":
        elements = st.integers(-(10**6), 10**6)
    return draw(hnp.arrays(dtype, shape, elements=elements))


class Odd:
    """An object that is no number and no sequence, with a __float__ that raises."""

    def __float__(self) -> float:
        raise RuntimeError("Odd.__float__")

    def __len__(self) -> int:
        return 2


def nested(leaves: st.SearchStrategy[Any], bounded: bool = False) -> st.SearchStrategy[Any]:
    """Lists, pairs and dicts of `leaves`, numpy arrays of any dtype, odd objects."""
    return st.recursive(
        st.one_of(leaves, arrays(bounded), st.builds(Odd)),
        lambda inner: st.one_of(
            st.lists(inner, max_size=4),
            st.tuples(inner, inner),
            st.dictionaries(st.one_of(st.text(max_size=6), st.integers(0, 3)), inner, max_size=3),
        ),
        max_leaves=8,
    )


values = nested(scalars)

# Torques: in a working range, or refused at once (non-finite, beyond f64), or so
# large that the integrator fails at once (1e100). Not 1e10 to 1e20 N m: the
# adaptive integrator then grinds towards its smallest step, one period taking
# seconds to hours (docs/reliability.md, "Property tests"; not a crash).
torque_numbers = st.one_of(
    st.floats(-1e6, 1e6), st.integers(-(10**6), 10**6), st.sampled_from([math.nan, math.inf, -math.inf, 1e100, -1e300]),
    st.sampled_from([10**400, -(10**400)]),
)
torque_junk = nested(st.one_of(st.none(), st.booleans(), torque_numbers, st.text(max_size=12), st.binary(max_size=6),
                               st.complex_numbers(max_magnitude=1e6), numberlike), bounded=True)


def _flat_keys(d: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.append(key)
        if isinstance(v, dict):
            out.extend(_flat_keys(v, key + "."))
    return out


REAL_KEYS = sorted(set(_flat_keys(paper().to_dict()) + _flat_keys(free().to_dict())))
keys = st.one_of(
    st.sampled_from(REAL_KEYS),
    st.sampled_from(REAL_KEYS).map(lambda k: k + ".x"),
    st.text(alphabet="ab.c_1 \"'[]\n\0", max_size=12),
)


# ------------------------------------------------------------ Scenario.replace

@PROPERTY
@given(st.dictionaries(keys, st.one_of(values, finite, st.sampled_from([0.45, 0.5, 2, "rk4", "none", [0.0, 0.0]])),
                       max_size=3))
def test_replace_gives_a_valid_scenario_or_names_the_key(edits: dict[str, Any]) -> None:
    sc = paper()
    before = (sc.text, sc.to_toml())
    ok, got = outcome(sc.replace, edits)
    assert (sc.text, sc.to_toml()) == before, "replace changed the scenario it was called on"
    if ok:
        # A valid scenario: its TOML reads back into the same experiment, and it
        # builds its model.
        assert isinstance(got, flexarm.Scenario)
        assert flexarm.Scenario.from_toml(got.to_toml()) == got
        flexarm.Model(got)
    else:
        assert isinstance(got, (flexarm.ScenarioError, TypeError)), f"{type(got).__name__}: {got}"
        if isinstance(got, flexarm.ScenarioError):
            assert "(replaced: " in str(got) and "key `" in str(got), str(got)


@PROPERTY
@given(values)
def test_replace_refuses_what_is_no_mapping_of_str_keys(edits: Any) -> None:
    sc = paper()
    ok, got = outcome(sc.replace, edits)
    if ok:
        # Only a mapping of str keys gets through: a dict (or empty) of str keys.
        assert isinstance(edits, dict) and all(isinstance(k, str) for k in edits)


# -------------------------------------------------------------- Simulator.step

taus = st.one_of(
    st.tuples(finite, finite),
    st.tuples(st.one_of(finite, numberlike), st.one_of(finite, numberlike)),
    st.lists(finite, min_size=2, max_size=2).map(np.array),
    st.tuples(torque_numbers, torque_numbers),
    torque_junk,
)


@PROPERTY
@given(st.lists(taus, min_size=1, max_size=6))
def test_step_tau_moves_the_external_arm_or_leaves_it_as_it_was(seq: list[Any]) -> None:
    sim = flexarm.Simulator(free(kind="external"))
    for tau in seq:
        before = snapshot(sim)
        ok, got = outcome(sim.step, tau, allowed=REFUSALS + (flexarm.SimulationError,))
        if ok:
            assert isinstance(got, flexarm.Sensors)
            assert all_real(tau), f"step accepted {tau!r}, which is not real numbers"
            assert np.all(np.isfinite(sim.a)) and (sim.t > before[0] or sim.finished)
            assert list(sim.tau) == [float(x) for x in np.asarray(tau, dtype=float).ravel()]
        elif isinstance(got, flexarm.SimulationError):
            # A simulation failure (a torque of 1e6 N m): the log up to it stays.
            assert sim.log()["t"].size >= 1
            return
        else:
            assert snapshot(sim) == before, f"step({tau!r}) raised {got!r} and changed the simulator"


@PROPERTY
@given(taus)
def test_step_tau_is_refused_by_a_law_of_its_own(tau: Any) -> None:
    sim = flexarm.Simulator(paper())
    before = snapshot(sim)
    ok, got = outcome(sim.step, tau)
    if tau is None:
        # step(None) is step(): the law's own period.
        assert ok and sim.t > 0.0
    else:
        assert not ok and isinstance(got, TypeError), got
        assert snapshot(sim) == before


# ------------------------------------------------------------- Simulator.reset

def states(d: int) -> st.SearchStrategy[Any]:
    near = st.lists(st.floats(-0.5, 0.5), min_size=d, max_size=d)
    mixed = st.lists(st.one_of(st.floats(-0.5, 0.5), numberlike), min_size=d, max_size=d)
    return st.one_of(st.none(), near, near.map(np.array), st.lists(any_float, min_size=d, max_size=d), mixed, values)


@PROPERTY
@given(states(4), states(4), st.one_of(st.floats(0.0, 0.05), any_float, huge_ints, st.text(max_size=3)))
def test_reset_restarts_at_the_state_given_or_leaves_the_simulator(a: Any, a_dot: Any, t: Any) -> None:
    sim = flexarm.Simulator(free())
    sim.step()
    before = snapshot(sim)
    ok, got = outcome(sim.reset, a, a_dot, t)
    if ok:
        assert sim.t == float(t)
        assert all(x is None or all_real(x) for x in (a, a_dot)), f"reset accepted {a!r}, {a_dot!r}"
        if a is not None:
            assert sim.a.tobytes() == np.asarray(a, dtype=float).tobytes()
        # As a new simulator reset there: the same log and state, now and after a
        # period.
        fresh = flexarm.Simulator(free())
        fresh.reset(a, a_dot, t)
        assert snapshot(sim) == snapshot(fresh)
        ok, _ = outcome(sim.step, allowed=REFUSALS + (flexarm.SimulationError,))
        if ok:
            fresh.step()
            assert snapshot(sim) == snapshot(fresh)
    else:
        assert snapshot(sim) == before, f"reset raised {got!r} and changed the simulator"


@PROPERTY
@given(states(4), states(4), st.one_of(st.floats(0.0, 0.04), any_float))
def test_reset_on_a_rigid_surface_refuses_the_wrong_side(a: Any, a_dot: Any, t: Any) -> None:
    sim = flexarm.Simulator(paper())
    before = snapshot(sim)
    ok, got = outcome(sim.reset, a, a_dot, t)
    if not ok:
        assert snapshot(sim) == before, f"reset raised {got!r} and changed the simulator"


# ------------------------------------------------------------------ linearize

def check_linearization(d: dict[str, Any]) -> None:
    if d["kind"] == "continuous":
        nx = len(d["states"])
        assert d["A"].shape == (nx, nx) and d["B"].shape == (nx, 2)
        assert d["C"].shape[1] == nx and d["D"].shape == (d["C"].shape[0], 2)
        for k in "ABCD":
            assert np.all(np.isfinite(d[k])), k
    else:
        n = len(d["states"])
        assert d["kind"] == "sampled" and d["matrix"].shape == (n, n)
        assert np.all(np.isfinite(d["matrix"]))
        if d["plant"] is not None:
            check_linearization(d["plant"])


@PROPERTY
@given(st.lists(st.floats(-0.3, 0.3), min_size=4, max_size=4), st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
       st.sampled_from(["none", "pd", "hamiltonian", "external"]), st.integers(0, 3))
def test_simulator_linearize_changes_nothing(a: list[float], a_dot: list[float], kind: str, steps: int) -> None:
    sc = (paper() if kind in ("hamiltonian", "pd") else free()).replace({"controller.kind": kind})
    sim = flexarm.Simulator(sc)
    outcome(sim.reset, a, a_dot, 0.0)
    tau = [(0.1, 0.0)] if kind == "external" else []
    for _ in range(steps):
        if not outcome(sim.step, *tau, allowed=REFUSALS + (flexarm.SimulationError,))[0]:
            return
    before = snapshot(sim)
    ok, got = outcome(sim.linearize, allowed=REFUSALS + (flexarm.SimulationError,))
    assert snapshot(sim) == before, f"linearize changed the simulator ({'ok' if ok else repr(got)})"
    if ok:
        check_linearization(got)


@PROPERTY
@given(states(4), states(4), st.one_of(st.tuples(finite, finite), values),
       st.one_of(st.tuples(st.booleans(), st.booleans()), values))
def test_model_linearize_gives_finite_matrices_or_refuses(a: Any, a_dot: Any, tau: Any, locked: Any) -> None:
    model = flexarm.Model(free())
    ok, got = outcome(model.linearize, a, a_dot, tau, locked)
    if ok:
        assert all(all_real(x) for x in (a, a_dot, tau)), f"linearize accepted {a!r}, {a_dot!r}, {tau!r}"
        check_linearization(got)


# ---------------------------------------------------------------------- sweep

@PROPERTY
@given(st.lists(st.dictionaries(keys, st.one_of(values, finite, st.sampled_from([0.01, 0.02, "rk4", 3])), max_size=2),
                min_size=1, max_size=4))
def test_sweep_rows_are_results_or_errors_never_crashes(params: list[dict[str, Any]]) -> None:
    ok, got = outcome(flexarm.sweep, free(duration=0.01), params, threads=1)
    if not ok:
        # Only a parameter set that is no mapping of str keys is refused whole.
        assert isinstance(got, TypeError), repr(got)
        return
    rows = got.rows
    assert len(rows) == len(params)
    for row, p in zip(rows, params):
        if row["ok"]:
            assert row["error"] is None and row["t_end_s"] == pytest.approx(0.01)
        else:
            assert isinstance(row["error"], str) and row["error"], row
            assert "internal error" not in row["error"], row["error"]


# ------------------------------------------------------------------------ gym

gymnasium = pytest.importorskip("gymnasium")
import flexarm.gym  # noqa: E402,F401


actions = st.one_of(
    hnp.arrays(np.float32, 2, elements=st.floats(-1, 1, width=32)),
    st.tuples(st.one_of(st.floats(-1, 1), numberlike), st.one_of(st.floats(-1, 1), numberlike)),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    st.tuples(any_float, any_float),
    values,
)


@settings(PROPERTY, max_examples=40)
@given(st.lists(actions, min_size=1, max_size=4))
def test_gym_step_steps_or_refuses_and_a_refusal_changes_nothing(seq: list[Any]) -> None:
    env = gymnasium.make("flexarm/PressTrack-v0", episode_seconds=0.1)
    twin = gymnasium.make("flexarm/PressTrack-v0", episode_seconds=0.1)
    env.reset(seed=3)
    twin.reset(seed=3)
    for action in seq:
        ok, got = outcome(env.step, action)
        if not ok:
            continue
        # Only real numbers are actions (numpy would drop an imaginary part or
        # parse strings); the twin takes only the accepted ones: the same step
        # to the bit.
        assert all_real(action), f"an action that is not real numbers was accepted: {action!r}"
        want = twin.step(action)
        obs, reward, terminated, truncated, info = got
        assert obs.dtype == np.float32 and obs.shape == (19,) and np.all(np.abs(obs) <= 1)
        assert math.isfinite(reward) and isinstance(terminated, bool) and isinstance(truncated, bool)
        assert obs.tobytes() == want[0].tobytes() and reward == want[1] and (terminated, truncated) == want[2:4]
        if terminated or truncated:
            return
