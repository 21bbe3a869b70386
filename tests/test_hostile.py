"""Hostile and careless input (issue 22): nothing written where it should not be, nothing replaced,
no unbounded work, one line and exit code 2.

Table-driven: each case builds its inputs in a fresh folder, runs one CLI command, and checks the
exit code, that the one line on stderr names the culprit, that no file outside the case's allowed
set appeared and that no existing file changed, within a time bound. Every case failed on the
code before issue 22 (a name that became a path, a silent overwrite, an allocation of gigabytes,
a traceback).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import pytest
import yaml

from rbfnet import cli, training

GOOD_SPEC = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2"


def _tiny_cfg(tmp: Path, name: str = "tiny") -> dict:
    src = [{"model": "indicial", "maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"]}]
    val = [{"model": "indicial", "maneuvers": ["harmonic-pitch:amp_deg=3,freq_hz=3,duration_s=0.3"]}]
    return {
        "name": name,
        "data": {"dt_s": 2e-3, "cache_dir": str(tmp / "cache"), "train": src, "validation": val},
        "model": {"n_lags": 3, "n_centers": 4},
        "training": {"phases": [{"kind": "teacher", "epochs": 2}]},
        "tracking": {"tensorboard": False},
    }


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("rom")
    training.train(training.cfgmod.resolve(_tiny_cfg(tmp)), tmp / "run", quiet=True)
    return tmp / "run" / "best.pt"


NAME = "01_harmonic-pitch"  # what the CLI calls an unnamed --maneuver of that kind


def _simulated(folder: Path, spec: str = GOOD_SPEC) -> Path:
    """A loads file written by the CLI itself (indicial level), returned."""
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(folder), "--quiet"]
    assert cli.main(argv) == 0
    (written,) = [p for p in folder.glob("*.csv") if p.stem.startswith(NAME)]
    return written


def _renamed(src: Path, dest: Path, name: str) -> Path:
    """``src`` with its ``# name =`` header line set to ``name``."""
    lines = src.read_text().splitlines()
    lines = [f"# name = {name}" if ln.startswith("# name") else ln for ln in lines]
    if not any(ln.startswith("# name") for ln in lines):
        lines.insert(0, f"# name = {name}")
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text("\n".join(lines) + "\n")
    return dest


def _snapshot(root: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in root.rglob("*") if p.is_file() and "cache" not in p.parts}


# -- the cases: (id, setup(tmp, ckpt) -> (argv, allowed new paths), expected message fragments) --------


def names_in_data_file(tmp, ckpt):
    f = _renamed(_simulated(tmp / "sim"), tmp / "in" / "motion.csv", "../../escaped")
    return ["predict", "--checkpoint", str(ckpt), "--motion", str(f), "--out", str(tmp / "out")], []


def absolute_name_in_data_file(tmp, ckpt):
    f = _renamed(_simulated(tmp / "sim"), tmp / "in" / "motion.csv", str(tmp / "abs"))
    return ["predict", "--checkpoint", str(ckpt), "--motion", str(f), "--out", str(tmp / "out")], []


def evaluate_plot_names(tmp, ckpt):
    _renamed(_simulated(tmp / "sim"), tmp / "data" / "a.csv", "../x")
    (tmp / "sim" / f"{NAME}.csv").unlink()
    return ["evaluate", "--checkpoint", str(ckpt), "--data", str(tmp / "data"), "--out", str(tmp / "out")], []


def convert_name(tmp, ckpt):
    hist = tmp / "history.csv"
    hist.write_text('"Time_Iter","Cur_Time","CL","CD","CMz"\n' + "".join(f"{i},{i * 1e-3:.4f},0.1,0.01,0.0\n" for i in range(50)))  # fmt: skip
    spec = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.049"
    argv = ["convert", "--su2", str(hist), "--maneuver", spec, "--mach", "0.3", "--name", "../../escaped"]
    return [*argv, "--out", str(tmp / "out")], []


def config_name_without_out(tmp, ckpt):
    cfg = tmp / "bad.yaml"
    cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, name="../../escaped")))
    os.chdir(tmp)
    return ["train", "--config", str(cfg), "--quiet"], []


