"""The OpenFOAM levels: the O-grid's geometry and quality, the case folder, and a smoke run.

The smoke run (a coarse RANS case of a few dozen steps, forceCoeffs parsed back) needs OpenFOAM;
it is skipped without one, except where ``RBFNET_REQUIRE_OPENFOAM=1`` (CI installs Debian's
``openfoam`` package and sets it), where a missing installation fails.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import openfoam_or_skip, signal_simulate_once_its_solver_runs

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.aero import foamcase
from rbfnet.aero import openfoam as of
from rbfnet.aero.ogrid import (
    OGrid,
    _half_thickness,
    grid_points,
    polymesh,
    quality,
    surface,
)
from rbfnet.conditions import Condition

COARSE = OGrid(n_around=80, n_radial=30, first_cell=1e-3, radius=15.0)


def test_surface_lies_on_the_naca_section_and_closes_at_the_trailing_edge():
    g = OGrid(n_around=120)
    p = surface(g)
    assert p.shape == (120, 2)
    np.testing.assert_allclose(np.abs(p[:, 1]), _half_thickness(p[:, 0], 0.12), atol=1e-6)
    np.testing.assert_allclose(p[0], [1.0, 0.0], atol=1e-12)  # TE, closed (y = 0 there)
    assert abs(_half_thickness(np.array([1.0]), 0.12)[0]) < 2e-5
    assert np.isclose(p[:, 0].min(), 0.0, atol=1e-12)  # the LE is a grid point
    # counter-clockwise: positive enclosed area, the closed-TE NACA 0012 value
    # 2 x 0.6 (0.2969 x 2/3 - 0.1260/2 - 0.3516/3 + 0.2843/4 - 0.1036/5) = 0.081706 c^2
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    assert area == pytest.approx(0.081706, rel=2e-3)


def test_ogrid_cells_are_closed_positive_and_near_orthogonal():
    g = OGrid()  # the default 18k-cell mesh (the RANS level's)
    m = polymesh(g)
    q = quality(m, g.cells)
    assert q["cells"] == 18000
    assert q["min_volume"] > 0
    assert q["max_open"] < 1e-12  # every cell is closed
    assert q["max_non_orthogonality_deg"] < 62  # the probe's mesh: 61
    # the wall patch is the airfoil: its area is the perimeter x span (perimeter 2.0394 c for 0012)
    name, _, start, count = m["patches"][0]
    assert name == "wall" and count == g.n_around
    f = m["faces"][start : start + count]
    pts = m["points"][f]
    area = np.linalg.norm(np.cross(pts[:, 1] - pts[:, 0], pts[:, 3] - pts[:, 0]), axis=1).sum()
    assert area == pytest.approx(2.0394 * g.span, rel=2e-3)
    # the far field reaches the requested radius about mid-chord
    r = np.hypot(grid_points(g)[-1, :, 0] - 0.5, grid_points(g)[-1, :, 1])
    assert r.min() > 0.9 * g.radius and r.max() < 1.1 * g.radius
    # internal faces in OpenFOAM's order: owner < neighbour, sorted by owner then neighbour
    own, nb = m["owner"][: len(m["neighbour"])], m["neighbour"]
    assert (own < nb).all()
    assert np.all(np.diff(own * g.cells + nb) > 0)


def test_bad_grid_parameters_are_refused():
    with pytest.raises(ValueError, match="even"):
        OGrid(n_around=81)
    with pytest.raises(ValueError, match="cannot reach"):
        OGrid(n_radial=10, first_cell=3.0, radius=20)


def test_a_missing_installation_gets_one_clear_message(monkeypatch, tmp_path):
    monkeypatch.setenv("RBFNET_OPENFOAM_BASHRC", str(tmp_path / "nowhere" / "bashrc"))
    with pytest.raises(of.OpenFOAMMissing, match="no such file"):
        of.bashrc()
    m = mv.parse("harmonic-pitch:amp_deg=2,freq_hz=5,duration_s=0.01").sample(1e-3)
    with pytest.raises(of.OpenFOAMMissing):
        aero.get("openfoam-rans", cache_dir=str(tmp_path), progress=False).simulate([m], Condition(mach=0.3))
    assert not (tmp_path / "openfoam").exists()  # nothing written before the check


def test_case_plan_spins_up_then_moves_on_whole_steps(tmp_path):
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=5,duration_s=0.0311").sample(1e-3)
    s = of.Settings(spinup_cv=1.0)
    p = of.plan(m, cond, "euler", COARSE, s)
    tc = cond.chord_m / cond.velocity_mps
    assert p.dt_s == pytest.approx(0.04 * tc)
    assert p.t_start_s == pytest.approx(25 * p.dt_s)  # 1 c/V = 25 steps of 0.04
    steps = (p.end_s - p.t_start_s) / p.dt_s
    assert steps == pytest.approx(round(steps)) and p.end_s - p.t_start_s >= 0.0311 - 1e-12
    assert p.motion.t[-1] > p.end_s  # the table covers the last step
    held = p.motion.t < p.t_start_s
    np.testing.assert_allclose(p.motion.theta[held], m.theta[0])  # the initial pose, held
    k = np.searchsorted(p.motion.t, p.t_start_s + 0.02)  # the maneuver, shifted by the spin-up
    assert p.motion.theta[k] == pytest.approx(np.interp(p.motion.t[k] - p.t_start_s, m.t, m.theta), abs=1e-4)
    case = of.write_case(tmp_path / "case", p)
    for rel in (
        "constant/polyMesh/faces",
        "constant/motion.dat",
        "constant/dynamicMeshDict",
        "0/U",
        "0/p",
        "system/controlDict",
        "system/fvSchemes",
        "system/fvSolution",
        "Allrun",
        "case.json",
    ):
        assert (case / rel).is_file(), rel
    assert not (case / "0" / "nuTilda").exists()  # the inviscid level has no SA
    info = json.loads((case / "case.json").read_text())
    assert info["level"] == "openfoam-euler" and info["mesh"]["n_around"] == 80
    # the wall moves with the mesh: its normal velocity from the mesh flux, tangential free
    u_wall = next(line for line in (case / "0" / "U").read_text().splitlines() if line.strip().startswith("wall"))
    assert "fixedNormalInletOutletVelocity" in u_wall and "movingWallVelocity" in u_wall
    assert "fixedFluxPressure" in (case / "0" / "p").read_text()
    assert os.access(case / "Allrun", os.X_OK)


def test_the_case_templates_are_all_used_and_filled(tmp_path, monkeypatch):
    # every template of rbfnet/aero/templates is written by some kind of case, and no field is left
    used = []
    fill = foamcase.template
    monkeypatch.setattr(foamcase, "template", lambda name, **v: used.append(name) or fill(name, **v))
    m = mv.parse("harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=5,duration_s=0.01").sample(1e-3)
    cond, s = Condition(mach=0.3), of.Settings(spinup_cv=0.2)
    for fid in ("euler", "rans"):
        of.write_case(tmp_path / f"{fid}-m", of.plan(m, cond, fid, COARSE, s))
        of.write_case(tmp_path / f"{fid}-s", of.steady_plan(0.1, cond, fid, COARSE, s, iterations=10))
    shipped = {f.name for f in (Path(foamcase.__file__).parent / "templates").iterdir()}
    assert set(used) == shipped
    for f in tmp_path.rglob("*"):
        if f.is_file() and "polyMesh" not in f.parts and f.name != "motion.dat":
            assert "@{" not in f.read_text(), f
    with pytest.raises(KeyError, match="nu"):
        fill("transportProperties")  # a field left unfilled names itself


def test_smoke_case_runs_and_its_force_coefficients_come_back(tmp_path):
    openfoam_or_skip()
    cond = Condition(mach=0.3)
    tc = cond.chord_m / cond.velocity_mps
    # alpha = 4 deg held: 1.6 c/V of impulsively started RANS flow on a coarse mesh (40 steps)
    m = mv.parse(f"ramp-pitch:alpha0_deg=4,rate_deg_per_s=0,duration_s={1.6 * tc:.8f}").sample(0.04 * tc)
    level = aero.get(
        "openfoam-rans", grid=COARSE, settings=of.Settings(spinup_cv=0.0), cache_dir=str(tmp_path), progress=False
    )
    loads = level.simulate([m], cond, start="steady")
    cn, cm = loads.CN[0], loads.Cm[0]
    assert np.isfinite(cn).all() and np.isfinite(cm).all() and len(cn) == len(m)
    # lift builds up towards the steady value (thin-airfoil 2 pi alpha = 0.44, x 1.048 Prandtl-Glauert)
    assert 0.1 < cn[-1] < 0.6 and cn[-1] > cn[len(cn) // 4]
    assert abs(cm[-1]) < 0.05
    (case,) = list((tmp_path / "openfoam").iterdir())
    done = json.loads((case / "DONE").read_text())
    assert done["cpu_s"] > 0 and (case / "postProcessing" / "forceCoeffs1").is_dir()
    # cached: the second call reads the finished case instead of running it again
    stamp = (case / "DONE").stat().st_mtime
    again = level.simulate([m], cond, start="steady")
    np.testing.assert_array_equal(again.CN, loads.CN)
    assert (case / "DONE").stat().st_mtime == stamp
    # the Prandtl-Glauert factor is applied once
    raw = of.read_case(case)
    assert math.isclose(raw.frame["CN"].iloc[-1], cn[-1], rel_tol=1e-6)


def test_checkmesh_passes_the_default_mesh(tmp_path):
    openfoam_or_skip()
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:amp_deg=2,freq_hz=5,duration_s=0.01").sample(1e-3)
    case = of.write_case(tmp_path / "case", of.plan(m, cond, "rans", OGrid(), of.Settings()))
    of.foam("checkMesh", case, "log.checkMesh")
    log = (case / "log.checkMesh").read_text()
    assert "cells:            18000" in log
    for ok in (
        "Boundary definition OK",
        "Cell to face addressing OK",
        "Upper triangular ordering OK",
        "Cell volumes OK",
        "Non-orthogonality check OK",
        "Face pyramids OK",
    ):
        assert ok in log, ok
    nonortho = float(log.split("Mesh non-orthogonality Max:")[1].split()[0])
    assert nonortho < 62
    # what checkMesh does flag, as in the project's probe: a few skewed faces in the trailing-edge
    # fan, where the wall normals of the two surfaces meet (known; they did not stop the solver)
    if "Failed" in log:
        assert "Failed 1 mesh checks" in log and "highly skew faces" in log
        assert int(log.split("highly skew faces")[0].split()[-1]) <= 12


def test_steady_case_turns_the_free_stream_and_the_force_directions(tmp_path):
    cond = Condition(mach=0.15)
    p = of.steady_plan(math.radians(6.0), cond, "rans", COARSE, of.Settings(), iterations=200)
    case = of.write_case(tmp_path / "s", p)
    ctl = (case / "system" / "controlDict").read_text()
    assert "application simpleFoam;" in ctl
    a = math.radians(6.0)
    assert f"liftDir ({-math.sin(a):.12g} {math.cos(a):.12g} 0)" in ctl
    assert "steadyState" in (case / "system" / "fvSchemes").read_text()
    assert "staticFvMesh" in (case / "constant" / "dynamicMeshDict").read_text()
    assert not (case / "constant" / "motion.dat").exists()
    assert "type noSlip;" in (case / "0" / "U").read_text()
    assert "simpleFoam" in (case / "Allrun").read_text()


def test_steady_inviscid_lift_follows_thin_airfoil_theory_on_a_coarse_mesh(tmp_path):
    openfoam_or_skip()
    cond = Condition(mach=0.15)
    grid = OGrid(n_around=100, n_radial=40, first_cell=5e-4, radius=15.0)
    (r,) = of.polar([4.0], "euler", cond, grid, of.Settings(), tmp_path, iterations=1500)
    thin = 2 * math.pi * math.radians(4.0) / math.sqrt(1 - 0.15**2)
    assert r["converged"]
    assert 0.85 * thin < r["CL"] < 1.2 * thin  # a coarse mesh loses some lift at the trailing edge
    assert abs(r["Cm"]) < 0.02  # about the quarter chord: near zero in attached flow


def test_tmr_reader_finds_ladsons_three_zones():
    from rbfnet.data.tmr import MEASUREMENTS, read_zones

    names, zones = read_zones(MEASUREMENTS / "CLCD_Ladson_expdata.dat")
    assert names == ["alpha, deg", "cl", "cd"]
    assert list(zones) == ["80 grit", "120 grit", "180 grit"]
    z = zones["80 grit"]
    assert z.shape[1] == 3 and z[:, 0].min() < -4 and z[:, 0].max() > 19
    # the lift slope of the attached range: about 0.105-0.11 per degree at Re = 6e6
    small = np.abs(z[:, 0]) < 7
    assert 0.100 < np.polyfit(z[small, 0], z[small, 1], 1)[0] < 0.115


def test_tmr_reader_names_file_and_line_of_a_bad_row(tmp_path):
    from rbfnet.data.history import DataError
    from rbfnet.data.tmr import read_zones

    f = tmp_path / "bad.dat"
    f.write_text('variables="a","b"\n1 2\n3 x\n')
    with pytest.raises(DataError, match="line 3"):
        read_zones(f)


def _pitching_plan(fidelity: str) -> of.CasePlan:
    """40 steps (1.6 c/V) of pitching at k = 0.2 on the coarse mesh, no spin-up, a write every 10."""
    cond = Condition(mach=0.3)
    tc = cond.chord_m / cond.velocity_mps
    m = mv.parse(f"harmonic-pitch:alpha0_deg=2,amp_deg=2,k=0.2,duration_s={1.6 * tc:.8f}", cond).sample(0.04 * tc)
    return of.plan(m, cond, fidelity, COARSE, of.Settings(spinup_cv=0.0, write_cv=0.4))


def _end_at_step(case: Path, p: of.CasePlan, steps: int):
    """Make the case's solver stop after ``steps`` steps; returns the function that undoes it."""
    ctl = case / "system" / "controlDict"
    full = ctl.read_text()
    ctl.write_text(full.replace(f"endTime {p.end_s:.12g};", f"endTime {steps * p.dt_s:.12g};"))
    return lambda: ctl.write_text(full)


