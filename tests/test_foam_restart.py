"""A case stopped between its field write and that step's forceCoeffs row continues to the loads of
an uninterrupted run (the flaky Dask test of issue 18, made deterministic).

pimpleFoam writes a step's fields (``runTime.write()``) and only then, at the top of its next loop
(``runTime.run()``), runs the function objects, forceCoeffs' row of that step among them. A solver
killed in between (SIGKILL'd as soon as its time folder is whole: 2 of 8 tries here) leaves a whole
time folder and no row for its time; continued from that folder, the solver starts at the next
step, so the row was never written and the loads read back interpolated it (CI: |dCN| 1.8e-4 at the
restart time, the mean of its neighbours). The stopped state is made here by hand: the solver run
to the write, its last row cut off, as the kill leaves it; needs OpenFOAM (see conftest).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import openfoam_or_skip

from rbfnet import maneuvers as mv
from rbfnet.aero import foamcase
from rbfnet.aero import openfoam as of
from rbfnet.aero.ogrid import OGrid
from rbfnet.conditions import Condition

COARSE = OGrid(n_around=80, n_radial=30, first_cell=1e-3, radius=15.0)
COND = Condition(mach=0.3)
TC = COND.chord_m / COND.velocity_mps


def _plan() -> of.CasePlan:
    """50 steps (2 c/V) of pitching at k = 0.1 on the coarse mesh, no spin-up, a write every 10."""
    m = mv.parse(f"harmonic-pitch:alpha0_deg=2,amp_deg=2,k=0.1,duration_s={2.0 * TC:.8f}", COND).sample(0.04 * TC)
    return of.plan(m, COND, "euler", COARSE, of.Settings(spinup_cv=0.0, write_cv=0.4))


def _killed_after_write(case: Path, p: of.CasePlan, step: int) -> None:
    """Leave ``case`` as a solver SIGKILL'd after its field write at ``step`` (a write step) and
    before forceCoeffs wrote that step's row: run to ``step``, then cut the file's last row."""
    ctl = case / "system" / "controlDict"
    full = ctl.read_text()
    ctl.write_text(full.replace(f"endTime {p.end_s:.12g};", f"endTime {step * p.dt_s:.12g};"))
    of.foam("pimpleFoam", case, "log.pimpleFoam")
    ctl.write_text(full)
    (coeffs,) = sorted((case / foamcase.FORCE_FILE).glob("*/coefficient.dat"))
    lines = coeffs.read_text().splitlines(keepends=True)
    assert float(lines[-1].split()[0]) == pytest.approx(step * p.dt_s, rel=1e-9)
    coeffs.write_text("".join(lines[:-1]))
    assert (case / f"{step * p.dt_s:.12g}").is_dir()  # the write the solver finished


@pytest.mark.parametrize("step", [10, 50], ids=["first-write", "last-write"])
def test_a_case_killed_between_its_write_and_its_forces_row_continues_to_the_same_loads(tmp_path, step):
    """Killed after the first write (the CI failure: the restart time's row missing) or after the
    last one, at the end time (no step left to run: the case could never finish)."""
    openfoam_or_skip()
    p = _plan()
    whole = of.write_case(tmp_path / "whole", p)
    of.run_case(whole)
    part = of.write_case(tmp_path / "part", p)
    _killed_after_write(part, p, step)
    of.run_case(part)  # continues: the write without its row is not a restart point
    a, b = of.read_case(whole).frame, of.read_case(part).frame
    assert len(b) == len(a) == 50 and np.all(np.diff(b["t_s"]) > 0)  # every step once, none skipped
    np.testing.assert_allclose(b["t_s"], a["t_s"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b["CN"], a["CN"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["Cm"], a["Cm"], rtol=0, atol=1e-6)
    # and on the maneuver's samples, as the level reads them (np.interp would fill a gap silently)
    t = np.arange(51) * p.dt_s
    np.testing.assert_allclose(of.read_case(part, t).frame["CN"], of.read_case(whole, t).frame["CN"], atol=1e-6)


def test_a_step_missing_from_the_forces_is_an_error_not_an_interpolation(tmp_path):
    """A case continued past a lost row (as rbfnet did before it checked the rows) reads back with
    one step fewer: read_case names the step rather than interpolate it from its neighbours."""
    openfoam_or_skip()
    p = _plan()
    case = of.write_case(tmp_path / "c", p)
    of.run_case(case)
    (coeffs,) = sorted((case / foamcase.FORCE_FILE).glob("*/coefficient.dat"))
    lines = coeffs.read_text().splitlines(keepends=True)
    rows = [i for i, ln in enumerate(lines) if not ln.startswith("#")]
    coeffs.write_text("".join(ln for i, ln in enumerate(lines) if i != rows[9]))  # step 10's row
    with pytest.raises(of.OpenFOAMFailed, match=f"steps missing .* at t = {10 * p.dt_s:.6g} s"):
        of.read_case(case)