def predict_into_the_input_folder(tmp, ckpt):
    f = _renamed(_simulated(tmp / "sim"), tmp / "in" / "motion.csv", "other")
    return ["predict", "--checkpoint", str(ckpt), "--motion", str(f), "--out", str(tmp / "in")], []


def evaluate_into_the_data_folder(tmp, ckpt):
    _simulated(tmp / "data")
    return ["evaluate", "--checkpoint", str(ckpt), "--data", str(tmp / "data"), "--out", str(tmp / "data")], []


def simulate_over_a_dataset(tmp, ckpt):
    _simulated(tmp / "data")
    spec = GOOD_SPEC.replace("amp_deg=2", "amp_deg=3")
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec]
    return [*argv, "--out", str(tmp / "data"), "--quiet"], []


def motion_over_a_file(tmp, ckpt):
    argv = ["motion", "--maneuver", GOOD_SPEC, "--mach", "0.3", "--out", str(tmp / "motions"), "--quiet"]
    assert cli.main(argv) == 0
    return [*argv[:2], GOOD_SPEC.replace("amp_deg=2", "amp_deg=4"), *argv[3:]], []


def export_over_a_file(tmp, ckpt):
    (tmp / "rom.ts").write_text("precious")
    return ["export", "--checkpoint", str(ckpt), "--out", str(tmp / "rom.ts")], []


def huge_duration(tmp, ckpt):
    spec = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=1e9"
    return ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(tmp / "out")], []


def huge_cycles(tmp, ckpt):
    spec = "harmonic-pitch:amp_deg=2,freq_hz=2,cycles=1e12"
    return ["predict", "--checkpoint", str(ckpt), "--maneuver", spec, "--out", str(tmp / "out")], []


def tiny_step(tmp, ckpt):
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", GOOD_SPEC, "--dt-s", "1e-12"]
    return [*argv, "--out", str(tmp / "out")], []


def schroeder_harmonics(tmp, ckpt):
    spec = "schroeder-pitch:amp_deg=2,n_freq=1000000000,period_s=1,duration_s=1"
    return ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(tmp / "out")], []


def three_rows_spanning_a_megasecond(tmp, ckpt):
    f = tmp / "data" / "long.csv"
    f.parent.mkdir()
    f.write_text("# mach = 0.3\n# chord_m = 1\nt_s,theta_deg,h_m,CN,Cm\n0,0,0,0,0\n5e5,1,0,0.1,0\n1e6,0,0,0,0\n")
    return ["evaluate", "--checkpoint", str(ckpt), "--data", str(tmp / "data"), "--out", str(tmp / "out")], []


def _train_edited(tmp: Path, edit, name: str = "c.yaml"):
    """argv of ``train`` with the tiny config changed by ``edit(cfg)``, written to ``name``."""
    c = _tiny_cfg(tmp)
    edit(c)
    (tmp / name).write_text(yaml.safe_dump(c))
    return ["train", "--config", str(tmp / name), "--out", str(tmp / "out"), "--quiet"], []


def centres_by_the_hundred_million(tmp, ckpt):
    return _train_edited(tmp, lambda c: c["model"].update(n_centers=100_000_000), "big.yaml")


def yaml_alias_bomb(tmp, ckpt):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    (tmp / "bomb.yaml").write_text("\n".join(lines) + "\nname: *a8\n")
    return ["train", "--config", str(tmp / "bomb.yaml"), "--out", str(tmp / "out"), "--quiet"], []


def a_fifo_as_motion(tmp, ckpt):
    os.mkfifo(tmp / "pipe.csv")
    return ["predict", "--checkpoint", str(ckpt), "--motion", str(tmp / "pipe.csv"), "--out", str(tmp / "out")], []


def zero_validate_every(tmp, ckpt):
    return _train_edited(tmp, lambda c: c["training"].update(validate_every=0))


def negative_horizon(tmp, ckpt):
    return _train_edited(tmp, lambda c: c["training"]["phases"].append({"kind": "free", "epochs": 1, "horizons": [-5]}))


