"""tagpipe.stages.qc: detectors, flag masks, and the damage they must find; tag slips; fusion tolerance."""

import math

import numpy as np
import pytest

from tagpipe.deployment import Deployment, Sensor
from tagpipe.errors import ConfigError
from tagpipe.stages.fusion import fuse
from tagpipe.io import read_deployment
from tagpipe.stages.orient.rotation import euler_to_matrix, matrix_to_euler
from tagpipe.stages.orient.slips import SlipConfig, detect_slips, split_orientation
from tagpipe.stages.qc import FLAG_BITS, QCConfig, QCInterval, QCReport, assess, flag_names
from tagpipe.synth import dolphin_scenario, resting_scenario, synthesize
from tagpipe.synth.damage import damage_deployment

SLIP_S = 1000.0


@pytest.fixture(scope="module")
def clean():
    return synthesize(dolphin_scenario(duration_s=1800.0, seed=3)).deployment


@pytest.fixture(scope="module")
def damaged(clean):
    return damage_deployment(clean, seed=5, slip_at_s=SLIP_S)


def _interval_mask(intervals, t):
    out = np.zeros(t.shape, dtype=bool)
    for i in intervals:
        out |= (t >= i.start_s) & (t < i.end_s)
    return out


def detection_figures(report, log, t):
    """Recall of the gap samples per channel, clip segments found, slip time error."""
    recall = {}
    for name in ("A", "M", "G", "depth"):
        truth = log.mask(t[name], "gap", name)
        found = _interval_mask(report.of_kind("gap", name), t[name])
        recall[name] = (found & truth).sum() / truth.sum()
        assert not (found & ~truth).any(), f"{name}: gap flagged where there is none"
    clips_found = 0
    for c in log.of_kind("clip"):
        inside = (t["A"] >= c.start_s) & (t["A"] < c.end_s) & ~log.mask(t["A"], "gap", "A")
        if inside.sum() < 3:
            continue  # a clip hidden by a gap leaves nothing to see
        hit = _interval_mask(report.of_kind("clip", c.channel), t["A"])
        clips_found += (hit & inside).sum() >= 0.9 * inside.sum()
    slip_err = min((abs(s.t_s - log.slip_at_s) for s in report.slips), default=np.inf)
    return recall, clips_found, slip_err


def test_clean_record_has_no_findings(clean):
    report = assess(clean)
    counts = report.counts()
    assert {k: counts[k] for k in ("gap", "clip", "spike", "slip")} == \
        {"gap": 0, "clip": 0, "spike": 0, "slip": 0}
    assert dict(report.coverage) == {"A": 1.0, "M": 1.0, "G": 1.0, "depth": 1.0}
    assert report.unit_suspicions == () and report.orientation["source"] == "animal-frame"
    assert not report.sample_flags(clean["A"].time_s).any()


def test_qc_finds_the_damage(damaged, capsys):
    dep, log = damaged
    report = assess(dep)
    t = {n: dep[n].time_s for n in ("A", "M", "G", "depth")}
    recall, clips_found, slip_err = detection_figures(report, log, t)
    n_clips = sum(1 for c in log.of_kind("clip"))
    with capsys.disabled():
        print(f"\nQC on damaged 30-min record: gap recall {recall}, clips {clips_found}/"
              f"{n_clips}, slip error {slip_err:.2f} s")
    assert all(r >= 0.9 for r in recall.values())
    assert clips_found == n_clips == 4
    assert slip_err <= 2.0 and len(report.slips) == 1
    assert report.coverage["A"] == pytest.approx(
        1 - log.mask(t["A"], "gap", "A").mean(), abs=1e-12)
    flags = report.sample_flags(t["A"])
    truth_any_gap = log.mask(t["A"], "gap")
    assert ((flags & FLAG_BITS["gap"]) > 0)[truth_any_gap].mean() >= 0.99
    assert ((flags & FLAG_BITS["slip"]) > 0)[np.abs(t["A"] - SLIP_S) < 4.0].all()
    assert any("tag slip" in w and "1000.0 s" in w for w in report.warnings)


