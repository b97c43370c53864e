"""Issue 17: the tag-driven run's outer loop, which carries a deployment drag factor.

The unit checks cover the scaled swimmer and the loop's step; the round trips use model-driven
synthetic deployments whose animal has a known drag factor (its body drag × k), processed with
the parameter set's own drag: the loop must find k from the tag's strokes and the fused speed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tagpipe.model.errors import ModelInputError
from tagpipe.model.params import default_params
from tagpipe.model.swimmer import build_swimmer
from tagpipe.stages.bending.amplitude_refine import (DRAG_FACTOR_RANGE, DRAG_SPEED_EXPONENT,
                                                     drag_factor, next_drag_factor)


@pytest.fixture(scope="module")
def swimmer():
    return build_swimmer(default_params())


def test_scaled_swimmer_shares_everything_but_the_body_drag(swimmer):
    scaled = swimmer.with_drag_factor(1.5)
    assert scaled.hydro.form_factor == pytest.approx(1.5 * swimmer.hydro.form_factor, rel=1e-15)
    assert scaled.hydro.crossflow_drag_coefficient == pytest.approx(
        1.5 * swimmer.hydro.crossflow_drag_coefficient, rel=1e-15)
    assert scaled.chain is swimmer.chain and scaled.fluke is swimmer.fluke
    assert scaled.hydro.fins is swimmer.hydro.fins
    assert swimmer.with_drag_factor(1.0) is swimmer
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ModelInputError, match="drag factor"):
            swimmer.with_drag_factor(bad)


def test_scaled_swimmer_glides_with_the_scaled_drag(swimmer):
    # straight glide at 2 m/s, no bending: the body's force along the path is its friction,
    # which the factor scales exactly
    from tagpipe.model.solve.kernel_data import kernel_data
    from tagpipe.model.body.hydro import H_CROSSFLOW, H_FORM

    a, b = kernel_data(swimmer), kernel_data(swimmer.with_drag_factor(2.0))
    assert b.hydro[H_FORM] == pytest.approx(2 * a.hydro[H_FORM], rel=1e-15)
    assert b.hydro[H_CROSSFLOW] == pytest.approx(2 * a.hydro[H_CROSSFLOW], rel=1e-15)
    np.testing.assert_array_equal(np.delete(b.hydro, [H_FORM, H_CROSSFLOW]),
                                  np.delete(a.hydro, [H_FORM, H_CROSSFLOW]))


def test_loop_step_and_reported_factor():
    p = DRAG_SPEED_EXPONENT
    assert next_drag_factor(1.0, 1.1) == pytest.approx(1.1 ** p)
    assert next_drag_factor(2.0, 0.9) == pytest.approx(2 * 0.9 ** p)
    assert next_drag_factor(1.0, 100.0) == DRAG_FACTOR_RANGE[1]
    assert next_drag_factor(1.0, 0.01) == DRAG_FACTOR_RANGE[0]
    um = np.full(50, 2.2)
    uf = np.full(50, 2.0)
    k, s = drag_factor(um, uf, 0.1 * uf, applied=1.5)
    assert k == pytest.approx(1.5 * 1.1 ** 2)
    assert s == pytest.approx(2 * k * 0.1)                 # no scatter: the speed's own σ
    assert np.isnan(drag_factor(um[:2], uf[:2], uf[:2])[0])


def _round_trip(tmp_path, k_true, loop, duration_s=300.0, seed=7):
    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.run.pipeline import process_deployment
    from tagpipe.run.run_config import RunConfig
    from tagpipe.stages.bending.config import BendingConfig
    from tagpipe.synth.model_driven import deployment_from_run, simulate_model_plan

    animal = build_swimmer(default_params()).with_drag_factor(k_true)
    model, cfg, plan, run = simulate_model_plan(duration_s, seed, model=animal,
                                                amplitude_variation=0.3)
    res = deployment_from_run(model, cfg, run, seed=seed, speed_sensor=True)
    path = tmp_path / f"drag_{k_true}.nc"
    write_animaltags_netcdf(res.deployment, path)
    out = []
    for on in loop:
        config = RunConfig(bending=BendingConfig(amplitude_source="tag", drag_factor_loop=on))
        summary = process_deployment(path, config, tmp_path / f"out_{on}")
        assert summary.status in ("ok", "model-mismatch"), summary.error
        out.append((summary, pd.read_csv(summary.strokes_csv_path)))
    return res.truth.tables["model_strokes"], out


def _work_error(df, truth):
    """Median |relative error| of the per-stroke positive work over the matched strokes."""
    from tagpipe.synth.truth_compare import round_trip_figures

    return round_trip_figures(df, truth, columns=("positive_work_J",), band=None)[
        "positive_work_J"][0]


@pytest.mark.parametrize("k_true", [1.5, pytest.param(0.7, marks=pytest.mark.slow)])
def test_loop_finds_the_animal_drag_factor(tmp_path, k_true):
    truth, [(on, df_on), (off, df_off)] = _round_trip(tmp_path, k_true, (True, False))
    k, s = on.drag_factor, on.drag_factor_std
    # seed 7 (the loop's step exponent was chosen looking at seed 5): 1.42 ± 0.08 for 1.5,
    # 0.714 ± 0.046 for 0.7 (5 min)
    assert abs(k - k_true) <= 2 * s and abs(k / k_true - 1) <= 0.15, (k, s)
    # the model then swims at the fused speed over the strokes (within 10 %); without the loop
    # the parameter set's drag stays and the model misses it by more than twice that much
    # (measured: 1.04 for 1.5; 0.95 for 0.7)
    ratio_on, ratio_off = (np.nanmedian(df["model_speed_mps"] / df["speed_mps"])
                           for df in (df_on, df_off))
    assert abs(ratio_on - 1) <= 0.10 and abs(ratio_off - 1) > 2 * abs(ratio_on - 1), (
        ratio_on, ratio_off)
    # the per-stroke work follows the tag's stroke either way (measured 3–8 % median error)
    assert _work_error(df_on, truth) <= 0.10 and _work_error(df_off, truth) <= 0.10