def test_an_interrupted_case_continues_from_its_last_write_to_the_same_loads(tmp_path):
    openfoam_or_skip()
    p = _pitching_plan("euler")
    whole = of.write_case(tmp_path / "whole", p)
    of.run_case(whole)
    part = of.write_case(tmp_path / "part", p)
    restore = _end_at_step(part, p, 20)
    of.foam("pimpleFoam", part, "log.pimpleFoam")  # stopped half-way, at a write
    restore()
    of.run_case(part)  # Allrun again: startFrom latestTime
    a, b = of.read_case(whole).frame, of.read_case(part).frame
    assert len(a) == len(b) and np.all(np.diff(b["t_s"]) > 0)  # the restart blocks merge without overlap
    np.testing.assert_allclose(b["CN"], a["CN"], atol=1e-6)
    np.testing.assert_allclose(b["Cm"], a["Cm"], atol=1e-6)


def _written_times(case: Path) -> list[float]:
    """The time folders the solver has written, after the initial 0."""
    from rbfnet.aero import foamrun

    return [t for t, _ in foamrun.written_times(case)]


def test_a_run_stopped_by_its_caller_stops_the_solver_and_its_cpu_time_adds_up(tmp_path):
    openfoam_or_skip()
    cond = Condition(mach=0.3)
    tc = cond.chord_m / cond.velocity_mps
    # 150 steps, a write every 10: run_case reports progress about once a second, the stop comes at
    # the first report past step 5 with a write to continue from, and the rest of the run (seconds
    # here, longer on a busy machine) cannot fit in between
    m = mv.parse(f"harmonic-pitch:amp_deg=2,k=0.2,duration_s={6.0 * tc:.8f}", cond).sample(0.04 * tc)
    case = of.write_case(tmp_path / "c", of.plan(m, cond, "euler", COARSE, of.Settings(spinup_cv=0.0, write_cv=0.4)))
    end = float(json.loads((case / "case.json").read_text())["end_s"])

    class Stop(Exception):
        pass

    def stop_once_running(t_done):  # on what the solver has done, never on elapsed time
        if t_done > 5 * 0.04 * tc and _written_times(case):
            raise Stop

    with pytest.raises(Stop):
        of.run_case(case, stop_once_running)
    (first,) = [json.loads(line) for line in (case / "cpu.jsonl").read_text().splitlines()]
    assert first["cpu_s"] > 0.2 and not (case / "DONE").exists()
    assert 5 * 0.04 * tc < first["reached_s"] < 0.9 * end, "the solver was not stopped mid-run"
    if Path("/proc").is_dir():  # no solver left running in the case folder
        cwds = []
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                cwds.append(os.path.realpath(f"/proc/{pid}/cwd"))
            except OSError:
                pass
        assert str(case.resolve()) not in cwds
    total = of.run_case(case)
    runs = [json.loads(line) for line in (case / "cpu.jsonl").read_text().splitlines()]
    done = json.loads((case / "DONE").read_text())
    assert len(runs) == 2 and done["runs"] == 2
    assert total == pytest.approx(sum(r["cpu_s"] for r in runs)) == pytest.approx(done["cpu_s"])
    assert runs[1]["reached_s"] == pytest.approx(end, rel=1e-6)


