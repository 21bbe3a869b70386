"""The ROM end to end: recovery of a known system, checkpoints, stepping, fusion, the CLI."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from conftest import revalidate_best

from rbfnet import checkpoint, cli, config, epochs, training
from rbfnet import inputs as inp
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data.history import History
from rbfnet.tracking import read_scalars
from rbfnet.windowing import valid_mask

COND = Condition(mach=0.3)


def arx_history(spec: str, name: str, dt: float = 2e-3) -> History:
    """A history whose loads follow a known linear ARX in the 'paper' inputs (lead 1, n = 2):
    y[k+1] = A1 y[k] + A2 y[k-1] + B0 u[k+1] + B1 u[k] + c, started at its fixed point."""
    m = mv.parse(spec).sample(dt, name=name)
    u = inp.compute("paper", m, COND)  # (T, 4)
    A1 = np.array([[0.6, 0.05], [0.0, 0.5]])
    A2 = np.array([[0.2, 0.0], [0.02, 0.1]])
    B0 = np.array([[2.0, 1.0, 0.0, -3.0], [-0.2, 0.5, 0.0, 0.1]])
    B1 = np.array([[-0.5, 0.3, 0.0, 1.0], [0.05, -0.1, 0.0, 0.0]])
    c = np.array([0.01, -0.002])
    ys = np.linalg.solve(np.eye(2) - A1 - A2, (B0 + B1) @ u[0] + c)
    y = [ys, ys]
    for k in range(1, len(u)):
        y.append(A1 @ y[-1] + A2 @ y[-2] + B0 @ u[k] + B1 @ u[k - 1] + c)
    y = np.array(y[1:])
    df = pd.DataFrame(
        {
            "t_s": m.t,
            "theta_deg": np.degrees(m.theta),
            "h_m": m.h,
            "theta_dot_degps": np.degrees(m.theta_dot),
            "h_dot_mps": m.h_dot,
            "CN": y[:, 0],
            "Cm": y[:, 1],
        }
    )
    return History(df, {"name": name, **COND.metadata()})


def small_cfg(**over) -> dict:
    user = {
        "model": {"inputs": "paper", "n_lags": 2, "n_centers": 4},
        "data": {"dt_s": 2e-3},
        "training": {"ridge": [1e-12], "phases": [{"kind": "teacher", "epochs": 0}]},
        "tracking": {"tensorboard": False},
    }
    for k, v in over.items():
        user[k] = {**user.get(k, {}), **v} if isinstance(v, dict) else v
    return config.resolve(user)


def test_recovers_a_known_linear_arx_system_exactly():
    train = [
        arx_history("chirp-pitch:alpha0_deg=1,amp_deg=4,f0_hz=1,f1_hz=8,duration_s=1", "a"),
        arx_history("chirp-plunge:alpha0_deg=-2,amp_m=0.3,f0_hz=1,f1_hz=8,duration_s=1", "b"),
    ]
    val = [
        arx_history(
            "harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=3,duration_s=0.6+harmonic-plunge:amp_m=0.2,freq_hz=5,duration_s=0.6",
            "v",
        )
    ]
    tr = training.Trainer(small_cfg(), train, val)
    res = tr.fit()
    seqs = training.prepare(val, "paper", False, ("CN", "Cm"), COND)
    pred = res.rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])[0]
    # a free run over 300 steps reproduces the system (the 4 RBF units and the ridge leave ~1e-6)
    assert np.abs(pred - seqs.y[0]).max() < 2e-5 * np.abs(seqs.y[0]).max()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A small but real ROM of the indicial level, trained through the public train() with a run folder."""
    out = tmp_path_factory.mktemp("run") / "r"
    cfg = config.resolve(
        {
            "name": "tiny",
            "data": {
                "dt_s": 2e-3,
                "cache_dir": str(out.parent / "cache"),
                "train": [
                    {
                        "model": "indicial",
                        "maneuvers": [
                            "chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.8",
                            "chirp-plunge:alpha0_deg=2,amp_m=0.3,f0_hz=1,f1_hz=6,duration_s=0.8",
                        ],
                    }
                ],
                "validation": [
                    {
                        "model": "indicial",
                        "maneuvers": [
                            {"name": "val", "spec": "harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=2,duration_s=0.6"}
                        ],
                    }
                ],
                "test": [
                    {
                        "model": "indicial",
                        "maneuvers": [
                            {
                                "name": "test_pitch",
                                "spec": "harmonic-pitch:alpha0_deg=0,amp_deg=3,freq_hz=2.5,duration_s=0.8",
                            }
                        ],
                    }
                ],
            },
            "model": {"n_lags": 3, "n_centers": 6},
            "training": {
                "validate_every": 2,
                "phases": [
                    {"kind": "teacher", "epochs": 4, "batch_size": 256},
                    {"kind": "free", "epochs": 2, "horizons": [16, 0], "windows": 4, "steps_per_epoch": 1},
                ],
            },
            "tracking": {"figure_every": 2},
        }
    )
    res = training.train(cfg, out, quiet=True)
    return out, res


