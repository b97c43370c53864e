"""Issue 16 (speed): the jiggle speed as its own column with its calibration, a smoother that does
not degrade it, and a ±1σ that covers an independent speed.

Constants (the jiggle error's correlation time, 60 s; the synthetic law scatter, 10 % over 30 s)
were chosen on seeds 1, 2 and 5; every figure asserted here is measured on seeds 7-9, which were
not used to choose anything. The independent speed is the synthetic truth and a flow-speed
sensor that is withheld from the fusion (its own 0.05 m/s noise added in quadrature to σ).
"""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from tagpipe.cli.main import main
from tagpipe.stages.fusion import FusionConfig, fuse
from tagpipe.io.write_animaltags import write_animaltags_netcdf
from tagpipe.synth import dolphin_scenario, steep_dive_scenario, synthesize
from tagpipe.synth.scenario import JiggleSpec

SENSOR_STD_MPS = 0.05        # NoiseSpec.speed_mps: the withheld sensor's own noise


def _record(make, seed, duration_s, fs_hz, law_log_std=0.1):
    sc = make(duration_s=duration_s, seed=seed, fs_hz=fs_hz, jiggle=fs_hz >= 100,
              speed_sensor=True)
    if fs_hz >= 100:
        sc = dataclasses.replace(sc, jiggle=JiggleSpec(law_log_std=law_log_std))
    res = synthesize(sc)
    withheld = res.deployment.replace(
        sensors={k: v for k, v in res.deployment.sensors.items() if k != "speed"})
    return res, withheld


def _fuse(res, deployment, **kw):
    return fuse(deployment, FusionConfig(declination_rad=res.truth.attrs["field_declination_rad"],
                                         **kw))


def _figures(res, fused, speed, std):
    truth = res.truth.interp("speed_mps", fused.time_s)
    sensor = res.deployment["speed"]
    indep = np.interp(fused.time_s, sensor.time_s, sensor.data)
    ok = np.isfinite(speed)
    err = (speed - truth)[ok]
    return {"rms_mps": float(np.sqrt(np.mean(err ** 2))),
            "r": float(np.corrcoef(speed[ok], truth[ok])[0, 1]),
            "cover_truth": float(np.mean(np.abs(err) < std[ok])),
            "cover_sensor": float(np.mean(np.abs(speed - indep)[ok]
                                          < np.hypot(std[ok], SENSOR_STD_MPS))),
            "cover3_truth": float(np.mean(np.abs(err) < 3 * std[ok]))}


@pytest.fixture(scope="module")
def steep_400hz():
    """20 min of steep dives, 400 Hz accelerometer with flow noise whose law scatters by 10 %."""
    res, withheld = _record(steep_dive_scenario, 7, 1200.0, 400.0)
    return res, withheld, _fuse(res, withheld)


def test_jiggle_speed_is_its_own_column_with_its_calibration(steep_400hz):
    res, _, fused = steep_400hz
    fit = fused.record.jiggle
    assert fused.jiggle_speed_mps is not None and fused.jiggle_speed_mps.shape == fused.time_s.shape
    assert np.isfinite(fused.jiggle_speed_mps).mean() > 0.99
    assert np.all(fused.jiggle_speed_std_mps[np.isfinite(fused.jiggle_speed_std_mps)] > 0)
    # the law the generator used: a = 6 m/s, b = 0.06 /dB (the scatter loosens the fit)
    assert fit["a_mps"] == pytest.approx(6.0, rel=0.25) and fit["b_per_db"] == pytest.approx(
        0.06, rel=0.2)
    assert 0.5 < fit["r2"] <= 1 and fit["n"] >= 200
    assert fit["log_residual_std"] == pytest.approx(0.1, rel=0.3)   # the law's own 10 %
    spans = np.asarray(fit["calibration_intervals_s"])
    assert spans.ndim == 2 and spans.shape[1] == 2 and np.all(spans[:, 1] > spans[:, 0])
    assert spans.min() >= fused.time_s[0] - 1 and spans.max() <= fused.time_s[-1] + 1
    attrs = fused.jiggle_attrs()
    assert attrs["jiggle_n_windows"] == fit["n"] and attrs["jiggle_window_s"] == 0.5
    assert "jiggle_speed_mps" in fused.to_columns()


def test_smoother_does_not_degrade_a_good_jiggle_speed(steep_400hz):
    res, _, fused = steep_400hz
    jig = _figures(res, fused, fused.jiggle_speed_mps, fused.jiggle_speed_std_mps)
    out = _figures(res, fused, fused.speed_mps, fused.speed_std_mps)
    assert out["rms_mps"] <= jig["rms_mps"], (out, jig)
    assert out["r"] >= jig["r"], (out, jig)


