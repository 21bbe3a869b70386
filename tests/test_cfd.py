"""CFD files in and out: SU2 history.csv, OpenFOAM forceCoeffs output, tabulated6DoFMotion tables.

The truth is a simulated history (indicial model): body loads CN, Cm about the moving moment
reference. The test turns it into what a solver writes (forces in fixed axes, the moment about a
fixed or a body-fixed origin) with its own 3-D geometry (scipy rotations and cross products, not
the module's formulas), writes files in each documented layout, reads them back and compares.
A wrong sign, a missing moment transfer or a mixed-up axis moves Cm or CN by far more than 1e-9.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.aero.model import transfer_moment as chord_transfer
from rbfnet.conditions import Condition
from rbfnet.data import history as hf
from rbfnet.data.forcecoeffs import (
    read_force_coeffs,
    read_tabulated6dof,
    write_tabulated6dof,
)
from rbfnet.data.history import DataError
from rbfnet.data.motionfile import motion_history
from rbfnet.data.su2 import read_history

# pivot and moment reference apart, chord not 1: a transfer that forgets either, or the 1/c, shows
COND = Condition(mach=0.3, chord_m=0.6, pivot_xc=0.35, moment_ref_xc=0.25)
DT = 2e-3
PITCH = "harmonic-pitch:alpha0_deg=3,amp_deg=5,freq_hz=2,duration_s=0.5"
PLUNGE = "harmonic-plunge:alpha0_deg=2,amp_m=0.2,freq_hz=3,duration_s=0.5"
SPECS = {"pitch": PITCH, "plunge": PLUNGE, "both": PITCH + "+" + PLUNGE.replace("alpha0_deg=2,", "")}
NOSE_UP = np.array([0.0, 0.0, -1.0])  # flow +x, lift +y: lifting the nose is a clockwise turn
TOL = 1e-9


@functools.cache
def truth(case: str, cond: Condition = COND):
    """(motion, loads) of the indicial model; loads CN, Cm (nose-up about the moving reference), CL, CD, CC."""
    m = mv.parse(SPECS[case], cond).sample(DT, name=case)
    return m, aero.get("indicial").simulate([m], cond).item(0)


def body_xy(m, xc, cond=COND):
    """(time, 3) position of chord station xc: rotate the rest offset from the pivot about -z, add h."""
    rot = Rotation.from_rotvec(m.theta[:, None] * NOSE_UP[None, :])
    offset = np.array([(xc - cond.pivot_xc) * cond.chord_m, 0.0, 0.0])
    return np.array([cond.pivot_xc * cond.chord_m, 0.0, 0.0]) + rot.apply(offset) + np.outer(m.h, [0, 1, 0])


def moment_vector(m, loads, origin, cond=COND):
    """(time, 3) moment about ``origin`` ((time, 3) or (3,), m) over q c^2, from the true loads:
    M(P) = M(Q) + (Q - P) x F with M(Q) = Cm(Q) times the nose-up axis and F = (CD, CL, 0)."""
    q = body_xy(m, cond.moment_ref_xc, cond)
    force = np.stack([loads["CD"], loads["CL"], np.zeros_like(loads["CL"])], axis=1)
    return loads["Cm"][:, None] * NOSE_UP + np.cross((q - origin) / cond.chord_m, force)


def rest_xy(xc, cond=COND):
    return np.array([xc * cond.chord_m, 0.0, 0.0])


# ----------------------------------------------------------------------------------------------
# file writers in the solvers' layouts
# ----------------------------------------------------------------------------------------------

SU2_COLS = [
    "Time_Iter",
    "Outer_Iter",
    "Inner_Iter",
    "Cur_Time",
    "Time_Step",
    "rms[Rho]",
    "rms[RhoU]",
    "CD",
    "CL",
    "CSF",
    "CMx",
    "CMy",
    "CMz",
    "CFx",
    "CFy",
    "CFz",
    "CEff",
]


def su2_text(t, cl, cd, cmz, inner=3, cur_time=True):
    """history.csv as SU2 writes it: quoted names, padded; a row per inner iteration, the last converged."""
    cols = [c for c in SU2_COLS if cur_time or c != "Cur_Time"]
    head = ",".join(f'"{c}"' if i < 3 else f'"{c}"'.center(24) for i, c in enumerate(cols))
    out = [head]
    for n in range(len(t)):
        for k in range(inner):
            last = k == inner - 1
            junk = 1.0 if last else 1.0 + 0.3 * (inner - k)  # earlier inner iterations: not converged
            val = {
                "Time_Iter": n,
                "Outer_Iter": 0,
                "Inner_Iter": k,
                "Cur_Time": t[n],
                "Time_Step": DT,
                "rms[Rho]": -3.0 - k,
                "rms[RhoU]": -2.5 - k,
                "CD": cd[n] * junk,
                "CL": cl[n] * junk,
                "CSF": 0.0,
                "CMx": 0.0,
                "CMy": 0.0,
                "CMz": cmz[n] * junk,
                "CFx": cd[n] * junk,
                "CFy": cl[n] * junk,
                "CFz": 0.0,
                "CEff": cl[n] / cd[n] if cd[n] else 0.0,
            }
            out.append(",".join(f"{val[c]:>12d}" if c in SU2_COLS[:3] else f"{val[c]:>24.15e}" for c in cols))
    return "\n".join(out) + "\n"


def foam_header(layout, pitch_axis=(0, 0, 1), cofr=None):
    lines = ["# Force coefficients"]
    if layout != "old":
        lines += [
            "# dragDir     : (1 0 0)",
            "# sideDir     : (0 0 1)",
            "# liftDir     : (0 1 0)",
            "# rollAxis    : (1 0 0)",
            f"# pitchAxis   : ({' '.join(str(x) for x in pitch_axis)})",
            "# yawAxis     : (0 1 0)",
            "# magUInf     : 102.09",
            "# lRef        : 0.6",
            "# Aref        : 0.06",
        ]
    if cofr is not None:
        lines.append(f"# CofR        : ({cofr[0]:.10g} {cofr[1]:.10g} 0.03)")
    cols = {
        "esi": "Time Cd Cd(f) Cd(r) Cl Cl(f) Cl(r) CmPitch CmRoll CmYaw Cs Cs(f) Cs(r)",
        "v1912": "Time Cd Cs Cl CmRoll CmPitch CmYaw Cd(f) Cd(r) Cs(f) Cs(r) Cl(f) Cl(r)",
        "old": "Time Cm Cd Cl Cl(f) Cl(r)",
    }[layout]
    sep = "\t" if layout == "esi" else "    "
    return lines + ["# " + sep.join(cols.split())], cols.split(), sep


def foam_rows(cols, sep, t, cl, cd, cm):
    out = []
    for i in range(len(t)):
        v = {
            "Time": t[i],
            "Cd": cd[i],
            "Cl": cl[i],
            "CmPitch": cm[i],
            "Cm": cm[i],
            "Cd(f)": 0.5 * cd[i],
            "Cd(r)": 0.5 * cd[i],
            "Cl(f)": 0.5 * cl[i] + cm[i],
            "Cl(r)": 0.5 * cl[i] - cm[i],
            "CmRoll": 1e-3,
            "CmYaw": -1e-3,
            "Cs": 0.0,
            "Cs(f)": 0.0,
            "Cs(r)": 0.0,
        }
        out.append(sep.join(f"{v[c]:.15e}" if c != "Time" else f"{v[c]:.10g}" for c in cols))
    return out


def foam_text(layout, t, cl, cd, cm, **kw):
    head, cols, sep = foam_header(layout, **kw)
    return "\n".join(head + foam_rows(cols, sep, t, cl, cd, cm)) + "\n"


def solver_view(case, origin_xc, moving, cond=COND):
    """What a solver reports: t, CL, CD and the moment vector about its origin (rest or moving)."""
    m, loads = truth(case, cond)
    origin = body_xy(m, origin_xc, cond) if moving else rest_xy(origin_xc, cond)
    return m, loads, moment_vector(m, loads, origin, cond)


def assert_loads(h, m, loads):
    f = h.frame
    np.testing.assert_allclose(f["t_s"], m.t, atol=1e-12)
    np.testing.assert_allclose(f["theta_deg"], np.degrees(m.theta), atol=TOL)
    np.testing.assert_allclose(f["h_m"], m.h, atol=TOL)
    for c in ("CN", "Cm", "CL", "CD", "CC"):
        np.testing.assert_allclose(f[c], loads[c], rtol=0, atol=TOL, err_msg=c)


# ----------------------------------------------------------------------------------------------
# SU2
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["pitch", "plunge", "both"])
@pytest.mark.parametrize("mode,origin_xc", [("fixed", None), ("fixed", 0.0), ("moving", None), ("moving", 0.0)])
def test_su2_history_gives_body_loads_about_the_moving_reference(tmp_path, case, mode, origin_xc):
    oxc = COND.moment_ref_xc if origin_xc is None else origin_xc
    m, loads, mom = solver_view(case, oxc, mode == "moving")
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t, loads["CL"], loads["CD"], mom[:, 2]))  # CMz: the +z component
    h = read_history(p, SPECS[case], COND, moment_origin=mode, origin_xc=origin_xc)
    assert len(h.frame) == len(m.t)  # one row per time step: the last inner iteration
    assert_loads(h, m, loads)
    assert h.meta["mach"] == COND.mach and h.meta["moment_ref_xc"] == COND.moment_ref_xc


def test_su2_moving_origin_is_a_transfer_along_the_chord(tmp_path):
    """Independent oracle: an origin riding with the body at the leading edge differs from the
    quarter chord by the chord-wise transfer of the aero models, Cm_LE = Cm_c/4 - CN (0.25 - 0)."""
    m, loads = truth("both")
    cm_le = chord_transfer(loads["Cm"], loads["CN"], COND.moment_ref_xc, 0.0)
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t, loads["CL"], loads["CD"], -cm_le))
    h = read_history(p, SPECS["both"], COND, moment_origin="moving", origin_xc=0.0)
    np.testing.assert_allclose(h.frame["Cm"], loads["Cm"], atol=TOL)
    # read as if the origin had stayed put, the plunge's drag term and the pitch's lift arm go wrong
    wrong = read_history(p, SPECS["both"], COND, moment_origin="fixed", origin_xc=0.0)
    assert np.abs(wrong.frame["Cm"] - loads["Cm"]).max() > 1e-4


def test_su2_motion_from_a_motion_object_file_or_table(tmp_path):
    m, loads, mom = solver_view("both", COND.moment_ref_xc, False)
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t, loads["CL"], loads["CD"], mom[:, 2], inner=1))
    csv = hf.write(tmp_path / "motion.csv", motion_history(m, COND, "both"), float_format="%.17g")
    table = write_tabulated6dof(tmp_path / "motion.dat", m, COND)
    for motion in (m, csv, str(csv), table):
        h = read_history(p, motion, COND, moment_origin="fixed")
        assert_loads(h, m, loads)


def test_su2_without_cur_time_uses_time_iter_and_dt(tmp_path):
    m, loads, mom = solver_view("plunge", COND.moment_ref_xc, True)
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t, loads["CL"], loads["CD"], mom[:, 2], cur_time=False))
    with pytest.raises(DataError) as e:
        read_history(p, SPECS["plunge"], COND)
    assert e.value.column == "Cur_Time" and e.value.line == 1 and "dt_s" in str(e.value)
    h = read_history(p, SPECS["plunge"], COND, dt_s=DT)
    assert_loads(h, m, loads)


def test_su2_history_writes_and_reads_back_as_a_project_file(tmp_path):
    m, loads, mom = solver_view("both", COND.moment_ref_xc, True)
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t, loads["CL"], loads["CD"], mom[:, 2]))
    h = read_history(p, SPECS["both"], COND, name="run7", fidelity="high")
    back = hf.read(hf.write(tmp_path / "run7.csv", h, float_format="%.17g"))
    assert back.name == "run7" and back.meta["fidelity"] == "high" and "SU2" in back.meta["source"]
    assert back.condition() == COND
    for c in ("CN", "Cm", "CL", "CD", "CC", "theta_deg", "h_m", "theta_dot_degps", "h_dot_mps"):
        np.testing.assert_allclose(back.frame[c], h.frame[c], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(back.motion().h_dot, m.h_dot, atol=TOL)


# ----------------------------------------------------------------------------------------------
# OpenFOAM forceCoeffs
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["pitch", "plunge", "both"])
@pytest.mark.parametrize("layout", ["esi", "v1912", "old"])
@pytest.mark.parametrize("pitch_axis", [(0, 0, 1), (0, 0, -1)])
def test_force_coeffs_give_body_loads_about_the_moving_reference(tmp_path, case, layout, pitch_axis):
    cofr = 0.0 if layout == "old" else COND.moment_ref_xc  # CofR fixed in space, at rest position
    m, loads, mom = solver_view(case, cofr, False)
    cm_file = mom @ np.asarray(pitch_axis, float)  # forceCoeffs: Cm = M . pitchAxis
    name = "forceCoeffs.dat" if layout == "old" else "coefficient.dat"
    p = tmp_path / name
    p.write_text(foam_text(layout, m.t, loads["CL"], loads["CD"], cm_file, pitch_axis=pitch_axis))
    h = read_force_coeffs(p, SPECS[case], COND, pitch_axis=pitch_axis, cofr_xc=cofr if layout == "old" else None)
    assert_loads(h, m, loads)
    assert ("coefficient.dat" if layout != "old" else "forceCoeffs.dat") in h.meta["source"]


def test_force_coeffs_plunge_correction_is_the_probes(tmp_path):
    """Independent oracle, the probe's pitfall 6: with CofR, pivot and reference at c/4 and pure
    plunge, Cm_c/4 = Cm_file - h C_Fx / c (C_Fx = Cd for dragDir x)."""
    cond = Condition(mach=0.3, chord_m=0.6, pivot_xc=0.25, moment_ref_xc=0.25)
    m, loads = truth("plunge", cond)
    cm_file = loads["Cm"] + m.h * loads["CD"] / cond.chord_m
    p = tmp_path / "coefficient.dat"
    p.write_text(foam_text("esi", m.t, loads["CL"], loads["CD"], -cm_file, pitch_axis=(0, 0, 1)))
    h = read_force_coeffs(p, SPECS["plunge"], cond)
    np.testing.assert_allclose(h.frame["Cm"], loads["Cm"], atol=TOL)
    assert np.abs(m.h * loads["CD"]).max() / cond.chord_m > 1e-4  # the correction matters here


def test_force_coeffs_restart_block_overrides_the_overlap(tmp_path):
    m, loads, mom = solver_view("both", COND.moment_ref_xc, False)
    cm = mom[:, 2]
    t, cl, cd = m.t, loads["CL"], loads["CD"]
    i_end, i_restart = 150, 100  # the first run got to t = 0.3 s; the restart went back to 0.2 s
    head, cols, sep = foam_header("esi")
    first = foam_rows(cols, sep, t[: i_end + 1], cl[: i_end + 1] + 0.5, cd[: i_end + 1], cm[: i_end + 1] - 0.1)
    first = foam_rows(cols, sep, t[:i_restart], cl[:i_restart], cd[:i_restart], cm[:i_restart]) + first[i_restart:]
    # an off-grid sample in the superseded part must go too
    first.insert(i_restart + 3, foam_rows(cols, sep, [t[i_restart + 2] + DT / 2], [9.0], [9.0], [9.0])[0])
    second = foam_rows(cols, sep, t[i_restart:], cl[i_restart:], cd[i_restart:], cm[i_restart:])
    p = tmp_path / "coefficient.dat"
    p.write_text("\n".join(head + first + head + second) + "\n")
    h = read_force_coeffs(p, SPECS["both"], COND)
    assert_loads(h, m, loads)
    # the same as two start-time folders of postProcessing
    root = tmp_path / "case" / "postProcessing" / "forceCoeffs1"
    (root / "0").mkdir(parents=True)
    (root / "0.2").mkdir()
    (root / "0" / "coefficient.dat").write_text("\n".join(head + first) + "\n")
    (root / "0.2" / "coefficient.dat").write_text("\n".join(head + second) + "\n")
    (root / "0.5").mkdir()  # a restart that stopped before its first step: header only
    (root / "0.5" / "coefficient.dat").write_text("\n".join(head) + "\n")
    h = read_force_coeffs(root, SPECS["both"], COND)
    assert_loads(h, m, loads)
    assert h.name == "case"
    # a time past the motion is reported in the file (and line) that holds it
    short = PITCH.replace("duration_s=0.5", "duration_s=0.3")
    _raises(
        lambda: read_force_coeffs(root, short, COND),
        root / "0.2" / "coefficient.dat",
        "Time",
        len(head) + 1 + 51,
        ["outside the maneuver"],
    )


def test_force_coeffs_header_must_agree_with_the_arguments(tmp_path):
    m, loads, mom = solver_view("both", COND.moment_ref_xc, False)
    p = tmp_path / "coefficient.dat"
    p.write_text(foam_text("esi", m.t, loads["CL"], loads["CD"], -mom[:, 2], pitch_axis=(0, 0, -1)))
    with pytest.raises(DataError) as e:
        read_force_coeffs(p, SPECS["both"], COND)  # default pitch_axis (0, 0, 1)
    assert e.value.line == 6 and "pitchAxis" in str(e.value) and "pitch_axis=(0.0, 0.0, -1.0)" in str(e.value)
    h = read_force_coeffs(p, SPECS["both"], COND, pitch_axis=(0, 0, -1))
    assert_loads(h, m, loads)
    # CofR in the header (leading edge at the origin): used when it is the moment reference...
    p.write_text(foam_text("esi", m.t, loads["CL"], loads["CD"], mom[:, 2], cofr=rest_xy(COND.moment_ref_xc)))
    assert_loads(read_force_coeffs(p, SPECS["both"], COND), m, loads)
    # ...refused when it is not, unless cofr_xc says where it is
    m, loads, mom = solver_view("both", 0.5, False)
    p.write_text(foam_text("esi", m.t, loads["CL"], loads["CD"], mom[:, 2], cofr=rest_xy(0.5)))
    with pytest.raises(DataError) as e:
        read_force_coeffs(p, SPECS["both"], COND)
    assert e.value.line == 11 and "cofr_xc" in str(e.value)
    assert_loads(read_force_coeffs(p, SPECS["both"], COND, cofr_xc=0.5), m, loads)


# ----------------------------------------------------------------------------------------------
# tabulated6DoFMotion
# ----------------------------------------------------------------------------------------------


def _omega_max(case):
    return 2 * math.pi * (3.0 if case != "pitch" else 2.0)


@pytest.mark.parametrize("case", ["pitch", "plunge", "both"])
@pytest.mark.parametrize("cofg_xc", [None, 0.6])
def test_tabulated6dof_round_trip(tmp_path, case, cofg_xc):
    m, _ = truth(case)
    p = write_tabulated6dof(tmp_path / "motion.dat", m, COND, cofg_xc)
    back = read_tabulated6dof(p, COND)
    np.testing.assert_allclose(back.t, m.t, atol=1e-15)
    # printed with 15 significant digits
    np.testing.assert_allclose(back.theta, m.theta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(back.h, m.h, rtol=0, atol=1e-14)
    # rates: the derivative of a not-a-knot cubic spline through samples of a sinusoid errs by
    # O((omega dt)^3) of the rate amplitude (O((omega dt)^2) for the acceleration); with the end
    # intervals' larger constant, (omega dt)^3 (resp. ^2) of the peak bounds it comfortably
    wdt = _omega_max(case) * DT
    for x, y in (("theta_dot", 3), ("h_dot", 3), ("theta_ddot", 2), ("h_ddot", 2)):
        ref = getattr(m, x)
        scale = np.abs(ref).max()
        if scale == 0:
            assert np.abs(getattr(back, x)).max() < 1e-9
            continue
        err = np.abs(getattr(back, x) - ref).max() / scale
        assert err < wdt**y, (x, err, wdt**y)
    assert back.name == case and back.spec == m.spec


@pytest.mark.parametrize("cofg_xc", [None, 0.0, 0.6])
def test_tabulated6dof_moves_the_airfoil_as_openfoam_would(tmp_path, cofg_xc):
    """Apply the table as OpenFOAM does, x' = CofG + d + R(rx, ry, rz) (x - CofG), to the leading
    and trailing edges: they must land where pitch about the pivot plus plunge puts them."""
    m, _ = truth("both")
    p = write_tabulated6dof(tmp_path / "motion.dat", m, COND, cofg_xc)
    text = p.read_text()
    assert f"CofG ({(COND.pivot_xc if cofg_xc is None else cofg_xc) * COND.chord_m:.15g} 0 0)" in text
    rows = [ln for ln in text.splitlines() if ln.startswith("(") and ln != "("]
    vals = np.array([[float(x) for x in r.replace("(", " ").replace(")", " ").split()] for r in rows])
    assert len(vals) == len(m.t)
    up = m.theta > 0  # nose-up lifts the leading edge above the pivot and drops the trailing edge
    assert up.any() and np.all(body_xy(m, 0.0)[up, 1] > m.h[up]) and np.all(body_xy(m, 1.0)[up, 1] < m.h[up])
    g = rest_xy(COND.pivot_xc if cofg_xc is None else cofg_xc)
    rot = Rotation.from_euler("xyz", vals[:, 4:7], degrees=True)
    for xc in (0.0, 1.0):
        moved = g + vals[:, 1:4] + rot.apply(rest_xy(xc) - g)
        np.testing.assert_allclose(moved, body_xy(m, xc), atol=1e-12)
    if cofg_xc is None:  # the probe's rows: (t ((0 h 0) (0 0 -alpha)))
        np.testing.assert_allclose(vals[:, 1], 0.0, atol=0)
        np.testing.assert_allclose(vals[:, 6], -np.degrees(m.theta), atol=1e-13)


def test_tabulated6dof_refuses_a_table_for_another_pivot(tmp_path):
    m, _ = truth("pitch")
    p = write_tabulated6dof(tmp_path / "motion.dat", m, COND)
    other = Condition(mach=0.3, chord_m=0.6, pivot_xc=0.25)
    with pytest.raises(DataError) as e:
        read_tabulated6dof(p, other)
    assert "pivot_xc" in str(e.value) and e.value.line is not None
    # without the header keys the x translation gives it away
    stripped = tmp_path / "bare.dat"
    stripped.write_text("\n".join(ln for ln in p.read_text().splitlines() if not ln.startswith("//")) + "\n")
    read_tabulated6dof(stripped, other)  # CofG lives in dynamicMeshDict: taken at the pivot, consistent
    with pytest.raises(DataError) as e:  # told where CofG is, the x translation gives the other pivot away
        read_tabulated6dof(stripped, other, cofg_xc=COND.pivot_xc)
    assert e.value.column == "dx" and e.value.line == 3  # count, '(', then the first row (theta != 0)


def test_motion_history_writes_a_motion_file(tmp_path):
    m, _ = truth("both")
    h = motion_history(m, COND, "both-motion")
    assert not h.has_loads and list(h.frame.columns) == ["t_s", "theta_deg", "h_m", "theta_dot_degps", "h_dot_mps"]
    back = hf.read(hf.write(tmp_path / "m.csv", h), kind="motion")
    assert back.name == "both-motion" and back.condition() == COND and back.meta["maneuver"] == m.spec


# ----------------------------------------------------------------------------------------------
# bad files: DataError naming file, column and line
# ----------------------------------------------------------------------------------------------


@pytest.fixture
def su2_file(tmp_path):
    m, loads, mom = solver_view("pitch", COND.moment_ref_xc, True)
    p = tmp_path / "history.csv"
    p.write_text(su2_text(m.t[:20], loads["CL"], loads["CD"], mom[:, 2], inner=2))
    return p


def _edit(p, line, old, new):
    lines = p.read_text().splitlines()
    assert old in lines[line - 1]
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    p.write_text("\n".join(lines) + "\n")


def _raises(fn, path, column, line, words=()):
    with pytest.raises(DataError) as e:
        fn()
    err = e.value
    assert err.path == str(path) and err.column == column and err.line == line, str(err)
    assert str(path) in str(err)
    for w in words:
        assert w in str(err), str(err)
    return err


def test_su2_bad_files(su2_file):
    p = su2_file
    read = functools.partial(read_history, p, PITCH, COND)
    text = p.read_text()
    # a renamed column: found 'Cmz', did you mean 'CMz'?
    _edit(p, 1, '"CMz"', '"Cmz"')
    _raises(read, p, "CMz", 1, ["did you mean 'CMz'", "'Cmz'"])
    # a missing one, after blank leading lines
    p.write_text("\n\n" + text.replace('"CL"', '"XX"'))
    _raises(read, p, "CL", 3, ["missing column"])
    # a non-numeric cell in a column that is used: line 2 + 2 inner rows per step -> step 4's last row
    p.write_text(text)
    row = p.read_text().splitlines()[8].split(",")
    cl_at = [c.strip().strip('"') for c in text.splitlines()[0].split(",")].index("CL")
    row[cl_at] = "   abc"
    lines = p.read_text().splitlines()
    lines[8] = ",".join(row)
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "CL", 9, ["not a number", "abc"])
    # nan
    lines = text.splitlines()
    r = lines[5].split(",")
    r[cl_at] = "nan"
    lines[5] = ",".join(r)
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "CL", 6, ["not finite"])
    # decreasing time: step 5 relabelled as step 2
    lines = text.splitlines()
    for i in (10, 11):
        r = lines[i].split(",")
        r[0] = f"{2:>12d}"
        lines[i] = ",".join(r)
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "Time_Iter", 11, ["time goes back"])
    # time that does not advance between steps
    lines = text.splitlines()
    t_col = [c.strip().strip('"') for c in lines[0].split(",")].index("Cur_Time")
    prev = lines[8].split(",")[t_col]
    for i in (9, 10):
        r = lines[i].split(",")
        r[t_col] = prev
        lines[i] = ",".join(r)
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "Cur_Time", 11, ["does not increase"])
    # a ragged row
    lines = text.splitlines()
    lines[4] = lines[4].rsplit(",", 1)[0]
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, None, 5, ["values where the header has"])
    # empty, header only, missing file
    p.write_text("")
    _raises(read, p, None, None, ["empty"])
    p.write_text(text.splitlines()[0] + "\n")
    _raises(read, p, None, 1, ["no data"])
    p.unlink()
    _raises(read, p, None, None, ["no such file"])


def test_su2_times_outside_the_motion(su2_file):
    short = "harmonic-pitch:alpha0_deg=3,amp_deg=5,freq_hz=2,duration_s=0.01"
    _raises(lambda: read_history(su2_file, short, COND), su2_file, "Cur_Time", 2 + 2 * 6 + 1, ["outside the maneuver"])


@pytest.fixture
def foam_file(tmp_path):
    m, loads, mom = solver_view("pitch", COND.moment_ref_xc, False)
    p = tmp_path / "coefficient.dat"
    p.write_text(foam_text("esi", m.t[:20], loads["CL"], loads["CD"], -mom[:20, 2]))
    return p  # 10 header lines + column header on line 11: data from line 12


def test_force_coeffs_bad_files(foam_file):
    p = foam_file
    read = functools.partial(read_force_coeffs, p, PITCH, COND)
    text = p.read_text()
    read()  # the unbroken file is fine
    p.write_text(text.replace("\tCl\t", "\tCL\t"))
    _raises(read, p, "Cl", 11, ["did you mean 'Cl'"])
    p.write_text(text.replace("CmPitch", "Cmpitch"))
    _raises(read, p, "CmPitch", 11, ["missing column"])
    lines = text.splitlines()
    r = lines[14].split("\t")
    r[4] = "1.2.3"
    lines[14] = "\t".join(r)
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "Cl", 15, ["not a number"])
    lines = text.splitlines()
    lines[16], lines[17] = lines[17], lines[16]
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, "Time", 18, ["goes back", "header"])
    lines = text.splitlines()
    lines[13] = lines[13].rsplit("\t", 2)[0]
    p.write_text("\n".join(lines) + "\n")
    _raises(read, p, None, 14, ["values where the header"])
    p.write_text("\n".join(text.splitlines()[11:]) + "\n")
    _raises(read, p, None, 1, ["before the '# Time"])
    p.write_text("  \n")
    _raises(read, p, None, None, ["empty"])
    p.write_text("\n".join(text.splitlines()[:11]) + "\n")
    _raises(read, p, None, 11, ["no data"])


def test_tabulated6dof_bad_files(tmp_path):
    m, _ = truth("pitch")
    p = write_tabulated6dof(tmp_path / "motion.dat", m, COND)
    read = functools.partial(read_tabulated6dof, p, COND)
    text = p.read_text()
    lines = text.splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.startswith("(0 "))  # 0-based index of row t = 0
    n1 = first + 1  # its 1-based line

    def put(i, old, new):
        ls = text.splitlines()
        ls[i] = ls[i].replace(old, new, 1)
        p.write_text("\n".join(ls) + "\n")

    put(
        first + 2,
        "((",
        "((x",
    )
    _raises(read, p, "dx", n1 + 2, ["not a number"])
    ls = text.splitlines()
    ls[first + 3], ls[first + 4] = ls[first + 4], ls[first + 3]
    p.write_text("\n".join(ls) + "\n")
    _raises(read, p, "t", n1 + 4, ["does not increase"])
    put(first - 2, str(len(m.t)), str(len(m.t) + 1))
    _raises(read, p, None, n1 - 2, ["says"])
    put(first + 1, " (0 0 ", " (0 0.5 ")
    _raises(read, p, "ry", n1 + 1, ["not a 2-D"])
    put(first + 1, ")))", "))")
    _raises(read, p, None, n1 + 2, ["expected ')'"])
    p.write_text("")
    _raises(read, p, None, None, ["empty"])
    p.write_text("// only a comment\n")
    _raises(read, p, None, 1, ["only comments"])


# ----------------------------------------------------------------------------------------------
# the command line: rbfnet motion, rbfnet convert
# ----------------------------------------------------------------------------------------------

CLI_COND = [
    "--mach",
    str(COND.mach),
    "--chord-m",
    str(COND.chord_m),
    "--pivot-xc",
    str(COND.pivot_xc),
    "--moment-ref-xc",
    str(COND.moment_ref_xc),
]


def test_cli_motion_then_convert_round_trip(tmp_path, capsys):
    from rbfnet import cli

    # the solver's motion file, written by rbfnet motion
    assert (
        cli.main(
            [
                "motion",
                "--maneuver",
                SPECS["both"],
                *CLI_COND,
                "--dt-s",
                str(DT),
                "--format",
                "openfoam",
                "--out",
                str(tmp_path / "motions"),
                "--quiet",
            ]
        )
        == 0
    )
    table = next((tmp_path / "motions").glob("*.dat"))
    # what OpenFOAM would report for that motion (CofR fixed at the reference's rest position)
    m, loads, mom = solver_view("both", COND.moment_ref_xc, False)
    p = tmp_path / "coefficient.dat"
    p.write_text(foam_text("esi", m.t, loads["CL"], loads["CD"], mom @ NOSE_UP, pitch_axis=(0, 0, -1)))
    out = tmp_path / "data"
    assert (
        cli.main(
            [
                "convert",
                "--openfoam",
                str(p),
                "--motion",
                str(table),
                *CLI_COND,
                "--pitch-axis",
                "0,0,-1",
                "--fidelity",
                "high",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    h = hf.read(next(out.glob("*.csv")))  # a valid project file, ready as training data
    np.testing.assert_allclose(h.frame["CN"], loads["CN"], atol=1e-8)
    np.testing.assert_allclose(h.frame["Cm"], loads["Cm"], atol=1e-8)
    assert h.meta["fidelity"] == "high"
    # SU2 the same way, with the motion as a spec
    m, loads, mom = solver_view("pitch", COND.moment_ref_xc, True)
    s = tmp_path / "history.csv"
    s.write_text(su2_text(m.t, loads["CL"], loads["CD"], mom[:, 2]))
    assert (
        cli.main(
            [
                "convert",
                "--su2",
                str(s),
                "--maneuver",
                SPECS["pitch"],
                *CLI_COND,
                "--out",
                str(tmp_path / "su2.csv"),
                "--quiet",
            ]
        )
        == 0
    )
    np.testing.assert_allclose(hf.read(tmp_path / "su2.csv").frame["Cm"], loads["Cm"], atol=1e-8)
    # bad input: one line, exit 2, nothing written
    capsys.readouterr()
    p.write_text(p.read_text().replace("Cl", "Cx", 1))
    assert (
        cli.main(
            [
                "convert",
                "--openfoam",
                str(p),
                "--motion",
                str(table),
                *CLI_COND,
                "--pitch-axis",
                "0,0,-1",
                "--out",
                str(tmp_path / "bad.csv"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "coefficient.dat" in err[0] and not (tmp_path / "bad.csv").exists()
    assert cli.main(["convert", "--openfoam", str(p), *CLI_COND, "--out", str(tmp_path / "bad.csv")]) == 2