def test_run_folder_has_config_log_events_checkpoints_and_summary(trained):
    out, res = trained
    for f in ("config.yaml", "train.log", "best.pt", "last.pt", "summary.csv", "summary.txt"):
        assert (out / f).is_file(), f
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["model"]["n_lags"] == 3 and cfg["name"] == "tiny"
    scalars = read_scalars(out)
    assert {"teacher/loss", "free/loss", "val/rmse_CN", "val/rmse_Cm", "teacher/lr"} <= set(scalars)
    steps = [s for s, _ in scalars["teacher/loss"]]
    assert steps == sorted(steps) and len(steps) == 4
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary.maneuver) == {"test_pitch"} and np.isfinite(summary.rmse).all()
    assert "ridge" in (out / "train.log").read_text()


def test_kept_model_is_the_best_validated_one(trained):
    """best.pt validated again from scratch (its own free runs from steady flow with the initial
    loads) gives the best score the run logged, and the one train() returned."""
    out, res = trained
    score = revalidate_best(out)
    assert score == pytest.approx(res.best_score, rel=1e-12)


def test_checkpoint_round_trip_gives_identical_predictions(trained, tmp_path):
    out, res = trained
    rom = checkpoint.load(out / "best.pt")
    spec = "harmonic-pitch:alpha0_deg=1,amp_deg=2,freq_hz=3,duration_s=0.5"
    a = rom.predict(spec)
    p = checkpoint.save(rom, tmp_path / "again.pt")
    b = checkpoint.load(p).predict(spec)
    pd.testing.assert_frame_equal(a, b)
    raw = torch.load(out / "best.pt", weights_only=True)  # tensors and plain types only
    assert raw["format"] == "rbfnet.rom" and raw["version"] == checkpoint.VERSION
    assert raw["net"]["hyper"]["n_lags"] == 3 and raw["config"]["name"] == "tiny"


def test_predicted_histories_carry_their_motion_and_condition(trained):
    # what `rbfnet predict` writes: each motion's predict() frame, its header naming the motion,
    # the condition it was predicted at (a file's own wins) and the ROM step there
    from rbfnet.data.history import History

    out, _ = trained
    rom = checkpoint.load(out / "best.pt")
    man = mv.parse("harmonic-pitch:amp_deg=2,freq_hz=3,duration_s=0.3", rom.condition)
    other = dataclasses.replace(rom.condition, mach=0.35)
    frame = rom.predict(man, other).drop(columns=["CN", "Cm", "out_of_range"])
    motion_file = History(frame, {"name": "file", **other.metadata()})
    hs = rom.predict_histories([("man", man), ("file", motion_file)], y0=None, start="steady", source="test")
    assert [h.name for h in hs] == ["man", "file"]
    pd.testing.assert_frame_equal(hs[0].frame, rom.predict(man))
    assert hs[0].meta["maneuver"] == man.spec and hs[0].meta["fidelity"] == "rom"
    assert hs[0].meta["source"] == "test" and hs[0].meta["dt_s"] == pytest.approx(rom.dt_s)
    assert hs[1].condition().mach == pytest.approx(0.35) and "maneuver" not in hs[1].meta
    pd.testing.assert_frame_equal(hs[1].frame, rom.predict(motion_file))


