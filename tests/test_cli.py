"""The command line: simulate writes valid files; bad input exits 2 with one line, writes nothing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rbfnet import aero, cli
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data import history as hf


def test_simulate_writes_one_valid_file_per_maneuver(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = cli.main(
        [
            "simulate",
            "--model",
            "beddoes-leishman",
            "--mach",
            "0.3",
            "--dt-s",
            "1e-4",
            "--out",
            str(out),
            "--maneuver",
            "chirp-pitch:alpha0_deg=5,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=0.5",
            "--maneuver",
            "harmonic-plunge:amp_m=0.2,k=0.1,cycles=1",
        ]
    )
    assert rc == 0
    files = sorted(out.glob("*.csv"))
    assert [f.name for f in files] == ["01_chirp-pitch.csv", "02_harmonic-plunge.csv"]
    h = hf.read(files[0])
    assert h.meta["model"] == "beddoes-leishman" and h.meta["fidelity"] == "high"
    # the file holds exactly what the model computes for the maneuver in its header
    cond = h.condition()
    m = mv.parse(h.meta["maneuver"], cond).sample(h.dt)
    ref = aero.get("beddoes-leishman").simulate([m], cond)
    np.testing.assert_allclose(h.frame["CN"], ref.CN[0], rtol=1e-8, atol=1e-10)
    assert "wrote 2 file(s)" in capsys.readouterr().out


def test_simulate_reads_a_yaml_maneuver_list(tmp_path):
    y = tmp_path / "m.yaml"
    y.write_text(
        "maneuvers:\n  - name: a\n    spec: ramp-pitch:rate_deg_per_s=10,duration_s=0.2\n"
        "  - {name: b, kind: harmonic-pitch, amp_deg: 2, freq_hz: 2, cycles: 1}\n"
    )
    rc = cli.main(
        [
            "simulate",
            "--model",
            "indicial",
            "--mach",
            "0.3",
            "--maneuvers",
            str(y),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ]
    )
    assert rc == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["a.csv", "b.csv"]


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--model", "indicail", "--maneuver", "ramp-pitch:rate_deg_per_s=1,duration_s=1"], "did you mean 'indicial'"),
        (["--model", "indicial", "--maneuver", "ramp-pich:rate_deg_per_s=1,duration_s=1"], "did you mean 'ramp-pitch'"),
        (
            [
                "--model",
                "indicial",
                "--maneuver",
                "ramp-pitch:rate_deg_per_s=1,duration_s=1",
                "--maneuver",
                "ramp-pitch:rat=1,duration_s=1",
            ],
            "item 2",
        ),
        (["--model", "indicial"], "at least one"),
        (["--model", "indicial", "--maneuver", "ramp-pitch:rate_deg_per_s=1,duration_s=1", "--dt-s", "-1"], "positive"),
    ],
)
def test_simulate_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, extra, match):
    out = tmp_path / "never"
    rc = cli.main(["simulate", "--mach", "0.3", "--out", str(out)] + extra)
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_bad_yaml_names_the_file_and_line(tmp_path, capsys):
    y = tmp_path / "bad.yaml"
    y.write_text("maneuvers:\n  - spec: [unclosed\n")
    rc = cli.main(
        ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuvers", str(y), "--out", str(tmp_path / "o")]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert str(y) in err and "line" in err
    assert not (tmp_path / "o").exists()


def test_argparse_errors_are_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "rbfnet.cli", "simulate", "--mach", "x"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_help_lists_kinds_models_and_examples(capsys):
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--help"])
    text = capsys.readouterr().out
    for word in list(mv.REGISTRY) + list(aero.REGISTRY) + ["examples:"]:
        assert word in text


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0 and "rbfnet" in capsys.readouterr().out


def test_default_dt_is_the_papers_step_at_m03():
    from rbfnet.aero.model import default_step

    assert default_step(Condition(mach=0.3)) == 5e-5
    assert default_step(Condition(mach=0.3, chord_m=0.61)) == 5e-5
    assert default_step(Condition(mach=0.6)) == 2e-5


def test_every_command_help_lists_examples(capsys):
    commands = ["simulate", "train", "predict", "evaluate", "convert", "motion", "export"]
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    top = capsys.readouterr().out
    for c in commands:
        assert c in top
        with pytest.raises(SystemExit) as e:
            cli.main([c, "--help"])
        text = capsys.readouterr().out
        assert e.value.code == 0 and "examples:" in text
        assert f"rbfnet {c}" in text.split("examples:")[1], c