@pytest.mark.slow
def test_qc_finds_the_damage_in_a_two_hour_record(capsys):
    dep0 = synthesize(dolphin_scenario(duration_s=7200.0, seed=21)).deployment
    dep, log = damage_deployment(dep0, seed=8, nan_fraction=0.10, slip_at_s=4321.0)
    report = assess(dep)
    t = {n: dep[n].time_s for n in ("A", "M", "G", "depth")}
    recall, clips_found, slip_err = detection_figures(report, log, t)
    with capsys.disabled():
        print(f"\nQC on damaged 2-h record: gap recall {recall}, clips {clips_found}/4, "
              f"slip error {slip_err:.2f} s, NaN fraction {log.nan_fraction:.3f}")
    assert all(r >= 0.9 for r in recall.values()) and clips_found == 4 and slip_err <= 2.0


def test_sample_and_interval_flags_follow_the_documented_bits():
    intervals = (QCInterval("gap", "A", 1.0, 2.0, 10), QCInterval("clip", "A.x", 1.5, 3.0, 15),
                 QCInterval("gap", "depth", 1.8, 2.5, 7), QCInterval("vertical", "deployment",
                                                                       5.0, 6.0, 5))
    report = QCReport("x", None, 10.0, {"A": 0.9}, intervals, (), {"source": "animal-frame"},
                      (), ())
    t = np.array([0.5, 1.0, 1.6, 2.2, 2.9, 3.0, 5.5, 6.0])
    np.testing.assert_array_equal(report.sample_flags(t), [0, 1, 3, 3, 2, 0, 64, 0])
    assert report.sample_flags(t.reshape(2, 4)).shape == (2, 4)
    # per stroke: the OR of everything a stroke overlaps; an empty interval tests its point
    starts, ends = np.array([0.0, 0.9, 2.6, 4.0, 5.2, 2.2]), np.array([1.0, 1.2, 4.5, 5.0, 5.3, 2.2])
    np.testing.assert_array_equal(report.interval_flags(starts, ends), [0, 1, 2, 0, 64, 3])
    assert flag_names(3) == ("gap", "clip") and flag_names(64) == ("vertical",)
    assert report.fraction_flagged("gap") == pytest.approx(0.15)
    assert report.counts()["gap"] == 2 and len(report.table()) == 4
    assert sorted(FLAG_BITS.values()) == [1 << k for k in range(len(FLAG_BITS))]


def test_spikes_are_found_where_injected(clean):
    a = np.array(clean["A"].data)
    where = [5000, 20000, 41000, 60000, 77777]
    a[where, 2] += 40.0
    a[where[0] + 1, 2] += 35.0  # a two-sample glitch
    report = assess(clean.with_sensor(clean["A"].replace(data=a)))
    spikes = report.of_kind("spike", "A.z")
    found = sorted(int(round(s.start_s * 50.0)) for s in spikes)
    assert found == where
    assert spikes[0].n_samples == 2
    assert report.of_kind("spike", "A.x") == () and report.of_kind("spike", "M") == ()


def test_global_clipping_is_found(clean):
    a = np.clip(clean["A"].data, -7.0, 7.0)
    report = assess(clean.with_sensor(clean["A"].replace(data=a)))
    clipped = report.of_kind("clip", "A")
    n_truth = sum(((np.abs(a[:, j]) == 7.0)).sum() for j in range(3))
    runs_samples = sum(c.n_samples for c in clipped)
    assert runs_samples >= 0.8 * n_truth  # single samples at the rail are not plateaus
    assert all("rail 7 " in c.detail or "rail -7 " in c.detail for c in clipped)


def test_posture_rest_and_zero_speed():
    vertical = synthesize(resting_scenario(duration_s=200.0, pitch_rad=math.radians(78.0))
                          ).deployment
    report = assess(vertical)
    assert report.fraction_flagged("vertical") == pytest.approx(1.0, abs=0.01)
    assert report.fraction_flagged("resting") == pytest.approx(1.0, abs=0.02)
    assert report.fraction_flagged("zero_speed") == pytest.approx(1.0, abs=0.02)
    assert report.of_kind("inverted") == () and report.of_kind("surface") == ()
    upside = synthesize(resting_scenario(duration_s=30.0, roll_rad=math.pi, depth_m=0.5)
                        ).deployment
    report = assess(upside, QCConfig(surface_min_s=20.0))
    assert report.fraction_flagged("inverted") == pytest.approx(1.0, abs=0.05)
    assert report.fraction_flagged("surface") == pytest.approx(1.0, abs=0.05)
    assert report.of_kind("resting") == ()  # 30 s is shorter than rest_min_s