def test_predict_tensor_batches_motions_of_different_lengths(trained):
    out, _ = trained
    rom = checkpoint.load(out / "best.pt")
    ms = [
        mv.parse(s).sample(rom.dt_s)
        for s in (
            "harmonic-pitch:amp_deg=2,freq_hz=3,duration_s=0.4",
            "harmonic-plunge:amp_m=0.1,freq_hz=2,duration_s=0.2",
        )
    ]
    us = [rom.base_inputs(m, rom.condition) for m in ms]
    T = max(len(u) for u in us)
    batch = torch.zeros(2, T, us[0].shape[1])
    for b, u in enumerate(us):
        batch[b, : len(u)] = torch.as_tensor(u)
        batch[b, len(u) :] = torch.as_tensor(u[-1])
    y = rom.predict_tensor(batch, lengths=[len(u) for u in us])
    assert y.shape == (2, T, 2)
    for b, m in enumerate(ms):
        np.testing.assert_allclose(
            y[b, : len(m)].numpy(), rom.predict(m)[["CN", "Cm"]].to_numpy(), rtol=1e-12, atol=1e-14
        )


def test_stepper_equals_free_run(trained):
    out, _ = trained
    rom = checkpoint.load(out / "best.pt")
    m = mv.parse(
        "harmonic-pitch:alpha0_deg=1,amp_deg=2,freq_hz=3,duration_s=0.4+harmonic-plunge:amp_m=0.1,freq_hz=2,duration_s=0.4"
    ).sample(rom.dt_s)
    y0 = np.array([0.1, -0.001])
    full = rom.predict(m, y0=y0)
    sim = rom.stepper(y0=y0)
    steps = np.array(
        [sim.step(m.theta[k], m.theta_dot[k], m.h[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    )
    np.testing.assert_allclose(steps, full[["CN", "Cm"]].to_numpy(), rtol=1e-10, atol=1e-12)


def test_predictions_follow_the_model_they_learned(trained):
    out, _ = trained
    summary = pd.read_csv(out / "summary.csv")
    # a tiny ROM trained for seconds: still within 5 % of the training envelope on a new motion
    assert summary.nrmse_envelope.max() < 0.05


def test_fusion_wires_the_secondary_predictions_into_the_inputs(trained):
    out, _ = trained
    low = checkpoint.load(out / "best.pt")
    train = [arx_history("chirp-pitch:alpha0_deg=1,amp_deg=4,f0_hz=1,f1_hz=8,duration_s=1", "a")]
    val = [arx_history("harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=3,duration_s=0.6", "v")]
    cfg = small_cfg()
    cfg["data"]["dt_s"] = low.dt_s
    cfg["model"]["inputs"] = low.inputs  # primary and secondary share the input set
    tr = training.Trainer(cfg, train, val, secondary=low)
    rom = tr.fit().rom
    assert rom.fused and rom.input_names()[-2:] == ("CN_low", "Cm_low")
    assert rom.net.n_in == inp.n_inputs(low.inputs) + 2
    seqs = training.prepare(val, low.inputs, False, ("CN", "Cm"), COND)
    # by hand: the secondary rolls out first, its loads join the inputs of the primary
    ylow = low.predict_inputs(seqs.u)[0]
    u_full = rom.u_norm(np.concatenate([seqs.u[0], ylow], -1))
    by_hand = rom.y_norm.inverse(rom.net.rollout(torch.as_tensor(u_full)[None]).detach().numpy()[0])
    np.testing.assert_allclose(rom.predict_inputs(seqs.u)[0], by_hand, rtol=1e-10, atol=1e-12)
    # the fused checkpoint carries the secondary inside
    d = checkpoint.to_dict(rom)
    again = checkpoint.from_dict(d)
    assert again.fused and again.secondary.net.n_in == low.net.n_in


def test_cli_train_then_predict_then_evaluate(tmp_path, capsys):
    man = tmp_path / "m.yaml"
    man.write_text(yaml.safe_dump({"maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"]}))
    val = tmp_path / "v.yaml"
    val.write_text(
        yaml.safe_dump({"maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.5"}]})
    )
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "name": "cli",
                "data": {
                    "dt_s": 2e-3,
                    "cache_dir": str(tmp_path / "cache"),
                    "train": [{"model": "quasi-steady", "maneuvers": "m.yaml"}],
                    "validation": [{"model": "quasi-steady", "maneuvers": "v.yaml"}],
                    "test": [{"model": "quasi-steady", "maneuvers": "v.yaml"}],
                },
                "model": {"n_lags": 2, "n_centers": 3},
                "training": {"phases": [{"kind": "teacher", "epochs": 2}]},
                "tracking": {"tensorboard": False},
            }
        )
    )
    run = tmp_path / "run"
    assert cli.main(["train", "--config", str(cfg), "--out", str(run), "--quiet"]) == 0
    assert (run / "best.pt").is_file()
    # a second train into the same folder is refused without --resume
    assert cli.main(["train", "--config", str(cfg), "--out", str(run), "--quiet"]) == 2
    assert "--resume" in capsys.readouterr().err
    pred = tmp_path / "pred"
    assert (
        cli.main(
            [
                "predict",
                "--checkpoint",
                str(run / "best.pt"),
                "--out",
                str(pred),
                "--quiet",
                "--maneuver",
                "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.3",
            ]
        )
        == 0
    )
    files = list(pred.glob("*.csv"))
    assert len(files) == 1
    df = pd.read_csv(files[0], comment="#")
    assert {"t_s", "theta_deg", "CN", "Cm", "out_of_range"} <= set(df.columns) and len(df) == 151
    evo = tmp_path / "eval"
    assert cli.main(["evaluate", "--checkpoint", str(run / "best.pt"), "--out", str(evo), "--quiet"]) == 0
    assert (evo / "metrics.csv").is_file() and list(evo.glob("*_time.png"))
    # bad checkpoint: one line, exit 2
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    assert (
        cli.main(
            [
                "predict",
                "--checkpoint",
                str(bad),
                "--out",
                str(tmp_path / "x"),
                "--maneuver",
                "ramp-pitch:rate_deg_per_s=1,duration_s=1",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "bad.pt" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_config_errors_name_the_key_with_a_suggestion(tmp_path):
    with pytest.raises(config.ConfigError, match="did you mean 'n_lags'"):
        config.resolve({"model": {"n_lag": 3}})
    with pytest.raises(config.ConfigError, match="did you mean 'epochs'"):
        config.resolve({"training": {"phases": [{"kind": "teacher", "epoch": 3}]}})
    cfg = config.load(None, ["model.n_centers=7", "training.phases.1.lr=1e-4"])
    assert cfg["model"]["n_centers"] == 7 and cfg["training"]["phases"][1]["lr"] == 1e-4
    with pytest.raises(config.ConfigError, match=r"data.train\[0\]: files must be a non-empty list"):
        config.resolve({"data": {"train": [{"folder": "d", "files": "chirp_*.csv"}]}})
    with pytest.raises(config.ConfigError, match="unknown key 'file'"):
        config.resolve({"data": {"train": [{"folder": "d", "file": ["a.csv"]}]}})
    with pytest.raises(config.ConfigError, match="unknown key 'model.n_center'"):
        config.load(None, ["model.n_center=7"])
    for bad in (-1, 2.5, True):
        with pytest.raises(config.ConfigError, match=r"training.lloyd_steps must be an integer >= 0"):
            config.resolve({"training": {"lloyd_steps": bad}})


def test_every_key_has_its_defaults_type_and_a_bad_override_is_blamed_on_itself(tmp_path):
    # keys without a check of their own have their default's type (the schema is DEFAULTS_YAML)
    for user, msg in (
        ({"seed": 1.5}, "seed must be an integer, got 1.5"),
        ({"tracking": {"tensorboard": 2}}, "tracking.tensorboard must be true or false, got 2"),
        ({"tracking": {"figure_every": "often"}}, "tracking.figure_every must be an integer"),
        ({"name": ["a"]}, "name must be a string"),
        ({"data": {"outputs": "CN"}}, "data.outputs must be a non-empty list of distinct load channels"),
        ({"data": {"outputs": ["CN", "Cx"]}}, "load channels from CN, Cm, CL, CD, CC, got ['CN', 'Cx']"),
    ):
        with pytest.raises(config.ConfigError, match=re.escape(msg)):
            config.resolve(user)
    p = tmp_path / "run.yaml"
    p.write_text("model: {n_centers: 8}\n")
    # the file is fine: the override is named, not the file
    for item, msg in (
        ("model.linear=maybe", "override 'model.linear=maybe': model.linear must be true or false, got 'maybe'"),
        ("training.patience=1.5", "override 'training.patience=1.5': training.patience must be an integer >= 1"),
        # YAML 1.1's no/yes/on/off are not booleans on the command line (a slip more often than not)
        ("model.linear=no", "override 'model.linear=no': model.linear must be true or false, got 'no'"),
    ):
        with pytest.raises(config.ConfigError) as err:
            config.load(p, ["seed=3", item])
        assert str(err.value).startswith(msg) and str(p) not in str(err.value)
    assert config.load(p, ["model.linear=false"])["model"]["linear"] is False
    # a file that is wrong alone is blamed as before, whatever the overrides
    p.write_text("model: {linear: maybe}\n")
    with pytest.raises(config.ConfigError, match=re.escape(f"{p}: model.linear must be true or false")):
        config.load(p, ["seed=3"])
    p = tmp_path / "bad.yaml"
    p.write_text("model: [1, 2\n")
    with pytest.raises(config.ConfigError, match="bad.yaml, line"):
        config.load(p)


def test_an_override_reaches_into_a_secondary_config_file_and_not_into_a_scalar(tmp_path, monkeypatch):
    # fusion.secondary names a file: an override of its keys reads it in, its own relative paths
    # (maneuvers beside it) still resolved from its folder, the file itself untouched
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "moves.yaml").write_text("maneuvers: [{name: a, spec: 'step-pitch:amp_deg=1,duration_s=0.1'}]\n")
    low = sub / "low.yaml"
    low.write_text("name: low\nmodel: {n_centers: 8}\ndata: {train: [{model: indicial, maneuvers: moves.yaml}]}\n")
    p = tmp_path / "run.yaml"
    p.write_text("fusion: {secondary: sub/low.yaml}\n")
    monkeypatch.chdir(tmp_path / "sub")  # the file's path, not the current folder, anchors it
    cfg = config.load(p, ["fusion.secondary.model.n_centers=5", "fusion.secondary.seed=2"])
    sec = cfg["fusion"]["secondary"]
    assert sec["model"]["n_centers"] == 5 and sec["seed"] == 2 and sec["name"] == "low"
    assert sec["data"]["train"][0]["maneuvers"] == str((sub / "moves.yaml").resolve())
    assert config.load(p)["fusion"]["secondary"] == str(low.resolve()) and "n_centers: 8" in low.read_text()
    # an override given on the command line is relative to the current folder
    cfg = config.load(None, ["fusion.secondary=low.yaml", "fusion.secondary.model.n_centers=6"])
    assert cfg["fusion"]["secondary"]["model"]["n_centers"] == 6
    with pytest.raises(config.ConfigError, match=re.escape("override 'model.n_centers.x=3': model.n_centers is 8")):
        config.load(low, ["model.n_centers.x=3"])


def test_print_defaults(capsys):
    assert cli.main(["train", "--print-defaults"]) == 0
    text = capsys.readouterr().out
    assert "n_lags: 4" in text and yaml.safe_load(text)["model"]["linear"] is True
    assert math.isclose(config.defaults()["data"]["dt_s"], 1e-3)


def test_print_config_is_the_resolved_config_of_the_file_and_its_overrides(capsys, tmp_path, monkeypatch):
    from pathlib import Path

    monkeypatch.chdir(tmp_path)
    stall = Path(__file__).resolve().parents[1] / "configs" / "stall.yaml"
    argv = ["train", "--config", str(stall), "--print-config", "model.n_centers=200", "training.patience=7"]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"# resolved config of {stall} with model.n_centers=200 training.patience=7\n")
    printed = yaml.safe_load(text)
    assert printed == config.load(stall, ["model.n_centers=200", "training.patience=7"])
    assert printed["model"]["n_centers"] == 200 and printed["model"]["memory"] == [0.5, 1, 2, 4, 8, 16]
    assert printed["training"]["phases"][1] == {"kind": "output-error", "ridge": config.OUTPUT_ERROR_DEFAULTS["ridge"]}
    assert config.resolve(printed) == printed  # what it prints is a config that resolves to itself
    assert list(tmp_path.iterdir()) == []  # nothing trained, nothing written


def test_every_shipped_config_resolves():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "configs"
    files = sorted(root.glob("*.yaml"))
    assert {"quickstart.yaml", "paper_m03_euler.yaml", "paper_m03_fusion.yaml", "paper_m06_fusion.yaml"} <= {
        f.name for f in files
    }
    for f in files:
        cfg = config.load(f)
        for split in ("train", "validation", "test"):
            for src in cfg["data"][split]:
                if isinstance(src.get("maneuvers"), str):
                    assert Path(src["maneuvers"]).is_file(), (f.name, src["maneuvers"])
        sec = cfg["fusion"]["secondary"]
        if isinstance(sec, str):
            assert Path(sec).is_file(), (f.name, sec)


def _tiny_cfg(tmp_path, phases, **model):
    return config.resolve(
        {
            "name": "t",
            "data": {
                "dt_s": 2e-3,
                "cache_dir": str(tmp_path / "cache"),
                "train": [
                    {
                        "model": "indicial",
                        "maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"],
                    }
                ],
                "validation": [
                    {
                        "model": "indicial",
                        "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}],
                    }
                ],
            },
            "model": {"n_lags": 2, "n_centers": 4, **model},
            "training": {"validate_every": 1, "phases": phases},
            "tracking": {"tensorboard": False},
        }
    )


