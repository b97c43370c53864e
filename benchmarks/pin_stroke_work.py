"""Write the per-stroke work pins (``tests/data/sample_stroke_work.csv``, ``hour_stroke_work.csv``).

``tests/test_stroke_work_pin.py`` runs the packaged sample (and, marked slow, a synthetic 1-hour
50 Hz dolphin, :func:`hour_record`) with the default configuration and requires every stroke's
positive work and joint power within 0.5 % of these files: a labelled regression pin (issue 19:
faster kernels and integrators must not move the per-stroke results beyond the integrator's
tolerance).  Rewrite a pin only when a change is meant to move the physics, and say so in the
commit::

    python benchmarks/pin_stroke_work.py [--hour] [STROKES_CSV]

Without STROKES_CSV the record is run here; with it, that strokes table (``*.strokes.csv`` of a
default run of the record) is pinned.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

COLUMNS = ("stroke", "t_start_s", "positive_work_J", "joint_power_W")
DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
PINS = {"sample": DATA / "sample_stroke_work.csv", "hour": DATA / "hour_stroke_work.csv"}


def hour_record(folder) -> Path:
    """The 1-hour pin's record: the seed-7 synthetic dolphin at 50 Hz (the one-hour benchmark's),
    written as animaltags NetCDF into ``folder``."""
    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.synth import dolphin_scenario, synthesize

    path = Path(folder) / "dolphin_3600s_50Hz_seed7.nc"
    write_animaltags_netcdf(synthesize(dolphin_scenario(duration_s=3600.0, seed=7, fs_hz=50.0))
                            .deployment, path)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hour", action="store_true", help="the 1-hour record's pin")
    parser.add_argument("strokes_csv", nargs="?", help="pin this strokes table instead of a run")
    args = parser.parse_args(argv)
    pin = PINS["hour" if args.hour else "sample"]
    with tempfile.TemporaryDirectory() as out:
        if args.strokes_csv:
            table = Path(args.strokes_csv)
        else:
            from tagpipe.run.pipeline import process_deployment
            from tagpipe.sample_data import path as sample_path

            record = hour_record(out) if args.hour else sample_path()
            summary = process_deployment(record, None, Path(out) / "run")
            if summary.status != "ok":
                raise SystemExit(f"the record ended with status {summary.status}")
            table = next((Path(out) / "run").rglob("*.strokes.csv"))
        rows = list(csv.DictReader(table.open(encoding="utf-8")))
    pin.parent.mkdir(exist_ok=True)
    with pin.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r[c] for c in COLUMNS])
    print(f"wrote {pin.name}: {len(rows)} strokes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
