"""RBF layer, lag windows and the closed-loop rollout: exact maths."""

from __future__ import annotations

import platform
import warnings

import numpy as np
import pytest
import torch

from rbfnet.narx import NARX, RolloutDiverged
from rbfnet.rbf import RBFLayer, kmeans_pp, neighbour_widths
from rbfnet.windowing import regressor_dim, regressors, valid_mask, window


@pytest.mark.parametrize("width", ["center", "dim"])
def test_rbf_matches_the_definition_and_passes_gradcheck(width):
    layer = RBFLayer(3, 5, width)
    with torch.no_grad():
        layer.centers.normal_()
        layer.log_beta.uniform_(-0.5, 0.5)
    x = torch.randn(7, 3, requires_grad=True)
    phi = layer(x)
    beta = layer.beta
    ref = torch.exp(-(((x[:, None, :] - layer.centers[None]) / beta[None]) ** 2).sum(-1))
    torch.testing.assert_close(phi, ref, rtol=1e-12, atol=1e-12)
    assert torch.autograd.gradcheck(lambda x, c, lb: _phi(layer, x, c, lb), (x, layer.centers, layer.log_beta))


def _phi(layer, x, c, lb):
    layer.centers.data, layer.log_beta.data = c.data, lb.data
    inv2 = torch.exp(-2 * lb)
    return (
        torch.exp(-(((x[:, None, :] - c[None]) ** 2) * inv2[None]).sum(-1))
        if layer.width == "dim"
        else torch.exp(-(((x[:, None, :] - c[None]) ** 2).sum(-1)) * inv2[:, 0][None])
    )


def test_rbf_layer_gradcheck_through_module():
    layer = RBFLayer(2, 4, "dim")
    with torch.no_grad():
        layer.centers.normal_()
    x = torch.randn(5, 2, requires_grad=True)
    assert torch.autograd.gradcheck(layer, (x,))
    # gradients reach centres and widths
    layer(x).sum().backward()
    assert layer.centers.grad.abs().sum() > 0 and layer.log_beta.grad.abs().sum() > 0


def test_kmeans_pp_is_seeded_and_finds_separated_clusters():
    rng = np.random.default_rng(1)
    blobs = np.concatenate([rng.normal(m, 0.05, (200, 2)) for m in ((0, 0), (3, 0), (0, 3))])
    a, b = kmeans_pp(blobs, 3, seed=4), kmeans_pp(blobs, 3, seed=4)
    np.testing.assert_array_equal(a, b)
    found = sorted(map(tuple, np.round(a).astype(int)))
    assert found == [(0, 0), (0, 3), (3, 0)]
    w = neighbour_widths(a, 2)
    np.testing.assert_allclose(np.sort(w), [3.0, (3 + 18**0.5) / 2, (3 + 18**0.5) / 2], rtol=0.05)


def test_lloyd_steps_move_the_seeded_centres_to_the_cluster_means():
    # a dense blob and a sparse tail: the seeding alone puts centres on samples (spread by distance),
    # Lloyd steps move each to the mean of its samples, so the pure seeding keeps more in the tail
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.normal(0.0, 0.3, (2000, 2)), rng.uniform(2.0, 6.0, (100, 2))])
    seeded = kmeans_pp(x, 12, seed=3, lloyd_steps=0)
    assert all(np.isclose(x, c).all(1).any() for c in seeded)  # every centre is a sample
    moved = kmeans_pp(x, 12, seed=3, lloyd_steps=10)
    lab = ((x[:, None, :] - moved[None]) ** 2).sum(-1).argmin(1)
    for k, c in enumerate(moved):  # Lloyd's fixed point (to the last step's move)
        if (lab == k).any():
            np.testing.assert_allclose(c, x[lab == k].mean(0), atol=0.05)
    layer = RBFLayer(2, 12)
    layer.initialise(x, seed=3, lloyd_steps=0)
    np.testing.assert_array_equal(layer.centers.detach().numpy(), seeded)


