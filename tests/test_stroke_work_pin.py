"""Regression pin (labelled as such): the sample's per-stroke positive work and joint power
within 0.5 % of the stored values (``tests/data/sample_stroke_work.csv``, written by
``benchmarks/pin_stroke_work.py`` from the code before the kernel-compile changes of issue 19).

A change of the integrator, the compiled kernels or their packing must keep every stroke within
this tolerance; a change meant to move the physics rewrites the pin and says so."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tagpipe.run.pipeline import process_deployment
from tagpipe.sample_data import path as sample_path

PIN = Path(__file__).parent / "data" / "sample_stroke_work.csv"


def _read(path: Path) -> dict[str, np.ndarray]:
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows])
            for k in ("stroke", "t_start_s", "positive_work_J", "joint_power_W")}


@pytest.fixture(scope="module")
def strokes(tmp_path_factory) -> dict[str, np.ndarray]:
    out = tmp_path_factory.mktemp("pin")
    summary = process_deployment(sample_path(), None, out)
    assert summary.status == "ok"
    return _read(next(Path(out).rglob("*.strokes.csv")))


def test_same_strokes_as_the_pin(strokes):
    pin = _read(PIN)
    assert pin["stroke"].size == 696
    np.testing.assert_array_equal(strokes["stroke"], pin["stroke"])
    np.testing.assert_allclose(strokes["t_start_s"], pin["t_start_s"], rtol=0, atol=1e-6)


@pytest.mark.parametrize("column", ["positive_work_J", "joint_power_W"])
def test_per_stroke_energetics_within_half_a_percent(strokes, column):
    pin = _read(PIN)[column]
    got = strokes[column]
    assert np.all(np.isfinite(pin)) and np.all(pin > 0)
    rel = np.abs(got / pin - 1.0)
    assert rel.max() <= 5e-3, f"{column}: worst stroke {rel.max():.2e} at {int(np.argmax(rel))}"
