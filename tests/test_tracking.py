"""Run folder and TensorBoard monitoring (rbfnet.tracking): events are read back with TensorBoard's
own EventAccumulator, so these tests check what the dashboard would show, not just that calls run."""

from __future__ import annotations

import math
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from rbfnet.tracking import Plan, Run, read_hparams, read_scalars, read_tags  # noqa: E402

LINE = re.compile(r"^\d{4}-\d{2}-\d{2} \d{2}:\d{2}:\d{2}  (.*)$")


def _log_messages(run_dir) -> list[str]:
    lines = (run_dir / "train.log").read_text(encoding="utf-8").splitlines()
    messages = []
    for line in lines:
        match = LINE.match(line)
        assert match, f"not a timestamped log line: {line!r}"
        messages.append(match.group(1))
    return messages


def test_scalars_round_trip_exact_steps_and_values(tmp_path):
    # float32-representable values, so the comparison can be exact
    with Run(tmp_path / "run", quiet=True) as run:
        for step, loss in [(0, 1.5), (3, 0.75), (7, 0.125)]:
            run.scalar("train/loss", loss, step)
        run.scalars({"rmse_cn": 0.25, "rmse_cm": torch.tensor(0.5)}, step=2, prefix="val/")
        run.scalars({"rmse_cn": 0.0625, "rmse_cm": np.float64(0.375)}, step=5, prefix="val/")
    got = read_scalars(tmp_path / "run")
    assert got == {
        "train/loss": [(0, 1.5), (3, 0.75), (7, 0.125)],
        "val/rmse_cn": [(2, 0.25), (5, 0.0625)],
        "val/rmse_cm": [(2, 0.5), (5, 0.375)],
    }


def test_scalars_sorted_by_step_even_if_written_out_of_order(tmp_path):
    with Run(tmp_path / "run", quiet=True) as run:
        for step in (4, 1, 3):
            run.scalar("x", float(step), step)
    assert read_scalars(tmp_path / "run")["x"] == [(1, 1.0), (3, 3.0), (4, 4.0)]


def test_non_finite_scalars_are_logged_not_raised(tmp_path):
    with Run(tmp_path / "run", quiet=True) as run:
        run.scalar("loss", float("nan"), 0)
        run.scalar("loss", float("inf"), 1)
        run.scalar("loss", 2.0, 2)
    (s0, v0), (s1, v1), (s2, v2) = read_scalars(tmp_path / "run")["loss"]
    assert (s0, s1, s2) == (0, 1, 2)
    assert math.isnan(v0) and v1 == math.inf and v2 == 2.0


def test_histogram_and_figure_appear_in_tags(tmp_path):
    with Run(tmp_path / "run", quiet=True) as run:
        run.histogram("widths", torch.rand(4, 5, 3), step=0)
        run.histogram("centers", np.random.default_rng(0).normal(size=(20, 2)), step=1)
        # non-finite entries are dropped, an all-non-finite tensor writes nothing (no crash)
        run.histogram("with_nan", np.array([1.0, np.nan, 2.0, np.inf]), step=0)
        run.histogram("all_nan", np.full(3, np.nan), step=0)
        fig, ax = plt.subplots(figsize=(2, 2), dpi=40)
        ax.plot([0, 1], [1, 0])
        run.figure("fit/cn", fig, step=0)
        assert not plt.fignum_exists(fig.number), "figure() must close the figure"
    tags = read_tags(tmp_path / "run")
    assert set(tags["histograms"]) == {"widths", "centers", "with_nan"}
    assert tags["images"] == ["fit/cn"]
    assert tags["scalars"] == []


def test_hparams_entry_is_recorded(tmp_path):
    hp = {"n_centers": 40, "lr": 1e-3, "width": "dim", "lags": [2, 3], "seed": None, "k": np.int64(7)}
    with Run(tmp_path / "run", quiet=True) as run:
        run.scalar("train/loss", 0.5, 9)
        run.hparams(hp, {"rmse_cn": 0.25, "hparams/rmse_cm": float("nan")})
    got = read_hparams(tmp_path / "run")
    assert got == {
        "n_centers": 40.0,
        "lr": pytest.approx(1e-3),
        "width": "dim",
        "lags": "[2, 3]",
        "seed": "None",
        "k": 7.0,
    }
    scalars = read_scalars(tmp_path / "run")
    assert scalars["hparams/rmse_cn"] == [(9, 0.25)]  # at the last step seen
    assert math.isnan(scalars["hparams/rmse_cm"][0][1])  # no double prefix
    assert scalars["train/loss"] == [(9, 0.5)]


def test_read_hparams_empty_without_entry(tmp_path):
    with Run(tmp_path / "run", quiet=True) as run:
        run.scalar("a", 1.0, 0)
    assert read_hparams(tmp_path / "run") == {}


def test_log_writes_timestamped_lines(tmp_path):
    with Run(tmp_path / "run", quiet=True, tensorboard=False) as run:
        run.log("epoch 0: loss 1.0e+00")
        # readable while the run is still open (flushed per line)
        assert _log_messages(tmp_path / "run") == ["epoch 0: loss 1.0e+00"]
        run.log("two\nlines")
    assert _log_messages(tmp_path / "run") == ["epoch 0: loss 1.0e+00", "two", "lines"]


