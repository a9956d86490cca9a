"""Every repository path the README, the docs and the examples name exists.

A path is named in two ways: a Markdown link (`[text](docs/x.md)`, relative to the
file that holds it) and a path in backticks that starts at one of the
repository's top-level folders (`examples/choi1998.toml`, `crates/flexarm-core/src/sim/`).
Paths a user makes (`choi1998.mcap`, `torques.csv`, `out/`) start at no such
folder and are not checked. A glob (`examples/*.toml`) must match a file.
"""

from __future__ import annotations

import glob
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOP = ("crates", "docs", "examples", "scripts", "benches", "tests", "fuzz", ".ci")
#: Paths that name what a command writes inside the repository (not committed).
MADE_BY_COMMANDS = ("fuzz/corpus/", "fuzz/artifacts/", "fuzz/logs/")

BACKTICK = re.compile(r"`([^`\s]+)`")
LINK = re.compile(r"\]\(([^)\s]+)\)")


def documents() -> list[pathlib.Path]:
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
    files += sorted((ROOT / "examples").glob("**/*.toml"))
    return [f for f in files if f.is_file()]


def clean(path: str) -> str:
    """A named path without its anchor, test id (`x.py::test_y`), line suffix
    (`x.rs:12`) or trailing punctuation; a placeholder (`fuzz/NAME.dict`)
    becomes a glob."""
    path = path.split("#", 1)[0].split("::", 1)[0]
    path = re.sub(r"\b(NAME|TARGET|KIND)\b", "*", path)
    path = re.sub(r":\d+(:\d+)?$", "", path)
    return path.rstrip(".,;:)")


def named_paths(doc: pathlib.Path) -> list[tuple[int, str, pathlib.Path]]:
    """(line, as written, resolved) for each repository path `doc` names."""
    out = []
    for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
        for m in BACKTICK.finditer(line):
            p = clean(m.group(1))
            if p.split("/", 1)[0] in TOP and "/" in p and not re.search(r"[<>{}$|=]", p):
                out.append((n, m.group(1), ROOT / p))
        if doc.suffix == ".md":
            for m in LINK.finditer(line):
                target = m.group(1)
                if re.match(r"^[a-z]+:", target) or target.startswith("#"):
                    continue
                p = clean(target)
                if p:
                    out.append((n, target, (doc.parent / p).resolve()))
    return out


def exists(path: pathlib.Path) -> bool:
    text = str(path)
    if any(c in text for c in "*?["):
        return bool(glob.glob(text))
    return path.exists()


@pytest.mark.parametrize("doc", documents(), ids=lambda d: str(d.relative_to(ROOT)))
def test_every_path_a_document_names_exists(doc: pathlib.Path) -> None:
    missing = [
        f"{doc.relative_to(ROOT)}:{n}: {written}"
        for n, written, path in named_paths(doc)
        if not exists(path) and not str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path).startswith(MADE_BY_COMMANDS)
    ]
    assert not missing, "paths named but not in the repository:\n" + "\n".join(missing)


def test_the_check_sees_paths() -> None:
    # The scan finds the paths it is meant to: the README names the paper case.
    names = [w for _, w, _ in named_paths(ROOT / "README.md")]
    assert "examples/choi1998.toml" in names, names[:20]
    assert any(w.endswith(".md") for w in names), names[:20]
