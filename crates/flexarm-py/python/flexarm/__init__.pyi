"""Simulator of a planar two-link arm whose second link is a flexible
Euler-Bernoulli beam (Choi, Lee and Thompson 1998). SI units throughout.

Generalised coordinates are ``a = [theta1, theta2, q1..qn]`` (rad, rad, m),
``d = 2 + n`` of them; momenta are ``p = M(a) a_dot``.
"""

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Final, NotRequired, SupportsIndex, TypeAlias, TypedDict, final

import numpy as np
import numpy.typing as npt

# Sweeps (docs/sweeps.md).
from .sweeps import (
    Params as Params,
    SweepResult as SweepResult,
    grid as grid,
    metric_names as metric_names,
    normal as normal,
    read_sweep as read_sweep,
    sample as sample,
    sweep as sweep,
    uniform as uniform,
)

# Parameter identification (docs/identify.md).
from .identification import IdentifyResult as IdentifyResult, identify as identify

# Gain tuning (docs/sweeps.md, "Tuning a law").
from .tuning import TuneResult as TuneResult, tune as tune

__all__ = [
    "Log",
    "LogError",
    "LogRecoveredWarning",
    "Recovery",
    "Model",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SimulationError",
    "Simulator",
    "__version__",
    "read_log",
    # Sweeps.
    "Params",
    "SweepResult",
    "grid",
    "metric_names",
    "normal",
    "read_sweep",
    "sample",
    "sweep",
    "uniform",
    # Identification.
    "IdentifyResult",
    "identify",
    # Tuning.
    "TuneResult",
    "tune",
]

__version__: Final[str]

_Array = npt.NDArray[np.float64]

class ScenarioError(ValueError):
    """A scenario is unreadable, malformed or physically invalid. The message names
    the file, the dotted key, the line and column where known, and what would be
    valid."""

class SimulationError(RuntimeError):
    """The simulation failed (step size too small, non-finite state, Newton
    failure, constraint drift); the message says when (simulated time) and why."""

class LogError(ValueError):
    """A file given to ``read_log`` is no MCAP file, a truncated or corrupt one, or
    an MCAP file that ``flexarm run`` did not write; the message names the file."""

class LogRecoveredWarning(UserWarning):
    """``read_log`` read a log that ends early up to its last complete record."""

@dataclass(frozen=True)
class Recovery:
    """What ``read_log`` recovered of a log that ends early."""

    t_first: float
    t_last: float
    duration: float | None
    rows: int
    dropped_rows: int
    valid_bytes: int
    file_bytes: int
    dropped: str
    message: str

class Log(dict[str, Any]):
    """The dict ``Simulator.run()`` returns, read back by ``read_log``, and how the
    log ended (``recovery``: None for a closed log)."""

    recovery: Recovery | None
    impacts: dict[str, Any] | None
    """The ``/arm/impact`` events (``t``, ``normal_impulse``, ``tangential_impulse``,
    ``energy_loss``, ``kind``); None without the topic (no rigid surface)."""
    @property
    def closed(self) -> bool:
        """Whether the log was closed (it has its summary)."""

# A value of Scenario.replace: what a TOML value can be written from. numpy scalars
# and arrays are taken by `tolist()`; a Mapping is a whole table.
_Value: TypeAlias = (
    bool | int | float | str | np.generic | npt.NDArray[Any] | Sequence[_Value] | Mapping[str, _Value]
)

# Model.linearize() and Simulator.linearize() (docs/python.md, "Linearisation").
_Complex = npt.NDArray[np.complex128]

class _Linearization(TypedDict):
    kind: str
    A: _Array
    B: _Array
    C: _Array
    D: _Array
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    x: _Array
    tau: _Array
    locked: list[bool]
    eigenvalues: _Complex
    frequencies_hz: _Array
    damping_ratios: _Array

class _SampledMap(TypedDict):
    kind: str
    t: float
    period: float
    matrix: _Array
    states: list[str]
    x: _Array
    multipliers: _Complex
    frozen: list[str]
    spectral_radius: float
    frequencies_hz: _Array
    damping_ratios: _Array
    plant: _Linearization | None

# Scenario.to_dict(): every section and key of docs/scenario.md, defaults filled in.
class _Link1(TypedDict):
    mass: float
    length: float
    inertia: float
    com: float
    tip_inertia: float

