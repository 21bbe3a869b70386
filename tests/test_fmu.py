"""The FMU export (issue 23): an FMI 2.0 co-simulation FMU of native code that FMPy, a real client,
accepts and runs, and whose free run equals ROM.predict to 1e-10 on the paper's test motions (float64
C against float64 NumPy/torch; measured about 1e-14), for a plain ROM, one with the paper's inputs,
Mach and no lead, one with input memory, a fused ROM and a fused ROM with memory.

The FMU is built with the system C compiler; without one the module is skipped, saying so (CI has
gcc). The master loop is the FMI one for a model with direct feedthrough: set the motion at the
communication point, read the loads there, then fmi2DoStep."""

from __future__ import annotations

import copy
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import small_config

from rbfnet import checkpoint, cli, fmu, training
from rbfnet import maneuvers as mv
from rbfnet.rom import PredictionDiverged

fmpy = pytest.importorskip("fmpy", reason="the FMU tests run the FMU in FMPy (pip install fmpy, in the dev extra)")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

if fmu.compiler() is None:  # pragma: no cover - CI has gcc
    pytest.skip("no C compiler to build the FMU's binary (set $CC or install gcc)", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[1]
PAPER_TESTS = [
    m["spec"] for m in yaml.safe_load((ROOT / "configs/maneuvers/paper_tests.yaml").read_text())["maneuvers"]
]
# the training maneuvers cover the test motions' amplitudes (pitch 5 deg, plunge 0.5 m up to 2.5 Hz)
TRAIN = [
    "chirp-pitch:alpha0_deg=0,amp_deg=6,f0_hz=0.3,f1_hz=4,duration_s=2",
    "chirp-plunge:amp_m=0.6,f0_hz=0.3,f1_hz=4,duration_s=2",
]
VAL = [{"name": "v", "spec": "harmonic-pitch:amp_deg=4,freq_hz=1.5,duration_s=1"}]
TOL = 1e-10


def _cfg(tmp, model: dict, secondary=None, level="indicial") -> dict:
    return small_config(tmp, TRAIN, VAL, level, secondary, **model)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """name -> (ROM, path of its FMU)."""
    tmp = tmp_path_factory.mktemp("fmu")
    low = _cfg(tmp, {})
    cfgs = {
        "plain": _cfg(tmp, {}),
        "paper-inputs-mach-lead0": _cfg(tmp, {"inputs": "paper", "with_mach": True, "lead": 0}),
        "memory-rbf0": _cfg(tmp, {"memory": [1.0, 6.0], "rbf_lags": 0}),
        "fused": _cfg(tmp, {}, secondary=low, level="beddoes-leishman"),
        "fused-memory": _cfg(tmp, {"memory": [2.0], "rbf_lags": 0}, secondary=low, level="beddoes-leishman"),
    }
    out = {}
    for name, cfg in cfgs.items():
        rom = training.train(cfg, quiet=True).rom
        out[name] = (rom, fmu.to_fmu(rom, tmp / f"{name}.fmu"))
    assert out["fused"][0].secondary is not None and out["paper-inputs-mach-lead0"][0].net.lead == 0
    return out


def _states(rom, spec):
    """(T, 6) motion states of ``spec`` at the ROM step."""
    m = mv.parse(spec, rom.condition).sample(rom.dt_s)
    return np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1)


def _motion(rom, spec):
    """(T, 6) motion states of ``spec`` at the ROM step, and ROM.predict's loads (T, p)."""
    return _states(rom, spec), rom.predict(spec, warn=False)[list(rom.outputs)].to_numpy()


def _run(path, rom, M, trim=None, read_before_set=False):
    """The FMI master loop over the motion M (T, 6): loads (T, p) read at each communication point
    after the motion there is set (``read_before_set``: before, as FMPy's simulate_fmu reads)."""
    nm = len(fmu.motion_names(rom))
    s, ins, outs, refs = fmu.fmpy_instance(path, M[0], trim)
    ys, flags = [], []
    for k in range(len(M)):
        if k and read_before_set:
            ys.append(s.getReal(outs))
            s.setReal(ins, list(M[k, :nm]))
        else:
            if k:
                s.setReal(ins, list(M[k, :nm]))
            ys.append(s.getReal(outs))
        flags.append(s.getBoolean([refs["out_of_range"]])[0])
        if k < len(M) - 1:
            s.doStep(currentCommunicationPoint=k * rom.dt_s, communicationStepSize=rom.dt_s)
    s.terminate()
    s.freeInstance()
    return np.array(ys), np.array(flags)


# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["plain", "fused"])
def test_fmpy_validation_accepts_the_fmu_and_it_holds_sources_and_a_binary(built, name):
    rom, path = built[name]
    assert validate_fmu(str(path)) == []
    folder, suffix = fmu.platform_folder()
    with zipfile.ZipFile(path) as z:
        files = set(z.namelist())
    assert {"modelDescription.xml", "sources/fmu.c", "sources/kernel.c", "sources/model.h"} <= files
    assert f"binaries/{folder}/{path.stem}{suffix}" in files
    md = read_model_description(str(path))
    units = {v.name: v.declaredType.unit if v.declaredType else v.unit for v in md.modelVariables}
    assert units["theta"] == "rad" and units["h_dot"] == "m/s" and units["theta_ddot"] == "rad/s2"
    assert float(md.defaultExperiment.stepSize) == rom.dt_s
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == [*rom.outputs, "out_of_range"]


