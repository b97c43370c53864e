"""The speed/depth Kalman filter + RTS smoother."""

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from tagpipe.errors import MissingSensorError, TagpipeError
from tagpipe.stages.fusion import FusionConfig, SpeedModel, SpeedObservation, fuse
from tagpipe.stages.fusion.speed import smooth_speed, truncated_normal_moments

DEG = math.pi / 180


def test_truncated_normal_moments():
    m, s = truncated_normal_moments(np.array([0.0, 5.0, -3.0]), np.array([1.0, 0.5, 1.0]))
    assert m[0] == pytest.approx(math.sqrt(2 / math.pi))
    assert s[0] == pytest.approx(math.sqrt(1 - 2 / math.pi))
    assert m[1] == pytest.approx(5.0) and s[1] == pytest.approx(0.5)
    assert 0 < m[2] < 0.5 and 0 < s[2] < 1.0                # far below zero: small but positive


def _profile(fs=10.0, duration=600.0, speed=2.0, pitch_deg=None, seed=0, noise=0.03):
    t = np.arange(0, duration, 1 / fs)
    pitch = np.zeros_like(t) if pitch_deg is None else pitch_deg(t) * DEG
    u = np.full_like(t, speed) if np.isscalar(speed) else speed(t)
    depth = 50 + np.cumsum(-u * np.sin(pitch)) / fs
    depth = depth + np.random.default_rng(seed).normal(0, noise, t.size)
    return t, pitch, u, depth


def _run(t, pitch, depth, fs=10.0, **kw):
    return smooth_speed(t, pitch, fs, depth, fs, t[0],
                        model=SpeedModel(depth_noise_std_m=0.03), **kw)


def test_steady_descent_recovers_speed():
    t, pitch, u, depth = _profile(pitch_deg=lambda t: -40 + 0 * t)
    res = _run(t, pitch, depth)
    core = slice(100, -100)
    assert np.sqrt(np.mean((res.speed_mps[core] - 2.0) ** 2)) < 0.05
    assert np.all(res.speed_std_mps[core] < 0.15)


def test_level_swimming_carries_speed_with_growing_bounded_sigma():
    # dive at 40° for 100 s then level for 500 s: speed unobservable from depth
    pitch_fn = lambda t: np.where(t < 100, -40.0, 0.0)  # noqa: E731
    t, pitch, u, depth = _profile(pitch_deg=pitch_fn, duration=600)
    res = _run(t, pitch, depth)
    g = res.time_s
    sigma_dive = res.speed_std_mps[(g > 50) & (g < 90)].mean()
    # the pitch step at 100 s is a manoeuvre (σ_U × up to 3 for a few seconds); once that extra
    # spread has relaxed over a few τ, σ grows with the unobserved level stretch
    after = (g > 125) & (g < 170)
    sigma_level = res.speed_std_mps[g > 200]
    assert sigma_dive < 0.15
    assert np.all(np.diff(res.speed_std_mps[after]) >= -1e-9)   # grows after the dive ...
    assert np.all(sigma_level < 1.2) and sigma_level.max() > 3 * sigma_dive   # ... but bounded
    assert np.all(res.speed_mps > 0) and np.isfinite(res.speed_mps).all()
    # the level stretch relaxes toward the speed learnt while diving, not the prior
    assert abs(res.speed_mps[g > 300].mean() - 2.0) < 0.3


def test_speed_never_negative_even_when_depth_contradicts_pitch():
    # pitch slightly nose-up while depth increases: the linear posterior would go negative
    t = np.arange(0, 300, 0.1)
    pitch = np.full_like(t, 3 * DEG)
    depth = 10 + 0.1 * t
    res = _run(t, pitch, depth)
    assert np.all(res.speed_mps > 0) and np.all(res.speed_std_mps > 0)


