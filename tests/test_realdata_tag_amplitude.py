"""Issue 17 on real deployments: the tag-driven amplitude (``[bending] amplitude_source = "tag"``)
reports a per-stroke amplitude scale with its σ for every modelled stroke, and the deployment's
drag factor with its σ.

The 92-min beaked whale at 1 Hz runs by default; the 1–4 h records at 5 Hz run with ``-m slow``.
The files live in ``../shared/data`` (the tests skip without them).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from tagpipe.run import logs
from tagpipe.run.run_config import RunConfig
from tagpipe.stages.bending.config import BendingConfig

RECORDS = [
    pytest.param("beaked_whale_md13_134a_1Hz_Rwritten.nc", id="beaked_nc"),
    pytest.param("testset2_hs16_265c_harbourseal_DTAG4.nc", id="seal_nc", marks=pytest.mark.slow),
    pytest.param("rawtestset3_sw03_165a_spermwhale_DTAG2.nc", id="sperm_nc",
                 marks=pytest.mark.slow),
]


@pytest.mark.parametrize("name", RECORDS)
def test_tag_amplitude_and_drag_factor_on_a_real_record(real_file, tmp_path, name):
    cfg = RunConfig(bending=BendingConfig(amplitude_source="tag"))
    cfg = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, plots=False,
                                                              report=False))
    s = logs.process_deployment_logged(real_file(name), cfg, tmp_path)
    assert s.status in ("ok", "model-mismatch"), (s.status, s.error)
    assert s.amplitude_source == "tag"
    df = pd.read_csv(s.strokes_csv_path)
    modelled = np.isfinite(df["joint_power_W"].to_numpy())
    assert modelled.sum() >= 50
    scale = df["amplitude_scale"].to_numpy()[modelled]
    std = df["amplitude_scale_std"].to_numpy()[modelled]
    assert np.all(np.isfinite(scale) & (scale > 0)) and np.all(np.isfinite(std) & (std > 0))
    assert set(df["amplitude_source"][modelled]) <= {"tag", "speed-balance"}
    assert math.isfinite(s.drag_factor) and s.drag_factor > 0
    assert math.isfinite(s.drag_factor_std) and s.drag_factor_std > 0
