"""The README's Python example runs as written (from the repository root)."""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def python_blocks():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_python_examples():
    assert python_blocks(), "README.md has no ```python block"


@pytest.mark.parametrize("block", python_blocks())
def test_readme_python_block_runs(block, monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    if "log" in namespace:
        log = namespace["log"]
        assert log["theta"].shape[1] == 2 and len(log["t"]) == log["theta"].shape[0]
