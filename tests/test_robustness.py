"""Robustness (issue 6): the malformed-input corpus through every CLI command, random corruptions
of the CSV reader, untrusted checkpoints, out-of-range inputs and diverging predictions.

The corpus is ``tests/corpus/cases.yaml``: each case is fed to every command that takes its kind of
input, and each answer must be one line on stderr that names the file (and column and line where
there is one), exit code 2, no traceback, and nothing written.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import rbfnet
from rbfnet import checkpoint, cli, training
from rbfnet.data import history as hf

CORPUS = Path(__file__).parent / "corpus"
CASES = yaml.safe_load((CORPUS / "cases.yaml").read_text())
VALIDATION = [
    {"model": "indicial", "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}]}
]
GOOD_SPEC = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2"


def _tiny_cfg(tmp: Path, train_src: list, secondary=None) -> dict:
    return {
        "name": "tiny",
        "data": {"dt_s": 2e-3, "cache_dir": str(tmp / "cache"), "train": train_src, "validation": VALIDATION},
        "model": {"n_lags": 3, "n_centers": 4},
        "training": {"phases": [{"kind": "teacher", "epochs": 2}]},
        "fusion": {"secondary": secondary},
        "tracking": {"tensorboard": False},
    }


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory) -> Path:
    """A freshly trained tiny ROM (indicial level, n = 3, 4 centres)."""
    tmp = tmp_path_factory.mktemp("rom")
    src = [{"model": "indicial", "maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"]}]
    training.train(training.cfgmod.resolve(_tiny_cfg(tmp, src)), tmp / "run", quiet=True)
    return tmp / "run" / "best.pt"


class _Payload:
    """Unpickling this runs ``open(marker, 'w')``: what a malicious checkpoint would do."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _make_checkpoint(kind: str, good: Path, folder: Path) -> Path:
    p = folder / f"{kind}.pt"
    if kind == "truncated":
        data = good.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif kind == "newer-version":
        d = torch.load(good, weights_only=True)
        d["version"] = checkpoint.VERSION + 1
        torch.save(d, p)
    elif kind == "plain-tensor":
        torch.save(torch.zeros(3), p)
    elif kind == "csv":
        shutil.copy(CORPUS / "misspelled_column.csv", p)
    elif kind == "random-bytes":
        p.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "incomplete":
        d = torch.load(good, weights_only=True)
        del d["net"]
        torch.save(d, p)
    elif kind == "pickle-code":
        torch.save({"format": checkpoint.FORMAT, "payload": _Payload(folder / "PWNED")}, p)
    elif kind == "missing":
        pass
    else:
        raise ValueError(kind)
    return p


def _invocations(case: dict, tmp: Path, good_ckpt: Path):
    """(label, argv, out) for every command that takes this case's kind of input."""
    inp = tmp / "input"
    inp.mkdir()
    if "file" in case:
        src = CORPUS / case["file"]
        target = inp / src.name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, target)
    elif "make" in case:
        target = _make_checkpoint(case["make"], good_ckpt, inp)
    out = tmp / "out"
    for kind in case["as"]:
        if kind == "loads":
            data = target if target.is_dir() else inp
            yield (
                "evaluate --data",
                ["evaluate", "--checkpoint", str(good_ckpt), "--data", str(data), "--out", str(out)],
                out,
            )
            cfg = tmp / "run.yaml"
            cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, [{"folder": str(data)}])))
            yield "train (folder)", ["train", "--config", str(cfg), "--out", str(out), "--quiet"], out
        elif kind == "motion":
            yield (
                "predict --motion",
                ["predict", "--checkpoint", str(good_ckpt), "--motion", str(target), "--out", str(out)],
                out,
            )
        elif kind == "spec":
            yield (
                "simulate --maneuver",
                ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", case["spec"], "--out", str(out)],
                out,
            )
            yield (
                "predict --maneuver",
                ["predict", "--checkpoint", str(good_ckpt), "--maneuver", case["spec"], "--out", str(out)],
                out,
            )
        elif kind == "maneuvers":
            yield (
                "simulate --maneuvers",
                ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuvers", str(target), "--out", str(out)],
                out,
            )
            cfg = tmp / "run.yaml"
            cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, [{"model": "indicial", "maneuvers": str(target)}])))
            yield "train (maneuvers)", ["train", "--config", str(cfg), "--out", str(out), "--quiet"], out
        elif kind == "config":
            yield "train --config", ["train", "--config", str(target), "--out", str(out), "--quiet"], out
        elif kind == "checkpoint":
            yield (
                "predict --checkpoint",
                ["predict", "--checkpoint", str(target), "--maneuver", GOOD_SPEC, "--out", str(out)],
                out,
            )
            yield "evaluate --checkpoint", ["evaluate", "--checkpoint", str(target), "--out", str(out)], out
            cfg = tmp / "run.yaml"
            src = [{"model": "indicial", "maneuvers": [GOOD_SPEC]}]
            cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, src, secondary=str(target))))
            yield "train (fusion.secondary)", ["train", "--config", str(cfg), "--out", str(out), "--quiet"], out
        else:
            raise ValueError(f"case {case['id']}: unknown 'as' {kind!r}")


