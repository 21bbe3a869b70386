"""scripts/fusion_curves.py's verdict on issue 16's target: computed from the points, picked by
validation, never by the test."""

from __future__ import annotations

import pytest
from conftest import load_script


@pytest.fixture(scope="module")
def fc():
    return load_script("fusion_curves")


REF = {"CN": 1.0e-3, "Cm": 1.0e-4}


def _point(where, cost, cn, cm, val, high_cn=4.0e-3, high_cm=4.0e-4):
    return (where, cost, {"CN": cn, "Cm": cm, "val": val}, {"CN": high_cn, "Cm": high_cm})


def test_the_verdict_is_the_validation_pick_and_names_what_meets_on_the_test(fc):
    points = [
        _point("a", 0.35, 3.0e-3, 3.0e-4, val=0.001),  # validation's pick: 3x the reference
        _point("b", 0.35, 1.2e-3, 1.4e-4, val=0.002),  # within 1.4x, 2.9x better than high only
        _point("c", 0.60, 1.0e-3, 1.0e-4, val=0.0001),  # best everywhere, but too dear
    ]
    text = fc._verdict(points, REF)
    assert "is not met by the fused ROM that validation picks among those 2: a (35% of the cost): 3.00x" in text
    assert "The closest to the reference on the test: b (35% of the cost): 1.40x" in text
    assert "2.86x better than high only" in text
    assert text.endswith("1 of the 2 meet it on the test: b.")


def test_a_pick_within_both_ratios_meets_it_and_one_ratio_alone_does_not(fc):
    assert "is met by the fused ROM" in fc._verdict([_point("b", 0.40, 1.5e-3, 1.5e-4, val=0.1)], REF)
    # within 1.5x of the reference, but only 1.33x better than high only in Cm
    near = _point("d", 0.2, 1.0e-3, 1.5e-4, val=0.1, high_cm=2.0e-4)
    assert "is not met by" in fc._verdict([near], REF)
    assert fc._verdict([_point("e", 0.41, 1.0e-3, 1.0e-4, val=0.1)], REF).startswith("No fused ROM costs 40%")


def test_every_design_of_a_study_buys_the_same_expensive_seconds(fc):
    from rbfnet import maneuvers as mv

    for key, designs in fc.DESIGNS.items():
        seconds = {d: sum(mv.parse(s).duration_s for s in specs) for d, (_, specs) in designs.items()}
        assert set(seconds.values()) == {3.0}, (key, seconds)


def test_where_fusion_pays_is_the_cheapest_rom_near_the_reference_in_both_channels(fc):
    points = [
        _point("dear", 0.8, 1.0e-3, 1.0e-4, val=0.1),
        _point("cheap but off in Cm", 0.3, 1.0e-3, 1.6e-4, val=0.1),
        _point("cheapest near", 0.5, 1.4e-3, 1.5e-4, val=0.1),
    ]
    highs = [("all but one", 0.9, {"CN": 1.2e-3, "Cm": 1.1e-4}), ("few", 0.2, {"CN": 9e-3, "Cm": 9e-4})]
    text = fc._where_it_pays(points, highs, REF)
    assert "the cheapest fused ROM: cheapest near at 50% of the cost (1.40x, 1.50x)" in text
    assert text.endswith("less than all the expensive data: all but one at 90% of the cost (1.20x, 1.10x).")
    assert fc._where_it_pays(points[:2], highs[1:], REF).endswith(
        "cheapest high-only ROM on less than all the expensive data: none."
    )


def test_why_names_what_the_target_asks_and_when_it_asks_to_beat_the_reference(fc):
    # high only at 1.2x / 1.3x the reference: 1.5x better than it is below the reference in both channels
    near_ref = _point("n", 0.36, 1.1e-3, 1.3e-4, val=0.1, high_cn=1.2e-3, high_cm=1.3e-4)
    far = _point("f", 0.30, 3.0e-3, 3.0e-4, val=0.1)  # high only 4x the reference: the 1.5x bound binds
    text = fc._why([near_ref, far], REF)
    # n needs min(1.5e-3, 8e-4) = 8e-4 in CN (1.375x too high), min(1.5e-4, 8.67e-5) in Cm (1.5x): f needs
    # 1.5e-3 / 1.5e-4 and is 2x too high in both; n is the nearer
    assert "the fused ROM nearest to it, n, needs RMSE CN 8.00e-04, Cm 8.67e-05" in text
    assert "1.50x too high in Cm" in text
    assert "below the reference's own RMSE in CN and Cm" in text
    assert text.endswith("The lowest of any fused ROM there, channel by channel: CN 1.10x, Cm 1.30x the reference's.")
    assert "below the reference's own" not in fc._why([far], REF)
    # per test motion where both carry them
    by_f = {**far[2], "by": {"m1": {"CN": 1.0e-3, "Cm": 4.0e-4}, "m2": {"CN": 5.0e-3, "Cm": 2.0e-4}}}
    by_r = {**REF, "by": {"m1": {"CN": 1.0e-3, "Cm": 1.0e-4}, "m2": {"CN": 1.0e-3, "Cm": 1.0e-4}}}
    assert "Its CN RMSE over the reference's, by test motion: `m1` 1.0x, `m2` 5.0x." in fc._why(
        [(far[0], far[1], by_f, far[3])], by_r
    )
    floor = {"the validation run": 0.25, "the shortest run": 0.16}
    text = fc._why([_point("e", 0.67, 1.0e-3, 1.0e-4, val=0.1)], REF, floor)
    assert text == (
        "Why no fused ROM is cheap enough: the cheapest costs 67% of the reference's; every fused ROM here pays "
        "the validation run 25%, the shortest run 16% (together 41%)."
    )


def test_gains_say_where_fusion_stops_paying(fc):
    def row(step, cost, high, fused):
        return {"step": step, "high_cost": cost, "high": high, ("s", "inputs"): fused[0], ("s", "residual"): fused[1]}

    rows = [
        # best: residual, min(4e-3 / 1e-3, 4e-4 / 2e-4) = 2x (inputs: min(2, 1) = 1x)
        row("few", 20.0, {"CN": 4e-3, "Cm": 4e-4}, [{"CN": 2e-3, "Cm": 4e-4}, {"CN": 1e-3, "Cm": 2e-4}]),
        row("all", 100.0, {"CN": 1e-3, "Cm": 1e-4}, [{"CN": 1e-3, "Cm": 0.8e-4}, {"CN": 2e-3, "Cm": 1e-4}]),
    ]
    text = fc._gains(rows, [("s", "inputs"), ("s", "residual")], 100.0)
    assert "few (high only 20% of the cost) 2.00x; all (high only 100% of the cost) 1.00x." in text
    assert text.endswith("Below 1.5x (fusion no longer pays as the target asks): all.")
    assert fc._gains(rows[:1], [("s", "residual")], 100.0).endswith("Fusion pays 1.5x or more at every step.")
