"""Simulator of a planar two-link arm whose second link is a flexible
Euler-Bernoulli beam (Choi, Lee and Thompson 1998). SI units throughout.

The classes and functions are those of the extension module ``flexarm._flexarm``
(Rust, pyo3), re-exported here; their documentation is on each of them, and the
type stub is ``__init__.pyi`` beside this file.
"""

import os
import warnings
from dataclasses import dataclass
from typing import Any

from ._flexarm import (
    LogError,
    Model,
    Scenario,
    ScenarioError,
    Sensors,
    SimulationError,
    Simulator,
    __version__,
    _read_log,
)

class LogRecoveredWarning(UserWarning):
    """``read_log`` read a log that ends early (the ``.partial`` file of a killed
    ``flexarm run``, a log cut short) up to its last complete record; the result's
    ``recovery`` says what it holds. ``flexarm recover`` writes such a log as a
    closed one."""


@dataclass(frozen=True)
class Recovery:
    """What ``read_log`` recovered of a log that ends early (docs/reliability.md,
    "Recovering a killed run")."""

    t_first: float
    """Simulated time of the first row recovered, s (NaN without rows)."""
    t_last: float
    """Simulated time of the last row recovered, s (NaN without rows)."""
    duration: float | None
    """``sim.duration`` of the scenario in the log's metadata, s (None if it has none)."""
    rows: int
    """Rows recovered."""
    dropped_rows: int
    """Rows at the end dropped for lacking some of their messages."""
    valid_bytes: int
    """Bytes of the file read, every record before them whole."""
    file_bytes: int
    """The file's size, bytes."""
    dropped: str
    """What the dropped bytes were ("an unfinished chunk (...)")."""
    message: str
    """``recovered 41.2 s of the 600 s the scenario asked for ...; the log was not closed ...``"""


class Log(dict[str, Any]):
    """The dict ``Simulator.run()`` returns, read back from a log by ``read_log``,
    and how that log ended: ``recovery`` is None for a closed log, a
    :class:`Recovery` for one that ends early."""

    recovery: Recovery | None = None
    impacts: dict[str, Any] | None = None
    """The rigid contact's events (``/arm/impact``), one entry per impact or stick
    impulse at its own time: ``t`` (s), ``normal_impulse`` and
    ``tangential_impulse`` (N s), ``energy_loss`` (J) as float64 arrays and
    ``kind`` (a list of "impact" or "stick"); None for a log without the topic (no
    rigid surface)."""

    @property
    def closed(self) -> bool:
        """Whether the log was closed (it has its summary): nothing is missing."""
        return self.recovery is None


def read_log(path: str | os.PathLike[str]) -> Log:
    """The MCAP log of ``flexarm run`` at ``path`` (either encoding, protobuf or
    JSON) as the dict ``Simulator.run()`` returns for the same scenario: the same
    keys, dtypes and shapes, the same values to the bit. A log that ends early (a
    killed run's ``.partial`` file) is read up to its last complete record: the
    result's ``recovery`` says how far, and a :class:`LogRecoveredWarning` is
    issued. Raises FileNotFoundError (OSError) for a file that cannot be read and
    LogError for one that is damaged or not a flexarm log."""
    data, recovery, impacts = _read_log(path)
    log = Log(data)
    log.impacts = impacts
    if recovery is not None:
        log.recovery = Recovery(**recovery)
        warnings.warn(f"{os.fspath(path)}: {log.recovery.message}", LogRecoveredWarning, stacklevel=2)
    return log


# Sweeps (docs/sweeps.md).
from .sweeps import Params, SweepResult, grid, metric_names, normal, read_sweep, sample, sweep, uniform

# Parameter identification (docs/identify.md); scipy is imported when it runs.
from .identification import IdentifyResult, identify

# Gain tuning (docs/sweeps.md, "Tuning a law"); scipy is imported when it runs.
from .tuning import TuneResult, tune

# The stepping engine of flexarm.gym (not part of the public API).
from ._flexarm import _PressTrackBatch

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
