"""Parameter identification: ``identify`` and its ``IdentifyResult`` (docs/identify.md)."""

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import Scenario

__all__ = ["IdentifyResult", "identify"]

_Array = npt.NDArray[np.float64]

class IdentifyResult:
    keys: list[str]
    estimate: dict[str, float]
    initial: dict[str, float]
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    covariance: _Array
    correlation: _Array
    condition_number: float
    singular_values: _Array
    directions: list[dict[str, float]]
    warnings: list[str]
    residuals: list[dict[str, Any]]
    modal: list[dict[str, Any]]
    chi2: float
    dof: int
    reduced_chi2: float
    scale: str
    p_value: float | None
    success: bool
    message: str
    nfev: int
    evaluations: int
    jacobian: _Array
    log_scale: dict[str, bool]
    scenario: Scenario | None
    def __init__(self) -> None: ...
    def to_toml(self) -> str: ...
    def summary(self) -> str: ...
    def predict(self, f: Callable[[dict[str, float]], Any], executor: Any = None) -> dict[str, _Array]: ...
    def profile(
        self, key: str, values: Sequence[float] | None = None, n: int = 11, executor: Any = None
    ) -> dict[str, Any]: ...

def identify(
    scenario: Scenario | str | Any,
    params: Mapping[str, Any],
    *,
    data: Sequence[Mapping[str, Any]] = (),
    modes: Sequence[Mapping[str, Any]] = (),
    executor: Any = None,
    absolute_sigma: bool = False,
    jac: str = "2-point",
    diff_step: float = 1e-3,
    max_nfev: int | None = None,
    ftol: float = 1e-8,
    xtol: float = 1e-8,
    gtol: float = 1e-8,
    condition_warn: float = 100.0,
    verbose: int = 0,
) -> IdentifyResult: ...
