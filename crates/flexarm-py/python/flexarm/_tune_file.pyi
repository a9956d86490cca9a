# Private: `python -m flexarm tune TUNE.toml` (docs/sweeps.md, "Tuning a law").
import os
from typing import Any

from . import Scenario

def load(path: str | os.PathLike[str]) -> tuple[Scenario, dict[str, Any]]: ...
def main(argv: list[str] | None = None) -> int: ...
