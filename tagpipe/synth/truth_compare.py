"""A pipeline's per-stroke table against the true per-stroke energetics of a model-driven
synthetic deployment (:mod:`tagpipe.synth.model_truth`): the round-trip figures.

:func:`match_strokes` pairs each detected stroke with the truth's stroke that starts nearest to
it (within a quarter cycle); :func:`round_trip_figures` gives, per column, the median and 90th
percentile of |estimate / truth − 1| and Pearson's r over the matched strokes, and the coverage
of the truth by a ``*_lo_*``/``*_hi_*`` band (±1σ: inside the band; ±3σ: within 1.5 band widths
of the estimate).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["match_strokes", "round_trip_figures"]


def match_strokes(truth_start_s, truth_frequency_hz, start_s) -> tuple[np.ndarray, np.ndarray]:
    """Index of the truth's stroke nearest to each ``start_s`` [s] and whether it lies within a
    quarter of that stroke's cycle (bool)."""
    ts = np.asarray(truth_start_s, dtype=float)
    f = np.asarray(truth_frequency_hz, dtype=float)
    start = np.asarray(start_s, dtype=float)
    i = np.clip(np.searchsorted(ts, start), 1, ts.size - 1)
    j = np.where(np.abs(ts[i - 1] - start) < np.abs(ts[i] - start), i - 1, i)
    return j, np.abs(ts[j] - start) < 0.25 / f[j]


def round_trip_figures(table: Mapping, truth: Mapping,
                       columns=("positive_work_J", "joint_power_W"),
                       band: str | None = "joint_power_W") -> dict:
    """Round-trip figures of a strokes table (columns by name, e.g. a DataFrame) against the
    truth's ``model_strokes`` table.

    Returns
    -------
    dict
        ``matched`` (share of the table's strokes with a truth stroke); per column a tuple
        (median, 90th percentile of |est/true − 1|, Pearson r); with ``band`` (a column whose
        ``_lo``/``_hi`` siblings exist, e.g. ``joint_power_lo_W``), ``band1`` and ``band3``.
    """
    j, ok = match_strokes(truth["t_start_s"], truth["frequency_hz"],
                          np.asarray(table["t_start_s"], dtype=float))
    out = {"matched": float(ok.mean()) if ok.size else float("nan")}
    for col in columns:
        est = np.asarray(table[col], dtype=float)[ok]
        true = np.asarray(truth[col], dtype=float)[j[ok]]
        good = np.isfinite(est) & np.isfinite(true)
        err = np.abs(est[good] / true[good] - 1)
        out[col] = (float(np.median(err)), float(np.quantile(err, 0.9)),
                    float(np.corrcoef(est[good], true[good])[0, 1]))
    if band is not None:
        stem, unit = band.rsplit("_", 1)
        p = np.asarray(table[band], dtype=float)[ok]
        lo = np.asarray(table[f"{stem}_lo_{unit}"], dtype=float)[ok]
        hi = np.asarray(table[f"{stem}_hi_{unit}"], dtype=float)[ok]
        true = np.asarray(truth[band], dtype=float)[j[ok]]
        g = np.isfinite(lo) & np.isfinite(hi) & np.isfinite(true)
        out["band1"] = float(np.mean((true[g] >= lo[g]) & (true[g] <= hi[g])))
        out["band3"] = float(np.mean(np.abs(true[g] - p[g]) <= 1.5 * (hi[g] - lo[g])))
    return out
