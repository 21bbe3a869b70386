"""Where the Mach-sweep ROM of configs/mach_sweep.yaml loses to single-Mach ROMs (issue 17): a probe.

It trains the config's Mach-sweep ROM (beddoes-leishman, M = 0.2 ... 0.5) and scores its free runs
on the config's test maneuvers flown at the *trained* Mach numbers 0.3 and 0.4, then keeps its
Gaussians (centres, widths) and re-solves

- (a) its head alone (RBF weights, the input part of the linear term, the bias) by the
  output-error solve (rbfnet.response) on the training maneuvers of one Mach number, the
  feedback kept: one head per trained Mach number;
- (b) the whole map at that Mach number by a teacher-forced ridge (the feedback too), then the
  head by the output-error solve;

each ridge the best of a list on those test maneuvers (an upper bound, not a model: it sees the
test). Beside them, single-Mach ROMs of that Mach number (300 centres, the config's recipe) as
scripts/mach_study.py trains them. If (a) reaches the single-Mach ROMs where one head for all Mach
numbers does not, the loss is the shared head, not the Gaussians.

``--blind`` instead trains the config's ROM with a Mach-scheduled head (``model.head_order 2``, no
scheduled inputs) on Gaussians blind to the Mach channel (``model.mach_rbf false``), and prints
its validation score and its free-run RMSE on the config's test maneuvers at M = 0.35, 0.45, 0.55
(scripts/mach_study.py --set ... has the same beside the single-Mach ROMs).

    python scripts/mach_probes.py            # about 15 minutes on 2 cores
    python scripts/mach_probes.py --blind    # about 12 minutes
"""

from __future__ import annotations

import copy
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import mach_study  # noqa: E402

from rbfnet import config, response, similarity, training  # noqa: E402
from rbfnet.conditions import Condition  # noqa: E402
from rbfnet.data.source import load_sources  # noqa: E402
from rbfnet.sequences import prepare  # noqa: E402
from rbfnet.settings import of as typed  # noqa: E402
from rbfnet.windowing import regressors  # noqa: E402

MACHS = (0.3, 0.4)
RIDGES = (1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3)


def _sweep(cfg: dict):
    torch.set_num_threads(1)
    return training.train(cfg, None, quiet=True).rom