def test_a_diverging_learning_rate_restores_the_last_good_state(tmp_path):
    cfg = _tiny_cfg(
        tmp_path,
        [
            {
                "kind": "free",
                "optimizer": "adam",
                "lr": 1.0e3,
                "epochs": 3,
                "horizons": [32],
                "windows": 4,
                "steps_per_epoch": 2,
                "clip": 1.0e9,
            }
        ],
    )
    res = training.train(cfg, tmp_path / "run", quiet=True)
    log = (tmp_path / "run" / "train.log").read_text()
    assert "restored the last good state and halved the learning rate" in log
    # the kept model is still the initial, validated one, and it predicts finite loads
    assert res.best_score == pytest.approx(res.phase_scores[0]["best_score"])
    assert np.isfinite(
        res.rom.predict("harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2")[["CN", "Cm"]].to_numpy()
    ).all()


def test_resume_continues_to_the_same_final_model(tmp_path, monkeypatch):
    phases = [
        {"kind": "teacher", "epochs": 4},
        {"kind": "free", "epochs": 2, "horizons": [16], "windows": 4, "steps_per_epoch": 2},
    ]
    cfg = _tiny_cfg(tmp_path, phases)
    ref = training.train(cfg, tmp_path / "a", quiet=True).rom
    # interrupt a second run after its third epoch's checkpoint, then resume it
    calls = {"n": 0}
    real_save = training.Trainer._state

    def interrupting_state(self, *args, **kw):
        st = real_save(self, *args, **kw)
        calls["n"] += 1
        if calls["n"] == 4:  # init + 3 epochs
            raise KeyboardInterrupt
        return st

    monkeypatch.setattr(training.Trainer, "_state", interrupting_state)
    with pytest.raises(KeyboardInterrupt):
        training.train(cfg, tmp_path / "b", quiet=True)
    monkeypatch.setattr(training.Trainer, "_state", real_save)
    assert (tmp_path / "b" / "last.pt").is_file()
    again = training.train(cfg, tmp_path / "b", resume=True, quiet=True).rom
    spec = "harmonic-pitch:amp_deg=2,freq_hz=3,duration_s=0.3"
    np.testing.assert_array_equal(
        again.predict(spec)[["CN", "Cm"]].to_numpy(), ref.predict(spec)[["CN", "Cm"]].to_numpy()
    )