@pytest.mark.parametrize("name", ["plain", "paper-inputs-mach-lead0", "memory-rbf0", "fused", "fused-memory"])
def test_the_fmu_free_run_equals_rom_predict_on_the_paper_test_motions(built, name):
    rom, path = built[name]
    worst = 0.0
    for spec in PAPER_TESTS:
        M, ref = _motion(rom, spec)
        got, _ = _run(path, rom, M)
        worst = max(worst, float(np.abs(got - ref).max()))
    assert worst <= TOL, f"{name}: the FMU's free run is {worst:.3g} from ROM.predict"


def test_trim_loads_start_the_run_like_predict_y0(built):
    rom, path = built["fused"]
    M, _ = _motion(rom, PAPER_TESTS[2])
    y0 = np.array([0.05, -0.01])
    ref = rom.predict(PAPER_TESTS[2], y0=y0, warn=False)[list(rom.outputs)].to_numpy()
    got, _ = _run(path, rom, M, trim=y0)
    np.testing.assert_allclose(got[0], y0, rtol=0, atol=1e-15)
    assert np.abs(got - ref).max() <= TOL


def test_simulate_fmu_equals_predict_for_a_map_without_feedthrough(built):
    """FMPy's simulate_fmu sets the inputs at t, steps, and records at t + dt: exact for lead 0."""
    rom, path = built["paper-inputs-mach-lead0"]
    names = fmu.motion_names(rom)
    for spec in PAPER_TESTS:
        M, ref = _motion(rom, spec)
        t = np.arange(len(M)) * rom.dt_s
        sig = np.zeros(len(M), dtype=[("time", float)] + [(n, float) for n in names])
        sig["time"] = t
        for j, n in enumerate(names):
            sig[n] = M[:, j]
        res = simulate_fmu(
            str(path),
            stop_time=t[-1],
            step_size=rom.dt_s,
            output_interval=rom.dt_s,
            input=sig,
            output=list(rom.outputs),
        )
        got = np.stack([res[o] for o in rom.outputs], -1)
        assert len(got) == len(ref)
        assert np.abs(got - ref).max() <= TOL


def test_feedthrough_loads_read_before_the_new_motion_are_those_of_the_held_motion(built):
    """A lead-1 ROM's loads at an instant depend on the motion there: read before the master sets
    it (FMPy's simulate_fmu does), they are the held motion's; setting it recomputes them, and the
    committed run is unaffected."""
    rom, path = built["plain"]
    M, ref = _motion(rom, PAPER_TESTS[3])
    early, _ = _run(path, rom, M, read_before_set=True)
    assert np.abs(early[0] - ref[0]).max() <= TOL
    assert np.abs(early[1:] - ref[1:]).max() > 1e-4  # stale by one motion sample
    # the held motion's loads: the Python stepper, copied after instant k - 1, stepped with motion k - 1
    sim = rom.stepper()
    sim.step(*M[0])
    for k in range(1, 60):
        peek = copy.deepcopy(sim)
        assert np.abs(peek.step(*M[k - 1]) - early[k]).max() <= TOL
        sim.step(*M[k])


def test_a_long_step_follows_the_input_derivatives_and_a_fractional_one_is_refused(built, capsys):
    rom, path = built["plain"]
    M, ref = _motion(rom, "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=1")
    nm = len(fmu.motion_names(rom))
    s, ins, outs, _ = fmu.fmpy_instance(path, M[0])
    # communication steps of three ROM steps; the ramp is linear in time, so the motion's first
    # derivatives (from the samples) carry it exactly through the steps inside
    got, k = [], 0
    while k + 3 < len(M):
        s.setReal(ins, list(M[k, :nm]))
        got.append(s.getReal(outs))
        s.fmi2SetRealInputDerivatives(s.component, *_derivatives(ins, (M[k + 1, :nm] - M[k, :nm]) / rom.dt_s))
        s.doStep(currentCommunicationPoint=k * rom.dt_s, communicationStepSize=3 * rom.dt_s)
        k += 3
    assert np.abs(np.array(got) - ref[0:k:3]).max() <= TOL
    capsys.readouterr()
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=k * rom.dt_s, communicationStepSize=2.5 * rom.dt_s)
    assert f"not a whole number of ROM steps ({rom.dt_s!r} s)" in capsys.readouterr().out
    s.freeInstance()


def _derivatives(refs, values):
    import ctypes

    n = len(refs)
    return (
        (ctypes.c_uint * n)(*refs),
        n,
        (ctypes.c_int * n)(*([1] * n)),
        (ctypes.c_double * n)(*[float(v) for v in values]),
    )


