"""Bounds on the work an input may ask for (rbfnet.limits): defaults, overrides from the
environment, and what the checks that use them say."""

from __future__ import annotations

import pytest

from rbfnet import cli, config, limits
from rbfnet import maneuvers as mv


def test_defaults_and_overrides(monkeypatch):
    monkeypatch.delenv("RBFNET_MAX_SAMPLES", raising=False)
    assert limits.get("samples") == 5_000_000 == mv.MAX_SAMPLES
    monkeypatch.setenv("RBFNET_MAX_SAMPLES", "20_000_000")
    assert limits.get("samples") == 20_000_000
    monkeypatch.setenv("RBFNET_MAX_SAMPLES", " ")
    assert limits.get("samples") == 5_000_000
    for bad in ("abc", "0", "-5", "1e6"):
        monkeypatch.setenv("RBFNET_MAX_SAMPLES", bad)
        with pytest.raises(ValueError, match="RBFNET_MAX_SAMPLES=.*must be a positive integer"):
            limits.get("samples")
    with pytest.raises(KeyError, match="no limit 'sample'"):
        limits.get("sample")


def test_every_limit_is_read_where_it_is_checked(monkeypatch):
    spec = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=2"
    assert len(mv.parse(spec).sample(1e-3)) == 2001
    monkeypatch.setenv("RBFNET_MAX_SAMPLES", "1000")
    with pytest.raises(mv.ManeuverError, match=r"more than the 1,000 one history may hold .*RBFNET_MAX_SAMPLES raises"):
        mv.parse(spec).sample(1e-3)
    monkeypatch.setenv("RBFNET_MAX_CENTERS", "50")
    with pytest.raises(config.ConfigError, match=r"model.n_centers = 96 is above the 50 .*RBFNET_MAX_CENTERS"):
        config.resolve({})
    monkeypatch.setenv("RBFNET_MAX_LAGS", "3")
    monkeypatch.delenv("RBFNET_MAX_CENTERS")
    with pytest.raises(config.ConfigError, match=r"model.n_lags = 4 is above the 3 .*RBFNET_MAX_LAGS"):
        config.resolve({})
    monkeypatch.delenv("RBFNET_MAX_LAGS")
    # a data file resampled to the ROM step: checked before the grid is allocated
    import pandas as pd

    from rbfnet.data.history import DataError, History

    frame = pd.DataFrame({"t_s": [0.0, 1.0, 2.0], "theta_deg": [0.0, 1.0, 0.0], "h_m": [0.0] * 3})
    hist = History(frame, {}, "long.csv")
    monkeypatch.delenv("RBFNET_MAX_SAMPLES")
    assert len(hist.resample(1e-3).frame) == 2001
    with pytest.raises(DataError, match=r"long.csv.*more than the 1,000 one history may hold .*RBFNET_MAX_SAMPLES"):
        monkeypatch.setenv("RBFNET_MAX_SAMPLES", "1000")
        hist.resample(1e-3)
    monkeypatch.setenv("RBFNET_MAX_YAML_NODES", "10")
    with pytest.raises(Exception, match=r"more than 10 values.*RBFNET_MAX_YAML_NODES"):
        config.parse_yaml("a: &x [1, 2, 3, 4]\nb: [*x, *x, *x]\n")


def test_a_bad_limit_is_one_line_at_the_command_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("RBFNET_MAX_SAMPLES", "lots")
    spec = "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2"
    argv = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec]
    rc = cli.main([*argv, "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "RBFNET_MAX_SAMPLES='lots'" in err[0], err
    assert not (tmp_path / "out").exists()
    monkeypatch.setenv("RBFNET_MAX_SAMPLES", "10000000")  # raised: the same command runs
    assert cli.main([*argv, "--out", str(tmp_path / "out"), "--quiet"]) == 0