def cuda_without_cuda(tmp, ckpt):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    return [
        "predict",
        "--checkpoint",
        str(ckpt),
        "--maneuver",
        GOOD_SPEC,
        "--device",
        "cuda",
        "--out",
        str(tmp / "o"),
    ], []


def nan_initial_loads(tmp, ckpt):
    return ["predict", "--checkpoint", str(ckpt), "--maneuver", GOOD_SPEC, "--y0", "nan,0", "--out", str(tmp / "o")], []


def secondary_that_is_itself(tmp, ckpt):
    return _train_edited(tmp, lambda c: c.update(fusion={"secondary": "self.yaml"}), "self.yaml")


def simulate_what_the_reader_refuses(tmp, ckpt):
    spec = "ramp-pitch:alpha0_deg=0,rate_deg_per_s=1000,duration_s=0.2"  # to 200 deg
    return ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(tmp / "out")], []


def _edited_loads(tmp: Path, spec: str, edit) -> list[str]:
    """argv of ``evaluate --data`` on one simulated loads file changed by ``edit(lines) -> lines``."""
    f = _simulated(tmp / "data", spec)
    f.write_text("\n".join(edit(f.read_text().splitlines())) + "\n")
    return ["evaluate", "--checkpoint", "CKPT", "--data", str(tmp / "data"), "--out", str(tmp / "out")]


def _theta_column_in_radians(lines: list[str]) -> list[str]:
    i = next(k for k, ln in enumerate(lines) if ln.startswith("t_s,"))
    col = lines[i].split(",").index("theta_deg")
    out = lines[: i + 1]
    for ln in lines[i + 1 :]:
        cells = ln.split(",")
        cells[col] = repr(math.radians(float(cells[col])))
        out.append(",".join(cells))
    return out


def radians_with_plunge(tmp, ckpt):
    spec = "harmonic-pitch:amp_deg=4,freq_hz=2,duration_s=0.2+harmonic-plunge:amp_m=0.05,freq_hz=3,duration_s=0.2"
    argv = _edited_loads(tmp, spec, _theta_column_in_radians)
    return [str(ckpt) if a == "CKPT" else a for a in argv], []


def header_step_contradicts_the_data(tmp, ckpt):
    argv = _edited_loads(tmp, GOOD_SPEC, lambda ls: ["# dt_s = 0.001" if ln.startswith("# dt_s") else ln for ln in ls])
    return [str(ckpt) if a == "CKPT" else a for a in argv], []


def milliseconds_in_a_motion_file(tmp, ckpt):
    f = tmp / "ms.csv"  # 2 ms samples written as 0, 2, 4, ...: no rate columns, no header condition
    f.write_text("t_s,theta_deg,h_m\n" + "".join(f"{2 * k},{2 * math.sin(k / 10):.6f},0\n" for k in range(100)))
    return ["predict", "--checkpoint", str(ckpt), "--motion", str(f), "--out", str(tmp / "out")], []


def milliseconds_in_a_loads_file(tmp, ckpt):
    f = tmp / "data" / "ms.csv"  # with the header's condition, read by evaluate
    f.parent.mkdir()
    rows = "".join(f"{k * 0.5:g},{2 * math.sin(k / 10):.6f},0,{0.2 * math.sin(k / 10):.6f},0.0\n" for k in range(100))
    f.write_text("# mach = 0.3\n# chord_m = 1\nt_s,theta_deg,h_m,CN,Cm\n" + rows)
    return ["evaluate", "--checkpoint", str(ckpt), "--data", str(tmp / "data"), "--out", str(tmp / "out")], []


def astronomical_plunge_without_chord(tmp, ckpt):
    f = tmp / "data" / "far.csv"
    f.parent.mkdir()
    rows = "".join(f"{k * 1e-3:g},{2 * math.sin(k / 10):.6f},{'1e308' if k == 7 else '0'},0.1,0.0\n" for k in range(40))
    f.write_text("# mach = 0.3\nt_s,theta_deg,h_m,CN,Cm\n" + rows)
    return ["evaluate", "--checkpoint", str(ckpt), "--data", str(tmp / "data"), "--out", str(tmp / "out")], []


