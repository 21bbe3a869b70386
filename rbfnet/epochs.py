"""One epoch of each gradient phase of a fit: functions of a :class:`rbfnet.trainer.Trainer`'s
state, chosen by (kind, solver or optimizer) from :data:`EPOCHS`.

``tr`` is the :class:`rbfnet.trainer.Trainer` whose state an epoch moves (not imported here: the
Trainer imports this module). Every entry has the signature ``(trainer, optimizer, phase, epoch,
scheduled lr) -> mean loss``
and returns NaN after it restored the last good state (a non-finite loss or a diverging rollout).
The ``output-error`` phase is one solve, not epochs (``Trainer._output_error``).

- ``("teacher", "ridge")``: variable projection, :func:`projection_step`;
- ``("teacher", "adam")``: minibatch Adam on the one-step loss, :func:`minibatch_epoch`;
- ``("free", "lbfgs")``: one L-BFGS solve of the free-run loss on one draw of windows,
  :func:`lbfgs_epoch`;
- ``("free", "adam")``: ``steps_per_epoch`` Adam steps on fresh draws, :func:`adam_free_epoch`.
"""

from __future__ import annotations

import copy
import math

import torch

from . import settings as typed

__all__ = [
    "EPOCHS",
    "variant",
    "projection_step",
    "minibatch_epoch",
    "windows",
    "free_loss",
    "adam_free_epoch",
    "lbfgs_epoch",
]


def _set_lr(tr, opt, lr: float) -> None:
    """The scheduled rate, times the trainer's scale (halved at each restore)."""
    for g in opt.param_groups:
        g["lr"] = lr * tr.lr_scale


def projection_step(tr, opt, x: torch.Tensor, y: torch.Tensor, lr: float) -> float:
    """One variable-projection step: the gradient of the one-step loss on the centres and widths
    through the ridge head (differentiable through its solve), which is re-solved lazily before it
    is used (validation, the phase's end).

    Args:
        x: (N, D) teacher-forced regressors; y: (N, p) their next outputs (standardised).
    """
    _set_lr(tr, opt, lr)
    opt.zero_grad(set_to_none=True)
    # a Mach-scheduled head (model.head_order q) has (q + 1) times the Gaussian columns and costs
    # (q + 1)^2 times as much a solve: the centres and widths move for one head for every M, and
    # the scheduled head is solved on them (when it is next used, and by the output-error phase)
    coef, phi = tr._ridge_solve(x, y, schedule=False)
    _, yw = tr._weighted(phi, y)
    loss = torch.mean((phi @ coef - yw) ** 2)
    if not torch.isfinite(loss):
        tr._restore_good(opt, "teacher: non-finite loss")
        return math.nan
    loss.backward()
    opt.step()
    tr._head_stale = True
    return float(loss.detach())


def minibatch_epoch(tr, opt, x: torch.Tensor, y: torch.Tensor, batch: int, lr: float) -> float:
    """One pass of minibatch Adam over the teacher rows in a random order (the trainer's generator),
    each row scaled by its weight as in the ridge solves (``start_weight``, ``history_weight``).

    Args:
        x: (N, D) regressors; y: (N, p) next outputs; batch: rows per step.

    Returns:
        the mean over rows of the weighted squared error.
    """
    _set_lr(tr, opt, lr)
    scale = tr._scale_for(len(x))  # (N, 1)
    perm = torch.randperm(len(x), generator=tr.gen).to(tr.device)
    total, count = 0.0, 0
    for i in range(0, len(x), batch):
        idx = perm[i : i + batch]
        opt.zero_grad(set_to_none=True)
        loss = torch.mean(((tr.net(x[idx]) - y[idx]) * scale[idx]) ** 2)
        if not torch.isfinite(loss):
            tr._restore_good(opt, "teacher: non-finite loss")
            return math.nan
        loss.backward()
        opt.step()
        total += float(loss.detach()) * len(idx)
        count += len(idx)
    return total / max(count, 1)


