"""scripts/stall_probes.py's residual-weighted centre placement (the probe ``weighted``): the maths
of weighted k-means and of the weights, and the patch that leaves the package as it found it."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_script


@pytest.fixture(scope="module")
def sp():
    return load_script("stall_probes")


def test_one_centre_is_the_weighted_mean(sp):
    rng = np.random.default_rng(1)
    x, w = rng.normal(size=(200, 3)), rng.uniform(0.1, 5.0, 200)
    c = sp.weighted_kmeans(x, w, 1, lloyd_steps=1)
    np.testing.assert_allclose(c[0], (w[:, None] * x).sum(0) / w.sum(), rtol=1e-12, atol=1e-14)


def test_converged_centres_are_the_weighted_means_of_their_clusters(sp):
    rng = np.random.default_rng(2)
    # three far-apart blobs: Lloyd converges to one centre per blob
    x = np.concatenate([rng.normal(m, 0.1, size=(150, 2)) for m in ((0, 0), (5, 0), (0, 5))])
    w = rng.uniform(0.5, 2.0, len(x))
    c = sp.weighted_kmeans(x, w, 3, seed=0, lloyd_steps=50)
    lab = ((x[:, None, :] - c[None]) ** 2).sum(-1).argmin(1)
    assert sorted(np.bincount(lab, minlength=3)) == [150, 150, 150]
    for j in range(3):
        m = lab == j
        np.testing.assert_allclose(c[j], (w[m, None] * x[m]).sum(0) / w[m].sum(), rtol=1e-12, atol=1e-12)


def test_weights_pull_the_centres_where_they_are_large(sp):
    rng = np.random.default_rng(3)
    big = rng.normal((0, 0), 1.0, size=(1000, 2))  # dense, as the attached-flow samples are
    small = rng.normal((8, 0), 1.0, size=(100, 2))  # sparse, as the vortex events are
    x = np.concatenate([big, small])
    in_small = lambda c: int((c[:, 0] > 4).sum())  # noqa: E731
    even = sp.weighted_kmeans(x, np.ones(len(x)), 20, seed=0)
    w = np.concatenate([np.full(1000, 0.1), np.full(100, 50.0)])
    heavy = sp.weighted_kmeans(x, w, 20, seed=0)
    assert in_small(even) <= 6
    assert in_small(heavy) >= 14


def test_weighted_kmeans_refuses_weights_that_do_not_match(sp):
    x = np.zeros((10, 2))
    with pytest.raises(ValueError, match="10 positive weights"):
        sp.weighted_kmeans(x, np.ones(9), 2)
    with pytest.raises(ValueError, match="10 positive weights"):
        sp.weighted_kmeans(x, np.r_[np.ones(9), 0.0], 2)


def test_residual_weights_follow_what_a_linear_fit_misses(sp):
    rng = np.random.default_rng(4)
    x = rng.normal(size=(500, 4))
    y = x @ rng.normal(size=(4, 2)) + 0.3
    y[:25, 0] += 3.0 * np.tanh(5 * x[:25, 1])  # the nonlinear part lives in the first 25 rows
    for beta, power in ((0.9, 1.0), (0.99, 0.5), (0.0, 1.0)):
        w = sp.residual_weights(x, y, beta, power)
        assert w.shape == (500,) and np.all(w > 0)
        assert w.mean() == pytest.approx(1.0, rel=1e-12)  # (1 - beta) + beta e / mean(e) averages to 1
        if beta:
            assert w[:25].mean() > 5 * w[25:].mean()
        else:
            np.testing.assert_allclose(w, 1.0)
    # a map the linear fit holds: no residual to weigh by (an exact one), or noise alone, which
    # singles out no row by much
    lin = x @ rng.normal(size=(4, 2))
    np.testing.assert_allclose(sp.residual_weights(x[:, :1], np.ones((500, 2)), 0.9, 1.0), 1.0)
    noisy = sp.residual_weights(x, lin + 1e-6 * rng.normal(size=lin.shape), 0.9, 1.0)
    assert np.isfinite(noisy).all() and noisy.mean() == pytest.approx(1.0)


def test_residual_placement_restores_the_package(sp):
    from rbfnet import rbf, trainer

    init, km = trainer.Trainer.initialise, rbf.kmeans_pp
    with sp.residual_placement(0.9, 1.0):
        assert trainer.Trainer.initialise is not init
        assert rbf.kmeans_pp is km  # replaced only while a trainer initialises
    assert trainer.Trainer.initialise is init and rbf.kmeans_pp is km
    with pytest.raises(RuntimeError):
        with sp.residual_placement(0.9, 1.0):
            raise RuntimeError("a failed run")
    assert trainer.Trainer.initialise is init and rbf.kmeans_pp is km


def test_a_trainer_inside_places_its_centres_by_the_weighted_kmeans(sp, tmp_path, monkeypatch):
    from test_training import _tiny_cfg

    from rbfnet import training

    calls = []
    real = sp.weighted_kmeans

    def spy(x, w, k, seed=0, lloyd_steps=10):
        calls.append((x.shape, w.copy(), k))
        return real(x, w, k, seed, lloyd_steps)

    monkeypatch.setattr(sp, "weighted_kmeans", spy)
    cfg = _tiny_cfg(tmp_path, [{"kind": "teacher", "epochs": 1}])
    with sp.residual_placement(0.9, 1.0):
        res = training.train(cfg, tmp_path / "run", quiet=True)
    assert len(calls) == 1
    (rows, dim), w, k = calls[0]
    assert k == 4 and len(w) == rows and dim == res.rom.net.rbf_dim
    assert w.mean() == pytest.approx(1.0) and w.max() > 1.5 * w.min()
    # outside the context the trainer is the package's again: no call of the probe's k-means
    training.train(cfg, tmp_path / "run2", quiet=True)
    assert len(calls) == 1


def test_the_gate_is_the_logistic_of_the_distance_above_the_threshold(sp):
    a = np.radians(np.array([-30.0, -13.0, 0.0, 12.0, 13.0, 14.0, 90.0]))
    g = sp.gate(a, np.radians(13.0), np.radians(1.0))
    z = (np.abs(np.degrees(a)) - 13.0) / 1.0
    np.testing.assert_allclose(g, 1.0 / (1.0 + np.exp(-z)), rtol=1e-13)
    assert g[4] == 0.5 and g[1] == 0.5  # |alpha| at the threshold, either sign
    # far from the threshold: no overflow, and the limits 0 and 1
    far = sp.gate(np.array([0.0, 1e3]), 0.2, 1e-4)
    assert far[0] == 0.0 and far[1] == 1.0


def test_gated_memory_is_a_clock_of_the_time_above_the_threshold(sp):
    from rbfnet import inputs

    original = inputs.lag
    # |alpha| steps from 5 deg to 20 deg at sample 10 and stays: the gated channel is the lag of a
    # step from gate(5 deg) ~ 0 to gate(20 deg) ~ 1, 1 - e^(k - 9) after it
    angle = np.radians(np.r_[np.full(10, 5.0), np.full(40, 20.0)])
    e = np.array([0.9, 0.8])  # one plain lag, one gated
    with sp.gated_memory(1, [(13.0, 4.0)]):
        out = inputs.lag(angle, e)
        with pytest.raises(ValueError, match="3 memory gains for 1 \\+ 1"):
            inputs.lag(angle, np.r_[e, 0.5])
    assert inputs.lag is original
    np.testing.assert_allclose(out[:, 0], original(angle, e[:1])[:, 0], rtol=0, atol=0)
    lo, hi = (
        sp.gate(np.radians(5.0), np.radians(13.0), np.radians(1.0)),
        sp.gate(np.radians(20.0), np.radians(13.0), np.radians(1.0)),
    )
    k = np.arange(50)
    exact = np.where(k < 10, lo, hi + (lo - hi) * 0.8 ** (k - 9))
    np.testing.assert_allclose(out[:, 1], exact, rtol=1e-12, atol=1e-15)


def test_the_ensemble_is_the_mean_of_its_members_free_runs(sp):
    rng = np.random.default_rng(5)
    runs = [[rng.normal(size=(t, 2)) for t in (7, 11)] for _ in range(3)]  # 3 members, 2 motions
    mean = sp.averaged(runs)
    assert [m.shape for m in mean] == [(7, 2), (11, 2)]
    np.testing.assert_allclose(mean[1], (runs[0][1] + runs[1][1] + runs[2][1]) / 3, rtol=1e-14)
    assert sp.averaged(runs[:1])[0] is not runs[0][0] and np.array_equal(sp.averaged(runs[:1])[0], runs[0][0])


def test_the_oracle_columns_are_gaussians_of_the_standardised_states(sp):
    import torch

    rng = np.random.default_rng(6)
    S = rng.normal([0.5, 4.0, 0.3], [0.3, 5.0, 0.2], size=(400, 3))  # f'', tau_v, CN_v
    mu, sd, c, w = basis = sp.oracle_basis(S, 12, seed=0)
    np.testing.assert_allclose(mu, S.mean(0), rtol=1e-12)
    assert c.shape == (12, 3) and w.shape == (12,) and np.all(w > 0)
    # a state at a centre: that Gaussian is 1, the others exp(-d^2 / w^2)
    at = c[3] * sd + mu
    angle = torch.tensor([[2.0]])
    z = sp.oracle_columns(at[None], basis, angle).numpy()[0]
    d2 = ((c - c[3]) ** 2).sum(1)
    np.testing.assert_allclose(z[:12], np.exp(-d2 / w**2), rtol=1e-9, atol=1e-12)
    assert z[3] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(z[12:15], c[3], rtol=1e-9, atol=1e-12)  # the standardised state
    np.testing.assert_allclose(z[15:], 2.0 * z[:12], rtol=1e-14)  # the Gaussians times the angle
    assert sp.oracle_columns(S[:5], basis).shape == (5, 15)


def test_the_targets_met_are_counted_at_issue_15s_levels(sp):
    at = {"mean_CN": 0.010, "mean_Cm": 0.015, "max_CN": 0.02, "max_Cm": 0.03, "peak_pitch": 0.10}
    assert sp._met(at) == ["mean_CN", "mean_Cm", "max_CN", "max_Cm", "peak_CN"]  # at the target meets it
    over = dict(at, mean_Cm=0.0152, peak_pitch=0.109, peak_CN=0.05)  # peak_CN (every motion) does not count
    assert sp._met(over) == ["mean_CN", "max_CN", "max_Cm"]


def test_stall_seeds_reads_variants_and_spans_the_seeds():
    ss = load_script("stall_seeds")
    assert ss.variant("one stage=fusion.stages=1") == ("one stage", ["fusion.stages=1"])
    # overrides split at ';' only: a YAML value keeps its own '=' and ','
    label, over = ss.variant("narrow=fusion.stages=1; data.validation=[{a: b=c, d: e}]")
    assert label == "narrow" and over == ["fusion.stages=1", "data.validation=[{a: b=c, d: e}]"]
    assert ss.variant("alone") == ("alone", [])
    with pytest.raises(Exception, match="LABEL"):
        ss.variant("=fusion.stages=1")
    for name in ss.DEFAULT_VARIANTS:  # the defaults parse, each with overrides
        assert ss.variant(name)[1]
    keys = ("validation", "train_Cm", "mean_CN", "mean_Cm", "max_CN", "max_Cm")
    rows = [
        {"variant": f"seed {i}", "met": met, **dict(zip(keys, vals))}
        for i, (met, vals) in enumerate(
            [(5, (0.02, 0.012, 0.007, 0.011, 0.015, 0.02)), (4, (0.01, 0.017, 0.009, 0.016, 0.016, 0.03))]
        )
    ]
    rows.append({"variant": "mean", "met": 0, **dict.fromkeys(keys, 9.0)})  # the averaged row: left out
    s = ss.spread(rows)
    assert s["best"]["variant"] == "seed 1"  # the lower validation score, not the lower error
    assert s["mean_Cm"] == "1.10 %–1.60 %" and s["validation"] == "0.01–0.02" and s["met"] == "4–5"
    assert s["median_CN"] == "0.80 %"
