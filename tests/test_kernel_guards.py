"""Numerical faults end a segment, never a deployment (issue 16, Build 6).

A real pilot-whale record once failed after 150 s with ``ZeroDivisionError`` from the compiled
hybrid solve: a diverged segment had blade deflections so large that the mass matrix was
singular in floating point (a pivot exactly 0), yet every value was finite.  Here a crafted start
state of the same kind (blade modal deflections of 10¹⁰⁰ m) in one segment of a tag-driven run provokes
that zero pivot inside the compiled kernel, and a runaway-but-finite divergence is provoked with
the speed check switched off: each time only that segment is invalid (after its retry), only its
strokes are ``model_invalid``, and the rest of the run is bit-for-bit the clean one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tagpipe.stages.energetics import core as te
from tagpipe.run import pipeline
from tagpipe.stages.dynamics import DynamicsConfig, build_model, run_model
from tagpipe.stages.energetics.core import QUALITY_FLAGS
from tagpipe.model.solve import driven
from tagpipe.model.solve import kernels
from tagpipe.model.body import chain_rows
from tagpipe.model.solve import simulate as sim
from tagpipe.model.gait.law import BendingLaw
from tagpipe.model.gait.params import load_gait_params
from tagpipe.model.params import default_params
from tagpipe.model.solve.state_bounds import MAX_PITCH_RAD, runaway_rows
from tagpipe.model.swimmer import build_swimmer, evaluate
from tagpipe.stages.strokes.table import StrokeTable

needs_numba = pytest.mark.skipif(not kernels.kernel_available(), reason="numba is not installed")
WINDOW_S = (20.0, 44.0)
BLOWN_UP_M = 1e100       # blade modal deflection [m] that makes the compiled solve meet a zero pivot


def _batch(model, B=5):
    lay = sim.state_layout(model)
    y = sim.initial_state(model, B, speed_mps=np.linspace(1.5, 2.5, B))
    gait = BendingLaw.for_speed(np.full(B, 0.8), model.morphology.length_m, load_gait_params().gait)
    th, rate, acc = gait.evaluate(np.linspace(0.0, 0.4, B))
    return lay, y, th, rate, acc


def _eval(model, lay, y, th, rate, acc):
    return evaluate(model, y[:, lay.q_free], y[:, lay.qd_free], y[:, lay.hydro], th, rate, acc,
                    np.full(y.shape[0], 1.2))


@needs_numba
def test_compiled_solve_refuses_a_zero_pivot():
    A = np.array([[2.0, 1.0, 0.0], [4.0, 2.0, 0.0], [0.0, 0.0, 1.0]])    # rank 2: pivot 2 is 0
    x = np.zeros(3)
    assert not chain_rows.gaussian_solve(A.copy(), np.ones(3), x, 3)
    assert np.isnan(x).all()
    A = np.array([[2.0, 1.0], [1.0, 3.0]])
    assert chain_rows.gaussian_solve(A.copy(), np.array([3.0, 4.0]), x, 2)
    np.testing.assert_allclose(x[:2], [1.0, 1.0], rtol=1e-14)


@needs_numba
def test_zero_pivot_in_one_row_of_the_compiled_kernel_gives_only_that_row_nan():
    model = build_swimmer(default_params(), "ullt")
    lay, y, th, rate, acc = _batch(model)
    assert lay.n_modes > 0
    clean = _eval(model, lay, y, th, rate, acc)
    y[2, lay.modes] = BLOWN_UP_M
    fast = _eval(model, lay, y, th, rate, acc)      # raised ZeroDivisionError before
    others = np.array([0, 1, 3, 4])
    for name in ("qdd_free", "joint_torque_Nm", "fluke_force_N", "body_force_N"):
        np.testing.assert_array_equal(getattr(fast, name)[others], getattr(clean, name)[others])
    # the loads before the solve are finite; the solve itself refused the row
    assert np.isfinite(fast.body_force_N[2]).all() and np.isfinite(fast.fluke_force_N[2]).all()
    assert np.isnan(fast.qdd_free[2]).all() and np.isnan(fast.joint_torque_Nm[2]).all()
    # the state bounds flag the crafted row whatever its accelerations
    np.testing.assert_array_equal(runaway_rows(y, lay, model.morphology.length_m),
                                  [False, False, True, False, False])


def _hybrid_rows(M, h, Q, qdd_p):
    B, n = h.shape
    qdd, tau = np.empty((B, n - 3)), np.empty((B, 3))
    for r in range(B):
        chain_rows.hybrid_solve(M[r], h[r], Q[r], qdd_p[r], np.empty((n - 3, n - 3)), np.empty(n - 3),
                                qdd[r], tau[r])
    return qdd, tau


def test_hybrid_solve_gives_a_singular_row_nan():
    rng = np.random.default_rng(1)
    B, n = 4, 9                                   # 6 free coordinates and 3 prescribed joints
    G = rng.standard_normal((B, n, n))
    M = G @ np.swapaxes(G, 1, 2) + n * np.eye(n)
    h, Q, qdd_p = rng.standard_normal((B, n)), rng.standard_normal((B, n)), rng.standard_normal((B, 3))
    ref_q, ref_tau = _hybrid_rows(M, h, Q, qdd_p)
    # the solve satisfies M q̈ + h = Q + (0, τ)
    qq = np.concatenate([ref_q, qdd_p], axis=1)
    lhs = np.einsum("bij,bj->bi", M, qq) + h
    np.testing.assert_allclose(lhs[:, :6], Q[:, :6], atol=1e-10)
    np.testing.assert_allclose(lhs[:, 6:], Q[:, 6:] + ref_tau, atol=1e-10)
    M[1, :6, :6] = 0.0                            # singular free block in row 1
    qdd, tau = _hybrid_rows(M, h, Q, qdd_p)
    assert np.isnan(qdd[1]).all() and np.isnan(tau[1]).all()
    keep = [0, 2, 3]
    np.testing.assert_allclose(qdd[keep], ref_q[keep], rtol=1e-12)
    np.testing.assert_allclose(tau[keep], ref_tau[keep], rtol=1e-12)


def test_state_bounds_catch_finite_runaways_only():
    model = build_swimmer(default_params(), "ullt")
    lay = sim.state_layout(model)
    L = model.morphology.length_m
    assert lay.n_modes > 0
    y = sim.initial_state(model, 8, speed_mps=2.0, pitch_rad=0.3)
    nf = lay.n_free
    y[1, 2] = -78.0                       # the pilot whale's diverged pitch [rad]
    y[2, nf:nf + 2] = [1e7, -3e6]         # and its velocities [m/s]
    y[3, 3] = 3.5                         # fluke folded back beyond π
    y[4, nf + 3] = 250.0                  # fluke rate [rad/s]
    y[5, lay.modes.start] = 1.5 * L                     # blade deflection beyond a body length
    y[6, 2] = np.nan                      # non-finite: the finite check's business
    y[7, 2] = 0.99 * MAX_PITCH_RAD        # a steep loop, still inside
    np.testing.assert_array_equal(runaway_rows(y, lay, L),
                                  [False, True, True, True, True, True, False, False])


# ----------------------------------------------------------------------------- tag-driven run
@pytest.fixture(scope="module")
def record():
    from tagpipe.stages.bending.core import estimate_bending
    from tagpipe.stages.fusion import fuse
    from tagpipe.stages.strokes import detect_strokes
    from tagpipe.synth import dolphin_scenario, synthesize

    fused = fuse(synthesize(dolphin_scenario(120.0, seed=3)).deployment)
    found = detect_strokes(fused)
    kin = estimate_bending(fused, found, fluke_model="quasi-steady")
    sel = (kin.time_s >= WINDOW_S[0]) & (kin.time_s < WINDOW_S[1])
    kin = dataclasses.replace(kin, **{f.name: getattr(kin, f.name)[sel] for f in dataclasses.fields(kin)
                                      if isinstance(getattr(kin, f.name), np.ndarray)})
    tab = found.strokes
    inside = (tab.t_start_s >= WINDOW_S[0]) & (tab.t_end_s <= WINDOW_S[1] - 0.1)
    strokes = StrokeTable({name: np.asarray(col)[inside] for name, col in tab.columns.items()})
    return fused, strokes, kin


def _config(fluke):
    return DynamicsConfig(segment_s=8.0, warmup_s=3.0, min_segment_s=8.0, fluke_model=fluke,
                          steps_per_cycle=50, stability_safety=0.95, workers=1)


def _table(fused, strokes, model):
    mass, s_wet, rho = pipeline._animal_constants(build_model(default_params()))
    return te.stroke_energetics_table(strokes, fused, model, mass_kg=mass, wetted_area_m2=s_wet,
                                      water_density_kg_m3=rho, sensitivity=None)


def _check_only_middle_segment(fused, strokes, kin, clean, bad, fault):
    segs = clean.meta["segments"]
    assert len(segs) == 3 and clean.meta["invalid_segments"] == []
    assert bad.meta["invalid_segments"] == [1] and bad.meta["retried_segments"] == [1]
    seg = bad.meta["segments"][1]
    assert seg["fault"] == fault and seg["retried_dt_s"] == pytest.approx(0.5 * clean.meta["dt_s"])
    core = (kin.time_s >= segs[1]["core_start_s"]) & (kin.time_s < segs[1]["core_end_s"])
    np.testing.assert_array_equal(bad.valid, ~core)
    for name in ("joint_torque_Nm", "joint_power_W", "thrust_N", "speed_mps"):
        np.testing.assert_array_equal(getattr(bad, name)[~core], getattr(clean, name)[~core])
    ref, tab = _table(fused, strokes, clean), _table(fused, strokes, bad)
    touches = (tab.t_end_s > segs[1]["core_start_s"]) & (tab.t_start_s < segs[1]["core_end_s"])
    assert 5 <= touches.sum() < len(tab) - 5
    assert not ref.flagged("model_invalid").any()
    np.testing.assert_array_equal(tab.flagged("model_invalid"), touches)


@pytest.mark.parametrize("fluke", [pytest.param("ullt", marks=needs_numba), "quasi-steady"])
def test_blown_up_start_state_in_one_segment_flags_only_its_strokes(record, monkeypatch, fluke):
    """ULLT (the compiled path): blown-up blade deflections meet a zero pivot in the solve (NaN,
    a non-finite row).  Quasi-steady (the numpy path, rigid blades): the pilot whale's diverged
    state, pitch −78 rad and velocities of 10⁷ m/s, finite but a runaway."""
    fused, strokes, kin = record
    clean = run_model(kin, config=_config(fluke))
    t_start = clean.meta["segments"][1]["start_s"]
    batch_gait = driven._batch_gait

    def crafted(model, *args, **kw):
        y0, gait, ctrl, swim = batch_gait(model, *args, **kw)
        starts = args[4]
        rows = np.isclose(starts, t_start, rtol=0, atol=1e-9)
        y0 = y0.copy()
        lay = sim.state_layout(model)
        if lay.n_modes:
            y0[rows, lay.modes] = BLOWN_UP_M
        else:
            y0[rows, 2] = -78.0
            y0[rows, lay.n_free:lay.n_free + 2] = [1e7, -1e7]
        return y0, gait, ctrl, swim

    monkeypatch.setattr(driven, "_batch_gait", crafted)
    bad = run_model(kin, config=_config(fluke))
    fault = "non-finite" if fluke == "ullt" and kernels.kernel_enabled() else "runaway"
    _check_only_middle_segment(fused, strokes, kin, clean, bad, fault)


def test_finite_runaway_is_caught_without_the_speed_check(record, monkeypatch):
    """The bending amplitude ×10³ inside the middle core, with the speed check disabled
    (``max_speed_factor`` 10¹²): the segment runs away and is caught by the state bounds while
    every value is still finite."""
    fused, strokes, kin = record
    cfg = _config("quasi-steady")
    clean = run_model(kin, config=cfg)
    segs = clean.meta["segments"]
    a, b = segs[1]["core_start_s"] + 0.5, segs[2]["start_s"] - 0.2
    amp = kin.amplitude_scale.copy()
    amp[(kin.time_s >= a) & (kin.time_s < b)] *= 1e3
    driven_config = DynamicsConfig.driven
    monkeypatch.setattr(DynamicsConfig, "driven", lambda self, *a, **kw: dataclasses.replace(
        driven_config(self, *a, **kw), max_speed_factor=1e12))
    bad = run_model(dataclasses.replace(kin, amplitude_scale=amp), config=cfg)
    _check_only_middle_segment(fused, strokes, kin, clean, bad, "runaway")


@pytest.mark.slow
@pytest.mark.realdata
@needs_numba
def test_zero_pivot_in_a_real_deployment_ends_ok(real_file, tmp_path, monkeypatch):
    """The whole of ``tagpipe run``'s unit on a real record (the 92-min beaked whale at 1 Hz, the
    compiled ULLT path), once clean and once with the blown-up start state in the segment with
    the most strokes: the deployment ends as the clean run does (``model-mismatch``: the
    beaked-whale model does not reach the tag's speed, tests/test_realdata_matrix.py), only that
    segment's strokes are flagged ``model_invalid``, every other stroke keeps its numbers."""
    import json

    import h5py
    import pandas as pd

    from tagpipe.run.run_config import RunConfig

    path = real_file("beaked_whale_md13_134a_1Hz_Rwritten.nc")
    cfg = RunConfig()
    cfg = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, plots=False, report=False),
                              dynamics=dataclasses.replace(cfg.dynamics, workers=1))
    clean = pipeline.process_deployment(path, cfg, tmp_path / "clean")
    assert clean.status in ("ok", "model-mismatch"), clean.error
    ref = pd.read_csv(clean.strokes_csv_path)
    with h5py.File(clean.h5_path, "r") as f:
        meta = json.loads(f["model"].attrs["record_json"])
    segs = meta["segments"]
    inside = [((ref.t_end_s > s["core_start_s"]) & (ref.t_start_s < s["core_end_s"])).to_numpy()
              for s in segs]
    # the crafted state is placed by start time, and segments whose warm-ups both begin at the
    # end of a gap share one: take a segment whose start is its own
    starts = np.array([s["start_s"] for s in segs])
    own = [np.sum(np.isclose(starts, s["start_s"], rtol=0, atol=1e-9)) == 1 for s in segs]
    k = int(np.argmax([m.sum() if s["valid"] and o else -1
                       for s, m, o in zip(segs, inside, own)]))
    assert segs[k]["valid"] and inside[k].sum() >= 3
    batch_gait = driven._batch_gait

    def crafted(model, *args, **kw):
        y0, gait, ctrl, swim = batch_gait(model, *args, **kw)
        rows = np.isclose(args[4], segs[k]["start_s"], rtol=0, atol=1e-9)
        y0 = y0.copy()
        y0[rows, sim.state_layout(model).modes] = BLOWN_UP_M
        return y0, gait, ctrl, swim

    monkeypatch.setattr(driven, "_batch_gait", crafted)
    bad = pipeline.process_deployment(path, cfg, tmp_path / "bad")
    assert bad.status == clean.status, bad.error
    tab = pd.read_csv(bad.strokes_csv_path)
    with h5py.File(bad.h5_path, "r") as f:
        meta_bad = json.loads(f["model"].attrs["record_json"])
    assert meta_bad["invalid_segments"] == sorted(meta["invalid_segments"] + [k])
    assert k in meta_bad["retried_segments"] and meta_bad["segments"][k]["fault"] == "non-finite"
    flag = QUALITY_FLAGS["model_invalid"]
    was, now = (ref.quality & flag) != 0, (tab.quality & flag) != 0
    # the model's output grid is the record's (1 s): a stroke ending less than one sample before
    # the invalid core (or starting less than one after it) sees the interpolated validity drop
    reach = 1.0 + 1e-6
    near = ((ref.t_end_s > segs[k]["core_start_s"] - reach)
            & (ref.t_start_s < segs[k]["core_end_s"] + reach)).to_numpy()
    newly = now & ~was
    assert np.all(now[inside[k]]) and np.all(near[newly]) and np.all(now[was])
    keep = ~near
    assert keep.sum() > 50
    for name in te.MODEL_COLUMNS:
        assert tab[name][inside[k]].isna().all(), name
        np.testing.assert_allclose(tab[name][keep], ref[name][keep], rtol=1e-9, equal_nan=True,
                                   err_msg=name)
