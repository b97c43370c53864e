"""The README's tag-driven amplitude figure of one real deployment.

Usage: ``python docs/scripts/amplitude_figure.py OUT/<depid> docs/img/amplitude_real.png`` after
``tagpipe run <file> -o OUT --config C.toml`` with ``[bending] amplitude_source = "tag"`` in C.toml
(the default ``auto`` runs the real records of ``../shared/data`` on the gait law).  Left:
per-stroke amplitude scale ± 1σ against the fused speed, by the source that dominated; right:
positive work per stroke ± 1σ against ODBA.  Prints the figures the README quotes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def main(folder: str, out: str) -> None:
    folder = Path(folder)
    df = pd.read_csv(next(folder.glob("*.strokes.csv")))
    m = np.isfinite(df["joint_power_W"]) & np.isfinite(df["amplitude_scale"])
    d = df[m]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for src, colour in (("tag", "C0"), ("speed-balance", "C1")):
        s = d[d["amplitude_source"] == src]
        a.errorbar(s["speed_mps"], s["amplitude_scale"], yerr=s["amplitude_scale_std"], fmt=".",
                   ms=3, lw=0.5, color=colour, label=f"{src} ({len(s)})")
    a.axhline(1.0, color="k", lw=0.8, ls=":")
    a.set_xlabel("fused speed [m/s]")
    a.set_ylabel("amplitude scale a [-] (1: the parameter set's speed balance)")
    a.legend(fontsize=8)
    yerr = np.vstack([d["positive_work_J"] - d["positive_work_lo_J"],
                      d["positive_work_hi_J"] - d["positive_work_J"]])
    b.errorbar(d["odba_g"], d["positive_work_J"], yerr=yerr, fmt=".", ms=3, lw=0.5, color="C2")
    b.set_xlabel("ODBA over the stroke [g]")
    b.set_ylabel("positive joint work per stroke [J] ± 1σ")
    r = np.corrcoef(d["odba_g"], d["positive_work_J"])[0, 1]
    b.set_title(f"r = {r:.2f}", fontsize=9)
    fig.suptitle(folder.name, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    rel = (d["positive_work_hi_J"] - d["positive_work_lo_J"]) / (2 * d["positive_work_J"])
    print(f"{len(df)} strokes, {int(m.sum())} modelled; sources "
          f"{d['amplitude_source'].value_counts().to_dict()}; amplitude scale median "
          f"{d['amplitude_scale'].median():.3f} (10-90 %: {d['amplitude_scale'].quantile(0.1):.3f}"
          f"-{d['amplitude_scale'].quantile(0.9):.3f}), sigma median "
          f"{d['amplitude_scale_std'].median():.3f}; |tag residual| median "
          f"{d['tag_signal_residual'].abs().median():.2f}; work band median +-{rel.median():.3f};"
          f" r(work, ODBA) {r:.2f}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
