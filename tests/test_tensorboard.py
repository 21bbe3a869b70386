"""What a user sees in TensorBoard (issue 20), read through the real server's HTTP API: the
TensorBoard server runs in this process over a finished training run on the loopback interface."""

from __future__ import annotations

import json
import time
import urllib.request

import pytest

from rbfnet import training

pytest.importorskip("tensorboard")


def _get(url: str, body: dict | None = None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"} if data else {})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from tensorboard import program

    tmp = tmp_path_factory.mktemp("tb")
    src = [{"model": "indicial", "maneuvers": ["chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6"]}]
    val = [{"model": "indicial", "maneuvers": ["harmonic-pitch:amp_deg=3,freq_hz=3,duration_s=0.3"]}]
    test = [{"model": "indicial", "maneuvers": ["harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.3"]}]
    cfg = training.cfgmod.resolve(
        {
            "name": "tb",
            "data": {"dt_s": 2e-3, "cache_dir": str(tmp / "cache"), "train": src, "validation": val, "test": test},
            "model": {"n_lags": 3, "n_centers": 4},
            "training": {
                "validate_every": 1,
                "phases": [{"kind": "teacher", "epochs": 2}, {"kind": "free", "epochs": 1, "horizons": [32]}],
            },
            "tracking": {"tensorboard": True, "figure_every": 1},
        }
    )
    training.train(cfg, tmp / "run", quiet=True)
    tb = program.TensorBoard()
    tb.configure(
        argv=[None, "--logdir", str(tmp / "run" / "tb"), "--host", "127.0.0.1", "--port", "0", "--load_fast", "false"]
    )
    url = tb.launch()
    # the server loads the event files in its own thread: wait (bounded) until the run's last tag is in
    deadline = time.monotonic() + 60
    while "hparams/best_val_score" not in _get(url + "data/plugin/scalars/tags").get(".", {}):
        assert time.monotonic() < deadline, "TensorBoard did not load the run within 60 s"
        time.sleep(0.2)
    return url


def test_validation_comes_first_in_percent_of_the_envelope(server):
    layout = _get(server + "data/plugin/custom_scalars/layout")
    titles = [c["title"] for c in layout["category"]]
    assert titles[0].startswith("validation")
    charts = {ch["title"]: ch["multiline"]["tag"] for ch in layout["category"][0]["chart"]}
    assert charts["NRMSE per channel (% of the training envelope)"] == ["val/nrmse_CN_pct", "val/nrmse_Cm_pct"]
    tags = _get(server + "data/plugin/scalars/tags")["."]
    assert {"val/score", "val/nrmse_CN_pct", "val/nrmse_Cm_pct", "teacher/loss", "free/loss"} <= set(tags)
    pct = _get(server + "data/plugin/scalars/scalars?run=.&tag=val/nrmse_CN_pct")
    rmse = _get(server + "data/plugin/scalars/scalars?run=.&tag=val/rmse_CN")
    # percent of the envelope: a hundred and more times the raw RMSE here, never shown as 0
    assert pct and all(0 < p[2] < 100 and p[2] > 50 * r[2] for p, r in zip(pct, rmse))


def test_no_constant_series(server):
    tags = _get(server + "data/plugin/scalars/tags")["."]
    assert "free/lr" not in tags  # L-BFGS has no learning-rate schedule: it would be a flat 1
    for tag in tags:
        points = _get(server + f"data/plugin/scalars/scalars?run=.&tag={tag}")
        values = {v for _, _, v in points}
        assert len(points) == 1 or len(values) > 1, f"{tag} is constant over {len(points)} points"


def test_hparams_hold_the_resolved_config_with_booleans_and_the_test_metrics(server):
    exp = _get(server + "data/plugin/hparams/experiment", {"experimentName": ""})
    infos = {h["name"]: h for h in exp["hparamInfos"]}
    assert infos["model.linear"]["type"] == "DATA_TYPE_BOOL" and infos["fused"]["type"] == "DATA_TYPE_BOOL"
    assert {"training.phases", "training.ridge", "seed", "data.dt_s", "model.n_centers", "condition.mach"} <= set(infos)
    metrics = {m["name"]["tag"] for m in exp["metricInfos"]}
    assert {"hparams/best_val_score", "hparams/test_nrmse_CN_pct", "hparams/test_nrmse_Cm_pct"} <= metrics


def test_the_kept_model_is_drawn_on_validation_and_test_motions(server):
    tags = _get(server + "data/plugin/images/tags")["."]
    assert "val/prediction" in tags
    assert {"kept/validation/01_harmonic-pitch", "kept/test/01_harmonic-pitch"} <= set(tags), sorted(tags)


def test_the_horizon_is_charted_beside_the_free_loss_only_for_a_curriculum(server):
    # one horizon: no free/horizon series (it would be constant) and no chart for it
    assert "free/horizon" not in _get(server + "data/plugin/scalars/tags")["."]
    chart = "free rollout horizon (steps; the free loss grows with it)"
    one = training.cfgmod.resolve({"training": {"phases": [{"kind": "free", "epochs": 2, "horizons": [32]}]}})
    grows = training.cfgmod.resolve({"training": {"phases": [{"kind": "free", "epochs": 2, "horizons": [32, 0]}]}})
    assert chart not in training._layout(one)["training"]
    assert training._layout(grows)["training"][chart] == ["free/horizon"]