def test_a_run_stopped_before_its_first_write_continues_to_its_end(tmp_path):
    openfoam_or_skip()
    cond = Condition(mach=0.3)
    tc = cond.chord_m / cond.velocity_mps
    # 150 steps, one write at the end: the stop (first progress report past step 5) comes before it
    m = mv.parse(f"harmonic-pitch:amp_deg=2,k=0.2,duration_s={6.0 * tc:.8f}", cond).sample(0.04 * tc)
    case = of.write_case(tmp_path / "c", of.plan(m, cond, "euler", COARSE, of.Settings(spinup_cv=0.0, write_cv=6.0)))
    end = float(json.loads((case / "case.json").read_text())["end_s"])

    class Stop(Exception):
        pass

    def stop_once_running(t_done):
        if t_done > 5 * 0.04 * tc:
            raise Stop

    with pytest.raises(Stop):
        of.run_case(case, stop_once_running)
    assert not _written_times(case)
    # the run starts again from 0: Allrun drops the first run's forces, which the solver computes
    # again (kept, it wrote coefficient_0.dat beside them, and the run looked stopped at step 5)
    of.run_case(case)
    runs = [json.loads(line) for line in (case / "cpu.jsonl").read_text().splitlines()]
    assert len(runs) == 2 and runs[1]["reached_s"] == pytest.approx(end, rel=1e-6)
    t = of.read_case(case).frame["t_s"].to_numpy()
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(end, rel=1e-6)
    assert len(t) == round(end / (0.04 * tc)) and t[0] == pytest.approx(0.04 * tc)  # every step once