def export_torchscript_named_onnx(tmp, ckpt):
    return ["export", "--checkpoint", str(ckpt), "--format", "torchscript", "--out", str(tmp / "rom.onnx")], []


def linear_maybe(tmp, ckpt):
    return _train_edited(tmp, lambda c: c["model"].update(linear="maybe"))


CASES = [
    (names_in_data_file, ["motion.csv: # name", "'../../escaped'", "cannot be a file name"]),
    (absolute_name_in_data_file, ["motion.csv: # name", "cannot be a file name"]),
    (evaluate_plot_names, ["a.csv: # name", "'../x'", "cannot be a file name"]),
    (convert_name, ["--name", "'../../escaped'", "cannot be a file name"]),
    (config_name_without_out, ["bad.yaml: name", "'../../escaped'"]),
    (predict_into_the_input_folder, ["--out", "is the folder of the input motion.csv"]),
    (evaluate_into_the_data_folder, ["--out", f"is the folder of the input {NAME}.csv"]),
    (simulate_over_a_dataset, [f"{NAME}.csv: exists", "--overwrite"]),
    (motion_over_a_file, [f"{NAME}.csv: exists", "--overwrite"]),
    (export_over_a_file, ["rom.ts: exists", "--overwrite"]),
    (huge_duration, ["duration_s=1e9", "more than the 5,000,000"]),
    (huge_cycles, ["cycles=1e12", "more than the 5,000,000"]),
    (tiny_step, ["dt = 1e-12 s", "more than the 5,000,000"]),
    (schroeder_harmonics, ["n_freq", "Nyquist"]),
    (
        three_rows_spanning_a_megasecond,
        ["long.csv", "column 't_s'", "steps by 500000 s"],
    ),  # the resample bound: test_limits
    (centres_by_the_hundred_million, ["big.yaml", "model.n_centers = 100000000"]),
    (yaml_alias_bomb, ["bomb.yaml", "line 6", "alias bomb"]),
    (a_fifo_as_motion, ["pipe.csv", "not a regular file"]),
    (zero_validate_every, ["c.yaml", "training.validate_every must be an integer >= 1"]),
    (negative_horizon, ["c.yaml", "horizons must be a list of non-negative integers"]),
    (cuda_without_cuda, ["--device cuda", "no CUDA device"]),
    (nan_initial_loads, ["--y0 'nan,0'", "finite"]),
    (simulate_what_the_reader_refuses, ["01_ramp-pitch.csv", "not written, the reader would refuse it", "90 deg"]),
    (radians_with_plunge, [f"{NAME}_harmonic-plunge.csv", "column 'theta_deg'", "theta looks like radians"]),
    (header_step_contradicts_the_data, [f"{NAME}.csv", "column 't_s'", "header says dt_s = 0.001 s", "5e-05 s"]),
    (milliseconds_in_a_motion_file, ["ms.csv", "column 't_s'", "steps by 2 s", "milliseconds"]),
    (milliseconds_in_a_loads_file, ["ms.csv", "column 't_s'", "line 5", "102.1 semichords", "milliseconds"]),
    (astronomical_plunge_without_chord, ["far.csv", "column 'h_m'", "line 10", "no chord_m in the header"]),
    (export_torchscript_named_onnx, ["rom.onnx", "--format torchscript"]),
    (linear_maybe, ["c.yaml", "model.linear must be true or false", "'maybe'"]),
    (secondary_that_is_itself, ["self.yaml", "fusion.secondary leads back to", "cycle"]),
]