@pytest.mark.parametrize("marker", ["train.log", "last.pt"])
def test_existing_run_needs_resume(tmp_path, marker):
    out = tmp_path / "run"
    out.mkdir()
    (out / marker).write_bytes(b"")
    with pytest.raises(FileExistsError) as info:
        Run(out, tensorboard=False, quiet=True)
    message = str(info.value)
    assert "--resume" in message and "--out" in message and "\n" not in message


def test_resume_appends(tmp_path):
    out = tmp_path / "a" / "b" / "run"  # parents are created
    with Run(out, quiet=True) as run:
        run.log("first")
        run.scalar("loss", 1.0, 0)
        run.scalar("loss", 0.5, 1)
    with pytest.raises(FileExistsError):
        Run(out, quiet=True)
    with Run(out, quiet=True, resume=True) as run:
        run.log("second")
        run.scalar("loss", 0.25, 1)  # repeated step after resuming from an earlier checkpoint
        run.scalar("loss", 0.125, 2)
    assert _log_messages(out) == ["first", "second"]
    assert read_scalars(out)["loss"] == [(0, 1.0), (1, 0.25), (2, 0.125)]


def test_write_config_is_atomic_and_exact(tmp_path):
    text = 'model:\n  n_centers: 40\n  width: dim\nname: "m\u00e4ch 0.3"\n'
    with Run(tmp_path / "run", quiet=True, tensorboard=False) as run:
        path = run.write_config("old: 1\n")
        assert path == tmp_path / "run" / "config.yaml"
        path = run.write_config(text)
    assert path.read_bytes() == text.encode("utf-8")
    assert sorted(os.listdir(tmp_path / "run")) == [".lock", "config.yaml", "train.log"]  # .lock: one writer at a time


def test_tensorboard_off_writes_no_tb_but_logs(tmp_path):
    with Run(tmp_path / "run", tensorboard=False, quiet=True) as run:
        run.scalar("a", 1.0, 0)
        run.scalars({"b": 2.0}, 0)
        run.histogram("h", torch.ones(3), 0)
        fig = plt.figure()
        run.figure("f", fig, 0)
        assert not plt.fignum_exists(fig.number)
        run.hparams({"lr": 0.1}, {"loss": 1.0})
        run.flush()
        run.log("still logged")
    assert not (tmp_path / "run" / "tb").exists()
    assert _log_messages(tmp_path / "run") == ["still logged"]


def test_quiet_prints_nothing(tmp_path, capsys):
    with Run(tmp_path / "run", tensorboard=False, quiet=True) as run:
        run.log("hidden")
        assert list(run.progress(range(3), desc="epochs")) == [0, 1, 2]
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""
    assert _log_messages(tmp_path / "run") == ["hidden"]


def test_not_quiet_prints_log_and_quiet_none_follows_tty(tmp_path, capsys):
    with Run(tmp_path / "loud", tensorboard=False, quiet=False) as run:
        run.log("shown")
    assert "shown" in capsys.readouterr().err
    # under capsys stderr is not a TTY, so quiet=None means quiet
    with Run(tmp_path / "auto", tensorboard=False) as run:
        assert run.quiet
        run.log("hidden")
    assert capsys.readouterr().err == ""


def test_paths_and_close(tmp_path):
    run = Run(tmp_path / "run", quiet=True, tensorboard=False)
    assert run.path == tmp_path / "run"
    assert run.checkpoint_path("best") == tmp_path / "run" / "best.pt"
    assert run.checkpoint_path("last") == tmp_path / "run" / "last.pt"
    with pytest.raises(ValueError):
        run.checkpoint_path("epoch3")
    run.close()
    run.close()  # idempotent
    with pytest.raises(RuntimeError):
        run.log("after close")


def test_plan_estimates_every_phase_left_once_it_has_run_one_epoch():
    # teacher epochs of 2 s each; free epochs whose work grows (rollout steps 10, 20, 30, 40) at
    # 0.1 s a step: the true remaining time is known after every epoch
    epochs = [("teacher_0", 1.0)] * 3 + [("free_1", w) for w in (10.0, 20.0, 30.0, 40.0)]
    cost = [2.0] * 3 + [1.0, 2.0, 3.0, 4.0]
    plan = Plan(epochs)
    assert plan.remaining() == 0.0  # nothing measured yet
    plan.done(cost[0])
    # the free phase, not started, is priced at the mean epoch so far (2 s) scaled by its work
    assert plan.remaining() == pytest.approx(2 * 2.0 + 2.0 * (10 + 20 + 30 + 40) / 25.0)
    for c in cost[1:4]:
        plan.done(c)
    # one free epoch measured: exact from here on, though later epochs are longer
    assert plan.remaining() == pytest.approx(2.0 + 3.0 + 4.0)
    plan.done(cost[4])
    assert plan.remaining() == pytest.approx(7.0)
    assert plan.elapsed == pytest.approx(sum(cost[:5])) and plan.n_done == 5
    plan.done(3.0)
    plan.done(4.0)
    assert plan.remaining() == 0.0 and not plan.todo
    # an early stop drops the rest of its phase, and only of its phase
    plan = Plan([("teacher_0", 1.0)] * 4 + [("free_1", 5.0)] * 2)
    plan.done(1.0)
    plan.skip("teacher_0")
    assert plan.todo == [("free_1", 5.0)] * 2 and plan.remaining() == pytest.approx(2.0)