def test_auto_lag_order_finds_the_order_of_a_known_system():
    """Data from a known ARX of order 2: with n = 1 the initial fit cannot reproduce it, with n >= 2
    it can (up to the ridge and the RBF units); auto must not pick 1."""
    train = [
        arx_history("chirp-pitch:alpha0_deg=1,amp_deg=4,f0_hz=1,f1_hz=8,duration_s=1", "a"),
        arx_history("chirp-plunge:alpha0_deg=-2,amp_m=0.3,f0_hz=1,f1_hz=8,duration_s=1", "b"),
    ]
    val = [
        arx_history(
            "harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=3,duration_s=0.6+harmonic-plunge:amp_m=0.2,freq_hz=5,duration_s=0.6",
            "v",
        )
    ]
    cfg = small_cfg(model={"n_lags": "auto", "lag_candidates": [1, 2, 3], "rbf_lags": 1})
    picked = training.pick_lags(cfg, train, val)
    assert picked["model"]["n_lags"] in (2, 3)
    scores = {}
    for n in (1, 2):
        c = small_cfg(model={"n_lags": n, "rbf_lags": 1})
        t = training.Trainer(c, train, val)
        t.initialise()
        scores[n] = t.best_score
    assert scores[2] < 1e-2 * scores[1]  # order 1 misses the system by two orders of magnitude (measured: 480x)