@pytest.mark.parametrize("setup,expect", CASES, ids=[c[0].__name__ for c in CASES])
def test_each_case_is_refused_in_one_line_and_changes_nothing(setup, expect, ckpt, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    case = tmp_path / "case"
    case.mkdir()
    argv, allowed = setup(case, ckpt)
    capsys.readouterr()
    before = _snapshot(tmp_path)
    t0 = time.perf_counter()
    rc = cli.main(argv)
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, f"exit {rc}: {err!r}"
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in expect:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    after = _snapshot(tmp_path)
    assert {p for p in after if p not in before} <= set(allowed), sorted(set(after) - set(before))
    assert all(after.get(p) == b for p, b in before.items()), "an existing file changed or went away"
    assert not list(tmp_path.parent.glob("escaped*")) and not (tmp_path / "abs.csv").exists()
    assert took < 30.0, f"took {took:.1f} s"


def test_overwrite_replaces_and_a_failure_part_way_writes_nothing(tmp_path, monkeypatch, capsys):
    data = tmp_path / "data"
    first = _simulated(data).read_bytes()
    spec = GOOD_SPEC.replace("amp_deg=2", "amp_deg=3")
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(data), "--quiet"]
    assert cli.main([*argv, "--overwrite"]) == 0
    assert (data / f"{NAME}.csv").read_bytes() != first
    # the second of two files fails while it is written (a full disk): neither lands, no staging
    # folder stays, and the error is one line with exit code 2
    from rbfnet.data import history

    real, calls = history.write, []

    def failing(path, hist, *a, **k):
        calls.append(path)
        if len(calls) % 2 == 0:
            raise OSError(28, "No space left on device", str(path))
        return real(path, hist, *a, **k)

    monkeypatch.setattr(history, "write", failing)
    two = ["--maneuver", GOOD_SPEC, "--maneuver", spec]
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "note.txt").write_text("mine")
    capsys.readouterr()
    for out in (tmp_path / "fresh", kept):
        assert cli.main(["simulate", "--model", "indicial", "--mach", "0.3", *two, "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "No space left on device" in err[0], err
    assert not (tmp_path / "fresh").exists()
    assert sorted(p.name for p in kept.iterdir()) == ["note.txt"]


def test_a_run_killed_before_its_first_checkpoint_can_be_run_again_or_resumed(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp_path)))
    for resume in ([], ["--resume"]):
        out = tmp_path / f"run{len(resume)}"
        out.mkdir()
        (out / "config.yaml").write_text("name: tiny\n")  # what a SIGKILL before the first checkpoint leaves
        (out / "train.log").write_text("data: ...\n")
        (out / "tb").mkdir()
        assert cli.main(["train", "--config", str(cfg), "--out", str(out), "--quiet", *resume]) == 0
        assert "killed before its first checkpoint" in capsys.readouterr().err
        assert (out / "best.pt").is_file()
    # a folder with anything else in it is the user's: refused, untouched
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "train.log").write_text("x")
    (mine / "notes.txt").write_text("mine")
    assert cli.main(["train", "--config", str(cfg), "--out", str(mine), "--quiet"]) == 2
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt", "train.log"]


def test_resume_refuses_another_model_a_stateless_last_pt_and_a_live_writer(tmp_path, capsys):
    from rbfnet import tracking

    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp_path)))
    out = tmp_path / "run"
    assert cli.main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    changed = tmp_path / "changed.yaml"
    c = _tiny_cfg(tmp_path)
    c["model"]["n_centers"] = 9
    changed.write_text(yaml.safe_dump(c))
    cases = [
        (["--config", str(changed)], ["--resume", "builds another model", "model.n_centers: 4 -> 9"], None),
        (["--config", str(cfg)], ["last.pt holds a model but no training state"], "stateless"),
        (["--config", str(cfg)], ["another rbfnet process is writing this run folder"], "locked"),
    ]
    for argv, expect, how in cases:
        if how == "stateless":
            (out / "last.pt").write_bytes((out / "best.pt").read_bytes())  # a model without training state
        before = _snapshot(out)
        holder = tracking.Run(out, tensorboard=False, quiet=True, resume=True) if how == "locked" else None
        try:
            rc = cli.main(["train", *argv, "--out", str(out), "--resume", "--quiet"])
        finally:
            if holder is not None:
                holder.close()
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, (rc, err)
        for word in expect:
            assert word in err[0], (word, err[0])
        after = _snapshot(out)
        assert {p: b for p, b in after.items() if p.name != "train.log"} == {
            p: b for p, b in before.items() if p.name != "train.log"
        }, "the run folder changed"