@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT", "SIGKILL"])
def test_stopping_rbfnet_simulate_stops_its_solver(tmp_path, how):
    """SIGTERM or SIGINT to `rbfnet simulate --model openfoam-euler` stops its solver and ends the
    command; SIGKILL (no clean-up possible) still stops the solver: its shell gets SIGTERM from the
    kernel when its parent dies (PR_SET_PDEATHSIG) and passes it on. Synchronised on the solver's
    own process appearing, never on elapsed time."""
    import signal

    openfoam_or_skip()
    if not Path("/proc").is_dir():
        pytest.skip("needs /proc")
    signal_simulate_once_its_solver_runs(tmp_path, getattr(signal, how))


def test_a_case_on_two_mpi_ranks_gives_the_serial_loads_and_continues_on_one(tmp_path):
    """decomposePar, mpirun -np 2, reconstructPar: the loads of the serial run to the solver's
    tolerance (GAMG on two subdomains converges to the same tolerances by another path: measured
    |dCN| 8e-4 on the impulsive first step's 12.2, at most 5e-5 after it). A run stopped on two
    ranks continues on one from its last write, reconstructed, to the same loads."""
    openfoam_or_skip()
    p = _pitching_plan("rans")
    serial = of.write_case(tmp_path / "serial", p)
    of.run_case(serial)
    par = of.write_case(tmp_path / "par", p)
    of.run_case(par, np_ranks=2)
    assert (par / "processor1").is_dir() and "Finalising parallel run" in (par / "log.pimpleFoam").read_text()
    a, b = of.read_case(serial).frame, of.read_case(par).frame
    assert len(a) == len(b)
    np.testing.assert_allclose(b["CN"], a["CN"], rtol=1e-3, atol=2e-4)
    np.testing.assert_allclose(b["Cm"], a["Cm"], rtol=1e-3, atol=2e-4)
    # stopped at step 20 on two ranks, then continued on one
    mixed = of.write_case(tmp_path / "mixed", p)
    restore = _end_at_step(mixed, p, 20)
    with pytest.raises(of.OpenFOAMFailed, match="stopped at"):
        of.run_case(mixed, np_ranks=2)
    restore()
    of.run_case(mixed)
    assert not (mixed / "processor0").exists()  # reconstructed, then run serially
    c = of.read_case(mixed).frame
    assert len(c) == len(a) and np.all(np.diff(c["t_s"]) > 0)
    np.testing.assert_allclose(c["CN"], a["CN"], rtol=1e-3, atol=2e-4)
    np.testing.assert_allclose(c["Cm"], a["Cm"], rtol=1e-3, atol=2e-4)