def test_auto_lag_order_through_train_is_logged_and_stored(tmp_path):
    cfg = config.resolve(
        {
            "name": "auto",
            "data": {
                "dt_s": 2e-3,
                "cache_dir": str(tmp_path / "cache"),
                "train": [
                    {
                        "model": "indicial",
                        "maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"],
                    }
                ],
                "validation": [
                    {
                        "model": "indicial",
                        "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}],
                    }
                ],
            },
            "model": {"n_lags": "auto", "lag_candidates": [1, 3], "n_centers": 4},
            "training": {"phases": [{"kind": "teacher", "epochs": 1}]},
            "tracking": {"tensorboard": False},
        }
    )
    res = training.train(cfg, tmp_path / "run", quiet=True)
    log = (tmp_path / "run" / "train.log").read_text()
    n = res.rom.n_lags
    assert f"lag order: auto picked n = {n} (validation score of the initial fit by n: 1: " in log
    assert config.load(tmp_path / "run" / "config.yaml")["model"]["n_lags"] == n
    assert checkpoint.load(tmp_path / "run" / "best.pt").n_lags == n


def test_equal_history_weight_gives_every_history_the_same_total_weight():
    # a long and a short history: by default every row weighs 1 (start rows aside); 'equal'
    # scales each history's rows by mean(L) / L_b so that the two totals agree
    long_ = arx_history("chirp-pitch:alpha0_deg=1,amp_deg=4,f0_hz=1,f1_hz=8,duration_s=1.2", "long")
    short = arx_history("harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=3,duration_s=0.3", "short")
    totals = {}
    for mode in ("samples", "equal"):
        cfg = small_cfg(
            training={
                "ridge": [1e-12],
                "start_weight": 1.0,
                "history_weight": mode,
                "phases": [{"kind": "teacher", "epochs": 0}],
            }
        )
        tr = training.Trainer(cfg, [long_, short], [short])
        x, _ = tr.teacher_data()
        w = tr._row_scale[:, 0] ** 2  # (N,) row weights, history 0's rows first
        counts = valid_mask(tr.Lt, tr.U.shape[1], tr.net.n_lags).sum(1)  # valid rows per history
        n0 = int(counts[0])
        totals[mode] = (float(w[:n0].sum()), float(w[n0:].sum()))
        assert w.shape[0] == x.shape[0] == int(counts.sum())
    a, b = totals["samples"]
    assert a / b == pytest.approx(float(counts[0] / counts[1]))
    assert a / b > 3.5
    a, b = totals["equal"]
    assert a == pytest.approx(b, rel=0.02)
    with pytest.raises(config.ConfigError, match="history_weight"):
        small_cfg(training={"history_weight": "uniform"})