def test_gaps_are_missing_measurements_never_nan_into_filterpy(monkeypatch):
    seen = []
    original = KalmanFilter.update

    def spy(self, z, R=None, H=None):
        seen.append(z is None or bool(np.isfinite(z).all()))
        return original(self, z, R=R, H=H)

    monkeypatch.setattr(KalmanFilter, "update", spy)
    t, pitch, u, depth = _profile(pitch_deg=lambda t: -30 + 0 * t)
    depth[2000:3000] = np.nan                                    # 100 s without depth
    pitch[4000:4100] = np.nan                                    # 10 s without pitch
    res = _run(t, pitch, depth)
    assert seen and all(seen)
    g = res.time_s
    in_gap = (g > 230) & (g < 270)
    assert res.speed_std_mps[in_gap].mean() > 2 * res.speed_std_mps[(g > 100) & (g < 180)].mean()
    assert np.isfinite(res.speed_mps).all() and np.isfinite(res.speed_std_mps).all()
    assert abs(np.mean(res.speed_mps[(g > 300) & (g < 390)]) - 2.0) < 0.1


def test_speed_observations_pin_level_speed():
    t, pitch, u, depth = _profile(speed=lambda t: 1.5 + 0.5 * np.sin(2 * np.pi * t / 300),
                                  duration=900)
    obs = SpeedObservation("speed_sensor", t, u + np.random.default_rng(1).normal(0, 0.05, t.size),
                           np.full(t.size, 0.1))
    res = _run(t, pitch, depth, observations=(obs,))
    truth = np.interp(res.time_s, t, u)
    assert np.sqrt(np.mean((res.speed_mps - truth) ** 2)) < 0.05
    assert res.n_speed_obs["speed_sensor"] == res.time_s.size


def _deployment_without(name):
    from tagpipe.synth import dolphin_scenario, synthesize

    dep = synthesize(dolphin_scenario(duration_s=120, seed=4)).deployment
    sensors = {k: v for k, v in dep.sensors.items() if k != name}
    return dep.replace(sensors=sensors, source_path="some/dir/tag.nc")


def test_missing_depth_is_a_clear_error_naming_the_file():
    dep = _deployment_without("depth")
    with pytest.raises(MissingSensorError) as err:
        fuse(dep)
    assert isinstance(err.value, TagpipeError)
    assert "some/dir/tag.nc" in str(err.value) and "depth" in str(err.value)
    out = fuse(dep, FusionConfig(estimate_speed=False))        # attitude alone still works
    assert np.isnan(out.speed_mps).all() and np.isfinite(out.pitch_rad).all()


def test_missing_magnetometer_gives_attitude_without_heading_and_a_warning():
    out = fuse(_deployment_without("M"))
    assert np.isnan(out.heading_rad).all()
    assert np.isfinite(out.pitch_rad).all() and np.isfinite(out.speed_mps).all()
    assert out.record.heading_reference == "none"
    assert any("magnetometer" in w for w in out.warnings)


def test_missing_accelerometer_is_a_clear_error():
    with pytest.raises(MissingSensorError, match="accelerometer"):
        fuse(_deployment_without("A"))


def test_speed_sensor_is_used_when_present():
    from tagpipe.synth import dolphin_scenario, synthesize

    res = synthesize(dolphin_scenario(duration_s=900, seed=5, speed_sensor=True))
    out = fuse(res.deployment)
    truth = res.truth.interp("speed_mps", out.time_s)
    assert out.record.speed_observations["speed_sensor"] > 0
    assert np.sqrt(np.mean((out.speed_mps - truth) ** 2)) / truth.mean() < 0.05


def test_config_is_validated_with_key_paths():
    from tagpipe.errors import ConfigError

    with pytest.raises(ConfigError, match="fusion.orientation"):
        FusionConfig(orientation="sideways")
    with pytest.raises(ConfigError, match="fusion.smoother.rate_hz"):
        FusionConfig(smoother=SpeedModel(rate_hz=0.0))
    assert FusionConfig().as_dict()["smoother"]["speed_time_constant_s"] == 5.0
