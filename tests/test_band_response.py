"""Issue 17, the power band's deployment-level part: the inverse's linearised response to the
parameter priors and the fused speed's level (:mod:`tagpipe.stages.energetics.inverse_response`)
and its propagation (:mod:`tagpipe.stages.energetics.bands`)."""

from __future__ import annotations

import numpy as np
import pytest

from tagpipe.model.fluke.planform import planform_from_params
from tagpipe.model.params import default_params
from tagpipe.model.swimmer import build_swimmer
from tagpipe.stages.energetics.bands import amplitude_power_bands, deployment_rel_std
from tagpipe.stages.energetics.inverse_response import (PARAMETERS, response_windows,
                                                        solve_response, variant_params)


def _linear_model():
    """Slopes of a made-up linear inverse: ln Π, ln U and ln P as linear maps of
    (ln a, ln k, ln θ) with known coefficients."""
    M = {"amplitude": {"pitch": 0.9, "speed": 0.7, "joint_power": 2.0, "thrust_power": 2.2},
         "drag": {"pitch": 0.05, "speed": -0.5, "joint_power": -0.1, "thrust_power": -0.3}}
    for i, name in enumerate(PARAMETERS):
        M[name] = {"pitch": -1.0 + 0.4 * i, "speed": -0.6 + 0.3 * i,
                   "joint_power": 0.2 * i - 0.1, "thrust_power": 0.1 * i}
    return M


def test_solved_response_keeps_the_measured_pitch_and_speed():
    M = _linear_model()
    par, spd = solve_response(M, "tag-loop")
    A = np.array([[M["amplitude"]["pitch"], M["drag"]["pitch"]],
                  [M["amplitude"]["speed"], M["drag"]["speed"]]])
    for name in PARAMETERS:
        # a parameter change ε and the inverse's (δa, δk): pitch and speed unchanged, and the
        # power change is what the exponents say
        d = np.linalg.solve(A, -np.array([M[name]["pitch"], M[name]["speed"]]))
        for p in ("joint_power", "thrust_power"):
            assert par[p][name] == pytest.approx(
                M[name][p] + M["amplitude"][p] * d[0] + M["drag"][p] * d[1], rel=1e-12)
        pitch = M[name]["pitch"] + A[0] @ d
        speed = M[name]["speed"] + A[1] @ d
        assert abs(pitch) < 1e-12 and abs(speed) < 1e-12
    # a fused speed 1 % faster: the model must swim 1 % faster at the same pitch
    d = np.linalg.solve(A, [0.0, 1.0])
    assert spd["joint_power"] == pytest.approx(2.0 * d[0] - 0.1 * d[1], rel=1e-12)


def test_solved_response_without_the_loop_and_with_the_gait_law():
    M = _linear_model()
    par, spd = solve_response(M, "tag")
    for name in PARAMETERS:
        da = -M[name]["pitch"] / M["amplitude"]["pitch"]
        assert par["joint_power"][name] == pytest.approx(M[name]["joint_power"] + 2.0 * da)
    assert spd == {"joint_power": 0.0, "thrust_power": 0.0}
    # the gait law's speed loop holds the speed itself: the variant's change is the answer
    par, spd = solve_response(M, "speed-loop")
    assert par["thrust_power"] == {name: M[name]["thrust_power"] for name in PARAMETERS}
    # a singular system (the amplitude does not move the pitch) gives NaN, not a number
    M["amplitude"]["pitch"] = 0.0
    M["drag"]["pitch"] = 0.0
    par, spd = solve_response(M, "tag-loop")
    assert np.isnan(par["joint_power"]["mass"]) and np.isnan(spd["joint_power"])


def test_a_response_with_an_undefined_exponent_is_not_used():
    from tagpipe.stages.energetics.inverse_response import InverseResponse, _usable

    par = {law: {"mass": 3.0, "fluke_area": -0.1, "stiffness": np.nan}
           for law in ("joint_power", "thrust_power")}
    r = InverseResponse(parameter_exponents=par,
                        speed_exponents={"joint_power": 0.3, "thrust_power": 0.9},
                        amplitude_exponents={"joint_power": 1.8, "thrust_power": 1.6},
                        slopes={}, mode="tag-loop", windows_s=[], strokes=100)
    assert not _usable(r, {"mass": 0.1, "fluke_area": 0.1, "stiffness": 0.3})
    # a prior with σ 0 needs no exponent
    assert _usable(r, {"mass": 0.1, "fluke_area": 0.1, "stiffness": 0.0})
    # and the band is never a silent NaN: as_dict is JSON-able with None for NaN
    assert r.as_dict()["parameter_exponents"]["joint_power"]["stiffness"] is None


