"""flexarm with `arm.link2.axial_shortening` against a geometrically exact beam:
Exudyn's ANCF cable elements (benches/exudyn_reference.py: exact kinematics, the
physical axial stiffness), on the two cases of docs/performance.md ("Against a
geometrically exact beam") where the second-order theory can come within the
issue's 3e-7 m of the converged beam over the whole run:

- spin2: the elbow bent, link 1 turning at 2 rad/s, free, 2 s;
- driven: the same pose from rest spun up by 4 N m at joint 1, 1 s.

Exudyn runs here at 32 elements and 2.5e-5 s (modified Newton on the increment),
whose own distance from the converged beam is known (docs/performance.md: 5.9e-8 m
on spin2, 1.5e-8 m on driven); flexarm (8 modes, rk853, rtol 1e-10) must be within
3e-7 m of the converged beam, so within 3e-7 m less that of this run. Without the
key flexarm is 2.6e-5 m and 1.9e-6 m off: the check tells the models apart.

The third case, free at 4 rad/s (7.7e-7 m with the key), is beyond what an
inextensible second-order 8-mode model reaches, for reasons docs/model.md lists;
it is in the peer comparison, not here. Exudyn is optional: scripts/test.sh
installs it with pip where it can, and this module is skipped without it. About
10 s of CPU.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip(
    "exudyn",
    reason="Exudyn (PyPI `exudyn`) is not installed: the geometrically exact reference of the axial-shortening "
    "check cannot run (scripts/test.sh installs it with pip where the platform has a wheel)",
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches"))
import axial_gap as ag  # noqa: E402  (benches/ is not a package)
import exudyn_reference as er  # noqa: E402

TOLERANCE = 3e-7  # m: issue 30's tolerance on the tip against the converged beam
ELEMENTS, STEP = 32, 2.5e-5
# Exudyn at (ELEMENTS, STEP) against its converged run (docs/performance.md), m.
EXUDYN_OWN_ERROR = {"spin2": 5.9e-8, "driven": 1.5e-8}


@pytest.mark.parametrize("name", ["spin2", "driven"])
def test_the_key_brings_the_tip_within_tolerance_of_the_exact_beam(name: str) -> None:
    case = er.CASES[name]
    exact, cpu, _ = er.simulate(er.arm_params(), case, ELEMENTS, STEP, newton="increment")
    on = ag.flexarm_tip(case, 8, 1e-10, 1e-12, extra={"arm.link2.axial_shortening": True})
    off = ag.flexarm_tip(case, 8, 1e-10, 1e-12)
    assert len(on) == len(exact) == int(round(case.duration / er.SAMPLE)) + 1
    err_on, err_off = ag.error(on, exact).max(), ag.error(off, exact).max()
    print(f"{name}: Exudyn {ELEMENTS} elements at {STEP:g} s ({cpu:.1f} s CPU); flexarm 8 modes, max |tip - "
          f"Exudyn's tip| over the run: {err_on:.2e} m with the key, {err_off:.2e} m without")
    assert err_on < TOLERANCE - EXUDYN_OWN_ERROR[name], f"{name}: {err_on:.3e} m"
    assert err_off > 20 * err_on, f"{name}: without the key {err_off:.3e} m"
