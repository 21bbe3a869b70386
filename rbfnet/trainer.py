"""The Trainer: initialisation, teacher forcing, then free-running fine-tuning of one ROM.

1. Initialisation: RBF centres by seeded k-means++ on the teacher-forced regressors, widths from
   neighbour distances, and the linear head (RBF weights, linear term, bias) by ridge least
   squares, the ridge strength chosen by free-run error on the validation maneuvers. No gradient
   step has been taken yet.
2. Phases from the config, in order:
   - ``teacher``: one-step loss on the true lags. With ``solver: ridge`` (the default) it is
     variable projection: Adam moves the centres and widths while the head is, at every step, the
     ridge solution for them (differentiable through the linear solve), so a step can never leave
     the head off its optimum; ``solver: adam`` trains everything by minibatch Adam instead;
   - ``free``: closed-loop rollouts over windows with a horizon curriculum up to whole maneuvers,
     backpropagation through time, gradient clipping, cosine learning rate (``optimizer: lbfgs``,
     the default, or ``adam``);
   - ``output-error``: one exact solve of the head for the free-run error of whole training
     maneuvers (:mod:`rbfnet.response`; needs ``rbf_lags: 0``), the ridge chosen on validation.

   The epochs of the gradient phases are :data:`rbfnet.epochs.EPOCHS`, by (kind, solver or
   optimizer).
3. Validation is a free run from steady flow with the initial loads on held-out maneuvers
   (split by maneuver, never by time);
   the score is the mean over maneuvers and channels of RMSE / training envelope. The best state
   over the whole run (initialisation included) is kept, so fine-tuning can never make the kept
   model worse on validation. Early stopping after ``patience`` validations without improvement.
   A non-finite loss or a rollout beyond ``divergence_bound`` restores the last good state and
   halves the learning rate, with a message.

Everything random draws from one ``torch.Generator`` seeded by the config, whose state is saved in
``last.pt`` with the optimizer's, so ``--resume`` continues the same sequence of batches.

:mod:`rbfnet.training` runs a whole training (config, data sources, the secondary ROM of a fused
model, run folder, checkpoints, the test-set summary) around a :class:`Trainer`.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from . import config as cfgmod
from . import epochs, plots, problem, response
from . import settings as typed
from .data.history import History
from .rom import ROM
from .sequences import pad
from .tracking import Plan
from .windowing import regressors, valid_mask

__all__ = ["Trainer", "TrainingResult"]


@dataclass
class TrainingResult:
    rom: ROM
    best_score: float
    phase_scores: list[dict]
    history: dict[str, list[tuple[int, float]]]
    times: dict[str, float]


def _ridge(gram: torch.Tensor, rhs: torch.Tensor, shrink) -> torch.Tensor:
    """(F, F) Phi^T Phi, (F, p) Phi^T y -> (F, p) head coefficients minimising |Phi c - y|^2 +
    shrink |c|^2, the last feature (the bias) not shrunk (:func:`rbfnet.response.ridge_solve`)."""
    return response.ridge_solve(gram, rhs, shrink, [gram.shape[0] - 1])


def _device(name: str) -> torch.device:
    """The torch device of ``device: auto | cpu | cuda`` (auto: CUDA when torch sees one)."""
    if name == "cuda" and not torch.cuda.is_available():
        raise cfgmod.ConfigError("device: cuda requested but torch sees no CUDA device")
    return torch.device("cuda" if name == "cuda" or (name == "auto" and torch.cuda.is_available()) else "cpu")


class Trainer:
    """Fits a ROM to training histories, validating on held-out ones.

    Args:
        cfg: resolved config (:func:`rbfnet.config.resolve`): stored with the ROM as it is, read
            through its typed form ``self.settings`` (:mod:`rbfnet.settings`).
        train, val: training and validation histories (at the ROM step).
        run: a :class:`rbfnet.tracking.Run` for logs, TensorBoard and checkpoints (optional).
        secondary: low-fidelity ROM for fusion (its predictions join the inputs).
        train_low, val_low: real low-fidelity outputs per history instead of the secondary's rollout.
    """

    def __init__(
        self,
        cfg: dict,
        train: list[History],
        val: list[History],
        run=None,
        secondary: ROM | None = None,
        train_low: list[np.ndarray] | None = None,
        val_low: list[np.ndarray] | None = None,
    ):
        self.cfg = cfg
        self.settings = st = typed.of(cfg)
        self.run = run
        self.dtype = torch.float64 if st.dtype == "float64" else torch.float32
        self.device = _device(st.device)
        torch.manual_seed(st.seed)
        self.gen = torch.Generator().manual_seed(st.seed)
        self.condition = st.condition
        pb = problem.build(st, cfg, train, val, secondary, train_low, val_low, self.device, self.dtype, self.log)
        self.strategy, self.tr, self.va, self.f_va = pb.strategy, pb.tr, pb.va, pb.f_va
        self.rom, self.net, self.envelope = pb.rom, pb.net, pb.envelope
        u_norm, y_norm, tr, va, net = pb.rom.u_norm, pb.rom.y_norm, pb.tr, pb.va, pb.net
        t = lambda a: torch.as_tensor(a, device=self.device, dtype=self.dtype)  # noqa: E731
        n = net.n_lags  # a warm start may have taken the secondary's lag order
        # every history starts from steady flow: n copies of its first sample in front teach the map
        # that y[0] is its fixed point at u[0], which is how a free run from steady flow starts
        front = lambda a: np.concatenate([np.repeat(a[:1], n, axis=0), a], axis=0)  # noqa: E731
        ut, self.len_tr = pad([front(u_norm(u)) for u in tr.u])
        yt, _ = pad([front(y_norm(y)) for y in tr.y])
        uv, self.len_va = pad([u_norm(u) for u in va.u])
        self.U, self.Y, self.Uv = t(ut), t(yt), t(uv)
        # free runs from steady flow with the initial loads known (the steady solution a run starts from)
        self.Y0v = t(np.stack([y_norm(y[0]) for y in va.y]))
        self.Lt = torch.as_tensor(self.len_tr, device=self.device)
        self.bound = float(st.training.divergence_bound)
        self.history: dict[str, list[tuple[int, float]]] = {}
        self.best_score = math.inf
        self.best_state = None
        self.good_state = None
        self.phase_scores: list[dict] = []
        self.times: dict[str, float] = {}
        self.step = 0  # global epoch counter (TensorBoard step)

    # -- helpers ------------------------------------------------------------------------------
    def log(self, msg: str) -> None:
        if self.run is not None:
            self.run.log(msg)

    def _scalar(self, tag: str, value: float) -> None:
        self.history.setdefault(tag, []).append((self.step, float(value)))
        if self.run is not None:
            self.run.scalar(tag, float(value), self.step)

    def teacher_data(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Valid teacher-forced regressors X (N, D) and targets (N, p), rows scaled by the square
        root of their weight: ``start_weight`` for the first ``start_steps`` predictions of every
        history (its start from steady flow, a handful of rows among thousands), 1 elsewhere."""
        x, y = regressors(self.Y, self.U, self.net.n_lags, self.net.lead)
        mask = valid_mask(self.Lt, self.U.shape[1], self.net.n_lags)
        tc = self.settings.training
        # row r predicts y[r + n] of the front-padded sequence, i.e. original sample r
        r = torch.arange(x.shape[1], device=x.device)
        w = torch.where(r < int(tc.start_steps), float(tc.start_weight), 1.0).to(x.dtype)
        w = w[None, :].expand(x.shape[0], -1)  # (B, T)
        if tc.history_weight == "equal":
            # history b's rows r < L_b scaled by mean(L) / L_b: each history's total weight is equal
            L = self.Lt.to(x.dtype)
            w = w * (L.mean() / L)[:, None]
        sw = w.sqrt()[:, :, None]  # (B, T, 1)
        self._row_scale = sw[mask]  # (N, 1)
        return x[mask], y[mask]

    def _weighted(self, phi: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rows of the teacher data scaled by the square root of their weight (``teacher_data``)."""
        s = self._scale_for(phi.shape[0])
        return phi * s, y * s

    def _scale_for(self, rows: int) -> torch.Tensor:
        """The (N, 1) row scale of the last ``teacher_data()``; refused for data of another length
        (its weights would be dropped or misaligned)."""
        s = getattr(self, "_row_scale", None)
        if s is None or s.shape[0] != rows:
            raise ValueError(
                f"row weights are for {'no teacher data' if s is None else f'{s.shape[0]} rows'}, got {rows} rows: "
                "weight only the rows of the last teacher_data()"
            )
        return s

    @torch.no_grad()
    def validate(self) -> tuple[float, dict[str, float], list[np.ndarray] | None]:
        """Free run from steady flow with the initial loads on the validation maneuvers: (score, mean
        RMSE per channel, predictions)."""
        try:
            if self.device.type == "cpu":
                y = self.net.rollout_fast(self.Uv.numpy(), self.Y0v.numpy(), bound=self.bound)
            else:
                y = self.net.rollout(self.Uv, None, bound=self.bound, y0=self.Y0v).cpu().numpy()
        except Exception:  # RolloutDiverged or non-finite
            return math.inf, {o: math.inf for o in self.rom.outputs}, None
        pred = self.rom.y_norm.inverse(y)
        preds = [pred[b, :n] for b, n in enumerate(self.len_va)]
        per = {o: [] for o in self.rom.outputs}
        score = []
        for p, truth, f in zip(preds, self.va.y, self.f_va):
            p, truth = p / f, truth / f  # the network's scaled loads -> physical (rbfnet.similarity)
            for j, o in enumerate(self.rom.outputs):
                r = float(np.sqrt(np.mean((p[:, j] - truth[:, j]) ** 2)))
                per[o].append(r)
                score.append(r / max(self.envelope[o], 1e-12))
        return float(np.mean(score)), {o: float(np.mean(v)) for o, v in per.items()}, preds

    def _record_validation(self, tag: str) -> bool:
        self._refresh_head()
        score, per, preds = self.validate()
        self._scalar("val/score", score)
        for o, v in per.items():
            self._scalar(f"val/rmse_{o}", v)
            # the same in % of the training envelope: readable (not 1e-5 shown as 0) and comparable
            self._scalar(f"val/nrmse_{o}_pct", 100.0 * v / max(self.envelope[o], 1e-12))
        improved = score < self.best_score
        if improved:
            self.best_score = score
            self.best_state = copy.deepcopy(self.net.state_dict())
        if math.isfinite(score):
            self.good_state = copy.deepcopy(self.net.state_dict())
        every = self.settings.tracking.figure_every
        if self.run is not None and preds is not None and every and self.step % every == 0:
            self._figure(preds)
        self.log(
            f"{tag}: validation score {score:.4g} ({', '.join(f'RMSE {o} {v:.3g}' for o, v in per.items())})"
            + (" *" if improved else "")
        )
        return improved

    def _figure(self, preds) -> None:
        t = np.arange(len(self.va.y[0])) * self.rom.dt_at(self.rom.at_mach(self.va.mach[0]))
        f = self.f_va[0]  # the network's scaled loads -> physical
        truth = {o: self.va.y[0][:, j] / f for j, o in enumerate(self.rom.outputs)}
        pred = {"ROM": {o: preds[0][:, j] / f for j, o in enumerate(self.rom.outputs)}}
        fig = plots.time_history(t, truth, pred, channels=self.rom.outputs, title=f"validation: {self.va.names[0]}")
        self.run.figure("val/prediction", fig, self.step)

    def _histograms(self) -> None:
        if self.run is not None:
            self.run.histogram("rbf/centers", self.net.rbf.centers.detach(), self.step)
            self.run.histogram("rbf/width", self.net.rbf.beta.detach(), self.step)

    # -- initialisation -----------------------------------------------------------------------
    @torch.no_grad()
    def initialise(self) -> None:
        t0 = time.perf_counter()
        x, y = self.teacher_data()
        tc = self.settings.training
        best = (math.inf, None, None)
        if self.strategy.transfer:
            # warm-start: the secondary's centres and widths stay; its head is the first candidate
            coef = self.net.head_coef()  # (F, p), as set_head takes it
            score, _, _ = self.validate()
            self.log(f"init: the secondary's network as it is: validation score {score:.4g}")
            best = (score, coef.clone(), None)
        else:
            self.net.rbf.initialise(
                self.net.rbf_input(x),
                seed=self.settings.seed,
                width_scale=tc.width_scale,
                lloyd_steps=tc.lloyd_steps,
            )
        phi, yw = self._weighted(self.net.features(x), y)  # (N, F), (N, p)
        gram = phi.T @ phi
        rhs = phi.T @ yw
        scale = torch.diagonal(gram).mean()
        ridge_best = (math.inf, float(tc.ridge[0]))
        for lam in tc.ridge:
            coef = _ridge(gram, rhs, float(lam) * scale)
            self.net.set_head(coef)
            score, per, _ = self.validate()
            self.log(f"init: ridge {float(lam):.0e}: validation score {score:.4g}")
            if score < best[0] or best[1] is None:
                best = (score, coef, float(lam))
            if score < ridge_best[0]:
                ridge_best = (score, float(lam))
        self.net.set_head(best[1])
        # the ridge of the later head solves: the best of the re-solved heads (a warm start may
        # keep the secondary's own head, which no ridge made here)
        self.ridge = best[2] if best[2] is not None else ridge_best[1]
        # the same shrinkage per sample, for losses that are means: lam * mean(diag(Phi^T Phi)) / N
        self.penalty = float(self.ridge * scale / phi.shape[0])
        self.times["init"] = time.perf_counter() - t0
        centres = "the secondary's centres" if self.strategy.transfer else "k-means++ centres"
        head = "the secondary's head kept" if best[2] is None else f"ridge {self.ridge:.0e}"
        self.log(f"init: {centres} ({self.net.n_centers}), {head} chosen on validation ({self.times['init']:.2f} s)")
        self._record_validation("init")
        self._histograms()
        self.phase_scores.append({"phase": "init", "best_score": self.best_score})

    # -- phases -------------------------------------------------------------------------------
    def _restore_good(self, opt, why: str) -> None:
        self.net.load_state_dict(self.good_state if self.good_state is not None else self.best_state)
        for g in opt.param_groups:
            g["lr"] *= 0.5
        self.lr_scale *= 0.5
        self.log(f"{why}: restored the last good state and halved the learning rate (scale {self.lr_scale:g})")

    def _ridge_solve(
        self, x: torch.Tensor, y: torch.Tensor, schedule: bool = True
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Head coefficients (F, p) by ridge on the features of x, and the features (N, F);
        differentiable in the RBF parameters. ``schedule=False``: one head for every Mach number
        (:meth:`NARX.features`)."""
        phi, yw = self._weighted(self.net.features(x, schedule), y)  # rows scaled by sqrt(weight)
        gram = phi.T @ phi
        return _ridge(gram, phi.T @ yw, float(self.ridge) * torch.diagonal(gram).mean().detach()), phi

    @torch.no_grad()
    def _refresh_head(self) -> None:
        if getattr(self, "_head_stale", False):
            coef, _ = self._ridge_solve(self._x_teacher, self._y_teacher)
            self.net.set_head(coef)
            self._head_stale = False

    def fit(self, resume: dict | None = None, save=None) -> TrainingResult:
        """Run initialisation (unless resuming) and every phase.

        Args:
            resume: the ``training`` dict of a ``last.pt`` to continue from.
            save: callable(kind, training_state) that writes checkpoints ("last" / "best").
        """
        phases = self.settings.training.phases
        start_phase, start_epoch = 0, 0
        self.lr_scale = 1.0
        bad = 0
        opt_state = None
        self._unsaved, self.checkpointed = None, resume is not None
        if resume is None:
            self.initialise()
            if save:
                st = self._state(0, 0, None, 0)
                save("best", st)
                save("last", st)  # so that --resume works from the first checkpoint on
                self.checkpointed = True
        else:
            self._load_state(resume)
            start_phase, start_epoch = int(resume["phase"]), int(resume["epoch"])
            bad = int(resume["bad"])
            opt_state = resume.get("optimizer")
            self.log(f"resumed at phase {start_phase}, epoch {start_epoch}")
        try:
            self._run_phases(phases, start_phase, start_epoch, resume, opt_state, bad, save)
        except KeyboardInterrupt:
            # Ctrl-C: keep the state of the last completed epoch (a consistent point that --resume
            # continues from exactly), then let the caller report the interruption
            if save and self._unsaved is not None:
                save("last", self._unsaved)
                st = self._unsaved
                self.log(
                    f"interrupted: saved last.pt at phase {st['phase']}, epoch {st['epoch']}; continue with --resume"
                )
            elif self.checkpointed:
                self.log("interrupted: last.pt holds the last completed epoch; continue with --resume")
            raise
        if self.best_state is not None:
            self.net.load_state_dict(self.best_state)
        if save:
            save("last", self._state(len(phases), 0, None, 0))
        return TrainingResult(self.rom, self.best_score, self.phase_scores, self.history, self.times)

    def _run_phases(self, phases, start_phase: int, start_epoch: int, resume, opt_state, bad: int, save) -> None:
        def first_epoch_of(pi: int) -> int:
            return start_epoch if pi == start_phase else 0

        plan = Plan(
            [
                (f"{ph.kind}_{pi}", self._epoch_work(ph, ep))
                for pi, ph in enumerate(phases)
                if pi >= start_phase
                for ep in range(first_epoch_of(pi), ph.epochs)
            ]
        )
        # one bar over the whole fit, in seconds, so that its ETA covers every phase left
        bar = self.run.progress(total=None, desc="training", unit="s") if self.run else None
        try:
            self._phases_loop(phases, start_phase, first_epoch_of, resume, opt_state, bad, save, plan, bar)
        finally:
            if bar is not None:
                bar.close()

    def _epoch_work(self, ph, ep: int) -> float:
        """Work of epoch ``ep`` of phase ``ph`` in that phase's unit (:class:`rbfnet.tracking.Plan`): 1 per
        teacher epoch or output-error solve; per free epoch the steps of its rollouts, n + horizon (the
        windows run as one batch, so a rollout's time grows with its length, far less with the batch)."""
        if not isinstance(ph, typed.FreePhase):
            return 1.0
        return float(self.net.n_lags + (ph.horizon(ep) or max(int(v) for v in self.len_tr)))

    def _tick(self, plan, bar, seconds: float, desc: str) -> None:
        plan.done(seconds)
        if bar is not None:
            bar.set_description_str(desc, refresh=False)
            bar.total = round(plan.elapsed + plan.remaining(), 1)
            bar.update(seconds)

    def _phases_loop(self, phases, start_phase, first_epoch_of, resume, opt_state, bad, save, plan, bar) -> None:
        tc = self.settings.training
        start_epoch = first_epoch_of(start_phase)
        for pi in range(start_phase, len(phases)):
            ph = phases[pi]
            kind = ph.kind
            t0 = time.perf_counter()
            fresh = not (pi == start_phase and resume is not None)
            if fresh and self.best_state is not None:
                # every phase refines the kept (best validated) model, not the last state of the
                # previous phase: teacher forcing can fit one step better and free-run worse
                self.net.load_state_dict(self.best_state)
                self._head_stale = False
            if kind == "output-error":
                if first_epoch_of(pi) < 1:  # one solve: done once, also across a resume
                    self._output_error(ph, pi, save)
                    self._tick(plan, bar, time.perf_counter() - t0, kind)
                self._finish_phase(pi, kind, t0)
                bad = 0
                continue
            variant = epochs.variant(ph)
            epoch_of, lbfgs = epochs.EPOCHS[variant], variant == ("free", "lbfgs")
            # variable projection moves the centres and widths alone: the head is their ridge solve
            params = self.net.rbf.parameters() if variant == ("teacher", "ridge") else self.net.parameters()
            if lbfgs:
                opt = torch.optim.LBFGS(
                    params, lr=1.0, max_iter=ph.steps_per_epoch, history_size=20, line_search_fn="strong_wolfe"
                )
            else:
                opt = torch.optim.Adam(params, lr=float(ph.lr))
            if pi == start_phase and opt_state is not None:
                opt.load_state_dict(opt_state)
            if kind == "teacher":
                self._x_teacher, self._y_teacher = self.teacher_data()
            n_epochs = ph.epochs
            first = start_epoch if pi == start_phase else 0
            for ep in range(first, n_epochs):
                t_ep = time.perf_counter()
                lr = float(ph.lr) * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * ep / max(n_epochs, 1))))
                loss = epoch_of(self, opt, ph, ep, lr)
                if isinstance(ph, typed.FreePhase) and len(ph.horizons) > 1:
                    # a curriculum: the loss grows with the windows, shown beside it
                    self._scalar("free/horizon", ph.horizon(ep) or max(self.len_tr))
                self.step += 1
                self._scalar(f"{kind}/loss", loss)
                if not lbfgs:  # L-BFGS's step length is its line search's, not a schedule: no flat 1
                    self._scalar(f"{kind}/lr", opt.param_groups[0]["lr"])
                last_epoch = ep + 1 == n_epochs
                validated = (ep + 1) % tc.validate_every == 0 or last_epoch
                if validated:
                    improved = self._record_validation(f"{kind} epoch {ep + 1}/{n_epochs}")
                    self._histograms()
                    bad = 0 if improved else bad + 1
                # the state after every epoch: written at validations, and on Ctrl-C in between
                self._unsaved = self._state(pi, ep + 1, opt, bad)
                if validated:
                    self._save_validated(save, improved)
                self._tick(plan, bar, time.perf_counter() - t_ep, f"{kind} {ep + 1}/{n_epochs}")
                if validated:
                    if bad >= tc.patience:
                        self.log(f"{kind}: early stopping after {bad} validations without improvement")
                        plan.skip(f"{kind}_{pi}")
                        break
            self._refresh_head()
            self._finish_phase(pi, kind, t0)
            bad = 0

    def _finish_phase(self, pi: int, kind: str, t0: float) -> None:
        self.times[f"{kind}_{pi}"] = time.perf_counter() - t0
        self.phase_scores.append(
            {"phase": f"{kind}_{pi}", "best_score": self.best_score, "seconds": self.times[f"{kind}_{pi}"]}
        )
        self.log(
            f"phase {pi} ({kind}) done in {self.times[f'{kind}_{pi}']:.1f} s; best validation score {self.best_score:.4g}"
        )

    def _output_error(self, ph: typed.OutputErrorPhase, pi: int, save) -> None:
        """The head solved for the free-run error of whole training maneuvers (:mod:`rbfnet.response`),
        each ridge of ``ph.ridge`` tried on validation; the best joins the kept models like an epoch."""
        t = lambda a: torch.as_tensor(a, device=self.device, dtype=self.dtype)  # noqa: E731
        rom = self.rom
        runs = [(t(rom.u_norm(u)), t(rom.y_norm(y))) for u, y in zip(self.tr.u, self.tr.y)]
        # each output's error in the validation score's units: RMSE / envelope
        cw = t([rom.y_norm.std[j] / max(self.envelope[o], 1e-12) for j, o in enumerate(rom.outputs)])
        L = np.asarray(self.len_tr, dtype=float)
        equal = self.settings.training.history_weight == "equal"
        G, b, _ = response.normal_equations(self.net, runs, cw, L.mean() / L if equal else None)
        n_feat = G.shape[0] // self.net.n_out
        before = copy.deepcopy(self.net.state_dict())
        best = (math.inf, None, None)
        for lam in ph.ridge:
            response.set_head(self.net, response.solve(G, b, float(lam), n_feat))
            score, _, _ = self.validate()
            self.log(f"output-error: ridge {float(lam):.0e}: validation score {score:.4g}")
            if score < best[0]:
                best = (score, copy.deepcopy(self.net.state_dict()), float(lam))
        self.net.load_state_dict(best[1] if best[1] is not None else before)
        self.step += 1
        improved = self._record_validation(
            f"output-error (ridge {best[2]:.0e})" if best[1] is not None else "output-error (every ridge diverged)"
        )
        self._unsaved = self._state(pi, 1, None, 0)
        self._save_validated(save, improved)

    def _save_validated(self, save, improved: bool) -> None:
        """After a validation: last.pt (and best.pt if it improved) from the state just taken."""
        if save:
            save("last", self._unsaved)
            if improved:
                save("best", self._unsaved)
            self.checkpointed = True
        self._unsaved = None

    # -- resumable state ----------------------------------------------------------------------
    def _state(self, phase: int, epoch: int, opt, bad: int) -> dict:
        return {
            "phase": phase,
            "epoch": epoch,
            "bad": bad,
            "step": self.step,
            # a copy: Adam and L-BFGS update their buffers in place after this epoch
            "optimizer": copy.deepcopy(opt.state_dict()) if opt is not None else None,
            "generator": self.gen.get_state(),
            "torch_rng": torch.get_rng_state(),
            "best_score": self.best_score,
            "best_state": self.best_state,
            "good_state": self.good_state,
            "current_state": copy.deepcopy(self.net.state_dict()),
            "lr_scale": self.lr_scale,
            "ridge": getattr(self, "ridge", None),
            "penalty": getattr(self, "penalty", 0.0),
            "phase_scores": self.phase_scores,
            "times": self.times,
            "history": {k: [[int(s), float(v)] for s, v in vals] for k, vals in self.history.items()},
        }

    def _load_state(self, st: dict) -> None:
        self.net.load_state_dict(st["current_state"])
        self.gen.set_state(st["generator"])
        torch.set_rng_state(st["torch_rng"])
        self.best_score = float(st["best_score"])
        self.best_state = st["best_state"]
        self.good_state = st["good_state"]
        self.lr_scale = float(st["lr_scale"])
        self.ridge = st.get("ridge")
        self.penalty = float(st.get("penalty") or 0.0)
        self.step = int(st["step"])
        self.phase_scores = list(st.get("phase_scores") or [])
        self.times = dict(st.get("times") or {})
        self.history = {k: [(int(s), float(v)) for s, v in vals] for k, vals in (st.get("history") or {}).items()}