def _files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


def test_the_corpus_is_big_and_well_formed():
    assert len(CASES) >= 25
    assert len({c["id"] for c in CASES}) == len(CASES)
    for c in CASES:
        assert c["expect"], f"case {c['id']} names no expected words"
        assert ("file" in c) + ("spec" in c) + ("make" in c) == 1, c["id"]
        if "file" in c:
            assert (CORPUS / c["file"]).exists(), c["id"]


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_every_command_refuses_the_case_with_one_line(case, ckpt, tmp_path, capsys):
    for label, argv, out in _invocations(case, tmp_path, ckpt):
        before = _files(tmp_path)
        rc = cli.main(argv)
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        where = f"{case['id']} via {label}"
        assert rc == 2, f"{where}: exit code {rc}, stderr {cap.err!r}"
        assert len(lines) == 1, f"{where}: expected one line, got {cap.err!r}"
        assert lines[0].startswith(f"rbfnet {argv[0]}: error: "), f"{where}: {lines[0]!r}"
        assert "Traceback" not in cap.err
        for word in case["expect"]:
            assert word in lines[0], f"{where}: {word!r} not in {lines[0]!r}"
        assert not out.exists(), f"{where}: wrote {sorted(_files(out)) if out.is_dir() else out}"
        new = {p for p in _files(tmp_path) - before if "cache" not in p.parts}
        assert not new, f"{where}: left files behind: {sorted(new)}"
        assert not (tmp_path / "input" / "PWNED").exists(), f"{where}: the checkpoint's code ran"


# -- random corruptions of the CSV reader (hypothesis) ----------------------------------------------


def _good_text() -> str:
    t = np.arange(30) * 2e-3
    th = 3.0 * np.sin(2 * np.pi * 2 * t)
    rows = "".join(f"{a:.4f},{b:.6f},0,{0.11 * b:.6f},{-0.002 * b:.6f}\n" for a, b in zip(t, th))
    return "# mach = 0.3\n# chord_m = 1\nt_s,theta_deg,h_m,CN,Cm\n" + rows


GOOD_TEXT = _good_text()
_PIECES = st.sampled_from(
    [
        ",",
        "\n",
        "nan",
        "inf",
        "-",
        "e",
        "E+400",
        "#",
        "=",
        " ",
        "\t",
        "\r",
        '"',
        "0",
        "9.5",
        "1e-300",
        "x",
        "CN",
        "t_s",
        "\x00",
        "é",
        ",,",
        "\n\n",
        "theta_deg",
        "# mach = 2",
    ]
)
_EDIT = st.tuples(
    st.sampled_from(["insert", "delete", "replace_line", "duplicate_line", "drop_line", "swap_lines", "truncate"]),
    st.integers(0, 10_000),
    st.integers(0, 10_000),
    _PIECES,
)


