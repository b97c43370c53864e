"""Issue 17's round-trip figures: model-driven synthetic deployments whose per-stroke amplitude
varies independently of the speed, processed with the tag-driven and the gait-law amplitude.

For each seed, with and without a speed sensor: a ``--minutes`` record from
:func:`tagpipe.synth.model_driven.simulate_model_plan` with ``amplitude_variation``, written as
animaltags NetCDF and run through :func:`tagpipe.run.pipeline.process_deployment` once per
amplitude source (priors 0: the synthetic animal is the parameter set); prints per source
the median / 90th percentile of |estimate/truth − 1| and Pearson r of the per-stroke positive
work and joint power, the joint-power band's ±1σ/±3σ coverage
(:mod:`tagpipe.synth.truth_compare`), the drag factor and the model-to-fused speed.
The acceptance test is ``tests/test_roundtrip_amplitude.py`` (slow); this prints its figures.

Usage::

    python benchmarks/bench_amplitude_roundtrip.py [--minutes 30] [--seeds 1 2 3]
        [--variation 0.3] [--sources tag gait-law]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--variation", type=float, default=0.3)
    parser.add_argument("--sources", nargs="+", default=["tag", "gait-law"])
    args = parser.parse_args()

    import numpy as np
    import pandas as pd

    from tagpipe.io.write_animaltags import write_animaltags_netcdf
    from tagpipe.run.pipeline import process_deployment
    from tagpipe.run.run_config import RunConfig
    from tagpipe.stages.bending.config import BendingConfig
    from tagpipe.stages.energetics.core import EnergeticsConfig
    from tagpipe.synth.model_driven import deployment_from_run, simulate_model_plan
    from tagpipe.synth.truth_compare import round_trip_figures

    pct = lambda x: f"{100 * x:.1f} %"  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            model, cfg, _, run = simulate_model_plan(60.0 * args.minutes, seed,
                                                     amplitude_variation=args.variation)
            for sensor in (True, False):
                res = deployment_from_run(model, cfg, run, seed=seed, speed_sensor=sensor)
                path = Path(tmp) / f"amp_{seed}_{int(sensor)}.nc"
                write_animaltags_netcdf(res.deployment, path)
                truth = res.truth.tables["model_strokes"]
                for src in args.sources:
                    config = RunConfig(bending=BendingConfig(amplitude_source=src),
                                       energetics=EnergeticsConfig(
                                           prior_mass_rel_std=0.0, prior_fluke_area_rel_std=0.0,
                                           prior_stiffness_rel_std=0.0))
                    s = process_deployment(path, config, Path(tmp) / f"out_{seed}_{sensor}_{src}")
                    df = pd.read_csv(s.strokes_csv_path)
                    fig = round_trip_figures(df, truth)
                    w, p = fig["positive_work_J"], fig["joint_power_W"]
                    ratio = np.nanmedian(df["model_speed_mps"] / df["speed_mps"])
                    print(f"seed {seed}, speed sensor {'yes' if sensor else 'no '}, {src:8s}: "
                          f"positive work {pct(w[0])} / {pct(w[1])}, r {w[2]:.3f}; joint power "
                          f"{pct(p[0])} / {pct(p[1])}; band ±1σ {pct(fig['band1'])}, ±3σ "
                          f"{pct(fig['band3'])}; drag factor {s.drag_factor:.3g} ± "
                          f"{s.drag_factor_std:.2g}; model/fused speed {ratio:.3f}; {s.status}",
                          flush=True)


if __name__ == "__main__":
    main()