def test_variant_parameter_sets_change_one_thing():
    p = default_params()
    base = build_swimmer(p)
    heavy = build_swimmer(variant_params(p, "mass", 1.1))
    assert heavy.mass_kg == pytest.approx(1.1 * base.mass_kg, rel=1e-6)
    assert heavy.morphology.length_m == base.morphology.length_m
    L = p.body.length_m
    plan, big = (planform_from_params(q.fluke, L) for q in (p, variant_params(p, "fluke_area", 1.1)))
    assert big.area_m2 == pytest.approx(1.1 * plan.area_m2, rel=1e-6)
    assert big.aspect_ratio == pytest.approx(plan.aspect_ratio, rel=1e-6)
    build_swimmer(variant_params(p, "fluke_area", 1.1))       # a valid parameter set
    stiff = variant_params(p, "stiffness", 1.25).spring
    assert stiff.k_lin_ventral_Nm_rad == pytest.approx(1.25 * p.spring.k_lin_ventral_Nm_rad)
    assert stiff.k_qdr_dorsal_Nm_rad2 == pytest.approx(1.25 * p.spring.k_qdr_dorsal_Nm_rad2)
    assert stiff.frequency_exponent == p.spring.frequency_exponent
    with pytest.raises(ValueError, match="unknown prior"):
        variant_params(p, "colour", 1.1)


def test_response_windows_sit_on_the_stroking_without_overlap():
    t0 = np.concatenate([np.arange(100.0, 400.0, 0.7), np.arange(900.0, 1500.0, 0.7)])
    w = response_windows(t0, t0 + 0.7, 0.0, 1600.0, 3, 90.0)
    assert 1 <= len(w) <= 3
    for (a, b), (c, _) in zip(w, w[1:]):
        assert b <= c
    for a, b in w:
        assert 0.0 <= a < b <= 1600.0 and b - a == pytest.approx(90.0)
        inside = (t0 >= a) & (t0 + 0.7 <= b)
        assert inside.sum() > 50
    assert response_windows(t0[:5], t0[:5] + 0.7, 0.0, 1600.0, 3, 90.0) == []


def test_deployment_factor_adds_in_quadrature_and_widens_the_band():
    rel = np.array([0.02, 0.10])
    s = deployment_rel_std(rel, 0.5, {"mass": 3.0, "fluke_area": -0.1, "stiffness": -1.0},
                           {"mass": 0.1, "fluke_area": 0.0, "stiffness": 0.3})
    np.testing.assert_allclose(s, np.sqrt((0.5 * rel) ** 2 + 0.3 ** 2 + 0.3 ** 2))
    # a prior with σ > 0 and no measured exponent: undefined, not silently zero
    assert np.isnan(deployment_rel_std(rel, 0.5, {"mass": np.nan}, {"mass": 0.1})).all()
    p = np.full(2000, 100.0)
    a = np.ones(2000)
    lo0, hi0 = amplitude_power_bands(p, a, np.zeros(2000), 2.0)
    np.testing.assert_array_equal(lo0, p)
    np.testing.assert_array_equal(hi0, p)
    lo, hi = amplitude_power_bands(p, a, np.zeros(2000), 2.0, deployment_std=0.2)
    # the log-normal factor's 15.9/84.1 % points, to the Monte Carlo's sampling error
    assert np.median(lo) == pytest.approx(100 * np.exp(-0.2), rel=0.02)
    assert np.median(hi) == pytest.approx(100 * np.exp(0.2), rel=0.02)
    lo1, hi1 = amplitude_power_bands(p, a, np.full(2000, 0.05), 2.0, deployment_std=0.2)
    assert np.median(hi1 - lo1) > np.median(hi - lo)


def test_sample_band_carries_the_inverse_response(tmp_path):
    """The bundled sample (tag-driven amplitude, outer loop on): the response is measured and
    recorded, its exponents are finite, and the table's band is the one the bands module makes
    from the table's own columns, the recorded exponents and the configured priors."""
    import json

    import h5py
    import pandas as pd

    from tagpipe.run.pipeline import process_deployment
    from tagpipe.sample_data import path as sample_path
    from tagpipe.stages.energetics.core import EnergeticsConfig

    summary = process_deployment(sample_path(), None, tmp_path / "out")
    assert summary.status == "ok"
    df = pd.read_csv(summary.strokes_csv_path)
    h5 = next((tmp_path / "out").rglob("*.tagpipe.h5"))
    with h5py.File(h5, "r") as f:
        meta = json.loads(f["kinematics"].attrs["record_json"])
        # the tag signal the model predicts (its torso pitch) beside the one the tag measured
        assert f["model/tag_pitch_rad"].attrs["units"] == "rad"
        np.testing.assert_allclose(
            f["model/tag_pitch_rad"][()],
            np.interp(f["model/time_s"][()], f["fused/time_s"][()], f["fused/pitch_rad"][()]),
            rtol=0, atol=1e-12)
        assert f["model/pitch_rad"].shape == f["model/tag_pitch_rad"].shape
    br = meta["band_response"]
    assert br["mode"] == "tag-loop" and br["strokes"] >= 50 and len(br["windows_s"]) == 1
    for law in ("joint_power", "thrust_power"):
        assert all(np.isfinite(v) for v in br["parameter_exponents"][law].values())
        assert np.isfinite(br["speed_exponents"][law])
        # a stroke's power against its amplitude at the speed held: between linear and cubic
        assert 1.0 < br["amplitude_exponents"][law] < 3.0
    cfg = EnergeticsConfig()
    ok = df["joint_power_W"].notna().to_numpy()
    assert ok.mean() > 0.95
    dep = deployment_rel_std(df["speed_std_mps"] / df["speed_mps"],
                             br["speed_exponents"]["joint_power"],
                             br["parameter_exponents"]["joint_power"], cfg.prior_rel_std())
    lo, hi = amplitude_power_bands(df["joint_power_W"], df["amplitude_scale"],
                                   df["amplitude_scale_std"],
                                   br["amplitude_exponents"]["joint_power"],
                                   deployment_std=dep, model_std=cfg.band_model_rel_std)
    np.testing.assert_allclose(df["joint_power_lo_W"][ok], lo[ok], rtol=1e-9)
    np.testing.assert_allclose(df["joint_power_hi_W"][ok], hi[ok], rtol=1e-9)
    # the priors widen it: the deployment part alone is a lower bound of the log-width
    width = 0.5 * np.log(df["joint_power_hi_W"][ok] / df["joint_power_lo_W"][ok])
    assert np.all(width >= 0.9 * dep[ok])
    assert np.all(df["joint_power_lo_W"][ok] < df["joint_power_W"][ok])
    assert np.all(df["joint_power_W"][ok] < df["joint_power_hi_W"][ok])