class _Link2(TypedDict):
    length: float
    density: float
    area: float
    area_moment: float
    youngs_modulus: float
    tip_mass: float
    tip_inertia: float
    modes: int
    boundary: str
    damping_ratio: float
    hub_inertia: float
    hub_mass: float
    geometric_stiffening: bool
    gauge_position: float

class _Arm(TypedDict):
    link1: _Link1
    link2: _Link2
    gravity: float
    joint_damping: list[float]
    joint_coulomb: list[float]
    joint_coulomb_speed: float

class _Surface(TypedDict):
    shape: str
    radius: float
    side: str

class _Contact(TypedDict):
    model: str
    stiffness: float
    damping: float
    restitution: float

class _Ramp(TypedDict):
    offset: float
    rate: float

class _Hybrid(TypedDict):
    position_gain: float
    velocity_gain: float
    force_gain: float
    force_integral_gain: float
    normal_damping: float
    modal_damping_gain: float
    force_ramp_time: float

class _Composite(TypedDict):
    fast_gain: float

class _Impedance(TypedDict):
    tangential_stiffness: float
    normal_stiffness: float
    damping: float
    compensate_beam: bool

class _ForcePi(TypedDict):
    force_gain: float
    force_integral_gain: float
    normal_damping: float
    tangential_stiffness: float
    tangential_damping: float

class _Pd(TypedDict):
    stiffness: list[float]
    damping: list[float]
    press: bool

class _Controller(TypedDict):
    kind: str
    rate_hz: float
    ki: list[float]
    kp: list[float]
    lambda_desired: NotRequired[list[float]]
    lambda_form: str
    theta1_desired: _Ramp
    elbow: str
    approach_margin: float
    force_integral_gain: float
    joint2_damping: float
    velocity_filter_hz: float
    force_desired: float
    hybrid: _Hybrid
    composite: _Composite
    impedance: _Impedance
    force_pi: _ForcePi
    pd: _Pd

class _Initial(TypedDict):
    theta: list[float]
    theta_dot: list[float]
    q: list[float]
    q_dot: list[float]

class _Sim(TypedDict):
    duration: float
    integrator: str
    rtol: float
    atol: float
    dt: float
    log_rate_hz: float

class _ScenarioDict(TypedDict):
    name: str
    arm: _Arm
    surface: _Surface
    contact: _Contact
    controller: _Controller
    initial: _Initial
    sim: _Sim

@final
class Scenario:
    """A parsed and validated experiment (one TOML scenario file). Immutable.

    ``==`` compares the experiment (every key, defaults filled in), not ``path`` or
    ``text``; unhashable. Pickles with its text and path, never rereading the file.
    """

    __hash__: ClassVar[None]  # type: ignore[assignment]

    @staticmethod
    def load(path: str | os.PathLike[str]) -> Scenario:
        """Reads and validates a scenario file; raises ScenarioError."""
    @staticmethod
    def from_toml(text: str) -> Scenario:
        """Parses and validates scenario TOML text; raises ScenarioError."""
    @property
    def name(self) -> str:
        """Name of the experiment (top-level ``name``)."""
    @property
    def modes(self) -> int:
        """Number of modal coordinates n: link 2's modes, plus link 1's when it is flexible."""
    @property
    def text(self) -> str:
        """The TOML text the scenario was parsed from."""
    @property
    def path(self) -> str | None:
        """The file it was read from, or None (``from_toml``); kept by ``replace``."""
    def replace(self, edits: Mapping[str, _Value]) -> Scenario:
        """A new scenario with the values at dotted keys (``"surface.radius"``)
        replaced, validated as a file; a dict replaces a whole table. Raises
        ScenarioError naming ``<path> (replaced: <keys>)`` and the key."""
    def to_dict(self) -> _ScenarioDict:
        """Every section and key as nested dicts, defaults filled in."""
    def to_toml(self) -> str:
        """Every section and key as TOML text, defaults filled in; from_toml reads
        it back into an equal scenario."""
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(
        self,
    ) -> tuple[Callable[[str, str | None, list[str]], Scenario], tuple[str, str | None, list[str]]]: ...

