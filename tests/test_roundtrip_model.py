"""Issue 8 round trip: a 30-minute model-driven synthetic deployment → ``process_deployment`` → the
per-stroke energetics match the model's own truth.

The synthetic tag carries a speed sensor: the pipeline's power follows the fused speed roughly as U³,
so without one the error is that of the accelerometer-only speed estimate, not of the pipeline's
inverse dynamics (see the issue note).  Slow: about 8 min of model time and 5 min of pipeline on two
idle cores.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

pytestmark = pytest.mark.slow


def test_thirty_minute_model_driven_round_trip(tmp_path):
    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.run.pipeline import process_deployment
    from tagpipe.synth.model_driven import deployment_from_run, simulate_model_plan
    from tagpipe.synth.truth_compare import match_strokes

    model, cfg, plan, run = simulate_model_plan(1800.0, 0)
    res = deployment_from_run(model, cfg, run, seed=0, speed_sensor=True)
    path = tmp_path / "roundtrip.nc"
    write_animaltags_netcdf(res.deployment, path)
    summary = process_deployment(path, None, tmp_path / "out")
    assert summary.status == "ok", summary.error

    df = pd.read_csv(summary.strokes_csv_path)
    truth = res.truth.tables["model_strokes"]
    n_true = len(truth["stroke"])
    # stroke count exact, ± one per glide edge
    assert abs(len(df) - n_true) <= 2 * len(plan.glide_cycles)

    j, ok = match_strokes(truth["t_start_s"], truth["frequency_hz"], df["t_start_s"])
    assert ok.mean() > 0.98
    for col in ("thrust_power_W", "positive_work_J", "efficiency"):
        err = np.abs(df[col].to_numpy()[ok] / np.asarray(truth[col])[j[ok]] - 1.0)
        assert np.nanmedian(err) <= 0.10, (col, np.nanmedian(err))
    for col in ("thrust_power_W", "joint_power_W"):
        lo = df[col.replace("_W", "_lo_W")].to_numpy()[ok]
        hi = df[col.replace("_W", "_hi_W")].to_numpy()[ok]
        t = np.asarray(truth[col])[j[ok]]
        assert np.mean((t >= lo) & (t <= hi)) > 0.8, col  # measured 0.95
