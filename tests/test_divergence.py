"""Forced model divergence (issue 10): an absurd input in one segment of the tag-driven run flags
that segment's strokes ``model_invalid`` and leaves every other stroke as it was.

A 24-s window of a synthetic dolphin record runs in three 8-s segments (quasi-steady fluke, coarse
steps) through :func:`tagpipe.stages.dynamics.run_model` and :func:`tagpipe.stages.energetics.core.
stroke_energetics_table`, once as estimated and once with the bending amplitude scaled by 10³
inside the middle segment's core, before the next segment's warm-up starts (so only that segment
sees it).  The segments start afresh from the steady table, so the others must be bit-for-bit the
same.

Implausible inputs (an absurd target speed or gait frequency, a NaN bias) never reach the
integrator: :meth:`tagpipe.model.solve.driven.DrivenInputs.screened` repairs those knots for the run (so
the time step is the clean run's) and ``withdraw`` invalidates the segments that integrated one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tagpipe.stages.energetics import core as te
from tagpipe.run import pipeline
from tagpipe.stages.dynamics import DynamicsConfig, build_model, run_model
from tagpipe.model.errors import ModelInputError
from tagpipe.model.params import default_params
from tagpipe.stages.strokes.table import StrokeTable

WINDOW_S = (20.0, 44.0)
CONFIG = DynamicsConfig(segment_s=8.0, warmup_s=3.0, fluke_model="quasi-steady",
                        steps_per_cycle=50, stability_safety=0.95)


def _window(kin, t0, t1):
    sel = (kin.time_s >= t0) & (kin.time_s < t1)
    kw = {f.name: (getattr(kin, f.name)[sel] if isinstance(getattr(kin, f.name), np.ndarray)
                   else getattr(kin, f.name)) for f in dataclasses.fields(kin)}
    return type(kin)(**kw)


@pytest.fixture(scope="module")
def record():
    from tagpipe.stages.bending.core import BendingConfig, estimate_bending
    from tagpipe.stages.fusion import fuse
    from tagpipe.stages.strokes import detect_strokes
    from tagpipe.synth import dolphin_scenario, synthesize

    fused = fuse(synthesize(dolphin_scenario(120.0, seed=3)).deployment)
    found = detect_strokes(fused)
    # the gait law's amplitude: the windowed kinematics drop the tag estimate's strokes
    kin = _window(estimate_bending(fused, found, fluke_model="quasi-steady",
                                   config=BendingConfig(amplitude_source="gait-law")), *WINDOW_S)
    tab = found.strokes
    inside = (tab.t_start_s >= WINDOW_S[0]) & (tab.t_end_s <= WINDOW_S[1] - 0.1)
    strokes = StrokeTable({name: np.asarray(col)[inside] for name, col in tab.columns.items()})
    clean = run_model(kin, config=CONFIG)
    return fused, strokes, kin, clean


def _table(fused, strokes, model):
    mass, s_wet, rho = pipeline._animal_constants(build_model(default_params()))
    return te.stroke_energetics_table(strokes, fused, model, mass_kg=mass, wetted_area_m2=s_wet,
                                      water_density_kg_m3=rho, sensitivity=None)


def test_one_absurd_segment_flags_only_its_strokes(record):
    fused, strokes, kin, clean = record
    segs = clean.meta["segments"]
    assert len(segs) == 3 and clean.valid.all() and clean.meta["invalid_segments"] == []
    a = segs[1]["core_start_s"] + 0.5
    b = segs[2]["start_s"] - 0.2                        # the next segment's warm-up starts here
    assert b - a > 2.0
    amp = kin.amplitude_scale.copy()
    amp[(kin.time_s >= a) & (kin.time_s < b)] *= 1e3
    bad = run_model(dataclasses.replace(kin, amplitude_scale=amp), config=CONFIG)

    # the deployment goes on: one invalid segment, exactly its core invalid, the rest untouched
    assert bad.meta["invalid_segments"] == [1]
    core = (kin.time_s >= segs[1]["core_start_s"]) & (kin.time_s < segs[1]["core_end_s"])
    np.testing.assert_array_equal(bad.valid, ~core)
    for name in ("joint_torque_Nm", "joint_power_W", "thrust_N", "speed_mps"):
        np.testing.assert_array_equal(getattr(bad, name)[~core], getattr(clean, name)[~core])
        assert np.all(np.isfinite(getattr(bad, name)[~core]))

    ref, tab = _table(fused, strokes, clean), _table(fused, strokes, bad)
    assert len(tab) == len(ref) == len(strokes) >= 20
    touches = (tab.t_end_s > segs[1]["core_start_s"]) & (tab.t_start_s < segs[1]["core_end_s"])
    assert 5 <= touches.sum() < len(tab) - 5
    np.testing.assert_array_equal(tab.flagged("model_invalid"), touches | ref.flagged("model_invalid"))
    assert not ref.flagged("model_invalid").any()
    for name in te.MODEL_COLUMNS:
        col, col_ref = np.asarray(tab.columns[name]), np.asarray(ref.columns[name])
        assert np.all(np.isnan(col[touches])), name
        # stroke means come from one cumulative sum over the record, so the invalid segment's
        # samples change the rounding of the later strokes' means (measured 2e-12)
        np.testing.assert_allclose(col[~touches], col_ref[~touches], rtol=1e-9, atol=0,
                                   equal_nan=True, err_msg=name)
    # never a NaN without a flag
    for name in ("thrust_power_W", "joint_power_W", "positive_work_J", "model_speed_mps"):
        col = np.asarray(tab.columns[name])
        assert np.all(tab.quality[np.isnan(col)] & te.QUALITY_FLAGS["model_invalid"]), name


def _faulty(kin, field, value, t0, t1):
    """The kinematics with ``field`` set to ``value`` (a column of ``bias_rad``: joint 2) in
    [t0, t1) [s]."""
    arr = np.array(getattr(kin, field), dtype=float)
    sel = (kin.time_s >= t0) & (kin.time_s < t1)
    if arr.ndim == 2:
        arr[sel, 1] = value
    else:
        arr[sel] = value
    return dataclasses.replace(kin, **{field: arr})


@pytest.mark.parametrize("field, value", [("target_speed_mps", 1e3), ("spring_frequency_hz", 1e3),
                                          ("bias_rad", np.nan), ("target_speed_mps", np.nan)])
def test_implausible_input_in_one_segment_flags_only_it(record, field, value):
    """An absurd target speed or gait frequency (which would set the time step: the run would
    never end) or a NaN bias inside the middle segment: that segment invalid, its strokes flagged
    ``model_invalid``, everything else as in the clean run, and no longer than it."""
    import time

    from tagpipe.model.solve.driven import DrivenInputs

    fused, strokes, kin, clean = record
    segs = clean.meta["segments"]
    reach = DrivenInputs.SCREEN_REACH_S + 3 * clean.meta["knot_spacing_s"] + 0.1
    a = segs[1]["core_start_s"] + reach     # clear of segment 0's core ...
    b = segs[2]["start_s"] - reach          # ... and of segment 2's warm-up
    assert b - a > 1.0
    cpu0 = time.process_time()
    bad = run_model(_faulty(kin, field, value, a, b), config=CONFIG)
    cpu = time.process_time() - cpu0
    assert cpu < 3.0 * clean.meta["wall_time_s"] + 5.0     # the step is the clean run's
    assert bad.meta["dt_s"] == clean.meta["dt_s"] and bad.meta["steps"] == clean.meta["steps"]
    assert bad.meta["invalid_segments"] == [1] == bad.meta["implausible_input_segments"]
    assert any("implausible inputs" in w for w in bad.meta["warnings"])
    core = (kin.time_s >= segs[1]["core_start_s"]) & (kin.time_s < segs[1]["core_end_s"])
    np.testing.assert_array_equal(bad.valid, ~core)
    for name in ("joint_torque_Nm", "joint_power_W", "thrust_N", "speed_mps"):
        assert np.all(np.isnan(getattr(bad, name)[core])), name
        np.testing.assert_allclose(getattr(bad, name)[~core], getattr(clean, name)[~core],
                                   rtol=1e-9, atol=1e-9, err_msg=name)
    # the works continue across the withdrawn core without its contribution
    after = kin.time_s >= segs[2]["core_start_s"]
    w_bad, w_clean = bad.joint_positive_work_J[after], clean.joint_positive_work_J[after]
    np.testing.assert_allclose(np.diff(w_bad, axis=0), np.diff(w_clean, axis=0), rtol=1e-9,
                               atol=1e-6)
    assert np.all(np.isfinite(w_bad))

    ref, tab = _table(fused, strokes, clean), _table(fused, strokes, bad)
    touches = (tab.t_end_s > segs[1]["core_start_s"]) & (tab.t_start_s < segs[1]["core_end_s"])
    assert 5 <= touches.sum() < len(tab) - 5
    np.testing.assert_array_equal(tab.flagged("model_invalid"), touches)
    for name in ("thrust_power_W", "joint_power_W", "positive_work_J"):
        col, col_ref = np.asarray(tab.columns[name]), np.asarray(ref.columns[name])
        assert np.all(np.isnan(col[touches])), name
        np.testing.assert_allclose(col[~touches], col_ref[~touches], rtol=1e-9, err_msg=name)


def test_screen_repairs_knots_and_refuses_a_schedule_without_any():
    from tagpipe.model.solve.driven import DrivenInputs

    n = 40
    t = 0.04 * np.arange(n)
    base = dict(time_s=t, cycle_fraction=2.0 * t, amplitude_scale=np.ones(n),
                bias_rad=np.zeros((n, 3)), bias_gate=np.ones(n), frequency_hz=np.full(n, 2.0),
                target_speed_mps=np.linspace(2.0, 3.0, n), target_path_angle_rad=np.zeros(n))
    ok, bad = DrivenInputs.screened(2.5, **base)
    assert not bad.any() and np.array_equal(ok.target_speed_mps, base["target_speed_mps"])
    speed = base["target_speed_mps"].copy()
    speed[10:13] = [1e3, np.nan, -1.0]           # 10 L/s of a 2.5-m animal is 25 m/s
    freq = base["frequency_hz"].copy()
    freq[30] = 8.1                               # f·L = 20.25 m/s > 20
    fixed, bad = DrivenInputs.screened(2.5, **{**base, "target_speed_mps": speed,
                                               "frequency_hz": freq})
    np.testing.assert_array_equal(np.flatnonzero(bad), [10, 11, 12, 30])
    np.testing.assert_allclose(fixed.target_speed_mps, base["target_speed_mps"], rtol=1e-12)
    np.testing.assert_allclose(fixed.frequency_hz, 2.0)
    with pytest.raises(ModelInputError, match="target_speed_mps"):
        DrivenInputs.screened(2.5, **{**base, "target_speed_mps": np.full(n, np.nan)})
