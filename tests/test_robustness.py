"""Robustness (issue 6): the malformed-input corpus through every CLI command, random corruptions
of the CSV reader, untrusted checkpoints, out-of-range inputs and diverging predictions.

The corpus is ``tests/corpus/cases.yaml``: each case is fed to every command that takes its kind of
input, and each answer must be one line on stderr that names the file (and column and line where
there is one), exit code 2, no traceback, and nothing written.
"""

from __future__ import annotations

import io
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rbfnet
from rbfnet import checkpoint, cli, training
from rbfnet.data import history as hf

CORPUS = Path(__file__).parent / "corpus"
CASES = yaml.safe_load((CORPUS / "cases.yaml").read_text())
VALIDATION = [{"model": "indicial", "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}]}]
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
            yield "evaluate --data", ["evaluate", "--checkpoint", str(good_ckpt), "--data", str(data), "--out", str(out)], out
            cfg = tmp / "run.yaml"
            cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, [{"folder": str(data)}])))
            yield "train (folder)", ["train", "--config", str(cfg), "--out", str(out), "--quiet"], out
        elif kind == "motion":
            yield "predict --motion", ["predict", "--checkpoint", str(good_ckpt), "--motion", str(target), "--out", str(out)], out
        elif kind == "spec":
            yield "simulate --maneuver", ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", case["spec"],
                                          "--out", str(out)], out
            yield "predict --maneuver", ["predict", "--checkpoint", str(good_ckpt), "--maneuver", case["spec"], "--out", str(out)], out
        elif kind == "maneuvers":
            yield "simulate --maneuvers", ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuvers", str(target),
                                           "--out", str(out)], out
            cfg = tmp / "run.yaml"
            cfg.write_text(yaml.safe_dump(_tiny_cfg(tmp, [{"model": "indicial", "maneuvers": str(target)}])))
            yield "train (maneuvers)", ["train", "--config", str(cfg), "--out", str(out), "--quiet"], out
        elif kind == "config":
            yield "train --config", ["train", "--config", str(target), "--out", str(out), "--quiet"], out
        elif kind == "checkpoint":
            yield "predict --checkpoint", ["predict", "--checkpoint", str(target), "--maneuver", GOOD_SPEC, "--out", str(out)], out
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