@pytest.mark.parametrize("mode", ["samples", "equal"])
def test_adam_teacher_loss_weights_its_rows_as_the_ridge_solves_do(mode):
    """solver: adam minimises the same weighted one-step loss as the ridge head: the rows of every
    minibatch scaled by start_weight and history_weight (it used to ignore both)."""
    long_ = arx_history("chirp-pitch:alpha0_deg=1,amp_deg=4,f0_hz=1,f1_hz=8,duration_s=1.2", "long")
    short = arx_history("harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=3,duration_s=0.3", "short")
    phase = {"kind": "teacher", "solver": "adam", "epochs": 1, "batch_size": 64}
    cfg = small_cfg(training={"ridge": [1e-12], "start_weight": 30.0, "history_weight": mode, "phases": [phase]})
    tr = training.Trainer(cfg, [long_, short], [short])
    tr.initialise()
    with torch.no_grad():
        tr.net.head.bias.add_(0.1)  # a residual on every row, so that the weights matter
    x, y = tr.teacher_data()
    w = tr._row_scale**2  # (N, 1)
    with torch.no_grad():
        r2 = (tr.net(x) - y) ** 2
    opt = torch.optim.Adam(tr.net.parameters(), lr=0.0)
    tr.lr_scale = 1.0  # as fit() sets it
    got = epochs.minibatch_epoch(tr, opt, x, y, len(x), 0.0)  # one batch of all rows, no step
    assert got == pytest.approx(float((w * r2).mean()), rel=1e-12)
    assert got > 2 * float(r2.mean())  # the start rows weigh 30
    # minibatches: the mean of the batches' weighted losses, the same total
    assert epochs.minibatch_epoch(tr, opt, x, y, 64, 0.0) == pytest.approx(got, rel=1e-10)