@final
class Model:
    """The arm model of a scenario: geometry, modes, constant matrices. Immutable.
    Pickles as its scenario.

    Vector arguments take lists, tuples or 1-D arrays of any numeric dtype; a
    wrong length, NaN or a non-numeric entry raises ValueError.
    """

    def __new__(cls, scenario: Scenario) -> Model: ...
    def __reduce__(self) -> tuple[type[Model], tuple[Scenario]]:
        """Pickles as ``Model(scenario)``: rebuilt bit for bit the same."""
    @property
    def dof(self) -> int:
        """Number of generalised coordinates d = 2 + n."""
    @property
    def modes(self) -> int:
        """Number of modal coordinates n: link 2's modes, plus link 1's when it is flexible."""
    def natural_frequencies(self) -> _Array:
        """Natural frequencies of link 2, rad/s, shape (n,), lowest first."""
    def mode_shape(self, j: SupportsIndex, x: npt.ArrayLike) -> _Array:
        """phi_j(x) (dimensionless), j from 0, x in [0, l2] m; same shape as x
        (0-d for a number). IndexError for a j out of range, TypeError for a j
        that is not an integer, ValueError for a bad x."""
    def mass_matrix(self, a: npt.ArrayLike) -> _Array:
        """Inertia matrix M(a), shape (d, d), symmetric positive definite."""
    def stiffness_matrix(self) -> _Array:
        """Stiffness K, shape (d, d), nonzero in the modal block only (N/m)."""
    def hamiltonian(self, a: npt.ArrayLike, p: npt.ArrayLike) -> float:
        """H(a, p) = 1/2 p^T M(a)^-1 p + V(a), J; a and p of length d."""
    def tip_position(self, a: npt.ArrayLike) -> _Array:
        """Tip position [X, Y] in the base frame, m, shape (2,)."""
    def linearize(
        self, a: npt.ArrayLike, a_dot: npt.ArrayLike, tau: npt.ArrayLike, locked: tuple[bool, bool] = ...
    ) -> _Linearization:
        """The free motion linearised at (a, a_dot, tau): A, B, C, D, eigenvalues,
        frequencies (Hz) and damping ratios of the oscillatory pairs (docs/python.md)."""

# The sampled signals of a run, N rows: the MCAP fields by name (docs/python.md, "Reading a
# log back"). The functional form, since `lambda` is a Python keyword. Shapes and units:
#   t (N,) s; theta (N, 2) rad; theta_dot (N, 2) rad/s; q (N, n) m; q_dot (N, n) m/s;
#   tip (N, 2) m, base frame; tip_deflection (N,) m, link 2's frame;
#   strain_gauge_angle (N,) rad, ((l2 - x_g)/3) w''(x_g) at arm.link2.gauge_position;
#   link1_strain_gauge_angle (N,) rad, the same on a flexible link 1 (0 if rigid);
#   energy (N,) J, the free Hamiltonian; tau (N, 2) N m, held over each period;
#   theta_desired (N, 2) rad, lambda and lambda_desired (N, 2) in the scenario's
#   lambda_form (joint: N m; cartesian: N), all zero without a controller;
#   force_desired (N,) N, the normal force the law is asked for (NaN for a law with
#   none);
#   phase: N of "free" (no controller), "approach" or "contact";
#   in_contact (N,) bool; normal_force (N,) N, >= 0 pushes the tip out of the surface;
#   radius_error (N,) m, |tip - center| minus the radius on a circle (zero without a
#   surface, NaN on a line); gap (N,) m, the tip's signed distance from the surface,
#   >= 0 on the free side (zero without a surface); tangential_force (N,) N, friction
#   on the tip along the surface tangent; slip_speed (N,) m/s, the tip's speed along
#   the tangent; stick (N,) bool, the contact sticks (rigid contact with friction);
#   the energy balance, cumulative from the first row, J (docs/model.md): work_torque,
#   dissipation_modal, dissipation_friction, dissipation_impact, contact_potential
#   (a compliant surface's spring energy), dissipation_contact, residual (N,) each.
_Log = TypedDict(
    "_Log",
    {
        "t": _Array,
        "theta": _Array,
        "theta_dot": _Array,
        "q": _Array,
        "q_dot": _Array,
        "tip": _Array,
        "tip_deflection": _Array,
        "strain_gauge_angle": _Array,
        "link1_strain_gauge_angle": _Array,
        "energy": _Array,
        "tau": _Array,
        "theta_desired": _Array,
        "lambda": _Array,
        "lambda_desired": _Array,
        "force_desired": _Array,
        "phase": list[str],
        "in_contact": npt.NDArray[np.bool_],
        "normal_force": _Array,
        "radius_error": _Array,
        "gap": _Array,
        "tangential_force": _Array,
        "slip_speed": _Array,
        "stick": npt.NDArray[np.bool_],
        "work_torque": _Array,
        "dissipation_modal": _Array,
        "dissipation_friction": _Array,
        "dissipation_impact": _Array,
        "contact_potential": _Array,
        "dissipation_contact": _Array,
        "residual": _Array,
    },
)

