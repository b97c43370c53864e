"""Tag-to-animal orientation: estimate an orientation table from surfacings and dives.

The convention of the orientation angles and the table is that of
:mod:`tagpipe.stages.orient.rotation`, which applies a table; this module estimates one.

Estimation
----------
Two methods after the tag tools' ``prh_predictor1`` and ``prh_predictor2``
(re-derived here in our frame, not translated):

``steep``
    For animals that rest level at the surface and dive steeply. For each dive
    deeper than ``steep_min_dive_depth_m``, the mean acceleration over a
    surface segment before the dive gives ``pitch0, roll0`` (the animal is
    level there on average); the first seconds of the descent, with the
    animal assumed not to roll, give ``heading0`` as the rotation about the
    animal's z axis that minimises the mean-square lateral (y) acceleration —
    a 2×2 eigenproblem in closed form. The 180° ambiguity is resolved by
    requiring descents to be nose-down.
``shallow``
    For animals that make short, roll-free shallow dives between breaths
    (dolphins). In a near-surface interval the acceleration direction sweeps
    the animal's sagittal plane, so the least-energy principal axis of the
    acceleration scatter is the animal's y axis; the pitch offset is chosen
    to make the mean pitch over the interval zero and the 180° ambiguity is
    resolved by requiring nose-down to go with increasing depth.

Each analysed segment gets a quality figure (dimensionless, lower is better:
the mean of the out-of-plane energy ratio and the RMS residual lateral
acceleration in g, as in the tag tools), and segments above
``poor_quality`` produce a warning. Consecutive segments that agree are merged
into one table row; a persistent change becomes a jump in the table.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from tagpipe.deployment import Deployment, OrientationTable
from tagpipe.errors import MissingSensorError
from tagpipe.stages.orient.rotation import euler_to_matrix, matrix_to_euler, wrap_angle

logger = logging.getLogger(__name__)

__all__ = ["OrientConfig", "OrientationSegment", "OrientationEstimate", "estimate_orientation"]

# --------------------------------------------------------------------------- estimation

@dataclasses.dataclass(frozen=True)
class OrientConfig:
    """Settings of the orientation estimator (times in s, depths in m).

    Attributes
    ----------
    method : {"auto", "steep", "shallow"}
        ``auto`` uses ``steep`` when at least ``steep_min_dives`` dives deeper
        than ``steep_min_dive_depth_m`` exist, else ``shallow``.
    analysis_rate_hz : float
        Data are decimated to at most this rate first (5 Hz, as the tag tools).
    steep_min_dive_depth_m : float
        Dives deeper than this are used by the steep method.
    steep_min_dives : int
        Dives needed for ``auto`` to pick the steep method.
    surface_depth_m : float
        Depth above which the animal counts as at the surface (dive edges).
    surface_length_s, descent_length_s, edge_gap_s : float
        Longest level (reference) segment, longest descent segment, and the
        margin kept from a dive edge (tag tools: 30, 15, 4 s).
    use_ascents : bool
        Also analyse the ends of dives (nose-up ascents).
    min_vertical_speed_mps : float
        A travel segment must descend (ascend) at least this fast on average.
    level_max_vertical_speed_mps, level_min_length_s : float
        A level stretch (the pitch/roll reference) keeps the low-passed depth
        rate below this for at least this long.
    level_search_s : float
        How far before a descent (after an ascent) the level stretch may lie.
    shallow_max_depth_m : float
        Near-surface intervals for the shallow method lie above this depth.
    shallow_min_length_s, shallow_max_length_s : float
        Interval lengths for the shallow method (tag tools: 30, 300 s).
    poor_quality : float
        Segments with a quality figure above this are flagged as poor.
    merge_tolerance_rad : float
        Consecutive estimates closer than this (each angle) share a table row.
    """

    method: str = "auto"
    analysis_rate_hz: float = 5.0
    steep_min_dive_depth_m: float = 5.0
    steep_min_dives: int = 2
    surface_depth_m: float = 1.0
    surface_length_s: float = 30.0
    descent_length_s: float = 15.0
    edge_gap_s: float = 4.0
    use_ascents: bool = False
    min_vertical_speed_mps: float = 0.3
    level_max_vertical_speed_mps: float = 0.1
    level_min_length_s: float = 5.0
    level_search_s: float = 300.0
    shallow_max_depth_m: float = 10.0
    shallow_min_length_s: float = 30.0
    shallow_max_length_s: float = 300.0
    poor_quality: float = 0.1
    merge_tolerance_rad: float = float(np.deg2rad(5.0))


@dataclasses.dataclass(frozen=True)
class OrientationSegment:
    """One analysed segment and the tag orientation it implies.

    Attributes
    ----------
    kind : str
        ``descent``, ``ascent`` (steep method) or ``surface`` (shallow method).
    t_start_s, t_end_s : float
        Data span the estimate used [s].
    cue_s : float
        Time the estimate refers to (dive edge or interval start) [s].
    pitch0_rad, roll0_rad, heading0_rad : float
        Estimated tag-on-animal angles [rad], FRD convention.
    quality : float
        Lower is better (see module docs); NaN when it could not be computed.
    poor : bool
        ``quality`` above the configured threshold.
    """

    kind: str
    t_start_s: float
    t_end_s: float
    cue_s: float
    pitch0_rad: float
    roll0_rad: float
    heading0_rad: float
    quality: float
    poor: bool

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class OrientationEstimate:
    """Result of :func:`estimate_orientation`.

    Attributes
    ----------
    table : OrientationTable or None
        Estimated orientation table (None when nothing could be estimated).
    method : str
        ``steep`` or ``shallow``.
    segments : tuple of OrientationSegment
        Every analysed segment.
    warnings : tuple of str
    """

    table: OrientationTable | None
    method: str
    segments: tuple[OrientationSegment, ...]
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        return {
            "method": self.method,
            "table": None if self.table is None else self.table.rows.tolist(),
            "segments": [s.as_dict() for s in self.segments],
            "warnings": list(self.warnings),
        }


def _accel_pitch_roll(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(a, axis=-1)
    pitch = np.arcsin(np.clip(a[..., 0] / norm, -1.0, 1.0))
    roll = np.arctan2(-a[..., 1], -a[..., 2])
    return pitch, roll


def _analysis_series(deployment: Deployment, rate_hz: float):
    """Unit-norm tag-frame acceleration and depth on one time base of at most ``rate_hz``."""
    from tagpipe.stages.fusion import filters  # here, not at the top: tagpipe.stages.fusion imports this module
    for name in ("A", "depth"):
        if name not in deployment:
            raise MissingSensorError(
                f"orientation estimation needs sensor {name!r}", path=deployment.source_path,
                field=name)
    acc, dep = deployment["A"], deployment["depth"]
    fs = min(rate_hz, acc.fs_hz, dep.fs_hz)
    t0 = max(acc.t0_s, dep.t0_s)
    t1 = min(acc.end_s, dep.end_s)
    t = t0 + np.arange(max(int(np.floor((t1 - t0) * fs)), 0)) / fs
    a = filters.resample_to(acc.data, acc.fs_hz, acc.t0_s, t, fs_out_hz=fs)
    d = filters.resample_to(dep.data, dep.fs_hz, dep.t0_s, t, fs_out_hz=fs)
    with np.errstate(invalid="ignore", divide="ignore"):  # a zero or NaN sample: a NaN row
        a = a / np.linalg.norm(a, axis=1, keepdims=True)
    return t, fs, a, d


def _runs(mask: np.ndarray) -> np.ndarray:
    """``(start, stop)`` index pairs of True runs (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return edges.reshape(-1, 2)


def _find_dives(depth: np.ndarray, min_depth_m: float, surface_m: float) -> np.ndarray:
    """``(start, end)`` indices of dives deeper than ``min_depth_m``.

    A dive starts at the last sample above ``surface_m`` before depth first
    exceeds ``min_depth_m`` and ends at the first sample above ``surface_m``
    after its deepest run (``find_dives`` in spirit).
    """
    d = np.where(np.isfinite(depth), depth, 0.0)
    shallow = np.flatnonzero(d < surface_m)
    dives = []
    last_end = -1
    for a, b in _runs(d > min_depth_m):
        if a <= last_end:
            continue
        i = np.searchsorted(shallow, a) - 1
        j = np.searchsorted(shallow, b)
        start = shallow[i] if i >= 0 else 0
        end = shallow[j] if j < shallow.size else d.size - 1
        if start <= last_end:
            continue
        dives.append((start, end))
        last_end = end
    return np.asarray(dives, dtype=np.int64).reshape(-1, 2)


def _travel_segment(d: np.ndarray, start: int, end: int, fs: float, cfg: "OrientConfig",
                    descent: bool) -> slice | None:
    """Steep-travel segment of one dive edge (indices), or None.

    It starts where the depth last leaves (descent) or ends where it first
    returns to (ascent) one fifth of the dive's maximum depth, so level
    swimming near the surface before a dive is not mistaken for the descent;
    it stays out of the dive's deepest fifth, is kept ``edge_gap_s`` from the
    edge, is at most ``descent_length_s`` long and must descend (ascend) at
    ``min_vertical_speed_mps`` or faster.
    """
    gap = int(round(cfg.edge_gap_s * fs))
    seg = d[start:end + 1]
    if seg.size < 3 or not np.isfinite(seg).any():
        return None
    kmax = start + int(np.nanargmax(seg))
    dmax = d[kmax]
    lo, hi = max(cfg.surface_depth_m, 0.2 * dmax), 0.8 * dmax
    length = int(round(cfg.descent_length_s * fs))
    if descent:
        above = np.flatnonzero(d[start:kmax + 1] < lo)
        t0 = start + (above[-1] + 1 if above.size else 0) + gap
        deep = np.flatnonzero(d[t0:kmax + 1] > hi)
        t1 = min(t0 + length, t0 + (deep[0] if deep.size else 0))
    else:
        above = np.flatnonzero(d[kmax:end + 1] < lo)
        t1 = kmax + (above[0] if above.size else end - kmax) - gap
        deep = np.flatnonzero(d[kmax:max(t1, kmax)] > hi)
        t0 = max(t1 - length, kmax + (deep[-1] + 1 if deep.size else 0))
    if t1 - t0 < int(round(3.0 * fs)):
        return None
    rate = np.nanmean(np.diff(d[t0:t1])) * fs
    if not abs(rate) > cfg.min_vertical_speed_mps:
        return None
    return slice(t0, t1)


def _level_runs(vz: np.ndarray, fs: float, cfg: "OrientConfig") -> np.ndarray:
    """``(start, stop)`` of level stretches: depth steady, so the animal is level on average.

    An animal resting at the surface, or swimming along its body axis at a
    constant depth (``-U sin θ ≈ 0``), has zero mean pitch; runs where the
    low-passed depth rate stays below ``level_max_vertical_speed_mps`` for at
    least ``level_min_length_s`` (after trimming ``edge_gap_s / 2`` at each
    end) qualify.
    """
    trim = int(round(0.5 * cfg.edge_gap_s * fs))
    runs = _runs(np.isfinite(vz) & (np.abs(vz) < cfg.level_max_vertical_speed_mps))
    runs = runs + np.array([trim, -trim])
    return runs[runs[:, 1] - runs[:, 0] >= int(round(cfg.level_min_length_s * fs))]


def _nearest_level(runs: np.ndarray, travel: slice, fs: float, cfg: "OrientConfig",
                   descent: bool) -> slice | None:
    """The last level stretch before a descent (first after an ascent), ≤ ``surface_length_s``."""
    length = int(round(cfg.surface_length_s * fs))
    reach = int(round(cfg.level_search_s * fs))
    if descent:
        cand = runs[(runs[:, 1] <= travel.start) & (runs[:, 1] >= travel.start - reach)]
        if not cand.size:
            return None
        a, b = cand[-1]
        return slice(max(a, b - length), b)
    cand = runs[(runs[:, 0] >= travel.stop) & (runs[:, 0] <= travel.stop + reach)]
    if not cand.size:
        return None
    a, b = cand[0]
    return slice(a, min(b, a + length))


def _planarity(a: np.ndarray) -> float:
    """Smallest over middle eigenvalue of the acceleration scatter (0 = planar motion)."""
    ev = np.linalg.eigvalsh(a.T @ a)
    return float(ev[0] / ev[1]) if ev[1] > 0 else np.nan


def _steep_segment(a: np.ndarray, fs: float, i_surf: slice, i_dive: slice, sign: float):
    """Tag orientation from a level surface segment and a steep, roll-free dive segment."""
    surf, dive = a[i_surf], a[i_dive]
    if len(surf) < 3 or len(dive) < 3 or not (np.isfinite(surf).all() and np.isfinite(dive).all()):
        return None
    p0, r0 = _accel_pitch_roll(surf.mean(axis=0))
    # remove pitch0/roll0: Ry(p0) Rx(r0) A_tag = Rz(h0)^T A_animal
    pr = euler_to_matrix(p0, r0, 0.0)
    aa = dive @ pr.T
    sxx, syy, sxy = (aa[:, 0] ** 2).sum(), (aa[:, 1] ** 2).sum(), (aa[:, 0] * aa[:, 1]).sum()
    # A_animal,y = sin(h) x + cos(h) y: minimise u^T S u over unit u = (sin h, cos h)
    w, v = np.linalg.eigh(np.array([[sxx, sxy], [sxy, syy]]))
    h0 = float(np.arctan2(v[0, 0], v[1, 0]))
    ax = np.cos(h0) * aa[:, 0] - np.sin(h0) * aa[:, 1]
    if np.sign(np.median(ax)) != sign:  # descents nose-down, ascents nose-up
        h0 = float(wrap_angle(h0 + np.pi))
    resid_y = np.sqrt(max(w[0], 0.0) / len(aa))
    quality = float(np.mean([_planarity(dive), resid_y]))
    return float(p0), float(r0), h0, quality


def _usable(res) -> bool:
    """A segment's estimate (three angles, then its quality) is usable when it exists and all
    four are finite: a record without motion (a constant accelerometer) gives a NaN quality, and
    a NaN weight would make the merged table NaN."""
    return res is not None and bool(np.all(np.isfinite(np.asarray(res[:4], dtype=float))))


def _shallow_segment(a: np.ndarray, vz: np.ndarray):
    """Tag orientation from a near-surface interval of roll-free shallow dives."""
    ok = np.isfinite(a).all(axis=1) & np.isfinite(vz)
    a, vz = a[ok], vz[ok]
    if len(a) < 10:
        return None
    w, v = np.linalg.eigh(a.T @ a)
    y_a = v[:, 0]                       # least-energy axis = animal y in tag coordinates
    mean = a.mean(axis=0)
    perp = mean - (mean @ y_a) * y_a
    if np.linalg.norm(perp) == 0:
        return None
    z_a = -perp / np.linalg.norm(perp)  # level animal reads A along -z
    x_a = np.cross(y_a, z_a)
    c = np.vstack([x_a, y_a, z_a])      # rows: animal axes in tag coords, v_a = C v_t
    ax = a @ x_a
    if np.ptp(ax) > 0 and np.polyfit(ax, vz, 1)[0] > 0:  # nose-down must go with descending
        c[0] *= -1.0
        c[1] *= -1.0
    p0, r0, h0 = (float(x) for x in matrix_to_euler(c))
    resid_y = float(np.std(a @ c[1]))
    quality = float(np.mean([w[0] / w[1] if w[1] > 0 else np.nan, resid_y]))
    return p0, r0, h0, quality


def _circmean(x: np.ndarray, w: np.ndarray) -> float:
    return float(np.arctan2((w * np.sin(x)).sum(), (w * np.cos(x)).sum()))


def _group_mean(group: list[OrientationSegment]) -> np.ndarray:
    w = np.array([1.0 / max(s.quality, 1e-3) for s in group])
    return np.array([_circmean(np.array([getattr(s, f) for s in group]), w)
                     for f in ("pitch0_rad", "roll0_rad", "heading0_rad")])


def _merge(segments: list[OrientationSegment], tol: float
           ) -> tuple[OrientationTable, int]:
    """Merge agreeing consecutive estimates; persistent changes become jumps.

    Returns the table and the number of lone estimates dropped as outliers (an
    estimate that agrees with neither neighbour is not evidence of a tag move).
    """
    groups: list[list[OrientationSegment]] = []
    for seg in sorted(segments, key=lambda s: s.cue_s):
        ang = np.array([seg.pitch0_rad, seg.roll0_rad, seg.heading0_rad])
        if groups and np.all(np.abs(wrap_angle(ang - _group_mean(groups[-1]))) <= tol):
            groups[-1].append(seg)
        else:
            groups.append([seg])
    dropped = 0
    if len(groups) > 1 and all(len(g) == 1 for g in groups):
        # nothing confirms anything: keep the best estimate alone
        best = min(groups, key=lambda g: g[0].quality)
        dropped = len(groups) - 1
        groups = [best]
    elif any(len(g) > 1 for g in groups):
        dropped = sum(len(g) for g in groups if len(g) == 1)
        kept: list[list[OrientationSegment]] = []
        for g in (g for g in groups if len(g) > 1):
            if kept and np.all(np.abs(wrap_angle(_group_mean(g) - _group_mean(kept[-1]))) <= tol):
                kept[-1].extend(g)
            else:
                kept.append(g)
        groups = kept
    rows = []
    for i, g in enumerate(groups):
        ang = _group_mean(g)
        if i == 0:
            rows.append([0.0, 0.0, *ang])
        else:
            t_jump = 0.5 * (groups[i - 1][-1].cue_s + g[0].cue_s)
            rows.append([t_jump, t_jump, *ang])
    return OrientationTable(np.asarray(rows)), dropped


def estimate_orientation(deployment: Deployment, config: OrientConfig | None = None
                         ) -> OrientationEstimate:
    """Estimate the tag-on-animal orientation table from acceleration and depth.

    Parameters
    ----------
    deployment : Deployment
        ``A`` in the tag frame and ``depth``.
    config : OrientConfig, optional

    Returns
    -------
    OrientationEstimate
        Table, per-segment estimates with quality, and warnings.

    Raises
    ------
    MissingSensorError
        When ``A`` or ``depth`` is absent.
    """
    cfg = config or OrientConfig()
    from tagpipe.stages.fusion import filters  # here, not at the top: tagpipe.stages.fusion imports this module

    if all(n in deployment for n in ("A", "depth")) and \
            min(deployment["A"].n_samples, deployment["depth"].n_samples) < 2:
        return OrientationEstimate(None, cfg.method, (), (
            "orientation: A or depth has fewer than 2 samples; tag orientation unknown",))
    t, fs, a, d = _analysis_series(deployment, cfg.analysis_rate_hz)
    warnings: list[str] = []
    if t.size < 10:
        return OrientationEstimate(None, cfg.method, (), (
            "orientation: A and depth overlap for fewer than 10 analysis samples; "
            "tag orientation unknown",))
    dives = _find_dives(d, cfg.steep_min_dive_depth_m, cfg.surface_depth_m)
    method = cfg.method
    if method == "auto":
        method = "steep" if len(dives) >= cfg.steep_min_dives else "shallow"
    segments: list[OrientationSegment] = []
    vz = filters.lowpass(filters.central_difference(d, fs), fs, 0.2)
    if method == "steep":
        levels = _level_runs(vz, fs, cfg)
        edges = [(s, e, True, "descent") for s, e in dives]
        if cfg.use_ascents:
            edges += [(s, e, False, "ascent") for s, e in dives]
        for start, end, descent, kind in edges:
            i_dive = _travel_segment(d, start, end, fs, cfg, descent)
            i_surf = None if i_dive is None else _nearest_level(levels, i_dive, fs, cfg, descent)
            if i_surf is None:
                continue
            res = _steep_segment(a, fs, i_surf, i_dive, -1.0 if descent else 1.0)
            if not _usable(res):
                continue
            span = (min(i_surf.start, i_dive.start), max(i_surf.stop, i_dive.stop) - 1)
            cue = i_dive.start if descent else i_dive.stop - 1
            segments.append(OrientationSegment(
                kind, float(t[span[0]]), float(t[span[1]]), float(t[cue]), *res[:3],
                quality=res[3], poor=bool(not res[3] <= cfg.poor_quality)))
    elif method == "shallow":
        near = np.isfinite(d) & (d < cfg.shallow_max_depth_m)
        lo, hi = (int(round(x * fs)) for x in (cfg.shallow_min_length_s, cfg.shallow_max_length_s))
        gap = int(round(cfg.edge_gap_s * fs))
        spans = []
        for s, e in _runs(near):
            s, e = s + gap, e - gap
            while e - s >= lo:        # cut long intervals into chunks of at most hi samples
                spans.append((s, min(s + hi, e)))
                s += hi
        if spans:  # drop intervals whose orientation variability is atypical (tag tools)
            var = np.array([np.linalg.norm(np.nanstd(a[s:e], axis=0)) for s, e in spans])
            q1, q3 = np.nanpercentile(var, [25, 75])
            med = np.nanmedian(var)
            keep = (var > med - 1.5 * (q3 - q1)) & (var < med + 1.5 * (q3 - q1))
            if len(spans) >= 4:
                spans = [sp for sp, k in zip(spans, keep) if k]
        for s, e in spans:
            res = _shallow_segment(a[s:e], vz[s:e])
            if not _usable(res):
                continue
            segments.append(OrientationSegment(
                "surface", float(t[s]), float(t[e - 1]), float(t[s]), *res[:3],
                quality=res[3], poor=bool(not res[3] <= cfg.poor_quality)))
    else:
        raise ValueError(f"unknown orientation method {cfg.method!r}")

    if not segments:
        warnings.append(f"orientation: no segment suitable for the {method} method; "
                        "tag orientation unknown")
        return OrientationEstimate(None, method, (), tuple(warnings))
    good = [s for s in segments if not s.poor]
    n_poor = len(segments) - len(good)
    if n_poor:
        warnings.append(f"orientation: {n_poor} of {len(segments)} {method}-method segments have "
                        f"poor quality (> {cfg.poor_quality:g}); "
                        + ("they were not used" if good else "the estimate rests on them alone"))
    table, dropped = _merge(good or segments, cfg.merge_tolerance_rad)
    if dropped:
        warnings.append(f"orientation: {dropped} estimate(s) agreeing with neither neighbour "
                        "were ignored")
    if len(table) > 1:
        warnings.append(f"orientation: the tag appears to move on the animal "
                        f"({len(table) - 1} change(s))")
    return OrientationEstimate(table, method, tuple(segments), tuple(warnings))
