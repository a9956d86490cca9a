"""Many runs of one scenario: ``grid``, ``sample`` and ``sweep`` (docs/sweeps.md)."""

import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any, overload

import numpy as np

from . import Scenario

__all__ = [
    "Normal",
    "Params",
    "SweepResult",
    "Uniform",
    "grid",
    "metric_names",
    "normal",
    "read_sweep",
    "sample",
    "sweep",
    "uniform",
]

def metric_names() -> tuple[str, ...]: ...
def _kind(executor: Any) -> str: ...

class Uniform:
    low: float
    high: float
    def __init__(self, low: float, high: float) -> None: ...
    def draw(self, rng: np.random.Generator, n: int) -> list[float]: ...
    def spec(self) -> dict[str, Any]: ...

class Normal:
    mean: float
    std: float
    def __init__(self, mean: float, std: float) -> None: ...
    def draw(self, rng: np.random.Generator, n: int) -> list[float]: ...
    def spec(self) -> dict[str, Any]: ...

def uniform(low: float, high: float) -> Uniform: ...
def normal(mean: float, std: float) -> Normal: ...

class Params(Sequence[dict[str, Any]]):
    rows: list[dict[str, Any]]
    spec: dict[str, Any]
    seed: int | None
    def __init__(
        self, rows: Iterable[Mapping[str, Any]], spec: Mapping[str, Any] | None = None, seed: int | None = None
    ) -> None: ...
    def __len__(self) -> int: ...
    @overload
    def __getitem__(self, i: int) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, i: slice) -> list[dict[str, Any]]: ...
    def __iter__(self) -> Iterator[dict[str, Any]]: ...

def grid(axes: Mapping[str, Sequence[Any]] | None = None, /, **kwargs: Sequence[Any]) -> Params: ...
def sample(n: int, distributions: Mapping[str, Any] | None = None, /, *, seed: int, **kwargs: Any) -> Params: ...

class SweepResult:
    rows: list[dict[str, Any]]
    param_keys: list[str]
    metrics: list[str]
    scenario: str
    spec: dict[str, Any]
    seed: int | None
    version: str
    def __init__(
        self,
        rows: list[dict[str, Any]],
        param_keys: Sequence[str],
        metrics: Sequence[str],
        scenario: str,
        spec: Mapping[str, Any],
        seed: int | None,
        version: str = ...,
    ) -> None: ...
    @property
    def columns(self) -> list[str]: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> dict[str, Any]: ...
    def __iter__(self) -> Iterator[dict[str, Any]]: ...
    def column(self, name: str) -> list[Any]: ...
    @property
    def failed(self) -> list[dict[str, Any]]: ...
    @property
    def beyond_linear_range(self) -> list[dict[str, Any]]: ...
    @property
    def succeeded(self) -> list[dict[str, Any]]: ...
    def metadata(self) -> dict[str, str]: ...
    def to_arrow(self) -> Any: ...
    def to_pandas(self) -> Any: ...
    def to_polars(self) -> Any: ...
    def write_parquet(self, path: str | os.PathLike[str]) -> None: ...

def read_sweep(path: str | os.PathLike[str]) -> SweepResult: ...

# A metric: a built-in name (metric_names()) or a callable of the run's log.
_Metric = str | Callable[[dict[str, Any]], Any]

def sweep(
    scenario: Scenario | str | os.PathLike[str],
    params: Iterable[Mapping[str, Any]],
    metrics: _Metric | Sequence[_Metric] | Mapping[str, _Metric] | None = None,
    executor: Any = None,
    chunksize: int | None = None,
    seed: int | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    *,
    threads: int | None = None,
    keep_logs: bool = False,
) -> SweepResult: ...