def windows(tr, horizon: int, count: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Training windows of the free-run phases.

    A window of sequence b from start s covers samples s ... s + n + horizon - 1 of the padded
    training sequence: its first n outputs are the rollout's true initial lags, the next horizon
    its targets; valid starts are s = 0 ... len_b - n - horizon.

    Args:
        horizon: steps predicted per window; <= 0 (or longer than every sequence) takes whole
            maneuvers.
        count: random windows drawn (the trainer's generator, weighted by each sequence's valid
            starts); <= 0 a fixed tiling of all training data overlapping by half.

    Returns:
        u (W, n + H, m), y (W, n + H, p), mask (W, n + H) of the samples that count.
    """
    n = tr.net.n_lags
    if horizon <= 0:
        T = tr.U.shape[1]
        mask = torch.arange(T, device=tr.device)[None, :] < tr.Lt[:, None]
        return tr.U, tr.Y, mask
    starts = torch.as_tensor(tr.len_tr - n - horizon + 1)  # number of valid starts per sequence
    ok = starts > 0
    if not bool(ok.any()):
        return windows(tr, 0, count)
    if count <= 0:
        # a fixed objective (what L-BFGS assumes) that covers all of the training data
        step = max(1, horizon // 2)
        pairs = [(bi, s0) for bi in range(len(tr.len_tr)) for s0 in range(0, int(starts[bi]), step)]
        b = torch.tensor([q[0] for q in pairs])
        s = torch.tensor([q[1] for q in pairs])
    else:
        weights = torch.where(ok, starts, torch.zeros_like(starts)).double()
        b = torch.multinomial(weights, count, replacement=True, generator=tr.gen)
        s = (torch.rand(count, generator=tr.gen, dtype=torch.float64) * starts[b]).long()
    t_idx = (s[:, None] + torch.arange(n + horizon)[None, :]).to(tr.device)  # (W, n + H)
    b = b.to(tr.device)
    y = tr.Y[b[:, None], t_idx]
    return tr.U[b[:, None], t_idx], y, torch.ones(y.shape[:2], dtype=torch.bool, device=tr.device)


def shrinkage(tr) -> torch.Tensor:
    """The ridge penalty of the initialisation on the head (bias excluded), per sample: free-run
    fine-tuning keeps the regularisation that validation chose instead of fitting it away."""
    w = tr.net.head.weight.pow(2).sum()
    if tr.net.head_order:
        w = w + tr.net.head_s.pow(2).sum()
    if tr.net.linear_order:
        w = w + tr.net.lin_s.pow(2).sum()
    if tr.net.lin is not None:
        w = w + tr.net.lin.weight.pow(2).sum()
    return getattr(tr, "penalty", 0.0) * w


def free_loss(tr, u, y, mask) -> tuple[torch.Tensor, torch.Tensor]:
    """(loss, prediction) of the closed-loop rollout of windows from their true first n outputs:
    the masked mean squared error of steps n ... plus the shrinkage."""
    n = tr.net.n_lags
    pred = tr.net.rollout(u, y[:, :n])  # (W, n + H, p)
    m = mask[:, n:].unsqueeze(-1).to(pred.dtype)
    return (((pred[:, n:] - y[:, n:]) ** 2) * m).sum() / (m.sum() * pred.shape[-1]) + shrinkage(tr), pred


def adam_free_epoch(tr, opt, ph: typed.FreePhase, horizon: int, lr: float) -> float:
    """``ph.steps_per_epoch`` Adam steps, each on ``ph.windows`` fresh windows, backpropagation
    through the rollout and the gradient clipped to ``ph.clip``."""
    _set_lr(tr, opt, lr)
    total = 0.0
    for _ in range(ph.steps_per_epoch):
        u, y, mask = windows(tr, horizon, ph.windows)
        opt.zero_grad(set_to_none=True)
        loss, pred = free_loss(tr, u, y, mask)
        if not torch.isfinite(loss) or float(pred.detach().abs().max()) > tr.bound:
            tr._restore_good(opt, f"free (horizon {horizon or 'full'}): diverging rollout")
            return math.nan
        loss.backward()
        torch.nn.utils.clip_grad_norm_(tr.net.parameters(), float(ph.clip))
        opt.step()
        total += float(loss.detach())
    return total / ph.steps_per_epoch


def lbfgs_epoch(tr, opt, ph: typed.FreePhase, horizon: int) -> float:
    """One L-BFGS solve (strong-Wolfe line search) of the free-run loss on one draw of windows.

    Second-order steps scale themselves to the curvature, where Adam's normalised steps of a
    fixed size knock a converged map off its optimum and its free runs with it. A failed solve
    keeps the state before it.
    """
    u, y, mask = windows(tr, horizon, ph.windows)

    def closure():
        opt.zero_grad(set_to_none=True)
        loss, _ = free_loss(tr, u, y, mask)
        if torch.isfinite(loss):
            loss.backward()
        return loss

    before = copy.deepcopy(tr.net.state_dict())
    try:
        loss = opt.step(closure)
    except (IndexError, RuntimeError):  # the line search met a diverging rollout (non-finite loss)
        loss = torch.tensor(math.nan)
    loss = loss.detach() if isinstance(loss, torch.Tensor) else torch.as_tensor(loss)
    if not torch.isfinite(loss) or any(not torch.isfinite(p).all() for p in tr.net.parameters()):
        tr.net.load_state_dict(before)
        tr.log(f"free (horizon {horizon or 'full'}): L-BFGS step failed; kept the previous state")
        return math.nan
    return float(loss)


def variant(ph: typed.TeacherPhase | typed.FreePhase) -> tuple[str, str]:
    """(kind, solver or optimizer) of a gradient phase: the key of :data:`EPOCHS`."""
    if isinstance(ph, typed.TeacherPhase):
        return "teacher", ph.solver
    return "free", ph.optimizer


#: one epoch of each gradient phase, by (kind, solver / optimizer): (trainer, optimizer, phase,
#: epoch, scheduled lr) -> mean loss, NaN after a restore
EPOCHS = {
    ("teacher", "ridge"): lambda tr, opt, ph, ep, lr: projection_step(tr, opt, tr._x_teacher, tr._y_teacher, lr),
    ("teacher", "adam"): lambda tr, opt, ph, ep, lr: minibatch_epoch(
        tr, opt, tr._x_teacher, tr._y_teacher, ph.batch_size, lr
    ),
    # the line search sets the step: no learning rate
    ("free", "lbfgs"): lambda tr, opt, ph, ep, lr: lbfgs_epoch(tr, opt, ph, ph.horizon(ep)),
    ("free", "adam"): lambda tr, opt, ph, ep, lr: adam_free_epoch(tr, opt, ph, ph.horizon(ep), lr),
}