def _driven_record(tmp_path, params, name):
    """A model-driven 5-min record (seed 5, speed sensor, ±30 % amplitude variation) of the
    animal ``params`` processed with the packaged parameter set: (strokes table, truth, band
    response)."""
    import json

    import h5py
    import pandas as pd

    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.run.pipeline import process_deployment
    from tagpipe.run.run_config import RunConfig
    from tagpipe.stages.bending.config import BendingConfig
    from tagpipe.synth.model_driven import deployment_from_run, simulate_model_plan

    model, cfg, _, run = simulate_model_plan(300.0, 5, model=build_swimmer(params),
                                             amplitude_variation=0.3)
    res = deployment_from_run(model, cfg, run, seed=5, speed_sensor=True)
    path = tmp_path / f"{name}.nc"
    write_animaltags_netcdf(res.deployment, path)
    summary = process_deployment(path, RunConfig(bending=BendingConfig(amplitude_source="tag")),
                                 tmp_path / name)
    with h5py.File(next((tmp_path / name).rglob("*.tagpipe.h5")), "r") as f:
        br = json.loads(f["kinematics"].attrs["record_json"])["band_response"]
    return pd.read_csv(summary.strokes_csv_path), res.truth.tables["model_strokes"], br


def _median_log_error(df, truth, law):
    from tagpipe.synth.truth_compare import match_strokes

    j, ok = match_strokes(truth["t_start_s"], truth["frequency_hz"], df["t_start_s"])
    return float(np.nanmedian(np.log(np.asarray(truth[f"{law}_W"])[j[ok]]
                                     / df[f"{law}_W"].to_numpy()[ok])))


@pytest.mark.slow
def test_a_heavier_animal_errs_as_the_response_predicts(tmp_path):
    """Validation of the mass exponent on data it did not see: the same plan swum by the
    parameter set's animal and by one 10 % heavier, both processed with the parameter set.  The
    heavier animal's median log error exceeds the other's by what the response predicts,
    n_mass ln 1.1 (measured: joint power 0.245 against 0.257 predicted, thrust power 0.226
    against 0.231; the fluke area × 1.1 gives −0.071 / −0.070, the stiffness × 1.3 −0.128 /
    −0.155), and the band with the default priors holds it (±3σ 100 %).  About 5 min."""
    from tagpipe.synth.truth_compare import round_trip_figures

    p = default_params()
    base = _driven_record(tmp_path, p, "nominal")
    heavy = _driven_record(tmp_path, variant_params(p, "mass", 1.1), "heavy")
    for law in ("joint_power", "thrust_power"):
        predicted = heavy[2]["parameter_exponents"][law]["mass"] * np.log(1.1)
        assert predicted > 0.1
        shift = _median_log_error(*heavy[:2], law) - _median_log_error(*base[:2], law)
        assert shift == pytest.approx(predicted, rel=0.2), law
    assert round_trip_figures(*heavy[:2])["band3"] >= 0.97


def test_a_failed_response_run_costs_the_band_its_priors_not_the_deployment(monkeypatch, caplog):
    from types import SimpleNamespace

    from tagpipe.errors import ConfigError
    from tagpipe.stages.energetics import inverse_response as ir
    from tagpipe.stages.energetics.core import EnergeticsConfig

    def fail(*args, **kwargs):
        raise ConfigError("joint 3 must lie ahead of the ball vertebra", field="fluke.root_chord")

    monkeypatch.setattr(ir, "inverse_response", fail)
    kin = SimpleNamespace(meta={"amplitude": {"source": "tag"}})
    with caplog.at_level("WARNING"):
        out, response = ir.band_response(kin, object(), None, None, None, EnergeticsConfig(),
                                         (np.zeros(1), np.ones(1)))
    assert response is None and out is kin
    assert "a response run failed" in caplog.text and "ball vertebra" in caplog.text
