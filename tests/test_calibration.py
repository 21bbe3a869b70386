"""The state model's constants fitted on training loads (rbfnet.aero.calibration, model.states_fit):
recovery of a known B-L model's constants from its own loads, what the fit refuses, and the config's
checks."""

from __future__ import annotations

import numpy as np
import pytest

from rbfnet import config
from rbfnet import maneuvers as mv
from rbfnet.aero import calibration, states
from rbfnet.aero.beddoes import params_at
from rbfnet.conditions import Condition
from rbfnet.data.source import simulate_histories

COND = Condition(mach=0.3, chord_m=1.0)
# two motions through stall, each with a vortex passage (tau_v runs past T_vl) and reattachment
STALLS = (
    "harmonic-pitch:alpha0_deg=12,amp_deg=7,freq_hz=1.5,duration_s=1.4",
    "harmonic-pitch:alpha0_deg=8,amp_deg=10,freq_hz=2.5,duration_s=0.8",
)
#: a B-L model whose time constants are not the published table's (T_f 3, T_vl 7): the data's
KNOWN = {"tf": 2.1, "tvl": 5.95}


def _histories(constants: dict) -> list:
    motions = [mv.parse(s).sample(4e-3) for s in STALLS]
    return simulate_histories(states.model_for(constants), motions, COND)


def _rms(hists: list, constants: dict) -> float:
    """RMS error of the state model with ``constants`` on the histories' CN and Cm, each over its span."""
    model = states.model_for(constants, keep=False)
    res = []
    for h in hists:
        loads = model.simulate([h.motion()], COND)
        for o in ("CN", "Cm"):
            y = h.frame[o].to_numpy()
            span = np.ptp(np.concatenate([g.frame[o].to_numpy() for g in hists]))
            res.append((getattr(loads, o)[0, : len(y)] - y) / span)
    return float(np.sqrt(np.mean(np.concatenate(res) ** 2)))


def test_the_fit_recovers_the_constants_of_the_model_that_made_the_loads():
    hists = _histories(KNOWN)
    published = params_at(0.3, "published")
    assert (published.tf, published.tvl) == (3.0, 7.0)
    assert _rms(hists, {}) > 0.01  # the published table is visibly off these loads
    got = calibration.fit(hists, ("CN", "Cm"), COND, ["tf", "tvl"])
    assert set(got) == {"tf", "tvl"}
    # Powell's search stops at a relative step of about 1e-3 in each constant
    np.testing.assert_allclose([got["tf"], got["tvl"]], [KNOWN["tf"], KNOWN["tvl"]], rtol=5e-3)
    assert _rms(hists, got) < 1e-3 * _rms(hists, {})


def test_the_fit_of_constants_the_loads_do_not_move_stays_at_the_table():
    # loads made with the published table: a fit of T_f and S1 starts at the optimum and stays there
    hists = _histories({})
    got = calibration.fit(hists, ("CN", "Cm"), COND, ["tf", "s1"])
    p = params_at(0.3, "published")
    np.testing.assert_allclose([got["tf"], got["s1"]], [p.tf, p.s1], rtol=2e-3)


def test_the_fit_refuses_unknown_constants_and_loads_the_model_does_not_compute():
    hists = _histories({})
    with pytest.raises(ValueError, match=r"unknown constants \['t_f'\]"):
        calibration.fit(hists, ("CN",), COND, ["t_f"])
    with pytest.raises(ValueError, match="named twice"):
        calibration.fit(hists, ("CN",), COND, ["tf", "tf"])
    with pytest.raises(ValueError, match="no constants"):
        calibration.fit(hists, ("CN",), COND, [])
    with pytest.raises(ValueError, match="none is a load"):
        calibration.fit(hists, ("CT",), COND, ["tf"])


@pytest.mark.parametrize(
    "model, match",
    [
        ({"states_fit": ["tf"]}, "set model.states"),
        ({"states": "beddoes-leishman", "states_fit": "tf"}, "list of distinct constant names"),
        ({"states": "beddoes-leishman", "states_fit": ["tf", "tf"]}, "list of distinct constant names"),
    ],
)
def test_config_refuses_a_fit_without_a_state_model_or_of_a_malformed_list(model, match):
    with pytest.raises(config.ConfigError, match=match):
        config.resolve({"model": model})
    assert config.resolve({})["model"]["states_fit"] == []