def test_data_at_another_mach_number_is_evaluated_and_predicted_with_a_warning(ckpt, tmp_path, capsys):
    data = tmp_path / "data"
    argv = ["simulate", "--model", "indicial", "--mach", "0.6", "--maneuver", GOOD_SPEC, "--out", str(data), "--quiet"]
    assert cli.main(argv) == 0
    capsys.readouterr()
    runs = [
        ["evaluate", "--checkpoint", str(ckpt), "--data", str(data), "--out", str(tmp_path / "ev"), "--quiet"],
        ["predict", "--checkpoint", str(ckpt), "--motion", str(data / f"{NAME}.csv"), "--out", str(tmp_path / "pr")],
    ]
    for argv in runs:
        assert cli.main(argv) == 0
        err = capsys.readouterr().err
        assert "M = 0.6, but the ROM was trained at M = 0.3 without a Mach input" in err, err
        assert f"{NAME}.csv" in err


def test_an_inconsistent_checkpoint_is_refused_when_it_is_loaded(ckpt, tmp_path, capsys):
    import torch

    d = torch.load(ckpt, weights_only=True)
    for k in ("mean", "std"):
        d["y_norm"][k] = d["y_norm"][k][:1]  # one output channel's scaling for a two-output map
    bad = tmp_path / "edited.pt"
    torch.save(d, bad)
    capsys.readouterr()
    for argv in (
        ["predict", "--checkpoint", str(bad), "--maneuver", GOOD_SPEC, "--out", str(tmp_path / "o")],
        ["export", "--checkpoint", str(bad), "--out", str(tmp_path / "rom.ts")],
    ):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "edited.pt: inconsistent checkpoint" in err[0] and "output scaling" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["edited.pt"]


def test_export_takes_its_format_from_the_suffix(ckpt, tmp_path):
    pytest.importorskip("onnx")
    assert cli.main(["export", "--checkpoint", str(ckpt), "--out", str(tmp_path / "rom.onnx"), "--quiet"]) == 0
    assert (tmp_path / "rom.onnx").read_bytes()[:2] != b"PK"  # an ONNX protobuf, not a TorchScript zip
    assert (tmp_path / "rom.start.onnx").is_file()
    assert cli.main(["export", "--checkpoint", str(ckpt), "--out", str(tmp_path / "rom.ts"), "--quiet"]) == 0
    assert (tmp_path / "rom.ts").read_bytes()[:2] == b"PK"
    # float32 for ONNX; refused (one line, nothing written) for TorchScript
    argv = ["export", "--checkpoint", str(ckpt), "--dtype", "float32", "--quiet"]
    assert cli.main([*argv, "--out", str(tmp_path / "rom32.onnx")]) == 0
    import onnx

    assert onnx.load(str(tmp_path / "rom32.onnx")).graph.input[0].type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert cli.main([*argv, "--out", str(tmp_path / "r32.ts")]) == 2 and not (tmp_path / "r32.ts").exists()


def test_a_second_command_writing_the_same_folder_is_refused(tmp_path, ckpt, capsys):
    """While one command stages and moves its files into --out, another that writes there is refused
    at once (exit 2, one line, nothing written), and succeeds once the first is done."""
    import fcntl

    motion = _simulated(tmp_path / "sim")
    out = tmp_path / "out"
    out.mkdir()
    argv = ["predict", "--checkpoint", str(ckpt), "--motion", str(motion), "--out", str(out)]
    held = os.open(out, os.O_RDONLY)  # what a command writing --out holds (rbfnet.output.Output)
    fcntl.flock(held, fcntl.LOCK_EX)
    try:
        capsys.readouterr()
        rc = cli.main(argv)
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert "another rbfnet command is writing this folder" in err and "nothing was written" in err
        assert list(out.iterdir()) == []
    finally:
        os.close(held)
    assert cli.main(argv) == 0
    assert [p.suffix for p in out.iterdir()] == [".csv"]


