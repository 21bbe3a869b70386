"""The typed config (rbfnet.settings) against the documented defaults and the resolved dict."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from rbfnet import config, settings
from rbfnet.conditions import Condition

ROOT = Path(__file__).resolve().parents[1]

SECTIONS = {
    "data": settings.DataSettings,
    "model": settings.ModelSettings,
    "fusion": settings.FusionSettings,
    "training": settings.TrainingSettings,
    "tracking": settings.TrackingSettings,
}


def _names(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_the_classes_declare_exactly_the_documented_keys():
    # the defaults and their comments live in DEFAULTS_YAML; the classes may not drift from them
    doc = yaml.safe_load(config.DEFAULTS_YAML)
    assert _names(settings.Settings) == set(doc)
    assert _names(Condition) == set(doc["condition"])
    for key, cls in SECTIONS.items():
        assert _names(cls) == set(doc[key]), key
    assert _names(settings.ExecutorSettings) == set(doc["data"]["executor"])
    for kind, cls in settings.PHASES.items():
        own = _names(cls) - ({"epochs"} if kind == "output-error" else set())  # one solve: epochs is fixed
        assert own == config.PHASE_KEYS[kind], kind


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_reads_into_the_same_values(path):
    cfg = config.load(path)
    st = settings.of(cfg)

    def same(typed, raw, where):
        if dataclasses.is_dataclass(typed):
            for f in dataclasses.fields(typed):
                if f.name in raw:
                    same(getattr(typed, f.name), raw[f.name], f"{where}.{f.name}")
        elif isinstance(raw, list):
            assert isinstance(typed, tuple) and len(typed) == len(raw), where
            for i, (a, b) in enumerate(zip(typed, raw)):
                same(a, b, f"{where}[{i}]")
        else:
            assert typed == raw and type(typed) is type(raw), where

    same(st, cfg, path.name)
    assert isinstance(st.condition, Condition) and st.condition.velocity_mps > 0


def test_a_key_missing_from_an_old_checkpoint_takes_its_default():
    cfg = config.resolve({"data": {"dt_s": 0.002}})
    del cfg["training"]["history_weight"]  # a config stored before the key existed
    del cfg["training"]["phases"][1]["clip"]
    st = settings.of(cfg)
    assert st.training.history_weight == "samples"
    assert st.training.phases[1].clip == 1.0
    assert st.data.dt_s == 0.002


def test_phases_are_typed_by_kind_and_give_their_horizons():
    cfg = config.resolve(
        {
            "model": {"rbf_lags": 0},
            "training": {
                "phases": [
                    {"kind": "teacher", "epochs": 3},
                    {"kind": "free", "epochs": 8, "horizons": [16, 64, 0]},
                    {"kind": "output-error"},
                ]
            },
        }
    )
    teacher, free, oe = settings.of(cfg).training.phases
    assert isinstance(teacher, settings.TeacherPhase) and teacher.solver == "ridge" and teacher.epochs == 3
    assert isinstance(oe, settings.OutputErrorPhase) and oe.epochs == 1
    assert oe.ridge == tuple(config.OUTPUT_ERROR_DEFAULTS["ridge"])
    # stage = epoch * len(horizons) // epochs: epochs 0-2 -> 16, 3-5 -> 64, 6-7 -> 0 (whole maneuvers)
    assert [free.horizon(e) for e in range(8)] == [16, 16, 16, 64, 64, 64, 0, 0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        free.epochs = 2