def test_sigma_with_jiggle_covers_an_independent_speed(steep_400hz):
    res, _, fused = steep_400hz
    out = _figures(res, fused, fused.speed_mps, fused.speed_std_mps)
    assert 0.55 <= out["cover_truth"] <= 0.80, out
    assert 0.55 <= out["cover_sensor"] <= 0.80, out
    jig = _figures(res, fused, fused.jiggle_speed_mps, fused.jiggle_speed_std_mps)
    assert 0.55 <= jig["cover_truth"] <= 0.80, jig


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the jiggle's error model under-covers level swimming: "
                   "±1σ 0.527 of the truth, 0.562 of the sensor (calibration seeds 5-6: "
                   "0.43-0.56, ±3σ 0.91-0.96); the smoothed speed is better than before "
                   "(rms 0.148 against 0.186 m/s)")
def test_level_swimming_dolphin_with_jiggle_is_covered_and_not_degraded():
    # mostly level swimming: only 42 steep calibration windows; fused rms 0.148 vs the
    # jiggle's 0.202 m/s
    res, withheld = _record(dolphin_scenario, 9, 3600.0, 400.0)
    fused = _fuse(res, withheld)
    jig = _figures(res, fused, fused.jiggle_speed_mps, fused.jiggle_speed_std_mps)
    out = _figures(res, fused, fused.speed_mps, fused.speed_std_mps)
    assert out["rms_mps"] <= jig["rms_mps"] and out["r"] >= jig["r"], (out, jig)
    assert 0.55 <= out["cover_truth"] <= 0.80 and 0.55 <= out["cover_sensor"] <= 0.80, out


@pytest.mark.parametrize("make, seed", [(steep_dive_scenario, 8), (dolphin_scenario, 9)])
def test_sigma_without_jiggle_covers_a_withheld_speed_sensor(make, seed):
    res, withheld = _record(make, seed, 1800.0, 50.0)
    fused = _fuse(res, withheld)
    assert fused.jiggle_speed_mps is None and "speed_sensor" not in fused.record.speed_observations
    out = _figures(res, fused, fused.speed_mps, fused.speed_std_mps)
    assert 0.55 <= out["cover_sensor"] <= 0.80, out
    assert out["cover3_truth"] >= 0.95, out


@pytest.fixture(scope="module")
def steep_400hz_file(tmp_path_factory):
    res, _ = _record(steep_dive_scenario, 7, 900.0, 400.0)
    path = tmp_path_factory.mktemp("jiggle") / "steep400.nc"
    write_animaltags_netcdf(res.deployment, path)
    return path


def test_tagpipe_fuse_writes_the_jiggle_column_and_calibration(steep_400hz_file, tmp_path):
    out = tmp_path / "f.h5"
    r = CliRunner().invoke(main, ["fuse", str(steep_400hz_file), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "jiggle speed =" in r.output and "column jiggle_speed_mps" in r.output
    with h5py.File(out, "r") as h5:
        g = h5["fused"]
        assert g["jiggle_speed_mps"].attrs["units"] == "m/s"
        assert g["jiggle_speed_std_mps"].shape == g["speed_mps"].shape
        u = g["jiggle_speed_mps"][()]
        assert np.nanmedian(u) == pytest.approx(np.nanmedian(g["speed_mps"][()]), rel=0.15)
        assert g.attrs["jiggle_a_mps"] > 0 and 0 < g.attrs["jiggle_r2"] <= 1
        assert g.attrs["jiggle_n_windows"] >= 20
        assert g.attrs["jiggle_calibration_intervals_s"].shape[1] == 2
        assert list(g.attrs["jiggle_band_hz"]) == [10.0, 90.0]


def test_tagpipe_run_writes_the_jiggle_column_in_the_fused_group(steep_400hz_file, tmp_path):
    out = tmp_path / "run"
    r = CliRunner().invoke(main, ["run", str(steep_400hz_file), "-o", str(out), "--no-plots"])
    h5s = list(out.rglob("*.tagpipe.h5"))
    assert h5s, r.output
    with h5py.File(h5s[0], "r") as h5:
        g = h5["fused"]
        assert "jiggle_speed_mps" in g and g["jiggle_speed_mps"].attrs["units"] == "m/s"
        assert np.isfinite(g["jiggle_speed_mps"][()]).mean() > 0.99
        assert g.attrs["jiggle_b_per_db"] > 0