class _Stats(TypedDict):
    """Work counters of a simulator."""

    t: float
    samples: int
    steps: int
    rejected: int
    rhs_evals: int
    jacobians: int
    factorizations: int
    contact_events: int
    first_touch: float | None
    max_contact_radius_error: float
    # The rigid surface's impacts: the first touch's normal impulse (N s; None on
    # a compliant surface or before a touch), their count, and the sums of the
    # normal impulses of every impact and stick impulse and of |tangential|
    # stick impulses (N s).
    impact_impulse: float | None
    impacts: int
    impulse_normal_sum: float
    impulse_tangential_sum: float

class _SensorsDict(TypedDict):
    t: float
    theta: _Array
    theta_dot: _Array
    q: _Array
    q_dot: _Array
    tip: _Array
    tip_deflection: float
    strain_gauge_angle: float
    link1_strain_gauge_angle: float
    in_contact: bool
    normal_force: float

@final
class Sensors:
    """One sensor sample, as a controller sees it at a control period's start: the
    plant's true values without ``[sensors]``; with it, the measurements (and the
    modal coordinates of the static gauge inversion). ``Simulator.true_sensors()``
    gives the truth. Read-only."""

    @property
    def t(self) -> float:
        """Time of the sample, s."""
    @property
    def theta(self) -> _Array:
        """Joint angles, rad, shape (2,)."""
    @property
    def theta_dot(self) -> _Array:
        """Joint rates, rad/s, shape (2,)."""
    @property
    def q(self) -> _Array:
        """Modal coordinates of link 2, m, shape (n,)."""
    @property
    def q_dot(self) -> _Array:
        """Modal rates, m/s, shape (n,)."""
    @property
    def a(self) -> _Array:
        """[theta1, theta2, q1..qn], shape (d,)."""
    @property
    def a_dot(self) -> _Array:
        """Velocities, shape (d,)."""
    @property
    def tip(self) -> _Array:
        """Tip position [X, Y] in the base frame, m, shape (2,)."""
    @property
    def tip_deflection(self) -> float:
        """Tip deflection in link 2's frame, m."""
    @property
    def strain_gauge_angle(self) -> float:
        """Strain-gauge deflection angle of link 2, ((l2 - x_g)/3) w''(x_g), rad (unfiltered)."""
    @property
    def link1_strain_gauge_angle(self) -> float:
        """Strain-gauge deflection angle of a flexible link 1, ((l1 - x_g1)/3) w1''(x_g1),
        rad (unfiltered; 0 for a rigid link 1)."""
    @property
    def in_contact(self) -> bool:
        """Whether the tip touches the surface."""
    @property
    def normal_force(self) -> float:
        """Normal contact force, N (0 off the surface)."""
    def to_dict(self) -> _SensorsDict:
        """The attributes above as a dict."""