def test_a_write_cut_short_by_a_stop_is_dropped_and_the_last_whole_one_kept(tmp_path):
    """A solver stopped while writing leaves its newest time folder half-written (a field missing,
    or one cut off before OpenFOAM's closing divider); startFrom latestTime would fail on it. The
    newest whole write is kept, in the case and in each processor folder."""
    from rbfnet.aero import foamrun

    footer = b"\n// ************************************************************************* //\n"

    def write(folder: Path, fields: dict[str, bytes]) -> None:
        folder.mkdir(parents=True)
        for name, body in fields.items():
            (folder / name).write_bytes(body)

    case = tmp_path / "c"
    whole = {"U": b"FoamFile {}\n(binary \x00\x01)" + footer, "p": b"FoamFile {}\n(\x02)" + footer}
    write(case / "0", whole)
    write(case / "0.1", whole)
    write(case / "0.2", {"U": whole["U"]})  # p never written
    write(case / "0.3", {"U": whole["U"], "p": b"FoamFile {}\n(\x02\x03"})  # p cut short
    write(case / "processor0" / "0", whole)
    write(case / "processor0" / "0.1", whole)
    write(case / "processor0" / "0.2", {"U": whole["U"][:20], "p": whole["p"]})
    write(case / "processor0" / "0.1" / "uniform", {"time": b"FoamFile {}\nvalue 0.1;" + footer})
    write(case / "0.4", {**whole, "phi": b"FoamFile {}\n(\x04"})  # a field beyond 0/'s cut short
    (case / "postProcessing").mkdir()
    removed = foamrun.drop_partial_writes(case)
    assert removed == [case / "0.4", case / "0.3", case / "0.2", case / "processor0" / "0.2"]
    assert sorted(d.name for d in case.iterdir()) == ["0", "0.1", "postProcessing", "processor0"]
    assert sorted(d.name for d in (case / "processor0").iterdir()) == ["0", "0.1"]
    assert foamrun.drop_partial_writes(case) == []  # whole writes are left alone