def _corrupt(text: str, edits) -> str:
    for op, i, j, piece in edits:
        lines = text.split("\n")
        if op == "insert":
            k = i % (len(text) + 1)
            text = text[:k] + piece + text[k:]
        elif op == "delete" and text:
            k = i % len(text)
            text = text[:k] + text[k + 1 + j % 8 :]
        elif op == "replace_line":
            lines[i % len(lines)] = piece
            text = "\n".join(lines)
        elif op == "duplicate_line":
            k = i % len(lines)
            text = "\n".join(lines[: k + 1] + lines[k:])
        elif op == "drop_line":
            del lines[i % len(lines)]
            text = "\n".join(lines)
        elif op == "swap_lines":
            a, b = i % len(lines), j % len(lines)
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        elif op == "truncate":
            text = text[: i % (len(text) + 1)]
    return text


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(_EDIT, min_size=1, max_size=4), kind=st.sampled_from(["loads", "motion"]))
# found by this test: a quote before the header joins lines into one field (pandas then sees fewer columns)
@example(edits=[("insert", 27, 0, '"'), ("insert", 0, 0, '"')], kind="loads")
def test_random_corruptions_load_correctly_or_raise_data_error(tmp_path, edits, kind):
    p = tmp_path / "fuzz.csv"
    p.write_bytes(_corrupt(GOOD_TEXT, edits).encode("utf-8", "surrogatepass"))
    try:
        h = hf.read(p, kind=kind)
    except hf.DataError as exc:
        assert str(p) in str(exc) and "\n" not in str(exc)
        return
    # what loads is a valid history: strictly increasing, uniform time, finite numbers
    t = h.frame["t_s"].to_numpy(float)
    assert len(t) >= 3 and np.all(np.diff(t) > 0)
    assert np.allclose(np.diff(t), np.diff(t).mean(), rtol=1e-3, atol=1e-9)
    assert np.isfinite(h.frame.select_dtypes("number").to_numpy()).all()
    if kind == "loads":
        assert {"CN", "Cm"} <= set(h.frame.columns)


# -- untrusted checkpoints -------------------------------------------------------------------------


def test_a_checkpoint_that_would_run_code_is_refused_without_running_it(ckpt, tmp_path):
    marker = tmp_path / "PWNED"
    evil = _make_checkpoint("pickle-code", ckpt, tmp_path)
    # the payload is real: an unguarded torch.load runs it
    torch.load(evil, weights_only=False)
    assert marker.exists()
    marker.unlink()
    with pytest.raises(checkpoint.CheckpointError, match="could run code"):
        rbfnet.load(evil)
    # hidden inside an otherwise valid checkpoint, too
    d = torch.load(ckpt, weights_only=True)
    d["config"]["note"] = _Payload(marker)
    hidden = tmp_path / "hidden.pt"
    torch.save(d, hidden)
    with pytest.raises(checkpoint.CheckpointError, match=r"\(io.open\)"):
        checkpoint.read(hidden)
    # and from a separate process through the CLI: refused, no traceback, nothing ran
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "rbfnet.cli",
            "predict",
            "--checkpoint",
            str(hidden),
            "--maneuver",
            GOOD_SPEC,
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "refused" in proc.stderr and "Traceback" not in proc.stderr
    assert not marker.exists() and not (tmp_path / "out").exists()


def test_the_checkpoint_loader_never_unpickles_without_weights_only(monkeypatch, ckpt):
    calls = []
    real = torch.load

    def spy(*args, **kw):
        calls.append(kw.get("weights_only"))
        return real(*args, **kw)

    monkeypatch.setattr(torch, "load", spy)
    rbfnet.load(ckpt)
    checkpoint.read(ckpt)
    assert calls and all(w is True for w in calls)


# -- inputs outside the training range; diverging predictions ------------------------------------


