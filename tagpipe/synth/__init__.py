"""Seeded synthetic deployments with exact ground truth.

>>> from tagpipe.synth import dolphin_scenario, synthesize
>>> result = synthesize(dolphin_scenario(duration_s=120, seed=1))
>>> result.deployment["A"].fs_hz, result.truth.depth_m.shape        # doctest: +SKIP

* :mod:`~tagpipe.synth.scenario` — what to synthesise (frozen dataclasses);
  :mod:`~tagpipe.synth.presets` — ready-made scenarios.
  :mod:`~tagpipe.synth.large_whale` — a blue-whale-like preset (slow fluking, deep dives).
* :mod:`~tagpipe.synth.gait` — stroke kinematics shared by the planner and the kinematic source;
  :mod:`~tagpipe.synth.rotations` — rotations in the DESIGN §3 convention.
* :mod:`~tagpipe.synth.damage` — damage a clean record as real records are damaged, with a log;
  :mod:`~tagpipe.synth.amplitude_variation` — per-stroke amplitude varying independently of speed.
* :mod:`~tagpipe.synth.trajectory` — the true motion: the pluggable
  :class:`TrajectorySource` and the default :class:`KinematicSource`
  (planned by :mod:`~tagpipe.synth.plan` from C² profiles).
* :mod:`~tagpipe.synth.sensors` — what a tag on the torso records.
* :mod:`~tagpipe.synth.core` — :func:`synthesize`;
  :mod:`~tagpipe.synth.truth` — :class:`Truth` and its HDF5 file.
* Model-driven deployments (the tag rides on the hydromechanical model's torso, with the true
  per-stroke energetics in the truth): :mod:`~tagpipe.synth.model_plan` (the seeded behaviour),
  :mod:`~tagpipe.synth.model_run` (the model's forward simulation),
  :mod:`~tagpipe.synth.model_truth` (per-stroke tables), :mod:`~tagpipe.synth.model_driven`
  (:class:`ModelSource`, :func:`synthesize_from_model`); imported on first use;
  :mod:`~tagpipe.synth.truth_compare` — a pipeline's strokes table against that truth.

Conventions are DESIGN §3: NED / FRD, a level animal at rest reads
``A = [0, 0, -g]``, ``R = Rz(ψ) Ry(θ) Rx(φ)``, depth rate ``-U sin θ``.
"""

from tagpipe.synth.core import SPECIES, SynthResult, synthesize
from tagpipe.synth.presets import dolphin_scenario, resting_scenario, steep_dive_scenario
from tagpipe.synth.scenario import (
                                    Bout,
                                    Dive,
                                    DiveSchedule,
                                    Gap,
                                    JiggleSpec,
                                    MagneticField,
                                    NoiseSpec,
                                    Roll,
                                    Scenario,
                                    SensorSet,
                                    SensorSpec,
                                    StrokeSpec,
                                    TagSpec,
                                    Turn,
)
from tagpipe.synth.sensors import GRAVITY_NED, field_ned, orientation_at, tag_rotation
from tagpipe.synth.trajectory import KinematicSource, Trajectory, TrajectorySource
from tagpipe.synth.truth import SERIES_UNITS, Truth, load_truth, save_truth, unit_from_name

#: Model-driven names, imported lazily (they pull in the model): name -> module.
_LAZY = {"GaitPlan": "model_plan", "make_gait_plan": "model_plan", "ModelRun": "model_run",
         "run_plan": "model_run", "MODEL_STROKE_UNITS": "model_truth",
         "model_stroke_tables": "model_truth", "ModelSource": "model_driven",
         "model_scenario": "model_driven", "synthesize_from_model": "model_driven",
         "simulate_model_plan": "model_driven", "deployment_from_run": "model_driven"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"tagpipe.synth.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'tagpipe.synth' has no attribute {name!r}")


__all__ = [
    "Bout", "Dive", "DiveSchedule", "GRAVITY_NED", "Gap", "JiggleSpec", "KinematicSource",
    "MagneticField", "NoiseSpec", "Roll", "SERIES_UNITS", "SPECIES", "Scenario", "SensorSet",
    "SensorSpec", "StrokeSpec", "SynthResult", "TagSpec", "TrajectorySource", "Trajectory",
    "Truth", "Turn", "dolphin_scenario", "field_ned", "load_truth", "orientation_at",
    "resting_scenario", "save_truth", "steep_dive_scenario", "synthesize", "tag_rotation",
    "unit_from_name", *_LAZY,
]
