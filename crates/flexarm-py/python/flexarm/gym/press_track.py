"""``flexarm/PressTrack-v0``: press the tip on the surface with a set force while
tracking a motion along it (docs/gym.md defines it in full).

The episode's stepping (control periods, reward, observation, termination) is
done in Rust by ``flexarm._PressTrackBatch``, the same code for this single
environment (one slot) and the native vector environment (N slots,
``flexarm.gym.vector``), so that both give the same numbers to the bit. This
module holds what runs once per episode (drawing the targets, building the
scenario) and the definitions both environments share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

import flexarm
from flexarm import _PressTrackBatch

from .render import draw_frame

#: The paper case (``examples/choi1998.toml``): the arm, the circle of 0.5 m about
#: joint 1, rigid contact, a 1 kHz law. The environment replaces the law, the
#: targets, the initial state and the duration.
PAPER_CASE = """\
name = "press-track"

[arm.link1]
mass = 10.0
length = 0.5
inertia = 1.6
com = 0.25

[arm.link2]
length = 0.5
density = 2800.0
area = 1.43e-4
area_moment = 4.77e-11
youngs_modulus = 70.0e9
tip_mass = 0.02
modes = 2
boundary = "clamped-mass"
damping_ratio = 0.0
hub_inertia = 0.0

[surface]
shape = "circle"
radius = 0.5
side = "outside"

[contact]
model = "rigid"

[controller]
kind = "hybrid"
rate_hz = 1000.0

[initial]
theta = [0.0, 2.0]