def test_a_saved_state_replays_the_same_loads_and_survives_serialisation(built):
    rom, path = built["fused"]
    M, ref = _motion(rom, PAPER_TESTS[3])
    nm = len(fmu.motion_names(rom))
    s, ins, outs, _ = fmu.fmpy_instance(path, M[0])

    def advance(k0, k1):
        ys = []
        for k in range(k0, k1):
            s.setReal(ins, list(M[k, :nm]))
            ys.append(s.getReal(outs))
            s.doStep(currentCommunicationPoint=k * rom.dt_s, communicationStepSize=rom.dt_s)
        return np.array(ys)

    advance(0, 50)
    saved = s.getFMUstate()
    blob = s.serializeFMUstate(saved)
    first = advance(50, 120)
    s.setFMUstate(saved)
    again = advance(50, 120)
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    third = advance(50, 120)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.abs(first - ref[50:120]).max() <= TOL
    s.freeFMUstate(saved)
    s.freeFMUstate(restored)
    s.freeInstance()


def test_out_of_range_flags_the_motion_and_runaway_loads_end_the_run(built, capsys):
    rom, path = built["plain"]
    # twice the trained pitch amplitude: flagged, as ROM.predict flags it
    spec = "harmonic-pitch:alpha0_deg=0,amp_deg=12,freq_hz=1,duration_s=1"
    M, ref = _motion(rom, spec)
    assert rom.predict(spec, warn=False)["out_of_range"].iloc[0] == 1
    got, flags = _run(path, rom, M)
    assert np.abs(got - ref).max() <= TOL
    assert not flags[0] and flags.any()  # starts at 0 deg, inside; leaves the range on the way up
    # far outside: ROM.predict refuses the run, the FMU reports an error at the same point
    spec = "ramp-pitch:alpha0_deg=0,rate_deg_per_s=3000,duration_s=1"
    M = _states(rom, spec)
    with pytest.raises(PredictionDiverged) as exc:
        rom.predict(spec, warn=False)
    step = re.search(r"at step (\d+) ", str(exc.value)).group(1)
    capsys.readouterr()
    with pytest.raises(FMICallException):
        _run(path, rom, M)
    assert f"prediction diverged at step {step} " in capsys.readouterr().out


def test_fmpy_builds_the_sources_into_a_binary_that_runs_the_same(built, tmp_path):
    """``sources/`` is enough for another platform: FMPy's own build (CMake) compiles it."""
    if shutil.which("cmake") is None:
        pytest.skip("FMPy builds FMU sources with CMake, which this machine lacks")
    from fmpy.build import build_platform_binary

    rom, path = built["fused"]
    d = Path(extract(str(path), unzipdir=str(tmp_path / "fmu")))
    shutil.rmtree(d / "binaries")
    build_platform_binary(d, build_dir=None)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in sorted(d.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(d).as_posix())
    M, ref = _motion(rom, PAPER_TESTS[0])
    # the binary is named after the modelIdentifier, which is the original file's stem
    got, _ = _run(rebuilt, rom, M)
    assert np.abs(got - ref).max() <= TOL


def test_cli_exports_an_fmu_and_refuses_what_it_cannot_write(built, tmp_path, capsys, monkeypatch):
    rom, _ = built["plain"]
    ck = checkpoint.save(rom, tmp_path / "best.pt")
    out = tmp_path / "wing rom.fmu"  # not a C identifier: the modelIdentifier is made one
    assert cli.main(["export", "--checkpoint", str(ck), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "FMI 2.0" in text and "theta_ddot" in text
    md = read_model_description(str(out))
    assert md.coSimulation.modelIdentifier == "wing_rom"
    M, ref = _motion(rom, PAPER_TESTS[1])
    assert np.abs(_run(out, rom, M)[0] - ref).max() <= TOL
    # an existing file is kept; a suffix of another format is refused; a failing compiler writes nothing
    assert cli.main(["export", "--checkpoint", str(ck), "--out", str(out)]) == 2
    assert cli.main(["export", "--checkpoint", str(ck), "--format", "fmu", "--out", str(tmp_path / "x.onnx")]) == 2
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    target = tmp_path / "other.fmu"
    assert cli.main(["export", "--checkpoint", str(ck), "--out", str(target)]) == 2
    assert "could not build the FMU" in capsys.readouterr().err
    assert not target.exists() and not list(tmp_path.glob(".other.fmu*"))


def test_the_flight_loop_flies_the_same_through_the_fmu_as_through_the_stepper(built, tmp_path, capsys):
    """examples/flight_loop.py, coupled to the structure: the FMU path's response equals the
    stepper's (the loads feed the structure back, so any difference would grow)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("flight_loop", ROOT / "examples" / "flight_loop.py")
    loop = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(loop)
    rom, path = built["fused"]
    ck = checkpoint.save(rom, tmp_path / "best.pt")
    ref = loop.main(["--checkpoint", str(ck), "--steps", "400"])
    got = loop.main(["--checkpoint", str(ck), "--steps", "400", "--fmu", str(path)])
    assert "FMU" in capsys.readouterr().out
    assert np.abs(got["history"] - ref["history"]).max() <= TOL
    assert np.abs(ref["history"][:, 1]).max() > 1e-3  # it moved: the pitch release is not trivial
