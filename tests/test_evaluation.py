"""Tests of rbfnet.evaluation (metrics of free-run predictions) and rbfnet.plots (figures)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import math  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rbfnet import evaluation as ev  # noqa: E402
from rbfnet import plots  # noqa: E402

N = 2000


def _period(n: int = N) -> np.ndarray:
    """One period of phase (rad), endpoint excluded: the polygon closes itself."""
    return np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ---------------------------------------------------------------- rmse, envelope


def test_rmse_known_values():
    assert ev.rmse(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0])) == 0.0
    # errors 3 and 4 -> sqrt((9 + 16) / 2)
    assert ev.rmse(np.array([3.0, 0.0]), np.array([0.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    assert ev.rmse(np.ones(10), np.zeros(10)) == pytest.approx(1.0)


def test_rmse_shape_mismatch_raises():
    with pytest.raises(ValueError, match="shape"):
        ev.rmse(np.zeros(3), np.zeros(4))


def test_envelope_over_two_histories():
    h1 = {"CN": np.array([0.0, 1.0, 0.5]), "Cm": np.array([-0.1, 0.0, 0.05])}
    h2 = {"CN": np.array([-0.5, 0.2]), "Cm": np.array([0.02, 0.2])}
    env = ev.envelope([h1, h2])
    assert env["CN"] == pytest.approx(1.5)  # 1.0 - (-0.5)
    assert env["Cm"] == pytest.approx(0.3)  # 0.2 - (-0.1)
    # a single history gives its own range, smaller than the joint one
    assert ev.envelope([h1])["CN"] == pytest.approx(1.0)


def test_envelope_missing_channel_raises():
    with pytest.raises(ValueError, match="Cm"):
        ev.envelope([{"CN": np.zeros(3)}])


# ---------------------------------------------------------------- loop area


def test_loop_area_circle_counter_clockwise_is_pi():
    t = _period()
    assert ev.loop_area(np.cos(t), np.sin(t)) == pytest.approx(np.pi, abs=1e-3)


def test_loop_area_circle_with_repeated_end_point():
    t = np.linspace(0.0, 2.0 * np.pi, N)  # endpoint included: zero-length closing edge
    assert ev.loop_area(np.cos(t), np.sin(t)) == pytest.approx(np.pi, abs=1e-3)


def test_loop_area_clockwise_is_minus_pi():
    t = _period()
    assert ev.loop_area(np.cos(t), -np.sin(t)) == pytest.approx(-np.pi, abs=1e-3)


@pytest.mark.parametrize("a, b", [(2.0, 0.5), (0.1, 0.3)])
def test_loop_area_ellipse(a, b):
    t = _period()
    # offset far from the origin, as a CN-alpha loop would be: the area must not depend on it
    alpha = 0.3 + a * np.cos(t)
    y = 1.2 + b * np.sin(t)
    assert ev.loop_area(alpha, y) == pytest.approx(np.pi * a * b, rel=1e-4)


def test_loop_area_of_a_line_is_zero():
    t = _period()
    alpha = np.cos(t)
    assert ev.loop_area(alpha, 2.0 * alpha) == pytest.approx(0.0, abs=1e-12)


def test_loop_area_of_two_cycles_adds_up():
    t = np.linspace(0.0, 4.0 * np.pi, 2 * N, endpoint=False)
    assert ev.loop_area(np.cos(t), np.sin(t)) == pytest.approx(2.0 * np.pi, abs=2e-3)


def test_loop_area_error_self_is_zero():
    t = np.linspace(0.0, 6.0 * np.pi, 3 * N, endpoint=False)
    y = np.sin(t) + 0.1 * np.sin(2 * t)
    assert ev.loop_area_error(np.cos(t), y, y, N) == 0.0


@pytest.mark.parametrize("phi", [0.3, 1.0, 2.0])
def test_loop_area_error_phase_shift_matches_analytic(phi):
    # 3 cycles, the first with a start transient: only the last cycle may count
    t = np.linspace(0.0, 6.0 * np.pi, 3 * N, endpoint=False)
    alpha = np.cos(t)
    truth = np.sin(t)
    pred = np.sin(t + phi)
    pred[: N // 2] += 5.0 * np.exp(-t[: N // 2])  # transient; would change the area if included
    # area of (cos t, sin(t + phi)) over one cycle is pi cos(phi); truth's is pi
    expected = abs(np.pi * math.cos(phi) - np.pi)
    assert ev.loop_area_error(alpha, pred, truth, N) == pytest.approx(expected, abs=1e-3)


def test_loop_area_error_bad_period_raises():
    x = np.zeros(10)
    with pytest.raises(ValueError, match="period_steps"):
        ev.loop_area_error(x, x, x, 11)


# ---------------------------------------------------------------- metrics


def _history(n: int = 200, phi: float = 0.0) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 4.0 * np.pi, n, endpoint=False)
    return {"CN": 0.5 + np.sin(t + phi), "Cm": -0.02 + 0.05 * np.cos(t + phi)}


def test_metrics_columns_and_normalisation():
    truth = _history()
    pred = {"CN": truth["CN"] + 0.1, "Cm": truth["Cm"] - 0.01}
    env = {"CN": 4.0, "Cm": 0.5}
    rows = ev.metrics("sine", pred, truth, env)
    assert [r["channel"] for r in rows] == ["CN", "Cm"]
    assert all(list(r) == list(ev.COLUMNS) for r in rows)
    cn, cm = rows
    assert cn["maneuver"] == "sine"
    assert cn["rmse"] == pytest.approx(0.1)
    assert cn["max_error"] == pytest.approx(0.1)
    assert cn["nrmse_envelope"] == pytest.approx(0.1 / 4.0)
    assert cm["nrmse_envelope"] == pytest.approx(0.01 / 0.5)
    own = truth["CN"].max() - truth["CN"].min()
    assert cn["nrmse_own"] == pytest.approx(0.1 / own)
    # no alpha/period: no loop metric
    assert math.isnan(cn["loop_area_error"]) and math.isnan(cm["loop_area_error"])


def test_metrics_nrmse_own_nan_for_constant_truth():
    n = 50
    truth = {"CN": np.full(n, 0.3), "Cm": np.full(n, -0.01)}
    pred = {"CN": np.full(n, 0.4), "Cm": np.full(n, -0.01)}
    rows = ev.metrics("hold", pred, truth, {"CN": 1.0, "Cm": 0.1})
    assert math.isnan(rows[0]["nrmse_own"]) and math.isnan(rows[1]["nrmse_own"])
    assert rows[0]["rmse"] == pytest.approx(0.1)
    assert rows[0]["nrmse_envelope"] == pytest.approx(0.1)


def test_metrics_skip_drops_warm_start():
    truth = _history()
    pred = {c: v.copy() for c, v in truth.items()}
    pred["CN"][:10] += 3.0  # error only in the first 10 samples
    env = {"CN": 2.0, "Cm": 0.1}
    with_err = ev.metrics("m", pred, truth, env)[0]
    assert with_err["rmse"] > 0.5 and with_err["max_error"] == pytest.approx(3.0)
    clean = ev.metrics("m", pred, truth, env, skip=10)[0]
    assert clean["rmse"] == 0.0 and clean["max_error"] == 0.0
    # skipping fewer samples keeps part of the error
    assert ev.metrics("m", pred, truth, env, skip=9)[0]["max_error"] == pytest.approx(3.0)


def test_metrics_loop_area_error_with_alpha():
    n_per, cycles = 400, 3
    t = np.linspace(0.0, 2.0 * np.pi * cycles, n_per * cycles, endpoint=False)
    alpha = np.radians(10.0) + np.radians(5.0) * np.cos(t)
    truth = {"CN": np.sin(t), "Cm": 0.1 * np.sin(t)}
    pred = {"CN": np.sin(t + 1.0), "Cm": 0.1 * np.sin(t)}
    rows = ev.metrics("pitch", pred, truth, {"CN": 2.0, "Cm": 0.2}, alpha=alpha, period_steps=n_per, skip=n_per)
    a = np.radians(5.0)
    assert rows[0]["loop_area_error"] == pytest.approx(a * np.pi * (1.0 - math.cos(1.0)), rel=1e-3)
    assert rows[1]["loop_area_error"] == pytest.approx(0.0, abs=1e-12)


def test_metrics_missing_channel_names_maneuver_and_channel():
    truth = _history()
    pred = {"CN": truth["CN"]}
    with pytest.raises(ValueError, match=r"'ramp'.*'Cm'"):
        ev.metrics("ramp", pred, truth, {"CN": 1.0, "Cm": 1.0})
    with pytest.raises(ValueError, match=r"'ramp'.*'Cm'"):
        ev.metrics("ramp", truth, {"CN": truth["CN"]}, {"CN": 1.0, "Cm": 1.0})


def test_metrics_shape_mismatch_names_maneuver_and_channel():
    truth = _history()
    pred = {"CN": truth["CN"][:-1], "Cm": truth["Cm"]}
    with pytest.raises(ValueError, match=r"'ramp'.*'CN'.*shape"):
        ev.metrics("ramp", pred, truth, {"CN": 1.0, "Cm": 1.0})


# ---------------------------------------------------------------- tables


def _rows():
    env = {"CN": 2.0, "Cm": 0.1}
    truth = _history()
    rows = []
    for i, name in enumerate(["sine_k0.1", "ramp|fast", "plunge"]):
        pred = {c: v + 0.01 * (i + 1) for c, v in truth.items()}
        rows += ev.metrics(name, pred, truth, env)
    return rows


def test_table_and_summary():
    df = ev.table(_rows())
    assert list(df.columns) == list(ev.COLUMNS)
    assert len(df) == 6
    s = ev.summary(df)
    assert list(s["channel"]) == ["CN", "Cm"]
    for m in ("rmse", "nrmse_envelope", "nrmse_own"):
        assert f"{m}_median" in s.columns and f"{m}_max" in s.columns
    cn = s[s["channel"] == "CN"].iloc[0]
    assert cn["rmse_median"] == pytest.approx(0.02)
    assert cn["rmse_max"] == pytest.approx(0.03)
    assert cn["nrmse_envelope_max"] == pytest.approx(0.03 / 2.0)
    assert cn["n_maneuvers"] == 3
    assert cn["worst_maneuver"] == "plunge"


def test_format_table_rows_columns_names():
    df = ev.table(_rows())
    text = ev.format_table(df)
    lines = text.splitlines()
    assert len(lines) == 2 + len(df)  # header, rule, rows
    assert lines[0].split() == list(ev.COLUMNS)
    for name in ("sine_k0.1", "ramp|fast", "plunge"):
        assert name in text
    assert "nan" in text  # loop_area_error without alpha
    # fixed width: every body line is as long as the rule, except for stripped trailing blanks
    assert all(len(line) <= len(lines[1]) for line in lines)
    s_lines = ev.format_table(ev.summary(df)).splitlines()
    assert len(s_lines) == 2 + 2


def test_to_markdown_structure():
    df = ev.table(_rows())
    md = ev.to_markdown(df)
    lines = md.splitlines()
    assert len(lines) == 2 + len(df)
    ncol = len(ev.COLUMNS)
    sep = lines[1]
    assert sep.startswith("|") and set(sep) <= set("|-:")
    assert sep.count("---") == ncol
    for name in ("sine_k0.1", "plunge"):
        assert name in md
    assert "ramp\\|fast" in md  # a '|' in a cell is escaped, not a column break
    for line in lines:
        # unescaped pipes: ncol + 1 per row
        assert line.replace("\\|", "").count("|") == ncol + 1
    s_md = ev.to_markdown(ev.summary(df), floatfmt=".2f")
    assert len(s_md.splitlines()) == 2 + 2
    assert "0.02" in s_md


# ---------------------------------------------------------------- plots


def _legend_count(ax) -> int:
    leg = ax.get_legend()
    return 0 if leg is None else len(leg.get_texts())


def _plot_data(n: int = 120):
    t = np.linspace(0.0, 1.0, n)
    truth = {"CN": np.sin(2 * np.pi * t), "Cm": 0.05 * np.cos(2 * np.pi * t)}
    preds = {
        "low only": {c: v + 0.05 for c, v in truth.items()},
        "high only": {c: 0.9 * v for c, v in truth.items()},
        "fused": {c: v + 0.01 for c, v in truth.items()},
    }
    return t, truth, preds


def test_time_history_axes_and_legends():
    t, truth, preds = _plot_data()
    fig = plots.time_history(t, truth, preds, title="sine", moment_ref_xc=0.25)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 4  # each channel, then its residual
    for ax, c in zip(fig.axes[::2], ("CN", "Cm")):
        assert _legend_count(ax) == 1 + len(preds)
        assert c in ax.get_ylabel()
    assert fig.axes[2].get_ylabel() == "Cm (-) about 0.25c"
    for ax, c in zip(fig.axes[1::2], ("CN", "Cm")):
        assert ax.get_ylabel() == f"error {c} (-)"
        # the residual of each prediction: prediction - truth, exactly
        for line, p in zip(ax.get_lines(), preds.values()):
            np.testing.assert_allclose(line.get_ydata(), p[c] - truth[c], rtol=0, atol=1e-15)
    assert fig.axes[-1].get_xlabel() == "t (s)"
    one = plots.time_history(t, truth, {"rom": preds["fused"]}, channels=("Cm",), residual=False)
    assert len(one.axes) == 1 and _legend_count(one.axes[0]) == 2


def test_time_history_missing_channel_raises():
    t, truth, preds = _plot_data()
    with pytest.raises(ValueError, match="Cm"):
        plots.time_history(t, truth, {"rom": {"CN": truth["CN"]}})


def test_loops_axes_units_and_degrees():
    t, truth, preds = _plot_data()
    alpha = np.radians(10.0 + 5.0 * np.cos(2 * np.pi * t))
    fig = plots.loops(alpha, truth, preds)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.get_xlabel() == "alpha (deg)"
        assert _legend_count(ax) == 1 + len(preds)
        x = ax.get_lines()[0].get_xdata()
        assert x.min() == pytest.approx(5.0, abs=0.1) and x.max() == pytest.approx(15.0, abs=1e-9)


def test_training_curves_skips_bad_values():
    history = {
        "teacher/loss": [(0, 1.0), (10, 0.1), (20, float("nan")), (30, 0.0), (40, 0.01)],
        "val/rmse_CN": [(0, 0.5), (20, float("inf")), (40, 0.2)],
        "val/broken": [(0, -1.0), (10, 0.0)],  # nothing drawable
    }
    fig = plots.training_curves(history, title="run")
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert _legend_count(ax) == 2
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert list(lines["teacher/loss"].get_xdata()) == [0, 10, 40]
    assert list(lines["val/rmse_CN"].get_ydata()) == [0.5, 0.2]
    empty = plots.training_curves({"x": [(0, -1.0)]})
    assert len(empty.axes) == 1 and _legend_count(empty.axes[0]) == 0


def test_fidelity_comparison_rmse_in_legend():
    t, truth, preds = _plot_data()
    fig = plots.fidelity_comparison(t, truth, preds)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    texts = [tx.get_text() for tx in fig.axes[0].get_legend().get_texts()]
    assert len(texts) == 1 + len(preds)
    assert texts[0] == "time-marching"
    assert texts[1] == "low only (RMSE 0.05)"
    assert texts[3] == "fused (RMSE 0.01)"
    expected = ev.rmse(preds["high only"]["CN"], truth["CN"])
    assert texts[2] == f"high only (RMSE {expected:.3g})"


def test_save_writes_png_and_plotting_leaves_pyplot_alone(tmp_path):
    """rbfnet's figures are not pyplot's (no backend chosen or changed, nothing to close); a pyplot
    figure given to save() is closed after it is written."""
    import matplotlib

    backend, open_before = matplotlib.get_backend(), plt.get_fignums()
    t, truth, preds = _plot_data()
    fig = plots.time_history(t, truth, preds)
    out = plots.save(fig, tmp_path / "new" / "dir" / "th.png")
    assert out == tmp_path / "new" / "dir" / "th.png"
    data = out.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == open_before and matplotlib.get_backend() == backend
    mine = plt.figure()
    plots.save(mine, tmp_path / "p.png")
    assert mine.number not in plt.get_fignums()
