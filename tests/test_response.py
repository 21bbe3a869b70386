"""The free run as a linear function of the head (rbfnet.response) and the output-error phase.

Checked against the rollout itself: the superposition of the loop's responses equals the free run
to round-off; the solve recovers a known head from that head's own free runs; the solved head is a
stationary point of the free-run loss (autograd through NARX.rollout).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from rbfnet import config, response, training
from rbfnet.narx import NARX


def _net(linear: bool = True, n: int = 3) -> NARX:
    """A small rbf_lags = 0 network with a random head, centres and widths, a stable feedback."""
    net = NARX(2, 3, n_lags=n, n_centers=6, linear=linear, rbf_lags=0)
    with torch.no_grad():
        net.rbf.centers.normal_()
        net.rbf.log_beta.fill_(0.3)
        net.head.weight.normal_(0.0, 0.3)
        net.head.bias.normal_(0.0, 0.1)
        if linear:
            net.lin.weight.normal_(0.0, 0.1)
            net.lin.weight[:, : 2 * n] *= 0.5  # small feedback: a stable loop
    return net


def _runs(k: int = 2, T: int = 60):
    g = torch.Generator().manual_seed(1)
    return [(torch.randn(T + 7 * j, 3, generator=g).cumsum(0) * 0.1, torch.randn(2, generator=g)) for j in range(k)]


def _theta(net: NARX) -> torch.Tensor:
    d_y = net.n_lags * net.n_out
    parts = [net.head.weight.detach().T]
    if net.linear:
        parts.append(net.lin.weight[:, d_y:].detach().T)
    return torch.cat([*parts, net.head.bias.detach()[None]])  # (F, p)


@pytest.mark.parametrize("linear", [True, False])
def test_superposed_responses_equal_the_free_run(linear):
    net = _net(linear)
    theta = _theta(net)
    for u, y0 in _runs():
        with torch.no_grad():
            free = net.rollout(u[None], None, y0=y0[None])[0]  # (T, p)
        z = response.features(net, u)
        ly = net.lin.weight[:, : net.n_lags * 2] if linear else torch.zeros(2, net.n_lags * 2)
        R = response.loop_responses(ly, z, net.n_lags)  # (T, p F, p)
        flat = torch.cat([theta[:, 0], theta[:, 1]])  # output 0's column first
        rebuilt = response.steady_response(ly, y0, len(u), net.n_lags) + torch.einsum("tcp,c->tp", R, flat)
        assert torch.allclose(rebuilt, free, rtol=0, atol=1e-12)


def test_the_solve_recovers_a_known_head_from_its_own_free_runs():
    truth = _net()
    theta = _theta(truth)
    runs = [(u, truth.rollout(u[None], None, y0=y0[None])[0].detach()) for u, y0 in _runs(3, 80)]
    net = _net()
    net.load_state_dict(truth.state_dict())
    response.set_head(net, torch.zeros_like(theta))  # the head forgotten, the feedback kept
    G, b, base = response.normal_equations(net, runs, torch.ones(2))
    assert base > 0
    solved = response.solve(G, b, 0.0, theta.shape[0])
    assert torch.allclose(solved, theta, rtol=0, atol=1e-8)
    # a large ridge shrinks every weight but the biases, which still carry the mean loads
    shrunk = response.solve(G, b, 1e8, theta.shape[0])
    assert float(shrunk[:-1].abs().max()) < 1e-6 < float(shrunk[-1].abs().min())
    response.set_head(net, solved)
    for u, y in runs:
        assert torch.allclose(net.rollout(u[None], None, y0=y[:1])[0], y, atol=1e-9)


def test_the_solved_head_is_a_stationary_point_of_the_free_run_loss():
    """Targets the network cannot fit exactly (another network's runs): the gradient of the
    weighted free-run loss with respect to the head vanishes at the solve, and any perturbation
    of the head raises the loss."""
    other = _net()
    with torch.no_grad():
        other.head.weight.mul_(-2.0)
    runs = [(u, other.rollout(u[None], None, y0=y0[None])[0].detach() + 0.01 * u[:, :2]) for u, y0 in _runs(2, 70)]
    net = _net()
    w = torch.tensor([1.0, 3.0])
    G, b, _ = response.normal_equations(net, runs, w)
    theta = response.solve(G, b, 0.0, G.shape[0] // 2)
    response.set_head(net, theta)

    def loss():
        return sum(((net.rollout(u[None], None, y0=y[:1])[0][1:] - y[1:]) * w).pow(2).sum() for u, y in runs)

    at = loss()
    net.zero_grad()
    at.backward()
    grads = [net.head.weight.grad, net.head.bias.grad, net.lin.weight.grad[:, net.n_lags * 2 :]]
    assert max(float(g.abs().max()) for g in grads) < 1e-8 * float(at)
    for scale in (1e-3, 1e-2):
        response.set_head(net, theta + scale * torch.randn_like(theta))
        with torch.no_grad():
            assert loss() > at


def test_the_phase_needs_rbf_lags_0_and_a_list_of_ridges(tmp_path):
    phases = [{"kind": "teacher", "epochs": 1}, {"kind": "output-error"}]
    with pytest.raises(config.ConfigError, match=r"output-error needs model.rbf_lags: 0"):
        config.resolve({"training": {"phases": phases}})
    cfg = config.resolve({"model": {"rbf_lags": 0}, "training": {"phases": phases}})
    assert cfg["training"]["phases"][1]["ridge"] == config.OUTPUT_ERROR_DEFAULTS["ridge"]
    for bad in ([], [-1.0], "1e-4", [float("nan")]):
        with pytest.raises(config.ConfigError, match=r"phases\[1\]: ridge must be a non-empty list"):
            config.resolve({"model": {"rbf_lags": 0}, "training": {"phases": [phases[0], {**phases[1], "ridge": bad}]}})
    with pytest.raises(config.ConfigError, match=r"unknown key 'epochs'"):
        config.resolve({"model": {"rbf_lags": 0}, "training": {"phases": [{"kind": "output-error", "epochs": 3}]}})


def test_an_override_of_a_phase_is_checked_against_that_phase_kind(tmp_path):
    # configs/stall.yaml's second phase is output-error: its ridges can be overridden on the command
    # line, and a key of the default phase at that index (free: lr) is refused with this kind's keys
    stall = Path(__file__).resolve().parents[1] / "configs" / "stall.yaml"
    cfg = config.load(stall, ["training.phases.1.ridge=[1e-6, 1e-5]"])
    assert cfg["training"]["phases"][1] == {"kind": "output-error", "ridge": [1e-6, 1e-5]}
    with pytest.raises(config.ConfigError, match=r"unknown key 'training.phases.1.lr' \(known: kind, ridge\)"):
        config.load(stall, ["training.phases.1.lr=1e-3"])


def test_training_with_the_phase_keeps_the_better_model_and_resumes_past_it(tmp_path):
    from test_training import _tiny_cfg

    phases = [{"kind": "teacher", "epochs": 2}, {"kind": "output-error", "ridge": [1e-8, 1e-4]}]
    cfg = _tiny_cfg(tmp_path, phases, rbf_lags=0, memory=[1.0, 4.0])
    res = training.train(cfg, tmp_path / "run", quiet=True)
    log = (tmp_path / "run" / "train.log").read_text()
    assert "output-error: ridge 1e-08: validation score" in log and "output-error: ridge 1e-04" in log
    teacher, oe = res.phase_scores[-2]["best_score"], res.phase_scores[-1]["best_score"]
    assert oe <= teacher and res.best_score == oe
    # a run resumed from its last checkpoint (written after the solve) does not solve again
    again = training.train(cfg, tmp_path / "run", resume=True, quiet=True)
    assert again.best_score == pytest.approx(res.best_score, rel=1e-12)
    assert (tmp_path / "run" / "train.log").read_text().count("output-error: ridge 1e-08") == 1


def test_ridge_solve_is_the_penalised_least_squares_with_the_biases_free():
    # the one ridge solve of the project (every head): stationary point of |Phi c - y|^2 +
    # s |c|^2 over the shrunk rows; a huge s leaves only the biases, at the means of y
    g = torch.Generator().manual_seed(0)
    phi = torch.cat([torch.randn(200, 5, generator=g, dtype=torch.float64), torch.ones(200, 1, dtype=torch.float64)], 1)
    y = torch.randn(200, 2, generator=g, dtype=torch.float64) + torch.tensor([3.0, -1.0], dtype=torch.float64)
    gram, rhs = phi.T @ phi, phi.T @ y
    c = response.ridge_solve(gram, rhs, 7.0, [5])
    d = torch.tensor([7.0] * 5 + [0.0], dtype=torch.float64)
    grad = phi.T @ (phi @ c - y) + d[:, None] * c  # half the objective's gradient
    torch.testing.assert_close(grad, torch.zeros_like(grad), rtol=0, atol=1e-10)
    big = response.ridge_solve(gram, rhs, 1e12, [5])
    torch.testing.assert_close(big[5], y.mean(0), rtol=0, atol=1e-8)
    assert float(big[:5].abs().max()) < 1e-8
    gram.requires_grad_(True)
    rhs.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda a, b: response.ridge_solve(a, b, 0.5, [5]), (gram, rhs))


def _scheduled(head_order: int, linear_order: int) -> NARX:
    """An rbf_lags = 0 network whose head (and linear term) are polynomials in dM = 0.1 u_2."""
    net = NARX(2, 3, n_lags=3, n_centers=6, rbf_lags=0, head_order=head_order, mach_index=2, linear_order=linear_order)
    net.set_mach_affine(0.1, 0.0)  # load_state_dict does not carry dM's map
    return net


@pytest.mark.parametrize("head_order,linear_order", [(2, 0), (1, 2)])
def test_the_solve_recovers_the_free_runs_of_a_mach_scheduled_map(head_order, linear_order):
    """The head polynomial in dM, and with linear_order 2 the linear term too (its feedback: each
    Mach number's loop has its own poles), runs at three Mach numbers: with the truth's Gaussians
    and feedback kept, the output-error solve finds a head (and scheduled input part) whose free
    runs are the truth's at every Mach number."""
    truth = _scheduled(head_order, linear_order)
    with torch.no_grad():
        truth.rbf.centers.normal_()
        truth.rbf.log_beta.fill_(0.3)
        for w in (truth.head.weight, truth.head_s, truth.bias_s):
            w.normal_(0.0, 0.3)
        truth.lin.weight.normal_(0.0, 0.1)
        truth.lin.weight[:, :6] *= 0.5
        if linear_order:
            truth.lin_s.normal_(0.0, 0.5)  # dM = +-0.1: the poles move by a few per cent
    runs = []
    for j, (u, y0) in enumerate(_runs(3, 80)):
        u = u.clone()
        u[:, 2] = float(j - 1)  # M fixed over a run, three Mach numbers
        runs.append((u, truth.rollout(u[None], None, y0=y0[None])[0].detach()))
    lys = [response._feedback(truth, u) for u, _ in runs]  # each run's loop
    assert (float((lys[0] - lys[2]).abs().max()) > 1e-2) == bool(linear_order)
    net = _scheduled(head_order, linear_order)
    net.load_state_dict(truth.state_dict())
    with torch.no_grad():
        net.head.weight.zero_(), net.head_s.zero_(), net.bias_s.zero_()
        net.lin.weight[:, 6:] = 0.0
        if linear_order:
            net.lin_s[:, :, 6:] = 0.0
    G, b, _ = response.normal_equations(net, runs, torch.ones(2))
    # the Mach channel's own lags repeat dM and the bias: a tiny ridge picks one of the equal heads
    response.set_head(net, response.solve(G, b, 1e-12, G.shape[0] // 2))
    if linear_order:
        torch.testing.assert_close(net.lin_s[:, :, :6], truth.lin_s[:, :, :6], rtol=0, atol=0)  # the feedback stays
    for u, y in runs:
        assert torch.allclose(net.rollout(u[None], None, y0=y[:1])[0], y, atol=1e-6)