def test_windowing_alignment_on_a_counting_signal():
    # y[t] = 10 t + channel, u[t] = 1000 + t: every entry says which time it came from
    B, T, n = 2, 9, 3
    t = torch.arange(T, dtype=torch.float64)
    y = torch.stack([10 * t, 10 * t + 1], -1).expand(B, T, 2)
    u = (1000 + t)[None, :, None].expand(B, T, 1)
    for lead in (0, 1):
        x, tgt = regressors(y, u, n, lead)
        assert x.shape == (B, T - n, regressor_dim(n, 2, 1, lead))
        for r in range(T - n):
            k = r + n - 1
            expect_y = [10 * (k - j) + c for j in range(n) for c in (0, 1)]
            expect_u = [1000 + k + lead - j for j in range(n + lead)]
            assert x[0, r].tolist() == expect_y + expect_u
            assert tgt[0, r].tolist() == [10 * (k + 1), 10 * (k + 1) + 1]
        # window() builds the same row from newest-first buffers
        k = 5
        yh = torch.stack([y[:, k - j] for j in range(n)], 1)
        uh = torch.stack([u[:, k + lead - j] for j in range(n + lead)], 1)
        torch.testing.assert_close(window(yh, uh), x[:, k - n + 1])
    m = valid_mask(torch.tensor([9, 6]), T, n)
    assert m.sum(1).tolist() == [6, 3]


def _random_narx(width="center", linear=True, lead=1, n=3, rbf_lags=None):
    torch.manual_seed(3)
    net = NARX(2, 2, n_lags=n, n_centers=6, width=width, linear=linear, lead=lead, rbf_lags=rbf_lags)
    with torch.no_grad():
        net.rbf.centers.normal_()
        net.rbf.log_beta.uniform_(0.0, 0.8)
        net.head.weight.normal_(0, 0.2)
        net.head.bias.normal_(0, 0.1)
        if linear:
            net.lin.weight.normal_(0, 0.15)
    return net


@pytest.mark.parametrize(
    "width,linear,lead,rbf_lags",
    [
        ("center", True, 1, None),
        ("dim", True, 0, None),
        ("center", False, 1, None),
        ("center", True, 1, 1),
        ("dim", True, 1, 2),
    ],
)
def test_rollout_equals_repeated_one_step_map(width, linear, lead, rbf_lags):
    net = _random_narx(width, linear, lead, rbf_lags=rbf_lags)
    B, T, n = 3, 25, net.n_lags
    u = torch.randn(B, T, 2)
    y0 = torch.randn(B, n, 2)
    fast = net.rollout(u, y0)
    # the slow, obvious way: build each regressor from the running prediction
    y = [y0[:, j] for j in range(n)]
    for k in range(n - 1, T - 1):
        yh = torch.stack([y[k - j] for j in range(n)], 1)
        uh = torch.stack([u[:, k + lead - j] for j in range(n + lead)], 1)
        y.append(net(window(yh, uh)))
    torch.testing.assert_close(fast, torch.stack(y, 1), rtol=1e-10, atol=1e-12)


def test_rollout_with_true_outputs_reproduces_teacher_forcing_on_its_first_step():
    net = _random_narx()
    y = torch.randn(2, 12, 2)
    u = torch.randn(2, 12, 2)
    free = net.rollout(u, y[:, : net.n_lags])
    tf = net.one_step(y, u)
    torch.testing.assert_close(free[:, net.n_lags], tf[:, 0])


def test_rollout_is_differentiable():
    net = _random_narx()
    u = torch.randn(2, 15, 2)
    net.rollout(u, torch.zeros(2, net.n_lags, 2)).pow(2).mean().backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in net.parameters())


class _DetachedFeedback:
    """``torch`` as rbfnet.narx sees it, except that ``cat`` detaches its first tensor: inside
    :meth:`NARX.rollout` (with its first outputs given) the only ``cat`` is the one that shifts the
    newest prediction into the lag buffer, so this is the rollout with ``y_next.detach()`` fed back."""

    def __getattr__(self, name):
        return getattr(torch, name)

    @staticmethod
    def cat(tensors, dim=0):
        return torch.cat([tensors[0].detach(), *tensors[1:]], dim=dim)


