"""Write the per-stroke work pin of the packaged sample (``tests/data/sample_stroke_work.csv``).

``tests/test_stroke_work_pin.py`` runs the sample with the default configuration and requires
every stroke's positive work and joint power within 0.5 % of this file: a labelled regression
pin (issue 19: faster kernels and integrators must not move the per-stroke results beyond the
integrator's tolerance).  Rewrite it only when a change is meant to move the physics, and say so
in the commit::

    python benchmarks/pin_stroke_work.py [STROKES_CSV]

Without an argument the sample is run here; with one, that strokes table (``*.strokes.csv`` of a
default run of the sample) is pinned.
"""

from __future__ import annotations

import csv
import sys
import tempfile
from pathlib import Path

COLUMNS = ("stroke", "t_start_s", "positive_work_J", "joint_power_W")
PIN = Path(__file__).resolve().parent.parent / "tests" / "data" / "sample_stroke_work.csv"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv:
        table = Path(argv[0])
        rows = list(csv.DictReader(table.open(encoding="utf-8")))
    else:
        from tagpipe.run.pipeline import process_deployment
        from tagpipe.sample_data import path as sample_path

        with tempfile.TemporaryDirectory() as out:
            summary = process_deployment(sample_path(), None, out)
            if summary.status != "ok":
                raise SystemExit(f"the sample ended with status {summary.status}")
            table = next(Path(out).rglob("*.strokes.csv"))
            rows = list(csv.DictReader(table.open(encoding="utf-8")))
    PIN.parent.mkdir(exist_ok=True)
    with PIN.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r[c] for c in COLUMNS])
    print(f"wrote {PIN.name}: {len(rows)} strokes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