[sim]
duration = 3.0
integrator = "rk45"
rtol = 1.0e-8
atol = 1.0e-10
"""

#: The observation, in order: (name, unit, scale, meaning). Entry i of the
#: observation is ``raw_i / scale``, clipped to [-1, 1]; the scales are about the
#: largest magnitudes of a working episode, so clipping marks a state far off the
#: task. The raw values are read at the end of the step's last control period.
OBSERVATION: tuple[tuple[str, str, float, str], ...] = (
    ("force_error", "N", 5.0, "normal force F minus the set force F*"),
    ("force_desired", "N", 5.0, "the set force F* (an episode target)"),
    ("tracking_error", "m", 0.1, "arc length of the tip minus the reference s*(t), the shortest way round"),
    ("speed_error", "m/s", 1.0, "tip speed along the surface's tangent minus the reference's"),
    ("speed_desired", "m/s", 1.0, "the reference's speed R theta1_rate* along the surface (an episode target)"),
    ("gap", "m", 0.1, "the tip's signed distance from the surface (>= 0 on the free side)"),
    ("gap_rate", "m/s", 1.0, "the tip's speed along the surface normal, into the free side"),
    ("elbow_error", "rad", 1.0, "theta2 minus the undeformed arm's elbow with its tip on the circle"),
    ("theta1_rate", "rad/s", 5.0, "joint 1 rate"),
    ("theta2_rate", "rad/s", 5.0, "joint 2 rate"),
    ("tip_deflection", "m", 0.1, "tip deflection of link 2, in its rotating frame"),
    ("tip_deflection_rate", "m/s", 1.0, "its rate"),
    ("in_contact", "1", 1.0, "1 while the tip touches the surface, else 0"),
    ("base_torque1", "N m", 20.0, "the base law's tau1 of the last period (residual mode; 0 in torque mode)"),
    ("base_torque2", "N m", 5.0, "the base law's tau2 of the last period (residual mode; 0 in torque mode)"),
    ("last_action1", "1", 1.0, "the last action, clipped to [-1, 1]"),
    ("last_action2", "1", 1.0, "the last action, clipped to [-1, 1]"),
    ("time_fraction", "1", 1.0, "t over the episode's duration"),
    ("surface_radius", "m", 1.0, "the circle's radius R (an episode target)"),
)

if tuple(name for name, *_ in OBSERVATION) != tuple(_PressTrackBatch.observation_names()):
    raise ImportError("flexarm.gym: the observation table does not match the extension module's; reinstall flexarm")

#: ``flexarm/PressTrack-v1``'s observation, in order: (name, unit, offset, scale).
#: Entry i is ``(raw_i - offset) / scale``, clipped to [-5, 5]: each scale is
#: about one standard deviation to the 99th percentile of the entry over working
#: episodes (the zero, a pressing and small random residuals, seeds 0 to 5;
#: docs/gym.md), so that a default learner sees entries of order 1; the targets
#: and the time are centred on their ranges (``None``: the centre and half-width
#: of the episode's range of that target, [-1, 1]).
OBSERVATION_V1: tuple[tuple[str, str, float | None, float | None], ...] = (
    ("force_error", "N", 0.0, 0.5),
    ("force_desired", "N", None, None),
    ("tracking_error", "m", 0.0, 0.01),
    ("speed_error", "m/s", 0.0, 0.1),
    ("speed_desired", "m/s", None, None),
    ("gap", "m", 0.0, 0.01),
    ("gap_rate", "m/s", 0.0, 0.1),
    ("elbow_error", "rad", 0.0, 0.05),
    ("theta1_rate", "rad/s", 0.0, 0.5),
    ("theta2_rate", "rad/s", 0.0, 1.0),
    ("tip_deflection", "m", 0.0, 0.02),
    ("tip_deflection_rate", "m/s", 0.0, 0.5),
    ("in_contact", "1", 0.5, 0.5),
    ("base_torque1", "N m", 0.0, 5.0),
    ("base_torque2", "N m", 0.0, 1.0),
    ("last_action1", "1", 0.0, 1.0),
    ("last_action2", "1", 0.0, 1.0),
    ("time_fraction", "1", 0.5, 0.5),
    ("surface_radius", "m", None, None),
)

#: The observation's bound in each version: v0 clips to [-1, 1], v1 to [-5, 5].
OBSERVATION_CLIP = {0: 1.0, 1: 5.0}

#: The defaults that differ between the versions (docs/gym.md, "Versions").
VERSION_DEFAULTS: dict[int, dict[str, Any]] = {
    0: {
        "residual_scale": (2.0, 0.5),
        "force_weight": 1.0,
        "tracking_weight": 1.0,
        "effort_weight": 0.1,
        "vibration_weight": 0.1,
        "termination_penalty": None,
        "alive_reward": 0.0,
        "touch_deadline": None,
    },
    1: {
        "residual_scale": (2.0, 2.0),
        "force_weight": 0.45,
        "tracking_weight": 0.45,
        "effort_weight": 0.05,
        "vibration_weight": 0.05,
        "termination_penalty": 0.0,
        "alive_reward": 1.0,
        "touch_deadline": 1.5,
    },
}

_UNSET: Any = object()

#: The per-step info keys (floats unless said): the reward's weighted parts
#: (each <= 0, summing with ``termination_penalty`` to the reward), the normal
#: force (N), the tracking error (m), the time (s), ``in_contact`` and
#: ``lost_surface`` (bools); ``error`` (str) only when the simulation failed.
INFO_KEYS: tuple[str, ...] = tuple(_PressTrackBatch.info_names())
_BOOL_INFO = frozenset({"in_contact", "lost_surface"})

def as_actions(action: npt.ArrayLike, rows: int) -> npt.NDArray[np.float64]:
    """``action`` as a (rows, 2) float64 array. Complex, text, bytes and dates are a
    TypeError (numpy's cast to float would drop an imaginary part or parse
    strings), as in the rest of the API; a wrong size a ValueError."""
    arr = np.asarray(action)
    odd = "cUSMmV"
    if arr.dtype.kind in odd or (
        arr.dtype.kind == "O"
        and any(isinstance(x, (str, bytes, complex)) or getattr(getattr(x, "dtype", None), "kind", "") in odd
                for x in arr.ravel())
    ):
        raise TypeError(f"actions must be real numbers, got {arr.dtype} values: {action!r:.60}")
    return np.asarray(arr, dtype=np.float64).reshape(rows, 2)


def _range(name: str, value: Sequence[float], low: float, high: float | None = None) -> tuple[float, float]:
    """A (lo, hi) range of finite floats with low <= lo <= hi (<= high)."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high) of numbers, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi and (high is None or hi <= high)):
        bound = f"{low} <= low <= high" + (f" <= {high}" if high is not None else "")
        raise ValueError(f"{name} must be finite with {bound}, got ({lo}, {hi})")
    return lo, hi


def _pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0):
        raise ValueError(f"{name} must be two finite numbers > 0, got ({a}, {b})")
    return a, b


@dataclass(frozen=True)
class Targets:
    """One episode's targets, drawn at reset."""

    force_desired: float
    """Set normal force F*, N."""
    speed_desired: float
    """Speed of the tangential reference along the surface, m/s."""
    surface_radius: float
    """Radius R of the circle about joint 1, m."""
    initial_gap: float
    """The undeformed tip's distance from the surface at t = 0, m (arm at rest)."""