@pytest.mark.parametrize("width", ["center", "dim"])
def test_free_run_loss_passes_a_closed_loop_gradcheck_and_a_detached_feedback_fails_it(width, monkeypatch):
    """The free phase's loss (rbfnet.training: MSE of rollout(u, y[:, :n])[:, n:] against y) in
    float64 on a tiny network: its backpropagation through time equals finite differences with
    respect to every parameter and the initial outputs; the same rollout with the fed-back
    prediction detached has other gradients, and gradcheck catches it."""
    import rbfnet.narx

    torch.manual_seed(5)
    net = NARX(2, 1, n_lags=2, n_centers=3, width=width, linear=True, lead=1)
    with torch.no_grad():
        net.rbf.centers.normal_()
        net.rbf.log_beta.uniform_(-0.2, 0.4)
        net.head.weight.normal_(0, 0.5)
        net.head.bias.normal_(0, 0.1)
        net.lin.weight.normal_(0, 0.3)
    B, T, n = 2, 10, net.n_lags
    u, y = torch.randn(B, T, 1), torch.randn(B, T, 2)

    class Rollout(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.net = net

        def forward(self, u, y_init):
            return self.net.rollout(u, y_init)

    module = Rollout()
    names = [k for k, _ in module.named_parameters()]

    def loss(y_init, *params):
        pred = torch.func.functional_call(module, dict(zip(names, params)), (u, y_init), strict=True)
        return ((pred[:, n:] - y[:, n:]) ** 2).mean()

    inputs = (y[:, :n].clone().requires_grad_(), *(p.detach().clone().requires_grad_() for p in net.parameters()))
    assert torch.autograd.gradcheck(loss, inputs, eps=1e-6, atol=1e-7, rtol=1e-6)
    value = loss(*inputs)
    real = torch.autograd.grad(value, inputs)

    monkeypatch.setattr(rbfnet.narx, "torch", _DetachedFeedback())
    detached_value = loss(*inputs)
    assert float(detached_value) == float(value)  # the same free run, only its gradient cut
    detached = torch.autograd.grad(detached_value, inputs)
    differs = [not torch.allclose(a, b, rtol=1e-3, atol=1e-6) for a, b in zip(real, detached)]
    assert all(differs), dict(zip(["y_init", *names], differs))
    assert not torch.autograd.gradcheck(loss, inputs, eps=1e-6, atol=1e-7, rtol=1e-6, raise_exception=False)


def test_steady_state_is_a_fixed_point():
    net = _random_narx()
    u0 = torch.randn(4, 2)
    ys = net.steady_state(u0)
    u = u0[:, None, :].expand(4, 30, 2)
    run = net.rollout(u)  # warm start from the steady state: stays there
    torch.testing.assert_close(run, ys[:, None, :].expand_as(run), atol=1e-8, rtol=0)


def test_diverging_rollout_is_stopped():
    net = _random_narx()
    with torch.no_grad():
        net.lin.weight.zero_()
        net.lin.weight[:, 0] = 3.0  # y[k+1] = 3 y[k] + ...: explodes
    with pytest.raises(RolloutDiverged, match="diverged at step"):
        net.rollout(torch.randn(1, 200, 2), torch.ones(1, net.n_lags, 2), bound=1e3)


@pytest.fixture(params=["kernel", "python"])
def fast_path(request, monkeypatch):
    """rollout_fast through the compiled kernel, and through its NumPy fallback (NumpyMap)."""
    from rbfnet import kernel

    if request.param == "python":
        monkeypatch.setenv("RBFNET_KERNEL", "0")
    elif not kernel.available():
        pytest.skip(f"no rollout kernel: {kernel.why_unavailable()}")
    return request.param


@pytest.mark.parametrize(
    "width,rbf_lags,lead,linear",
    [("center", None, 1, True), ("dim", 1, 1, True), ("center", 2, 0, True), ("center", 1, 1, False)],
)
def test_fast_rollout_equals_the_torch_rollout(width, rbf_lags, lead, linear, fast_path):
    net = _random_narx(width, linear, lead, rbf_lags=rbf_lags)
    u = torch.randn(3, 40, 2)
    y0 = torch.randn(3, 2) * 0.3
    ref = net.rollout(u, None, y0=y0).detach().numpy()
    fast = net.rollout_fast(u.numpy(), y0.numpy())
    np.testing.assert_allclose(fast, ref, rtol=1e-11, atol=1e-12)
    ref_fp = net.rollout(u).detach().numpy()
    np.testing.assert_allclose(net.rollout_fast(u.numpy()), ref_fp, rtol=1e-10, atol=1e-11)


@pytest.mark.parametrize("width", ["center", "dim"])
def test_fast_rollout_of_a_large_batch_equals_the_rollout(width, fast_path):
    net = _random_narx(width, True, 1, rbf_lags=1)
    u = torch.randn(35, 30, 2)  # the kernel splits it over 2 threads
    ref = net.rollout(u).detach().numpy()
    np.testing.assert_allclose(net.rollout_fast(u.numpy()), ref, rtol=1e-10, atol=1e-11)


@pytest.mark.parametrize("batch", [1, 40])
def test_fast_rollout_stops_at_the_first_diverging_step(batch, fast_path):
    net = _random_narx()
    with torch.no_grad():
        net.lin.weight.zero_()
        net.lin.weight[:, 0] = 3.0  # y[k+1] = 3 y[k] + ...: explodes
    u = torch.randn(batch, 200, 2)
    y0 = np.ones((batch, 2))
    with pytest.raises(RolloutDiverged) as fast:
        net.rollout_fast(u.numpy(), y0, bound=1e3)
    with pytest.raises(RolloutDiverged) as slow:
        net.rollout(u, None, bound=1e3, y0=torch.ones(batch, 2))
    assert fast.value.step == slow.value.step


def test_fast_rollout_reports_nan_at_its_step(fast_path):
    net = _random_narx()
    u = torch.randn(2, 50, 2).numpy()
    u[1, 20:] = np.nan  # y[k+1] reads u[k+1]: the first NaN output is y[20]
    with pytest.raises(RolloutDiverged) as exc:
        net.rollout_fast(u, np.zeros((2, 2)), bound=1e3)
    assert exc.value.step == 20


def test_steady_state_solves_a_slowly_contracting_map():
    # y[k+1] = 0.999 y[k] + ...: the plain iteration y <- F(y) closes 0.1 % of the gap per step,
    # Newton's method solves the fixed point to rounding
    net = _random_narx()
    with torch.no_grad():
        net.lin.weight[:, : 2 * net.n_lags] = 0.0
        net.lin.weight[0, 0] = net.lin.weight[1, 1] = 0.999
    u0 = torch.randn(3, 2)
    ys = net.steady_state(u0)
    x = torch.cat([ys.repeat(1, net.n_lags), u0.repeat(1, net.n_lags + net.lead)], dim=-1)
    torch.testing.assert_close(net(x), ys, atol=1e-11, rtol=0)
    assert float(ys.abs().max()) > 1.0  # the fixed point lies far from the start y = 0


def test_the_three_steady_solves_are_one_algorithm(fast_path):
    # the loaded ROM's solve (C kernel, or the torch fallback on the quadratic form) and the
    # exported step's (FixedPoint on the network, fixed steps) reach the same fixed point of a
    # slowly contracting map, where the plain iteration alone would be far off after 10 steps
    from rbfnet.narx import FixedPoint

    net = _random_narx().double()
    with torch.no_grad():
        net.lin.weight[:, : 2 * net.n_lags] = 0.0
        net.lin.weight[0, 0] = net.lin.weight[1, 1] = 0.99
    u0 = torch.randn(5, 2, dtype=torch.float64)
    loaded = torch.from_numpy(net.numpy_map().steady_state(u0.numpy()))
    u_hist = u0.repeat(1, net.n_lags + net.lead)  # (B, (n + lead) m)
    with torch.no_grad():
        exported = FixedPoint(net, net.n_lags, net.n_out, 8)(u_hist)
        plain = FixedPoint(net, net.n_lags, net.n_out, 0)(u_hist)
        x = torch.cat([loaded.repeat(1, net.n_lags), u_hist], dim=-1)
        residual = net(x) - loaded
    torch.testing.assert_close(residual, torch.zeros_like(residual), atol=1e-11, rtol=0)
    torch.testing.assert_close(exported, loaded, atol=1e-10, rtol=0)
    assert float((plain - loaded).abs().max()) > 1e-2  # Newton did the work


def test_kernel_builds_where_a_compiler_exists():
    import shutil

    from rbfnet import kernel

    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler")
    assert kernel.available(), kernel.why_unavailable()


def test_kernel_flags_are_those_the_compiler_accepts(monkeypatch, tmp_path):
    """A compiler that refuses the x86 tuning flags (as clang and ARM GCC refuse
    -mprefer-vector-width, and some ARM compilers -march=native) still builds the kernel, without them."""
    import shutil

    from rbfnet import kernel

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    fussy = tmp_path / "fussy-cc"
    fussy.write_text(
        "#!/bin/sh\n"
        'for a in "$@"; do case "$a" in -march=*|-mprefer-vector-width=*) echo "unknown $a" >&2; exit 1;; esac; done\n'
        f'exec {cc} "$@"\n'
    )
    fussy.chmod(0o755)
    assert (
        kernel.flags(cc)[:3] == ["-O3", "-march=native", "-mprefer-vector-width=256"] or platform.machine() != "x86_64"
    )
    got = kernel.flags(str(fussy))
    assert not any(f.startswith(("-march", "-mprefer")) for f in got) and {"-O3", "-shared", "-fPIC"} <= set(got)
    monkeypatch.setattr(kernel, "_tried", False)
    monkeypatch.setattr(kernel, "_lib", None)
    monkeypatch.setenv("RBFNET_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(fussy))
    assert kernel.available(), kernel.why_unavailable()
    net = _random_narx()
    u = torch.randn(2, 30, 2)
    np.testing.assert_allclose(net.rollout_fast(u.numpy()), net.rollout(u).detach().numpy(), rtol=1e-10, atol=1e-11)


def test_kernel_falls_back_with_its_reason_when_the_build_fails(monkeypatch, tmp_path):
    from rbfnet import kernel

    monkeypatch.setattr(kernel, "_tried", False)
    monkeypatch.setattr(kernel, "_lib", None)
    monkeypatch.setenv("RBFNET_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    with pytest.warns(RuntimeWarning, match=r"kernel is not used \(false failed"):
        assert not kernel.available()
    assert "false failed" in kernel.why_unavailable()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once: the second call is silent
        assert not kernel.available()
    assert list(tmp_path.iterdir()) == []  # nothing half-written left in the cache
    net = _random_narx()
    u = torch.randn(2, 30, 2)
    np.testing.assert_allclose(net.rollout_fast(u.numpy()), net.rollout(u).detach().numpy(), rtol=1e-10, atol=1e-11)


def _scheduled_narx(rbf_lags, width: str = "center") -> tuple[NARX, torch.Tensor]:
    """A random network with a head quadratic in dM (channel 2 holds M) and inputs at three Mach numbers."""
    net = NARX(2, 3, 3, 7, width, True, 1, rbf_lags, head_order=2, mach_index=2)
    net.set_mach_affine(0.1, -0.05)  # dM = 0.1 u - 0.05
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0.0, 0.3)
        net.lin.weight.mul_(0.3)
    u = torch.randn(3, 40, 3) * 0.3
    u[..., 2] = torch.tensor([0.0, 1.0, -1.0])[:, None]  # M constant over each run: dM = -0.05, 0.05, -0.15
    return net, u


@pytest.mark.parametrize("rbf_lags,width", [(0, "center"), (2, "center"), (1, "dim")])
def test_a_mach_scheduled_head_is_the_plain_map_of_its_mach_number(rbf_lags, width, fast_path):
    """W(dM) = W0 + dM W1 + dM^2 W2: each run's rollout is that of the specialised plain network at
    its own dM, in the torch loop, the fast path (one plain kernel run per Mach number) and the
    one-step map; the ridge features reproduce the map; the steady state is each row's own."""
    net, u = _scheduled_narx(rbf_lags, width)
    y0 = torch.randn(3, 2) * 0.1
    with torch.no_grad():
        ref = net.rollout(u, y0=y0)
        dm = net.dmach(u[:, 0].numpy())
        np.testing.assert_allclose(dm, [-0.05, 0.05, -0.15], rtol=0, atol=1e-15)
        own = torch.cat([net.specialise(float(d)).rollout(u[i : i + 1], y0=y0[i : i + 1]) for i, d in enumerate(dm)])
        torch.testing.assert_close(ref, own, rtol=0, atol=1e-13)
        np.testing.assert_allclose(net.rollout_fast(u.numpy(), y0.numpy()), ref.numpy(), rtol=1e-11, atol=1e-12)
        # the head at dM is the polynomial, written out
        d = float(dm[1])
        want = net.head.weight + d * net.head_s[0] + d * d * net.head_s[1]
        torch.testing.assert_close(net.specialise(d).head.weight, want, rtol=0, atol=1e-15)
        x, _ = regressors(ref, u, 3, 1)
        torch.testing.assert_close(net.features(x) @ net.head_coef(), net(x), rtol=0, atol=1e-13)
        steady = net.steady_state(u[:, 0])
        for i, d in enumerate(dm):
            torch.testing.assert_close(
                steady[i], net.specialise(float(d)).steady_state(u[i : i + 1, 0])[0], rtol=0, atol=1e-12
            )
    with pytest.raises(ValueError, match="specialise"):
        net.numpy_map()  # one map per Mach number: never silently the M_ref head


def test_a_mach_scheduled_head_scripts_and_a_plain_one_still_does():
    net, u = _scheduled_narx(0)
    x, _ = regressors(torch.zeros(3, 40, 2), u, 3, 1)
    torch.testing.assert_close(torch.jit.script(net)(x), net(x), rtol=0, atol=0)
    plain = _random_narx("center", True, 1)
    torch.jit.script(plain)  # the scheduled branch is compiled out (a TorchScript constant)
    with pytest.raises(ValueError, match="Mach input channel"):
        NARX(2, 3, 3, 7, head_order=1)


@pytest.mark.parametrize("width", ["center", "dim"])
def test_blind_dimensions_are_a_layer_on_the_seen_ones(width):
    """Distances that leave out dimensions 1 and 3 are those of a layer built on the other three
    (whatever the blind inputs and centre coordinates); the masked layer passes gradcheck, and its
    centres' blind coordinates get no gradient."""
    layer = RBFLayer(5, 4, width, blind=(3, 1))
    seen = RBFLayer(3, 4, width)
    with torch.no_grad():
        layer.centers.normal_()
        layer.log_beta.uniform_(-0.5, 0.5)
        seen.centers.copy_(layer.centers[:, [0, 2, 4]])
        seen.log_beta.copy_(layer.log_beta if width == "center" else layer.log_beta[:, [0, 2, 4]])
    x = torch.randn(6, 5, requires_grad=True)
    torch.testing.assert_close(layer(x), seen(x[:, [0, 2, 4]]), rtol=1e-13, atol=1e-14)
    x2 = x.detach().clone()
    x2[:, [1, 3]] += 10.0 * torch.randn(6, 2)
    torch.testing.assert_close(layer(x2), layer(x), rtol=0, atol=1e-14)
    assert torch.autograd.gradcheck(lambda z: layer(z), (x,))
    layer(x).sum().backward()
    assert float(layer.centers.grad[:, [1, 3]].abs().max()) == 0.0 and float(layer.centers.grad.abs().max()) > 0
    layer.initialise(torch.randn(200, 5), seed=1)
    assert float(layer.centers.detach()[:, [1, 3]].abs().max()) == 0.0  # k-means on what the distances see
    assert "sees" not in layer.state_dict() and "sees" not in RBFLayer(5, 4, width).state_dict()
    with pytest.raises(ValueError, match="blind"):
        RBFLayer(2, 3, width, blind=(0, 1))


def _blind_narx(rbf_lags, width, head_order):
    """A random network whose Gaussians are blind to the Mach channel (2), centres and widths random
    along it too, inputs at three Mach numbers."""
    net = NARX(2, 3, 3, 7, width, True, 1, rbf_lags, head_order=head_order, mach_index=2, blind_inputs=(2,))
    net.set_mach_affine(0.1, -0.05)
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0.0, 0.3)
        net.lin.weight.mul_(0.3)
    u = torch.randn(3, 40, 3) * 0.3
    u[..., 2] = torch.tensor([0.0, 1.0, -1.0])[:, None]
    return net, u


@pytest.mark.parametrize(
    "rbf_lags,width,head_order", [(0, "center", 0), (2, "center", 2), (1, "dim", 1), (3, "dim", 0)]
)
def test_gaussians_blind_to_mach_are_the_same_map_on_every_path(rbf_lags, width, head_order, fast_path):
    """Gaussians blind to M (blind_inputs): the torch rollout, the fast path (kernel or NumPy), the one-step map, the
    ridge features and the steady state agree, and with the linear term's Mach columns and the
    schedule at zero the loads do not depend on M at all (every Gaussian is the same at every M)."""
    net, u = _blind_narx(rbf_lags, width, head_order)
    assert net.rbf.blind == tuple(net._ry + j * 3 + 2 for j in range(rbf_lags + 1))
    y0 = torch.randn(3, 2) * 0.1
    with torch.no_grad():
        ref = net.rollout(u, y0=y0)
        np.testing.assert_allclose(net.rollout_fast(u.numpy(), y0.numpy()), ref.numpy(), rtol=1e-11, atol=1e-12)
        x, target = regressors(ref, u, 3, 1)  # target[:, r] = ref[:, r + 3], from x[:, r]
        torch.testing.assert_close(net(x), target, rtol=0, atol=1e-12)
        torch.testing.assert_close(net.features(x) @ net.head_coef(), net(x), rtol=0, atol=1e-13)
        if not head_order:
            np.testing.assert_allclose(net.numpy_map()(x.numpy()), net(x).numpy(), rtol=1e-12, atol=1e-13)
        steady = net.steady_state(u[:, 0])
        torch.testing.assert_close(
            net(torch.cat([steady.repeat(1, 3), u[:, 0].repeat(1, 4)], -1)), steady, atol=1e-10, rtol=0
        )
        # M only in the linear term and the schedule: zero both and M is gone from the map
        ny = net.n_lags * net.n_out
        net.lin.weight[:, ny + 2 :: 3] = 0.0
        if head_order:
            net.head_s.zero_()
            net.bias_s.zero_()
        out = net.rollout(u, y0=y0[:1].expand(3, 2))
        v = u.clone()
        v[..., 2] = 0.0  # all at one Mach number
        torch.testing.assert_close(out, net.rollout(v, y0=y0[:1].expand(3, 2)), rtol=0, atol=1e-13)
        s = net.specialise(0.0)
        assert s.blind_inputs == (2,) and s.rbf.blind == net.rbf.blind
    with pytest.raises(ValueError, match="blind_inputs"):
        NARX(2, 3, 3, 7, blind_inputs=(3,))


@pytest.mark.parametrize("head_order,linear_order,width", [(0, 2, "center"), (1, 2, "dim"), (2, 1, "center")])
def test_a_mach_scheduled_linear_term_is_the_plain_map_of_its_mach_number(head_order, linear_order, width, fast_path):
    """L(dM) = L0 + dM L1 (+ dM^2 L2), the feedback too: every path (the torch loop, the fast path,
    the one-step map, the ridge features, the steady state, TorchScript) is at each run the plain
    network specialised at that run's dM, whose linear term is the polynomial written out."""
    net = NARX(2, 3, 3, 7, width, True, 1, 1, head_order=head_order, mach_index=2, linear_order=linear_order)
    net.set_mach_affine(0.1, -0.05)
    with torch.no_grad():
        for prm in net.parameters():
            prm.normal_(0.0, 0.3)
        net.lin.weight.mul_(0.3)
        net.lin_s.mul_(0.5)
    u = torch.randn(3, 40, 3) * 0.3
    u[..., 2] = torch.tensor([0.0, 1.0, -1.0])[:, None]
    y0 = torch.randn(3, 2) * 0.1
    with torch.no_grad():
        ref = net.rollout(u, y0=y0)
        dm = net.dmach(u[:, 0].numpy())
        own = [net.specialise(float(d)) for d in dm]
        torch.testing.assert_close(
            ref, torch.cat([s.rollout(u[i : i + 1], y0=y0[i : i + 1]) for i, s in enumerate(own)]), rtol=0, atol=1e-13
        )
        d = float(dm[2])
        want = net.lin.weight + sum(d ** (j + 1) * net.lin_s[j] for j in range(linear_order))
        torch.testing.assert_close(own[2].lin.weight, want, rtol=0, atol=1e-15)
        np.testing.assert_allclose(net.rollout_fast(u.numpy(), y0.numpy()), ref.numpy(), rtol=1e-11, atol=1e-12)
        x, target = regressors(ref, u, 3, 1)
        torch.testing.assert_close(net(x), target, rtol=0, atol=1e-12)
        torch.testing.assert_close(net.features(x) @ net.head_coef(), net(x), rtol=0, atol=1e-13)
        torch.testing.assert_close(torch.jit.script(net)(x), net(x), rtol=0, atol=1e-14)
        steady = net.steady_state(u[:, 0])
        for i, s in enumerate(own):
            torch.testing.assert_close(steady[i], s.steady_state(u[i : i + 1, 0])[0], rtol=0, atol=1e-12)
        back = NARX(2, 3, 3, 7, width, True, 1, 1, head_order=head_order, mach_index=2, linear_order=linear_order)
        back.set_head(net.head_coef())  # the columns' writer and reader agree
        for name in ("head.weight", "lin.weight", "lin_s", "head.bias"):
            torch.testing.assert_close(back.state_dict()[name], net.state_dict()[name], rtol=0, atol=0)
    with pytest.raises(ValueError, match="linear_order"):
        NARX(2, 3, 3, 7, linear=False, linear_order=1, mach_index=2)
