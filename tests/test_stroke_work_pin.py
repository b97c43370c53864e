"""Regression pins (labelled as such): per-stroke positive work and joint power within 0.5 % of
stored values, written by ``benchmarks/pin_stroke_work.py`` from the code before the
kernel-compile changes of issue 19 — the packaged sample (``tests/data/sample_stroke_work.csv``)
and, marked slow, the synthetic 1-hour 50 Hz dolphin of the one-hour benchmark
(``tests/data/hour_stroke_work.csv``).

A change of the integrator, the compiled kernels or their packing must keep every stroke within
this tolerance; a change meant to move the physics rewrites the pin and says so."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tagpipe.run.pipeline import process_deployment
from tagpipe.sample_data import path as sample_path

DATA = Path(__file__).parent / "data"
COLUMNS = ("stroke", "t_start_s", "positive_work_J", "joint_power_W")


def _read(path: Path) -> dict[str, np.ndarray]:
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in COLUMNS}


def _run(record, out: Path) -> dict[str, np.ndarray]:
    summary = process_deployment(record, None, out)
    assert summary.status == "ok"
    return _read(next(Path(out).rglob("*.strokes.csv")))


def _check(strokes, pin, n_strokes):
    assert pin["stroke"].size == n_strokes
    np.testing.assert_array_equal(strokes["stroke"], pin["stroke"])
    np.testing.assert_allclose(strokes["t_start_s"], pin["t_start_s"], rtol=0, atol=1e-6)
    for column in ("positive_work_J", "joint_power_W"):
        ref, got = pin[column], strokes[column]
        assert np.all(np.isfinite(ref)) and np.all(ref > 0)
        rel = np.abs(got / ref - 1.0)
        assert rel.max() <= 5e-3, f"{column}: worst stroke {rel.max():.2e} at {int(np.argmax(rel))}"


def test_sample_per_stroke_energetics_within_half_a_percent(tmp_path):
    _check(_run(sample_path(), tmp_path / "out"), _read(DATA / "sample_stroke_work.csv"), 696)


@pytest.mark.slow
def test_one_hour_per_stroke_energetics_within_half_a_percent(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "pin_stroke_work", Path(__file__).parent.parent / "benchmarks" / "pin_stroke_work.py")
    pins = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pins)
    record = pins.hour_record(tmp_path)
    _check(_run(record, tmp_path / "out"), _read(DATA / "hour_stroke_work.csv"), 4197)