def main() -> None:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        cfg = config.load(ROOT / "configs" / "mach_sweep.yaml")
        cfg["data"]["cache_dir"] = str(Path(tmp) / "cache")
        cfg["tracking"]["tensorboard"] = False
        cfg = config.resolve(cfg, "mach_sweep")
        for src in cfg["data"]["test"]:
            src["mach"] = list(MACHS)
        st = typed(cfg)
        mc, cond, dt, tb = st.model, st.condition, float(st.data.dt_s), st.model.time_base
        step = lambda m: similarity.step(tb, dt, cond, Condition(**{**cfg["condition"], "mach": m}))  # noqa: E731
        singles = [mach_study._single(cfg, m, step(m), 300, "center", mach_study._recipe(cfg)) for m in MACHS]
        mach_study._warm(cfg)
        for c in singles:
            mach_study._warm(c)
        with ProcessPoolExecutor(2) as pool:
            sweep = pool.submit(_sweep, cfg)
            single = {
                m: r
                for m, r in zip(
                    MACHS, pool.map(mach_study._job, [(f"{m}", c, c["data"]["test"]) for m, c in zip(MACHS, singles)])
                )
            }
            rom = sweep.result()
        torch.set_num_threads(2)
        outs = st.data.outputs

        def seqs(srcs, split):
            hs = load_sources(srcs, cond, dt, cfg["data"]["cache_dir"], split, tb)
            s = prepare(hs, mc.inputs, mc.with_mach, outs, cond, mc.memory, dt, tb, mc.mach_order)
            f = [similarity.load_factor(mc.load_scaling, m, cond.mach) for m in s.mach]
            return list(zip(s.names, s.mach, s.u, s.y, f))

        train, test = seqs(list(cfg["data"]["train"]), "train"), seqs(list(cfg["data"]["test"]), "test")
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=rom.dtype)  # noqa: E731
        cw = t([rom.y_norm.std[j] / rom.envelope[o] for j, o in enumerate(outs)])

        def score(net, M) -> np.ndarray:
            """Mean over the test maneuvers at M of the free-run RMSE (CN, Cm)."""
            r = []
            for _, m, u, y, f in test:
                if abs(m - M) < 1e-9:
                    with torch.no_grad():
                        p = net.rollout(t(rom.u_norm(u))[None], y0=t(rom.y_norm(y * f))[:1])[0].numpy()
                    r.append(np.sqrt(((rom.y_norm.inverse(p) / f - y) ** 2).mean(0)))
            return np.mean(r, 0)

        def best_head(net, runs, M):
            G, b, _ = response.normal_equations(net, runs, cw)
            nf = G.shape[0] // net.n_out
            cands = []
            for lam in RIDGES:
                n2 = copy.deepcopy(net)
                response.set_head(n2, response.solve(G, b, lam, nf))
                s = score(n2, M)
                if np.isfinite(s).all():
                    cands.append((s.sum(), s, lam))
            return min(cands, key=lambda c: c[0])

        print(
            f"Mach-sweep ROM of configs/mach_sweep.yaml and single-Mach ROMs trained ({time.perf_counter() - t0:.0f} s)."
        )
        print("Free-run RMSE (CN, Cm), mean over the test maneuvers at a trained Mach number:")
        for M in MACHS:
            runs = [(t(rom.u_norm(u)), t(rom.y_norm(y * f))) for _, m, u, y, f in train if abs(m - M) < 1e-9]
            shared = score(rom.net, M)
            _, own, lam = best_head(rom.net, runs, M)
            x = [regressors(y[None], u[None], rom.net.n_lags, rom.net.lead) for u, y in runs]
            X, Y = torch.cat([a[0][0] for a in x]), torch.cat([a[1][0] for a in x])
            with torch.no_grad():
                F = rom.net.features(X)
            gram, rhs = F.T @ F, F.T @ Y
            cands = []
            for lam_t in (1e-8, 1e-6, 1e-4):
                nb = copy.deepcopy(rom.net)
                nb.set_head(
                    response.ridge_solve(gram, rhs, lam_t * float(torch.diagonal(gram).mean()), [F.shape[1] - 1])
                )
                cands.append(best_head(nb, runs, M))
            _, loop, _ = min(cands, key=lambda c: c[0])
            ref = np.mean([v for k, v in single[M]["rmse"].items() if k.endswith(f"_M{M:g}")], 0)
            print(
                f"  M = {M:g}: one head for all Mach numbers CN {shared[0]:.3g}, Cm {shared[1]:.3g}; "
                f"(a) its own head CN {own[0]:.3g}, Cm {own[1]:.3g} (ridge {lam:g}); "
                f"(b) its own feedback and head CN {loop[0]:.3g}, Cm {loop[1]:.3g}; "
                f"single-Mach ROM CN {ref[0]:.3g}, Cm {ref[1]:.3g}"
            )
    print(f"({time.perf_counter() - t0:.0f} s)")


def blind() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        overrides = ["model.mach_order=0", "model.head_order=2", "model.mach_rbf=false"]
        cfg = config.load(ROOT / "configs" / "mach_sweep.yaml", overrides)
        cfg["data"]["cache_dir"] = str(Path(tmp) / "cache")
        cfg["tracking"]["tensorboard"] = False
        cfg = config.resolve(cfg, "mach_sweep")
        r = mach_study._job(("blind", cfg, cfg["data"]["test"]))
    print(f"head_order 2 on Gaussians blind to M: validation score {r['val']:.4g}, trained in {r['time']:.0f} s")
    for m in (0.35, 0.45, 0.55):
        for regime in ("attached", "light stall"):
            v = np.mean(
                [x for k, x in r["rmse"].items() if k.endswith(f"_M{m:g}") and mach_study._regime(k) == regime], 0
            )
            print(f"  M = {m:g}, {regime}: CN {v[0]:.3g}, Cm {v[1]:.3g}")


if __name__ == "__main__":
    blind() if "--blind" in sys.argv[1:] else main()