def test_unit_suspicions():
    n, fs = 500, 10.0
    rng = np.random.default_rng(1)
    a_g = np.tile([0.0, 0.0, -1.0], (n, 1)) + rng.normal(0, 0.01, (n, 3))
    d = Deployment("u", {
        "A": Sensor("A", a_g, fs, "m/s^2", frame="animal", axes="FRD"),
        "G": Sensor("G", rng.normal(0, 30.0, (n, 3)), fs, "rad/s", frame="animal", axes="FRD"),
        "M": Sensor("M", np.tile([0.2, 0.0, 0.4], (n, 1)), fs, "uT", frame="animal", axes="FRD"),
        "depth": Sensor("depth", np.full(n, -50.0), fs, "m")})
    text = " | ".join(assess(d).unit_suspicions)
    assert "g instead of m/s^2" in text and "deg/s instead of rad/s" in text
    assert "gauss or nT" in text and "above the surface" in text


def test_bad_config():
    with pytest.raises(ConfigError) as info:
        QCConfig(spike_mad_factor=-1.0)
    assert info.value.field == "qc.spike_mad_factor"


# --------------------------------------------------------------------------- slips

def test_slip_detection_with_gyro_is_exact_and_quiet_on_clean_data(clean):
    assert detect_slips(clean) == ()
    for k, t_slip in enumerate((321.3, 777.7, 1500.1)):
        dep, _ = damage_deployment(clean, seed=k, nan_fraction=0.0, clip=None, slip_at_s=t_slip)
        slips = detect_slips(dep)
        assert len(slips) == 1 and slips[0].evidence == "gyro"
        assert abs(slips[0].t_s - t_slip) <= 0.2  # one analysis sample at 5 Hz


def test_slip_detection_without_gyro(clean):
    nog = clean.replace(sensors={k: v for k, v in clean.sensors.items() if k != "G"})
    assert detect_slips(nog) == ()
    dep, _ = damage_deployment(nog, seed=1, nan_fraction=0.0, clip=None, slip_at_s=SLIP_S)
    slips = detect_slips(dep)
    assert [round(s.t_s, 1) for s in slips] == [SLIP_S] and slips[0].evidence == "field"
    slow = dep.replace(sensors={k: v.replace(fs_hz=1.0) for k, v in dep.sensors.items()})
    assert detect_slips(slow) == ()  # 1 Hz cannot tell a jump from a turn
    assert detect_slips(dep, SlipConfig(spike_ratio=1e6)) == ()


def test_no_slips_in_the_sperm_whale_record(real_file):
    d = read_deployment(real_file("rawtestset3_sw03_165a_spermwhale_DTAG2.nc"))
    assert detect_slips(d) == ()


def test_orientation_table_is_split_at_the_slip():
    mis = (math.radians(10.0), math.radians(-15.0), math.radians(25.0))
    d = synthesize(dolphin_scenario(duration_s=2400.0, seed=4, misalignment=mis,
                                    orientation_known=False)).deployment
    dep, log = damage_deployment(d, seed=2, nan_fraction=0.0, clip=None, slip_at_s=1200.0)
    slips = detect_slips(dep)
    assert [s.t_s for s in slips] == [1200.0]
    table, warnings = split_orientation(dep, [s.t_s for s in slips])
    rows = table.rows
    assert rows.shape == (2, 5) and rows[1, 0] == rows[1, 1] == 1200.0
    after = matrix_to_euler(euler_to_matrix(*mis) @ euler_to_matrix(*log.slip_angles_rad))
    np.testing.assert_allclose(rows[0, 2:], mis, atol=math.radians(1.0))
    np.testing.assert_allclose(rows[1, 2:], np.array(after), atol=math.radians(1.0))
    assert "split at 1 tag slip" in warnings[-1]
    report = assess(dep)  # QC does the same on a tag-frame record
    assert report.orientation["source"] == "estimated"
    np.testing.assert_allclose(report.orientation["split_table"], rows, atol=1e-12)


# --------------------------------------------------------------------------- fusion tolerance