@final
class Simulator:
    """Time integration of a scenario from its initial state to ``duration``.
    ``step()`` and ``run()`` release the GIL; failures raise SimulationError.

    ``controller=f`` puts a Python law in the loop instead of ``controller.kind``'s:
    ``f(sensors)`` returns two torques (N m), called once per control period.
    ``residual=True`` adds the torques of ``step(tau)`` to ``controller.kind``'s own,
    period by period."""

    def __new__(
        cls,
        scenario: Scenario,
        controller: Callable[[Sensors], npt.ArrayLike] | None = None,
        *,
        residual: bool = False,
    ) -> Simulator: ...
    def step(self, tau: npt.ArrayLike | None = None) -> Sensors:
        """Advances one control period (torques held) and returns the sensors at
        its end; ``tau`` (N m) is required with ``controller.kind = "external"``,
        refused otherwise. With ``controller.kind = "none"`` (and no Python
        controller) there are no periods: it takes one integrator step, as long as
        ``sim.max_step`` and the tolerances allow (ending early at a contact
        event). No-op once finished."""
    def sensors(self) -> Sensors:
        """The sensors at the current state, without stepping: measured with a
        ``[sensors]`` table (once per period), true otherwise."""
    def true_sensors(self) -> Sensors:
        """The true state's sensors at the current state (what the law does not
        see when the scenario has ``[sensors]``)."""
    @property
    def measures(self) -> bool:
        """True when the law reads measurements (``[sensors]``)."""
    @property
    def commanded_torque(self) -> npt.NDArray[np.float64]:
        """The torques the law commanded for the last period, before the
        actuators, N m, shape (2,)."""
    def set_sensor_seed(self, seed: int) -> None:
        """Reseeds every noise source of ``[sensors]`` (before the first step or
        after ``reset()``)."""
    def reset(
        self, a: npt.ArrayLike | None = None, a_dot: npt.ArrayLike | None = None, t: float = 0.0
    ) -> None:
        """Restarts from (a, a_dot) (None: the scenario's initial state) at time t;
        the log, counters and the law's state restart too."""
    @property
    def scenario(self) -> Scenario:
        """The scenario this simulator was built from."""
    @property
    def tau(self) -> _Array:
        """Torques held over the current (last run) period, N m, shape (2,)."""
    @property
    def period(self) -> float:
        """Control period, s."""
    def run(self) -> _Log:
        """Runs to the end; returns the whole log since t = 0. Ctrl-C raises
        KeyboardInterrupt between two control periods; the simulator keeps its
        state and log, and run() or step() go on from there."""
    def log(self) -> _Log:
        """The log so far, without advancing."""
    def stats(self) -> _Stats:
        """Work counters so far."""
    @property
    def t(self) -> float:
        """Current simulated time, s."""
    @property
    def duration(self) -> float:
        """Final time, s."""
    @property
    def finished(self) -> bool:
        """True once t has reached duration."""
    @property
    def a(self) -> _Array:
        """Coordinates [theta1, theta2, q1..qn], shape (d,)."""
    @property
    def p(self) -> _Array:
        """Momenta M(a) a_dot, shape (d,)."""
    @property
    def a_dot(self) -> _Array:
        """Velocities M(a)^-1 p, shape (d,)."""
    def linearize(self) -> _Linearization | _SampledMap:
        """The linearisation at the current state: the loop over one control period
        with a law, the open-loop plant without one (docs/python.md)."""

def read_log(path: str | os.PathLike[str]) -> Log:
    """The MCAP log of ``flexarm run`` at ``path`` (either encoding, protobuf or
    JSON) as the dict ``Simulator.run()`` returns for the same scenario: the same
    keys, dtypes and shapes, the same values to the bit. A log that ends early is
    read up to its last complete record (``recovery``, and a LogRecoveredWarning).
    Raises FileNotFoundError (OSError) for a file that cannot be read and LogError
    for one that is damaged or not a flexarm log."""

def _read_log(path: str | os.PathLike[str]) -> tuple[_Log, dict[str, Any] | None, dict[str, Any] | None]: ...

# flexarm.gym's stepping engine (not public API): docs/gym.md.
@final
class _PressTrackBatch:
    """N episodes of flexarm/PressTrack-v0 or -v1 stepped together, the GIL released."""

    def __new__(
        cls,
        num_envs: int,
        *,
        control_periods: int,
        residual: bool,
        action_scale: tuple[float, float] | Sequence[float],
        weights: tuple[float, float, float, float] | Sequence[float],
        cost_scales: tuple[float, float, float] | Sequence[float],
        observation_scales: Sequence[float],
        loss_time: float,
        gap_limit: float,
        termination_penalty: float | None,
        episode_steps: int,
        threads: int = 1,
        observation_offsets: Sequence[float] | None = None,
        observation_clip: float = 1.0,
        alive_reward: float = 0.0,
        touch_deadline: float | None = None,
    ) -> _PressTrackBatch: ...
    @staticmethod
    def observation_names() -> list[str]: ...
    @staticmethod
    def info_names() -> list[str]: ...
    @property
    def num_envs(self) -> int: ...
    def reset(self, i: int, scenario: Scenario) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.ArrayLike, mask: npt.NDArray[np.bool_] | None = None
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.float64],
        list[str | None],
    ]: ...
    def render_state(self, i: int) -> dict[str, Any]: ...