def test_two_outputs_on_one_folder_take_turns(tmp_path):
    from rbfnet.output import Output, OutputError

    out = tmp_path / "new"
    with Output(out) as first:
        first.path("a.txt").write_text("a")
        with pytest.raises(OutputError, match="another rbfnet command"):
            Output(out).path("b.txt")
    assert (out / "a.txt").read_text() == "a"
    with Output(out) as second:  # the lock went with the first
        second.path("b.txt").write_text("b")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt"]


@pytest.mark.parametrize(
    "code, words",
    [
        (13, "Permission denied"),
        (30, "Read-only file system"),
        (36, "File name too long"),
        (122, "Disk quota exceeded"),
    ],
)
def test_an_os_error_while_files_move_in_leaves_the_folder_as_it_was(code, words, tmp_path, monkeypatch, capsys):
    """The OS refuses the second of two moves into --out (as root, chmod cannot make it refuse, so
    the error is injected): one line naming the file and the OS's reason, exit 2, the first file
    put back (the replaced one restored, byte for byte), nothing of the command left."""
    from rbfnet import output

    out = tmp_path / "out"
    spec2 = GOOD_SPEC.replace("amp_deg=2", "amp_deg=3")
    two = ["--maneuver", GOOD_SPEC, "--maneuver", spec2, "--out", str(out), "--quiet"]
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", *two]
    assert cli.main(argv) == 0
    before = _snapshot(out)
    assert len(before) == 2
    real, calls = os.replace, []

    def refusing(src, dst):  # only the moves of new files from the staging folder into --out
        s = Path(src)
        if s.parent.name.startswith(".rbfnet-staging-") and Path(dst).parent == out and not s.name.startswith(".old-"):
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(code, os.strerror(code), str(dst))
        return real(src, dst)

    monkeypatch.setattr(output.os, "replace", refusing)
    capsys.readouterr()
    # both files change (amplitudes 4 and 5 for 2 and 3), so whichever moves first would show
    spec3, spec4 = (GOOD_SPEC.replace("amp_deg=2", f"amp_deg={a}") for a in (4, 5))
    again = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec3, "--maneuver", spec4]
    rc = cli.main([*again, "--out", str(out), "--quiet", "--overwrite"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and words in err[0] and str(out) in err[0], err
    assert len(calls) == 2
    assert _snapshot(out) == before  # the first move undone, no staging folder left


# -- the read side: every way the OS can refuse an input file ----------------------------------------

READS = {  # command -> (argv from (tmp, ckpt, the input path), the input the test breaks)
    "predict --motion": lambda t, c, p: ["predict", "--checkpoint", str(c), "--motion", str(p), "--out", str(t / "o")],
    "predict --checkpoint": lambda t, c, p: [
        "predict",
        "--checkpoint",
        str(p),
        "--maneuver",
        GOOD_SPEC,
        "--out",
        str(t / "o"),
    ],  # fmt: skip
    "evaluate --data": lambda t, c, p: ["evaluate", "--checkpoint", str(c), "--data", str(p), "--out", str(t / "o")],
    "train --config": lambda t, c, p: ["train", "--config", str(p), "--out", str(t / "o"), "--quiet"],
}

BREAKS = {  # how the input is broken -> (make the path from tmp, what the line must say)
    "missing": (lambda t: t / "gone.csv", "gone.csv"),
    "a folder": (lambda t: (t / "dir.csv").mkdir() or t / "dir.csv", "dir.csv"),
    "below a file": (lambda t: (t / "f").write_text("x") and t / "f" / "a.csv", "a.csv"),
    "name too long": (lambda t: t / ("n" * 300 + ".csv"), "nnnn"),
    "a link loop": (lambda t: (t / "loop.csv").symlink_to(t / "loop.csv") or t / "loop.csv", "loop.csv"),
}


@pytest.mark.parametrize("how", list(BREAKS))
@pytest.mark.parametrize("command", list(READS))
def test_an_input_the_os_cannot_open_is_named_in_one_line(command, how, ckpt, tmp_path, capsys, monkeypatch):
    """Five real ways a path fails on every reading command: exit 2, one line naming the path, no
    traceback, nothing written."""
    monkeypatch.chdir(tmp_path)
    make, word = BREAKS[how]
    path = make(tmp_path)
    capsys.readouterr()
    rc = cli.main(READS[command](tmp_path, ckpt, path))
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "Traceback" not in err[0], err
    assert word in err[0], err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("code", [13, 5, 24])  # EACCES, EIO, EMFILE
@pytest.mark.parametrize("command", list(READS))
def test_an_input_the_os_refuses_to_read_is_named_in_one_line(command, code, ckpt, tmp_path, capsys, monkeypatch):
    """Errors that root cannot provoke by chmod, injected into every open of the input: exit 2, one
    line with the path and the OS's reason, nothing written."""
    import builtins
    import io

    monkeypatch.chdir(tmp_path)
    if command == "predict --checkpoint":
        path = tmp_path / "copy.pt"
        path.write_bytes(Path(ckpt).read_bytes())
    elif command == "train --config":
        path = tmp_path / "c.yaml"
        path.write_text(yaml.safe_dump(_tiny_cfg(tmp_path)))
    elif command == "evaluate --data":
        path = tmp_path / "data"
        _simulated(path)
    else:
        path = _simulated(tmp_path / "sim")
    real = io.open

    def refusing(file, *args, **kwargs):
        f = Path(os.fsdecode(file)) if isinstance(file, (str, bytes, os.PathLike)) else None
        if f is not None and (f == path or path in f.parents):
            raise OSError(code, os.strerror(code), str(f))
        return real(file, *args, **kwargs)

    monkeypatch.setattr(io, "open", refusing)
    monkeypatch.setattr(builtins, "open", refusing)
    capsys.readouterr()
    rc = cli.main(READS[command](tmp_path, ckpt, path))
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "Traceback" not in err[0], err
    assert path.name in err[0] and os.strerror(code) in err[0], err
    assert not (tmp_path / "o").exists()


def test_predict_speaks_the_same_words_as_simulate(ckpt, tmp_path):
    """--start impulsive (simulate's name for a start from rest) and --device auto, as train has it:
    predict's file equals rom.predict(start="rest")."""
    import numpy as np
    import pandas as pd

    from rbfnet import checkpoint

    spec = "ramp-pitch:alpha0_deg=0,rate_deg_per_s=30,duration_s=0.1"
    argv = ["predict", "--checkpoint", str(ckpt), "--maneuver", spec, "--start", "impulsive", "--device", "auto"]
    assert cli.main([*argv, "--out", str(tmp_path / "p"), "--quiet"]) == 0
    (written,) = (tmp_path / "p").glob("*.csv")
    got = pd.read_csv(written, comment="#")
    want = checkpoint.load(ckpt).predict(spec, start="rest", warn=False)
    np.testing.assert_allclose(got[["CN", "Cm"]].to_numpy(), want[["CN", "Cm"]].to_numpy(), rtol=0, atol=1e-6)
    assert got["t_s"].iloc[0] < 0  # the rest sample in front


def test_evaluate_draws_loops_of_periodic_motions_only(ckpt, tmp_path):
    """A ramp has no loop to draw; a harmonic motion gets its last cycle, on an axis that says it
    is the effective angle (issue 20)."""
    data = tmp_path / "data"
    ramp = "ramp-pitch:alpha0_deg=0,rate_deg_per_s=20,duration_s=0.2"
    for spec in ("harmonic-pitch:amp_deg=2,freq_hz=10,duration_s=0.2", ramp):  # two cycles; no cycle
        argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(data), "--quiet"]
        assert cli.main(argv) == 0
    out = tmp_path / "eval"
    assert cli.main(["evaluate", "--checkpoint", str(ckpt), "--data", str(data), "--out", str(out), "--quiet"]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["01_harmonic-pitch_loops.png", "01_harmonic-pitch_time.png", "01_ramp-pitch_time.png"], pngs
