"""Gain tuning: ``tune`` and its ``TuneResult`` (docs/sweeps.md, "Tuning a law")."""

import os
from collections.abc import Callable, Mapping
from typing import Any

from . import Scenario

__all__ = [
    "DEFAULT_WEIGHTS",
    "FORCE_COLUMN",
    "PENALTY_BEYOND_RANGE",
    "PENALTY_FAILED",
    "PENALTY_NO_FIGURES",
    "SCALES",
    "SUCCESS_CAP",
    "TuneResult",
    "default_objective",
    "tune",
]

DEFAULT_WEIGHTS: Mapping[str, float]
SCALES: Mapping[str, float | str]
SUCCESS_CAP: float
PENALTY_NO_FIGURES: float
PENALTY_BEYOND_RANGE: float
PENALTY_FAILED: float
FORCE_COLUMN: str

def default_objective(row: Mapping[str, Any], weights: Mapping[str, float] | None = None) -> float:
    """The per-run objective of ``tune`` (smaller is better), with its penalties."""

class TuneResult:
    best: dict[str, float]
    best_objective: float
    baseline: dict[str, float]
    baseline_objective: float
    baseline_rows: list[dict[str, Any]]
    history: list[dict[str, Any]]
    scenario: Scenario
    population: int
    generations: int
    candidates: int
    runs: int
    budget: int
    seed: int
    scales: dict[str, str]
    set_size: int
    def __init__(self, **kw: Any) -> None: ...
    @property
    def best_rows(self) -> list[dict[str, Any]]:
        """The rows of the best candidate, one per scenario of the set."""
    def to_toml(self) -> str:
        """The tuned scenario as TOML text."""

def tune(
    scenario: Scenario | str | os.PathLike[str],
    params: Mapping[str, Any],
    *,
    scenarios: Any = None,
    objective: Mapping[str, float] | Callable[[Mapping[str, Any]], float] | None = None,
    budget: int = 100,
    seed: int = 0,
    executor: Any = None,
    population: int | None = None,
    metrics: Any = None,
) -> TuneResult:
    """Tunes the values at ``params``' keys of ``scenario`` for the least mean
    objective over a set of scenarios (differential evolution, one sweep per
    generation)."""