def test_row_weights_are_refused_for_rows_they_are_not_for():
    """Trainer._weighted scales the rows of teacher_data(); for other rows (or before any) it raises
    instead of silently dropping the weights."""
    h = arx_history("chirp-pitch:amp_deg=4,f0_hz=1,f1_hz=8,duration_s=0.5", "a")
    tr = training.Trainer(small_cfg(), [h], [h])
    x0 = torch.zeros(5, tr.net.dim)
    with pytest.raises(ValueError, match="no teacher data"):
        tr._weighted(tr.net.features(x0), torch.zeros(5, 2))
    x, y = tr.teacher_data()
    phi, yw = tr._weighted(tr.net.features(x), y)
    torch.testing.assert_close(yw, y * tr._row_scale)
    with pytest.raises(ValueError, match=f"for {len(x)} rows, got {len(x) - 1} rows"):
        tr._weighted(tr.net.features(x[1:]), y[1:])


def test_the_result_table_is_printed_once(tmp_path, capsys):
    """Not quiet: the run's log lines on stderr, the test-set table once (stdout), not twice."""
    cfg = _tiny_cfg(tmp_path, [{"kind": "teacher", "epochs": 1}])
    cfg["data"]["test"] = cfg["data"]["validation"]
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert cli.main(["train", "--config", str(path), "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr()
    table_head = (tmp_path / "run" / "summary.txt").read_text().splitlines()[1]
    assert (out.out + out.err).count(table_head) == 1
    assert "\r" not in out.err  # no progress bar off a terminal
