"""Issue 17 round trip: model-driven synthetic deployments whose per-stroke amplitude varies
independently of the speed (``--amplitude-variation 0.3``) → ``process_deployment`` → the
per-stroke energetics against the model's truth.

The amplitude comes from the tag (``[bending] amplitude_source = "tag"``, which the default
``auto`` chooses on these records); the gait-law amplitude (the speed loop's) cannot see a strong
and a weak stroke at one speed.  The
constants of the estimate (``tag_model_std`` …) were set on seed 11; these tests use other seeds.
The fast test is a 5-minute record with a speed sensor; the slow ones are the acceptance runs
(30 min, three seeds, with and without a speed sensor).

The synthetic animal is the parameter set, so its priors are 0 here (``[energetics]
prior_*_rel_std = 0``): the band then holds the amplitude's σ, the fused speed's level through the
inverse and the model's per-stroke σ (``band_model_rel_std``, calibrated on seed 11).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest


def _known_animal():
    from tagpipe.stages.energetics.core import EnergeticsConfig

    return EnergeticsConfig(prior_mass_rel_std=0.0, prior_fluke_area_rel_std=0.0,
                            prior_stiffness_rel_std=0.0)


KNOWN_ANIMAL = _known_animal()


def _run(tmp_path, duration_s, seed, speed_sensor, source="tag"):
    from tagpipe.stages.bending.config import BendingConfig
    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.run.pipeline import process_deployment
    from tagpipe.run.run_config import RunConfig
    from tagpipe.synth.model_driven import deployment_from_run, simulate_model_plan

    model, cfg, plan, run = simulate_model_plan(duration_s, seed, amplitude_variation=0.3)
    res = deployment_from_run(model, cfg, run, seed=seed, speed_sensor=speed_sensor)
    path = tmp_path / f"amp_{seed}_{int(speed_sensor)}.nc"
    write_animaltags_netcdf(res.deployment, path)
    out = {}
    for src in ([source] if isinstance(source, str) else source):
        config = RunConfig(bending=BendingConfig(amplitude_source=src),
                           energetics=KNOWN_ANIMAL)
        summary = process_deployment(path, config, tmp_path / f"out_{src}")
        assert summary.status in ("ok", "model-mismatch"), summary.error
        out[src] = pd.read_csv(summary.strokes_csv_path), summary
    return res.truth.tables["model_strokes"], out


def _figures(df, truth):
    from tagpipe.synth.truth_compare import round_trip_figures

    return round_trip_figures(df, truth)


def test_five_minute_amplitude_variation_round_trip(tmp_path):
    truth, out = _run(tmp_path, 300.0, 5, True, source=("tag", "gait-law"))
    df, _ = out["tag"]
    modelled = np.isfinite(df["joint_power_W"].to_numpy())
    assert modelled.mean() > 0.9
    # every modelled stroke has its amplitude and σ
    assert np.all(np.isfinite(df["amplitude_scale"][modelled]))
    assert np.all(df["amplitude_scale_std"][modelled] > 0)
    assert set(df["amplitude_source"][modelled]) <= {"tag", "speed-balance"}
    fig = _figures(df, truth)
    assert fig["matched"] > 0.98
    for col in ("positive_work_J", "joint_power_W"):
        med, p90, r = fig[col]
        assert med <= 0.10 and p90 <= 0.25 and r >= 0.9, (col, fig[col])
    assert 0.5 <= fig["band1"] <= 0.85 and fig["band3"] >= 0.95, fig
    # the model's pitch follows the tag's: residuals mostly inside 3σ
    assert np.mean(np.abs(df["tag_signal_residual"][modelled]) <= 3) > 0.95
    # the gait law's amplitude misses the strong and the weak strokes
    base = _figures(out["gait-law"][0], truth)
    assert base["positive_work_J"][0] > 2 * fig["positive_work_J"][0], base


#: benchmarks/bench_amplitude_roundtrip.py prints every case's figures.  Joint-power band on seeds
#: 1–3 (with / without a speed sensor): ±1σ 0.715 / 0.767, 0.733 / 0.784, 0.686 / 0.777; ±3σ
#: 0.977 / 0.981, 0.977 / 0.981, 0.972 / 0.978.  Before the response-run exponent and the model's
#: σ, three of these six missed the bar (±1σ 0.802, 0.814; ±3σ 0.964).
CASES = [(1, True), (1, False), (2, True), (2, False), (3, True), (3, False)]


@pytest.mark.slow
@pytest.mark.parametrize("seed, speed_sensor", CASES)
def test_thirty_minute_amplitude_variation_acceptance(tmp_path, seed, speed_sensor):
    """Issue 17's acceptance; about 1.5 min of model and 1 min of pipeline on two idle cores."""
    truth, out = _run(tmp_path, 1800.0, seed, speed_sensor)
    fig = _figures(out["tag"][0], truth)
    for col in ("positive_work_J", "joint_power_W"):
        med, p90, r = fig[col]
        assert med <= 0.10 and p90 <= 0.25 and r >= 0.9, (col, fig[col])
    assert 0.55 <= fig["band1"] <= 0.80 and fig["band3"] >= 0.97, fig
