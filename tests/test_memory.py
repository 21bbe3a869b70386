"""Input memory channels (rbfnet.inputs, model.memory) and an RBF that sees no output
(model.rbf_lags = 0): the lags against their closed form, the steady start, the free run's three
code paths with rbf_lags = 0, and what config and checkpoint accept."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from rbfnet import checkpoint, config, inputs, kernel
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.narx import NARX

COND = Condition(mach=0.3, chord_m=1.0)


def test_lag_of_a_step_is_the_first_order_response_at_the_samples():
    # a_j' = (angle - a_j) / tau; angle jumps 0 -> 1 after sample 0: a_j(t_k) = 1 - exp(-k ds / tau)
    dt, taus = 4e-3, (1.0, 3.0, 10.0)
    ds = 2 * COND.velocity_mps * dt / COND.chord_m
    angle = np.r_[0.0, np.ones(200)]
    a = inputs.lag(angle, inputs.memory_gains(taus, dt, COND))
    k = np.arange(201)
    for j, tau in enumerate(taus):
        np.testing.assert_allclose(a[:, j], 1 - np.exp(-k * ds / tau), rtol=0, atol=1e-14)


def test_lag_is_the_recursion_of_one_memory_step_that_the_export_takes():
    # the exported step (rbfnet.export) advances the memory with inputs.memory_step, the training
    # data come from inputs.lag: the same recursion, to rounding
    rng = np.random.default_rng(0)
    angle, gains = rng.normal(size=300), inputs.memory_gains((0.5, 4.0, 16.0), 4e-3, COND)
    a = inputs.lag(angle, gains)
    step = np.empty_like(a)
    step[0] = angle[0]
    for k in range(1, len(angle)):
        step[k] = inputs.memory_step(step[k - 1], angle[k], gains)
    np.testing.assert_allclose(a, step, rtol=0, atol=1e-13)


def test_memory_of_a_ramp_lags_it_by_tau():
    # for angle = r t the first-order lag settles at r (t - tau_t), tau_t = tau c / (2 V) seconds;
    # the discrete step (angle held at its new value) leads by dt / 2 on top, to O(dt^2)
    dt, tau = 1e-4, 5.0
    m = mv.parse("ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=1").sample(dt)
    u = inputs.compute("effective", m, COND, memory=(tau,), dt_s=dt)
    tau_t = tau * COND.chord_m / (2 * COND.velocity_mps)
    r = math.radians(10)
    late = m.t > 20 * tau_t
    lag_s = (u[late, 0] - u[late, 3]) / r
    np.testing.assert_allclose(lag_s, tau_t - dt / 2 * (1 - dt / (6 * tau_t)), rtol=2e-3)


def test_memory_starts_steady_and_names_its_channels():
    m = mv.parse("harmonic-pitch:alpha0_deg=10,amp_deg=2,freq_hz=1,duration_s=0.2").sample(4e-3)
    u = inputs.compute("effective", m, COND, with_mach=True, memory=(2, 8))
    assert inputs.names("effective", True, (2, 8)) == (
        "alpha_e",
        "alpha_e_dot_hat",
        "q_hat",
        "alpha_e_mem2",
        "alpha_e_mem8",
        "mach",
    )
    assert u.shape == (len(m), 6)
    np.testing.assert_allclose(u[0, 3:5], u[0, 0], rtol=0, atol=0)  # a steady past
    assert u[-1, 5] == 0.3
    assert inputs.names("paper", False, (3,))[-1] == "theta_mem3"


@pytest.mark.parametrize("width", ["center", "dim"])
def test_rbf_without_outputs_free_runs_agree_on_every_path(width):
    net = NARX(2, 5, n_lags=3, n_centers=7, width=width, lead=1, rbf_lags=0).double()
    assert net.rbf_dim == 5  # u[k+1] only
    g = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for prm in net.parameters():
            prm.copy_(0.3 * torch.randn(prm.shape, generator=g, dtype=torch.float64))
        net.lin.weight[:, :6] *= 0.2  # a stable feedback
    u = torch.randn(3, 60, 5, generator=g, dtype=torch.float64)
    y0 = torch.randn(3, 2, generator=g, dtype=torch.float64)
    ref = net.rollout(u, y0=y0).detach().numpy()
    fast = net.rollout_fast(u.numpy(), y0.numpy())
    np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-13)
    if kernel.available():
        out, _ = kernel.rollout(
            np.ascontiguousarray(torch.cat([u[:, :1].expand(3, 2, 5), u], 1).numpy()),
            y0.numpy(),
            n=3,
            lead=1,
            ry=0,
            ru=5,
            bound=None,
            threads=1,
            **net._kernel_arrays(),
        )
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-13)
    # the one-step map of the NumPy path is the module's
    x = torch.randn(4, net.dim, generator=g, dtype=torch.float64)
    np.testing.assert_allclose(net.numpy_map()(x.numpy()), net(x).detach().numpy(), rtol=1e-12, atol=1e-13)


def test_rbf_lags_zero_needs_the_lead():
    with pytest.raises(ValueError, match="rbf_lags"):
        NARX(2, 3, n_lags=2, lead=0, rbf_lags=0)
    with pytest.raises(config.ConfigError, match=r"rbf_lags must be null or an integer in \[1, n_lags\] \(lead 0\)"):
        config.resolve({"model": {"lead": 0, "rbf_lags": 0}})
    assert config.resolve({"model": {"rbf_lags": 0}})["model"]["rbf_lags"] == 0


@pytest.mark.parametrize(
    "memory, problem",
    [
        (-1, "must be a list"),
        ([0], "positive"),
        ([1, "x"], "positive"),
        ([float("inf")], "positive"),
        ([True], "positive"),
        ([1, 1.0], "repeats"),
        (list(range(1, 18)), "at most 16"),
    ],
)
def test_config_refuses_bad_memory(memory, problem):
    with pytest.raises(config.ConfigError, match=problem):
        config.resolve({"model": {"memory": memory}})


def test_checkpoint_keeps_memory_and_reads_version_1(tmp_path):
    from rbfnet.data.normalizer import Normalizer
    from rbfnet.rom import ROM

    names = inputs.names("effective", False, (1.5, 6.0))
    net = NARX(2, len(names), n_lags=2, n_centers=3, rbf_lags=0).double()
    rom = ROM(
        net,
        Normalizer(np.zeros(5), np.ones(5), names),
        Normalizer(np.zeros(2), np.ones(2), ("CN", "Cm")),
        "effective",
        ("CN", "Cm"),
        4e-3,
        COND,
        memory=(1.5, 6.0),
    )
    back = checkpoint.load(checkpoint.save(rom, tmp_path / "m.pt"))
    assert back.memory == (1.5, 6.0) and back.input_names() == names
    d = checkpoint.to_dict(rom)
    d["memory"] = [1.5]  # four inputs named for a map of five
    with pytest.raises(checkpoint.CheckpointError, match="4 input channels"):
        checkpoint.from_dict(d)
    # a version-1 file (before memory) is a ROM without it
    old = NARX(2, 3, n_lags=2, n_centers=3).double()
    rom1 = ROM(
        old,
        Normalizer(np.zeros(3), np.ones(3), names[:3]),
        Normalizer(np.zeros(2), np.ones(2), ("CN", "Cm")),
        "effective",
        ("CN", "Cm"),
        4e-3,
        COND,
    )
    d1 = checkpoint.to_dict(rom1)
    d1["version"] = 1
    del d1["memory"]
    assert checkpoint.from_dict(d1).memory == ()