class PressTrackTask:
    """The settings of ``flexarm/PressTrack-v0`` shared by the single and the vector
    environment: the kwargs, checked, the base scenario and the batch settings.
    See :class:`PressTrackEnv` for the kwargs."""

    def __init__(
        self,
        *,
        scenario: flexarm.Scenario | str | None = None,
        action_mode: Literal["residual", "torque"] = "residual",
        base_controller: str = "hybrid",
        control_hz: float = 100.0,
        episode_seconds: float = 3.0,
        force_range: Sequence[float] = (0.5, 2.0),
        speed_range: Sequence[float] = (0.1, 0.3),
        radius_range: Sequence[float] = (0.45, 0.6),
        initial_gap_range: Sequence[float] = (0.002, 0.02),
        residual_scale: Sequence[float] = _UNSET,
        torque_scale: Sequence[float] = (15.0, 3.0),
        force_weight: float = _UNSET,
        tracking_weight: float = _UNSET,
        effort_weight: float = _UNSET,
        vibration_weight: float = _UNSET,
        force_scale: float = 1.0,
        tracking_scale: float = 0.01,
        vibration_scale: float = 0.05,
        loss_time: float = 0.1,
        gap_limit: float = 0.02,
        termination_penalty: float | None = _UNSET,
        alive_reward: float = _UNSET,
        touch_deadline: float | None = _UNSET,
        version: int = 0,
    ) -> None:
        if version not in VERSION_DEFAULTS:
            raise ValueError(f"version must be one of {sorted(VERSION_DEFAULTS)}, got {version!r}")
        self.version = int(version)
        defaults = VERSION_DEFAULTS[self.version]
        residual_scale = defaults["residual_scale"] if residual_scale is _UNSET else residual_scale
        force_weight = defaults["force_weight"] if force_weight is _UNSET else force_weight
        tracking_weight = defaults["tracking_weight"] if tracking_weight is _UNSET else tracking_weight
        effort_weight = defaults["effort_weight"] if effort_weight is _UNSET else effort_weight
        vibration_weight = defaults["vibration_weight"] if vibration_weight is _UNSET else vibration_weight
        if termination_penalty is _UNSET:
            termination_penalty = defaults["termination_penalty"]
        alive_reward = defaults["alive_reward"] if alive_reward is _UNSET else alive_reward
        touch_deadline = defaults["touch_deadline"] if touch_deadline is _UNSET else touch_deadline
        if scenario is None:
            base = flexarm.Scenario.from_toml(PAPER_CASE)
        elif isinstance(scenario, flexarm.Scenario):
            base = scenario
        else:
            base = flexarm.Scenario.load(scenario)
        if action_mode not in ("residual", "torque"):
            raise ValueError(f'action_mode must be "residual" or "torque", got {action_mode!r}')
        if action_mode == "residual" and base_controller == "external":
            raise ValueError('base_controller cannot be "external" (use action_mode="torque" for plain torques)')
        self.action_mode: Literal["residual", "torque"] = action_mode
        self.base_controller = str(base_controller)
        d = base.to_dict()
        if "lambda_desired" in d["controller"]:
            # The episode's set force is controller.force_desired, which the reward
            # judges the force against; an override would make the Hamiltonian laws
            # press with another.
            raise ValueError(
                "the scenario sets controller.lambda_desired (the Hamiltonian laws' override of the set force): "
                "leave it out, the environment sets controller.force_desired each episode"
            )
        rate_hz = float(d["controller"]["rate_hz"])
        if not (rate_hz > 0):
            raise ValueError(f"the scenario's controller.rate_hz must be > 0 (the control periods), got {rate_hz}")
        control_hz = float(control_hz)
        k = rate_hz / control_hz if control_hz > 0 and math.isfinite(control_hz) else float("nan")
        if not (k >= 1 and abs(k - round(k)) < 1e-9):
            raise ValueError(
                f"control_hz must divide controller.rate_hz = {rate_hz} Hz into a whole number of control periods "
                f"per step (e.g. {rate_hz / 10:g} Hz: 10 periods), got {control_hz}"
            )
        self.control_hz = control_hz
        self.periods_per_step = int(round(k))
        episode_seconds = float(episode_seconds)
        steps = round(episode_seconds * control_hz) if math.isfinite(episode_seconds) else 0
        if steps < 1:
            raise ValueError(f"episode_seconds must be at least one step (1 / control_hz = {1 / control_hz} s), got {episode_seconds}")
        self.episode_steps = int(steps)
        self.duration = self.episode_steps * self.periods_per_step / rate_hz
        self.l1 = float(d["arm"]["link1"]["length"])
        self.l2 = float(d["arm"]["link2"]["length"])
        self.modes = int(d["arm"]["link2"]["modes"])
        reach = (abs(self.l1 - self.l2), self.l1 + self.l2)
        self.force_range = _range("force_range", force_range, 0.0)
        self.speed_range = _range("speed_range", speed_range, -math.inf)
        self.radius_range = _range("radius_range", radius_range, 0.0)
        self.initial_gap_range = _range("initial_gap_range", initial_gap_range, 0.0)
        lo, hi = self.radius_range[0], self.radius_range[1] + self.initial_gap_range[1]
        if not (reach[0] < lo and hi < reach[1]):
            raise ValueError(
                f"radius_range plus initial_gap_range must stay inside the arm's reach {reach[0]} < r < {reach[1]} m, "
                f"got {lo} ..= {hi} m"
            )
        self.action_scale = _pair("residual_scale" if action_mode == "residual" else "torque_scale",
                                  residual_scale if action_mode == "residual" else torque_scale)
        self.weights = tuple(float(w) for w in (force_weight, tracking_weight, effort_weight, vibration_weight))
        self.cost_scales = (float(force_scale), float(tracking_scale), float(vibration_scale))
        self.loss_time = float(loss_time)
        self.gap_limit = float(gap_limit)
        self.termination_penalty = None if termination_penalty is None else float(termination_penalty)
        self.alive_reward = float(alive_reward)
        if not (math.isfinite(self.alive_reward) and self.alive_reward >= 0):
            raise ValueError(f"alive_reward must be finite and >= 0, got {alive_reward}")
        self.touch_deadline = None if touch_deadline is None else float(touch_deadline)
        self.observation_offsets, self.observation_scales = self._observation_scaling()
        self.observation_clip = OBSERVATION_CLIP[self.version]
        # The edits every episode shares, made once.
        kind = self.base_controller if action_mode == "residual" else "external"
        self.scenario = base.replace(
            {
                "controller.kind": kind,
                "sim.duration": self.duration,
                # One log row at each end: the environment reads the sensors.
                "sim.log_rate_hz": 1.0 / self.duration,
            }
        )
        # The shapes of link 2 for the drawing (the arm never changes).
        model = flexarm.Model(self.scenario)
        self.shape_x = np.linspace(0.0, self.l2, 17)
        self.shapes = np.array([model.mode_shape(j, self.shape_x) for j in range(self.modes)])

    def _observation_scaling(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The offsets and scales of the observation's entries in this version."""
        if self.version == 0:
            return (0.0,) * len(OBSERVATION), tuple(scale for _, _, scale, _ in OBSERVATION)
        ranges = {"force_desired": self.force_range, "speed_desired": self.speed_range, "surface_radius": self.radius_range}
        offsets, scales = [], []
        for name, _, offset, scale in OBSERVATION_V1:
            if offset is None or scale is None:
                lo, hi = ranges[name]
                offset, scale = 0.5 * (lo + hi), (0.5 * (hi - lo) if hi > lo else 1.0)
            offsets.append(float(offset))
            scales.append(float(scale))
        return tuple(offsets), tuple(scales)

    def check_time_limit(self, max_episode_steps: int | None) -> None:
        """Refuses, for the native vector environment (which applies no
        ``TimeLimit``), a ``max_episode_steps`` shorter than the episode's own
        length (``episode_seconds * control_hz`` steps, where it truncates
        itself): the spec would promise a limit the environment does not keep.
        A longer one is never reached."""
        if max_episode_steps is not None and 0 < int(max_episode_steps) < self.episode_steps:
            raise ValueError(
                f"max_episode_steps = {max_episode_steps} is shorter than the episode's {self.episode_steps} steps "
                f"(episode_seconds = {self.duration:g} s at control_hz = {self.control_hz:g} Hz), and the native vector "
                f"environment truncates at its episode's end: pass max_episode_steps={self.episode_steps} to "
                f"gymnasium.make_vec with these settings, or a shorter episode_seconds"
            )

    def batch(self, num_envs: int, threads: int = 1) -> _PressTrackBatch:
        """The Rust engine of ``num_envs`` slots with these settings."""
        return _PressTrackBatch(
            num_envs,
            control_periods=self.periods_per_step,
            residual=self.action_mode == "residual",
            action_scale=self.action_scale,
            weights=self.weights,
            cost_scales=self.cost_scales,
            observation_scales=list(self.observation_scales),
            observation_offsets=list(self.observation_offsets),
            observation_clip=self.observation_clip,
            alive_reward=self.alive_reward,
            touch_deadline=self.touch_deadline,
            loss_time=self.loss_time,
            gap_limit=self.gap_limit,
            termination_penalty=self.termination_penalty,
            episode_steps=self.episode_steps,
            threads=threads,
        )

    def observation_space(self) -> spaces.Space[npt.NDArray[np.float32]]:
        """``Box(-c, c, (19,), float32)``: c = 1 in v0, 5 in v1."""
        c = self.observation_clip
        return cast("spaces.Space[npt.NDArray[np.float32]]", spaces.Box(-c, c, (len(OBSERVATION),), np.float32))

    def action_space(self) -> spaces.Space[npt.NDArray[np.float32]]:
        """``Box(-1, 1, (2,), float32)``."""
        return cast("spaces.Space[npt.NDArray[np.float32]]", spaces.Box(-1.0, 1.0, (2,), np.float32))

    def draw(self, rng: np.random.Generator) -> Targets:
        """The targets of an episode, drawn uniformly from the ranges, in this order."""
        return Targets(
            force_desired=float(rng.uniform(*self.force_range)),
            speed_desired=float(rng.uniform(*self.speed_range)),
            surface_radius=float(rng.uniform(*self.radius_range)),
            initial_gap=float(rng.uniform(*self.initial_gap_range)),
        )

    def episode_scenario(self, targets: Targets, sensor_seed: int | None = None) -> flexarm.Scenario:
        """The scenario of an episode: the set force (``controller.force_desired``,
        what every law presses with and the reward judges the force against),
        the circle's radius, the arm at rest with theta1 = 0 and its undeformed
        tip ``initial_gap`` outside the circle (elbow on the positive branch), and
        the reference theta1*(t) = offset + (v* / R) t starting at the tip, so
        the tracking error is zero at t = 0. ``sensor_seed`` (an int >= 0; a
        scenario with ``[sensors]`` only) replaces ``sensors.seed``: that
        episode's noise realisation; None keeps the scenario's."""
        l1, l2, r = self.l1, self.l2, targets.surface_radius
        r0 = r + targets.initial_gap
        theta2 = math.acos((r0 * r0 - l1 * l1 - l2 * l2) / (2 * l1 * l2))
        elbow = math.acos((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2))
        phi0 = math.atan2(l2 * math.sin(theta2), l1 + l2 * math.cos(theta2))
        beta = math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
        f = targets.force_desired
        zeros = [0.0] * self.modes
        edits: dict[str, Any] = {
            "controller.force_desired": f,
            "controller.theta1_desired": {"offset": phi0 - beta, "rate": targets.speed_desired / r},
            "surface.radius": r,
            "initial.theta": [0.0, theta2],
            "initial.theta_dot": [0.0, 0.0],
            "initial.q": zeros,
            "initial.q_dot": zeros,
        }
        if sensor_seed is not None:
            edits["sensors.seed"] = self.check_sensor_seed(sensor_seed)
        return self.scenario.replace(edits)

    @property
    def has_sensors(self) -> bool:
        """Whether the scenario has a ``[sensors]`` table: the environment then
        observes the measured signals (docs/gym.md, "Observation")."""
        return "sensors" in self.scenario.to_dict()

    def check_sensor_seed(self, seed: object) -> int:
        """``seed`` as the ``sensors.seed`` of an episode: an int >= 0, with a
        ``[sensors]`` table in the scenario; ValueError (TypeError for a non-int)
        otherwise."""
        if not self.has_sensors:
            raise ValueError(
                "options['sensor_seed'] needs a scenario with a [sensors] table (docs/scenario.md): "
                "without it the environment observes the true state and there is no noise to seed"
            )
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise TypeError(f"options['sensor_seed'] must be an int >= 0, got {seed!r}")
        if not 0 <= int(seed) < 2**63:
            raise ValueError(f"options['sensor_seed'] must be an int in 0 ..= 2^63 - 1, got {seed}")
        return int(seed)


def reset_info(targets: Targets) -> dict[str, Any]:
    """The info dict of a reset: the episode's targets."""
    return {
        "force_desired": targets.force_desired,
        "speed_desired": targets.speed_desired,
        "surface_radius": targets.surface_radius,
        "initial_gap": targets.initial_gap,
    }


def step_info(row: npt.NDArray[np.float64], error: str | None) -> dict[str, Any]:
    """The info dict of a step from its row of the batch's info array."""
    info: dict[str, Any] = {}
    for key, value in zip(INFO_KEYS, row.tolist()):
        info[key] = bool(value) if key in _BOOL_INFO else value
    if error is not None:
        info["error"] = error
    return info


class PressTrackEnv(gymnasium.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """Press the tip of the flexible arm on a circle about joint 1 with a set
    force F* while its tip tracks a reference moving along the circle.

    Each episode draws its targets uniformly from the ranges (with the env's
    ``np_random``): F* from ``force_range`` (N), the reference's speed along the
    circle from ``speed_range`` (m/s), the radius R from ``radius_range`` (m) and
    the arm's start, at rest, its tip ``initial_gap_range`` (m) outside the circle.

    **Action** ``Box(-1, 1, (2,), float32)``, clipped to [-1, 1], held for
    ``k = controller.rate_hz / control_hz`` control periods (10 by default). With
    ``action_mode="residual"`` (the default) the torques are the base law's
    (``base_controller``, a ``controller.kind``: "hybrid" by default) plus
    ``residual_scale * action`` (N m), both of the same period; with
    ``action_mode="torque"`` they are ``torque_scale * action``.

    **Observation** 19 entries (``flexarm.gym.OBSERVATION``'s names): in v0 each
    ``raw / scale`` clipped to [-1, 1] (``Box(-1, 1)``), in v1 ``(raw - offset) /
    scale`` clipped to [-5, 5] (``Box(-5, 5)``, ``flexarm.gym.OBSERVATION_V1``),
    read at the end of the step.

    **Reward**: ``alive_reward`` (v1: 1; v0: 0) plus the mean over the step's
    periods of ``-(force_weight c(dF / force_scale) + tracking_weight c(e /
    tracking_scale) + effort_weight |action|^2 / 2 + vibration_weight c(dE_dot /
    vibration_scale))`` with ``c(x) = x^2 / (1 + x^2)``, each part in ``info``
    (``reward_force``, ...), and at termination ``- termination_penalty`` (v1: 0;
    v0's default None: the sum of the weights times the steps left, the worst the
    rest of the episode could cost). ``version`` (0 or 1) selects the defaults
    that differ (``flexarm.gym.VERSION_DEFAULTS``); the registrations set it.

    **Termination**: a failed simulation (``info["error"]`` holds the message) or,
    after the first touch, the tip off the surface for more than ``loss_time`` s
    or farther than ``gap_limit`` m from it, or no touch by ``touch_deadline`` s
    (v1: 1.5 s; v0: None) (``info["lost_surface"]``).
    **Truncation** at ``episode_seconds`` (``episode_seconds * control_hz``
    steps: 300 for the defaults, the registered ``max_episode_steps``; with a
    longer episode pass the matching ``max_episode_steps`` to ``gymnasium.make``,
    whose ``TimeLimit`` would cut it at 300 steps otherwise).

    ``render_mode="rgb_array"``: ``render()`` draws the arm, the surface, the
    reference point and the contact force into a ``(render_size, render_size, 3)``
    uint8 array with NumPy alone. docs/gym.md has the whole definition.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, render_mode: str | None = None, render_size: int = 256, **kwargs: Any) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f'render_mode must be None or "rgb_array", got {render_mode!r}')
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.task = PressTrackTask(**kwargs)
        self.observation_space = self.task.observation_space()
        self.action_space = self.task.action_space()
        self.metadata = dict(self.metadata, render_fps=self.task.control_hz)
        self._batch = self.task.batch(1)
        self._reset_done = False
        self.targets: Targets | None = None

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        sensor_seed = None if options is None else options.get("sensor_seed")
        if sensor_seed is not None:
            sensor_seed = self.task.check_sensor_seed(sensor_seed)
        self.targets = self.task.draw(self.np_random)
        obs = self._batch.reset(0, self.task.episode_scenario(self.targets, sensor_seed))
        self._reset_done = True
        return obs, reset_info(self.targets)

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if not self._reset_done:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        act = as_actions(action, 1)
        obs, reward, terminated, truncated, info, errors = self._batch.step(act)
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), step_info(info[0], errors[0])

    def render(self) -> npt.NDArray[np.uint8] | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        if not self._reset_done:
            raise gymnasium.error.ResetNeeded("call reset() before render()")
        return draw_frame(self._batch.render_state(0), self.task, self.render_size)