@pytest.fixture(scope="module")
def short():
    d = synthesize(dolphin_scenario(duration_s=600.0, seed=9)).deployment
    return d, fuse(d)


def test_fusion_tolerates_damage(short):
    clean, ref = short
    dep, _log = damage_deployment(clean, seed=5, slip_at_s=300.0)
    fused = fuse(dep)
    assert fused.n_samples == ref.n_samples
    for name in ("pitch_rad", "roll_rad", "depth_m", "speed_mps"):
        x = getattr(fused, name)
        assert not np.isinf(x).any()
        assert np.isfinite(x).mean() >= 0.8, name  # 10 % gaps (+ filter margins) at most


@pytest.mark.parametrize("dead", ["G", "M"])
def test_fusion_runs_without_a_dead_channel(short, dead):
    clean, ref = short
    s = clean[dead]
    dep = clean.with_sensor(s.replace(data=np.full_like(s.data, np.nan)))
    fused = fuse(dep)
    assert any(w.startswith(f"{dead}: only 0.0%") for w in fused.record.warnings)
    assert np.isfinite(fused.pitch_rad).all()
    rms = np.degrees(np.sqrt(np.mean((fused.pitch_rad - ref.pitch_rad) ** 2)))
    assert rms < 2.0
    if dead == "M":
        assert np.isnan(fused.heading_rad).all()


@pytest.mark.parametrize("name", ["testset2_hs16_265c_harbourseal_DTAG4.nc",
                                  "beaked_whale_md13_134a_1Hz_Rwritten.nc",
                                  "tdr10dd_test_sample.csv", "cats_test_sample.csv"])
def test_assess_real_files(real_file, name):
    d = read_deployment(real_file(name))
    report = assess(d)
    assert set(report.coverage) <= {"A", "M", "G", "depth", "speed"}
    assert all(0.0 <= v <= 1.0 for v in report.coverage.values())
    data = report.as_dict()
    assert data["deployment_id"] == d.deployment_id and data["flag_bits"]["gap"] == 1
    if name.startswith("testset2"):
        assert report.coverage == {"A": 1.0, "M": 1.0, "depth": 1.0}
        assert any("in g" in u for u in report.unit_suspicions)
    if name.startswith("beaked"):
        assert report.slips == () and any("too slow" in w for w in report.warnings)


# --------------------------------------------------------------------------- any input

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(a=hnp.arrays(np.float64, st.tuples(st.integers(0, 300), st.just(3)),
                    elements=st.one_of(st.floats(-50, 50), st.just(np.nan), st.just(9.81))),
       fs=st.sampled_from([1.0, 5.0, 50.0]), frame=st.sampled_from(["animal", "tag"]),
       with_depth=st.booleans())
def test_assess_any_record(a, fs, frame, with_depth):
    """Whatever the samples (gaps, constants, rails, tiny records), QC answers in plain data."""
    import json
    sensors = {"A": Sensor("A", a, fs, "m/s^2", frame=frame, axes="FRD")}
    if with_depth:
        sensors["depth"] = Sensor("depth", np.abs(a[:, 0]), fs, "m")
    report = assess(Deployment("any", sensors))
    json.dumps(report.as_dict(), allow_nan=False)
    assert all(0.0 <= v <= 1.0 for v in report.coverage.values())
    t = np.arange(a.shape[0]) / fs
    flags = report.sample_flags(t)
    assert flags.shape == t.shape
    gaps = ~np.isfinite(a).all(axis=1)
    np.testing.assert_array_equal((flags & FLAG_BITS["gap"]) > 0, gaps | (
        with_depth & ~np.isfinite(np.abs(a[:, 0]))))


def test_a_motionless_record_has_no_orientation_rather_than_a_nan_one():
    """Found by test_assess_any_record: a constant accelerometer at 1 Hz with a constant depth
    gave a shallow-method segment of NaN quality, and the merged table was NaN."""
    import json
    a = np.full((50, 3), 9.81)
    sensors = {"A": Sensor("A", a, 1.0, "m/s^2", frame="tag", axes="FRD"),
               "depth": Sensor("depth", np.abs(a[:, 0]), 1.0, "m")}
    report = assess(Deployment("any", sensors))
    json.dumps(report.as_dict(), allow_nan=False)