def test_inputs_beyond_the_training_range_warn_by_how_much_and_are_flagged(ckpt, tmp_path, capsys):
    rom = rbfnet.load(ckpt)
    lo, hi = rom.input_range["alpha_e"]
    spec = "harmonic-pitch:amp_deg=12,freq_hz=2,duration_s=0.4"
    with pytest.warns(
        UserWarning, match=r"outside the training range: alpha_e goes ([0-9.]+) deg (above|below)"
    ) as rec:
        df = rom.predict(spec)
    assert len(rec) == 1 and (df["out_of_range"] == 1).all()
    # by how much: the motion's excursion beyond the range, in degrees (to the 3 digits shown)
    u = rom.base_inputs(rom._motion(spec, rom.condition), rom.condition)[:, 0]
    beyond = np.degrees(max(u.max() - hi, lo - u.min()))
    shown = float(str(rec[0].message).split("alpha_e goes ")[1].split(" deg")[0])
    assert shown == pytest.approx(beyond, rel=5e-3)
    inside = rom.predict(GOOD_SPEC, warn=False)
    assert (inside["out_of_range"] == 0).all()
    rc = cli.main(
        [
            "predict",
            "--checkpoint",
            str(ckpt),
            "--maneuver",
            spec,
            "--maneuver",
            GOOD_SPEC,
            "--out",
            str(tmp_path / "pred"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 0 and err.count("warning:") == 1 and "outside the training range" in err
    flags = sorted(pd.read_csv(p, comment="#")["out_of_range"].max() for p in (tmp_path / "pred").glob("*.csv"))
    assert flags == [0, 1]


def _diverging(ckpt: Path, tmp_path: Path) -> Path:
    """The tiny ROM with its linear term scaled until the recursion is unstable."""
    d = torch.load(ckpt, weights_only=True)
    d["net"]["state"]["lin.weight"] = d["net"]["state"]["lin.weight"] * 40.0
    p = tmp_path / "unstable.pt"
    torch.save(d, p)
    return p


def test_a_diverging_prediction_is_stopped_and_reported_not_returned(ckpt, tmp_path, capsys, monkeypatch):
    bad = _diverging(ckpt, tmp_path)
    with pytest.raises(rbfnet.rom.PredictionDiverged, match=r"diverged at step \d+ \(t = "):
        rbfnet.load(bad).predict(GOOD_SPEC, warn=False)
    rc = cli.main(["predict", "--checkpoint", str(bad), "--maneuver", GOOD_SPEC, "--out", str(tmp_path / "pred")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "prediction diverged" in err[0]
    assert not (tmp_path / "pred").exists()
    # the stepper (a simulator's interface) stops too: compiled (fmu.c) and NumPy at the same step
    said = []
    for kernel in ("1", "0"):
        monkeypatch.setenv("RBFNET_KERNEL", kernel)
        st = rbfnet.load(bad).stepper()
        with pytest.raises(rbfnet.rom.PredictionDiverged, match=r"diverged at step \d+ \(t = ") as e:
            for _ in range(1000):
                st.step(0.05, 0.0)
        said.append(str(e.value))
    assert said[0] == said[1]


# -- nothing written outside what the user named -----------------------------------------------------


def test_commands_write_only_inside_their_out_folders(ckpt, tmp_path, monkeypatch, capsys):
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    cfg = tmp_path / "run.yaml"
    c = _tiny_cfg(
        tmp_path, [{"model": "indicial", "maneuvers": ["chirp-pitch:amp_deg=3,f0_hz=1,f1_hz=5,duration_s=0.4"]}]
    )
    del c["data"]["cache_dir"]  # the default: the run folder's own cache
    cfg.write_text(yaml.safe_dump(c))
    outs = {
        "simulate": tmp_path / "sim",
        "train": tmp_path / "run",
        "predict": tmp_path / "pred",
        "evaluate": tmp_path / "ev",
    }
    before = _files(tmp_path)
    assert (
        cli.main(
            [
                "simulate",
                "--model",
                "indicial",
                "--mach",
                "0.3",
                "--maneuver",
                GOOD_SPEC,
                "--out",
                str(outs["simulate"]),
                "--quiet",
            ]
        )
        == 0
    )
    assert cli.main(["train", "--config", str(cfg), "--out", str(outs["train"]), "--quiet"]) == 0
    assert (
        cli.main(
            ["predict", "--checkpoint", str(ckpt), "--maneuver", GOOD_SPEC, "--out", str(outs["predict"]), "--quiet"]
        )
        == 0
    )
    assert (
        cli.main(
            [
                "evaluate",
                "--checkpoint",
                str(outs["train"] / "best.pt"),
                "--data",
                str(outs["simulate"]),
                "--out",
                str(outs["evaluate"]),
                "--quiet",
            ]
        )
        == 0
    )
    capsys.readouterr()
    new = _files(tmp_path) - before
    assert new and all(any(o in p.parents for o in outs.values()) for p in new), sorted(new)
    assert not any(work.iterdir())
    assert (outs["train"] / "cache").is_dir()
