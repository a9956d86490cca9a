"""examples/notebook_paper_case.py: importing it runs nothing, and its helpers work on
a free-motion log. Its whole run (the paper case, examples/choi1998.toml) is not
repeated here: the paper case's figures and numbers are tested in Rust
(tests/paper.rs). The figures need matplotlib, a test requirement (tests/python/requirements.txt)."""

import importlib.util
from pathlib import Path

import pytest

import flexarm
from test_mcap_log import ROOT

PATH = ROOT / "examples" / "notebook_paper_case.py"


def load_notebook():
    spec = importlib.util.spec_from_file_location("notebook_paper_case", PATH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def short_free_run(tmp_path: Path) -> Path:
    text = (ROOT / "examples" / "free-vibration.toml").read_text().replace("duration = 5.0", "duration = 0.2")
    assert "duration = 0.2" in text
    path = tmp_path / "free.toml"
    path.write_text(text)
    return path


def test_notebook_imports_without_running(capsys):
    nb = load_notebook()
    assert nb.SCENARIO == ROOT / "examples" / "choi1998.toml" and nb.SCENARIO.is_file()
    assert callable(nb.main) and callable(nb.paper_figures)
    assert capsys.readouterr().out == ""


def test_notebook_helpers_on_a_free_run(tmp_path):
    nb = load_notebook()
    sc, log = nb.simulate(short_free_run(tmp_path))
    assert len(log["t"]) == 101
    assert nb.surface_radius(sc) is None and nb.contact_switch(log) is None
    assert nb.surface_radius(flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")) == 0.5


def test_notebook_draws_the_figures(tmp_path):
    pytest.importorskip("matplotlib", reason="matplotlib draws the figures: pip install -r tests/python/requirements.txt")
    nb = load_notebook()
    out = tmp_path / "plots"
    assert nb.main(["notebook", str(out), str(short_free_run(tmp_path))]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["fig3_joint_angles.png", "fig4a_tip_path.png", "fig4b_contact_force.png",
                     "fig5_tip_deflection.png", "fig6_torques.png"]
    for p in out.iterdir():
        assert p.read_bytes().startswith(b"\x89PNG") and p.stat().st_size > 10_000
