"""What every column of the per-stroke table and every ``quality`` bit means, in words.

The one place the meanings live: the HTML report (:mod:`tagpipe.stages.report.html`) shows them beside the
flag counts, and the documentation's output page is generated from them (``docs/hooks.py``).  The
names and units themselves come from the schema (:mod:`tagpipe.stages.schema`: the energetics'
and the strokes' tables, :data:`tagpipe.stages.schema.QUALITY_FLAGS`); a test checks that the
meanings here cover them exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["COLUMN_MEANINGS", "FLAG_MEANINGS", "column_rows", "flag_rows"]


#: Column of the per-stroke table → meaning (the unit is the table's own, see :func:`column_rows`).
COLUMN_MEANINGS: Mapping[str, str] = MappingProxyType({
    "stroke": "Stroke number, from 0 in time order.",
    "t_start_s": "Start of the stroke (a zero crossing of the stroke signal), from the record start.",
    "t_end_s": "End of the stroke (the next start of a full cycle).",
    "duration_s": "t_end_s − t_start_s.",
    "frequency_hz": "1 / duration_s: the stroke's own frequency.",
    "speed_mps": "Fused forward speed (Kalman/RTS smoother) averaged over the stroke.",
    "speed_std_mps": "1-σ of the fused speed, the smoother's per-sample σ averaged over the stroke "
                     "(errors are correlated over far longer than a stroke).",
    "depth_m": "Mean depth over the stroke (+ down).",
    "pitch_deg": "Mean body pitch over the stroke (+ nose up).",
    "model_speed_mps": "The model's mean centre-of-mass speed ⟨U⟩ over the stroke (its controllers "
                       "hold it on the fused speed).",
    "distance_m": "Distance the model animal travels during the stroke, ∫U dt.",
    "fluke_amplitude_m": "Peak-to-peak heave of the model's fluke notch.",
    "strouhal": "Strouhal number f A / ⟨U⟩ (frequency, fluke amplitude, model speed).",
    "thrust_N": "Mean thrust ⟨T⟩ along the centre-of-mass velocity (DESIGN §4.7).",
    "drag_N": "Mean drag ⟨D⟩ of the body, fins and fluke.",
    "drag_coefficient": "⟨D⟩ / (½ ρ ⟨U⟩² S_wet), on the wetted area.",
    "thrust_power_W": "Mean thrust power ⟨T U⟩.",
    "drag_power_W": "Mean drag power ⟨D U⟩.",
    "joint_power_W": "Mean total joint power ⟨Σ_j τ_j θ̇_j⟩ of the three active joints: the "
                     "muscles' mechanical output.",
    "positive_work_J": "Positive joint work Σ_j ∫max(P_j, 0) dt over the stroke.",
    "negative_work_J": "Negative joint work Σ_j ∫min(P_j, 0) dt over the stroke (≤ 0).",
    "efficiency": "Propulsive efficiency P_T / ⟨Σ P_j⟩ where the joint power is meaningfully "
                  "positive, else empty (flag efficiency_undefined).",
    "fluke_efficiency": "The fluke's Froude efficiency W_T / (W_T + L_fluke), the quantity published "
                        "fluke-efficiency estimates describe; empty with efficiency or where the "
                        "fluke's work on the water is not positive.",
    "cost_of_transport_J_per_kg_m": "Cost of transport ⟨Σ P_j⟩ / (M ⟨U⟩).",
    "thrust_power_lo_W": "Thrust power − 1σ. With the tag's amplitude: a seeded Monte Carlo "
                         "of the amplitude scale's σ (P ∝ a^n_a) times a log-normal factor for "
                         "the fused speed's level and the priors on mass, fluke area and "
                         "ball-vertebra stiffness, through the inverse's measured response. "
                         "With the gait-law amplitude: σ_P = |P| n σ_U / U and the priors, in "
                         "quadrature (stages/energetics/bands.py).",
    "thrust_power_hi_W": "Thrust power + 1σ (as thrust_power_lo_W).",
    "joint_power_lo_W": "Joint power − 1σ (as thrust_power_lo_W).",
    "joint_power_hi_W": "Joint power + 1σ (as thrust_power_lo_W).",
    "positive_work_lo_J": "Positive work − 1σ (as thrust_power_lo_W, with the joint power's "
                          "exponent).",
    "positive_work_hi_J": "Positive work + 1σ (as positive_work_lo_J).",
    "thrust_power_speed_exponent": "n = d ln P_T / d ln U used for the thrust-power band (from the "
                                   "model's steady states, or its glide drag).",
    "joint_power_speed_exponent": "n = d ln ⟨Σ P_j⟩ / d ln U used for the joint-power band.",
    "odba_g": "Mean overall dynamic body acceleration (1-norm of the high-passed acceleration) over "
              "the stroke.",
    "vedba_g": "Mean vectorial dynamic body acceleration (2-norm) over the stroke.",
    "msa_g": "Mean minimum specific acceleration | |A| − g | over the stroke.",
    **{f"joint{j}_power_W": f"Mean power τ_{j} θ̇_{j} of active joint {j} "
                            f"({('head|torso', 'torso|peduncle', 'mid-peduncle')[j - 1]}, at "
                            f"{(0.30, 0.62, 0.80)[j - 1]:.2f} L in the packaged dolphin)."
       for j in (1, 2, 3)},
    **{f"positive_work_joint{j}_J": f"Positive work of joint {j} over the stroke."
       for j in (1, 2, 3)},
    **{f"negative_work_joint{j}_J": f"Negative work of joint {j} over the stroke (≤ 0)."
       for j in (1, 2, 3)},
    # the stroke detector's own columns (``tagpipe strokes``; the HDF5 /strokes group is the above)
    "pitch_amplitude_rad": "Peak-to-peak torso pitch oscillation over the stroke.",
    "yaw_amplitude_rad": "Peak-to-peak torso yaw oscillation (lateral strokers; empty without a "
                         "gyroscope or a usable magnetometer).",
    "dorsoventral_accel_amplitude_mps2": "Peak-to-peak stroke-band specific force along body z.",
    "lateral_accel_amplitude_mps2": "Peak-to-peak stroke-band specific force along body y.",
    "pitch_rad": "Mean body pitch over the stroke (+ nose up).",
    "signal": "Source of the stroke signal at the stroke's middle (gyro, magnetometer, "
              "accelerometer).",
    "amplitude_scale": "Bending amplitude the model played over the stroke, relative to the speed "
                       "balance at the fused speed (1: the gait law's at that speed and "
                       "acceleration); bending.amplitude_source = \"tag\": estimated from the "
                       "tag's pitch oscillation, else 1 (the speed loop corrects it).",
    "amplitude_scale_std": "1-σ of amplitude_scale (0: prescribed by the gait law).",
    "amplitude_source": "What set the stroke's amplitude: tag, speed-balance (the tag's measurement "
                        "weighed less than the speed balance and prior) or gait-law.",
    "tag_pitch_amplitude_rad": "Torso-pitch fundamental amplitude over the stroke as the tag "
                               "measured it (gyro pitch rate / 2πf, else the fused pitch).",
    "model_pitch_amplitude_rad": "The same from the model's torso pitch: the tag signal the model "
                                 "predicts.",
    "tag_signal_residual": "(model_pitch_amplitude_rad − tag_pitch_amplitude_rad) / σ, σ the tag "
                           "fit's with the observation model's relative σ (bending."
                           "tag_model_std).",
    "model_valid_fraction": "Share of the stroke's model samples marked valid (1 = all).",
    "quality": "Sum of the quality bits below (0 = a clean stroke).",
})

#: Bit name of the ``quality`` column → meaning.
FLAG_MEANINGS: Mapping[str, str] = MappingProxyType({
    "edge": "First or last stroke of a bout: next to a glide, a gap or the record's end.",
    "irregular": "Duration outside 2/3–3/2 of its neighbours' median.",
    "weak": "Amplitude below half the local stroking amplitude.",
    "poor_signal": "The segment's stroke signal scored below strokes.good_quality.",
    "uncalibrated": "Detected on the accelerometer alone: no gyroscope or magnetometer fixes its "
                    "phase.",
    "bridged": "Re-timed from the rhythm around a short disturbance (a breath, a roll).",
    "noise": "The record's oscillations are sensor noise, not swimming (the stroke gate, "
             "gate.min_stroke_amplitude_deg): set in the stroke detector's table only; such "
             "strokes never reach the model.",
    "model_invalid": "The model columns are empty: the stroke's model segment diverged again after "
                     "a retry at half the step, was warming up, or had implausible inputs.",
    "efficiency_undefined": "Joint power, or the fluke's work on the water, not meaningfully "
                            "positive: efficiency / fluke_efficiency empty.",
    "speed_uncertain": "Fused speed missing, or its 1-σ above energetics.max_speed_rel_std of it.",
    "model_speed_mismatch": "The model could not hold the tag's speed (energetics."
                            "max_speed_mismatch).",
    "outside_calibration": "The morphology is outside the dolphin model's calibration (another "
                           "species or body size): values are the dolphin model's, not validated.",
    "band_undefined": "No power–speed exponent: the ±1σ band columns are empty.",
    "damaged_data": "A NaN gap, clipping, spike or tag slip found by the QC reaches the stroke "
                    "(directly, through the filters, or through the model's memory): its values "
                    "rest on repaired sensor data.",
    "tag_signal_misfit": "The model's torso-pitch amplitude is more than 3σ from the tag's "
                         "(|tag_signal_residual| > 3).",
    "speed_misfit": "The model's mean speed is more than 3 speed_std_mps from the fused speed.",
    "tag_signal_undefined": "Too few samples to fit the tag's pitch oscillation over the stroke: "
                            "the tag columns are empty.",
})


def column_rows(columns: Mapping[str, str]) -> list[tuple[str, str, str]]:
    """``(name, unit, meaning)`` for every column of a table's ``COLUMNS`` mapping.

    Parameters
    ----------
    columns : mapping of str to str
        Column name → unit (``1`` = dimensionless), e.g.
        :attr:`tagpipe.stages.energetics.core.EnergeticsTable.COLUMNS`.

    Returns
    -------
    list of tuple of str
        In the table's order; a column without a meaning here gets ``""``.
    """
    return [(name, unit, COLUMN_MEANINGS.get(name, "")) for name, unit in columns.items()]


def flag_rows(flags: Mapping[str, int]) -> list[tuple[int, str, str]]:
    """``(bit, name, meaning)`` for every quality bit, in bit order.

    Parameters
    ----------
    flags : mapping of str to int
        Flag name → bit value, e.g. :data:`tagpipe.stages.energetics.core.QUALITY_FLAGS`.

    Returns
    -------
    list of tuple
        A flag without a meaning here gets ``""``.
    """
    return [(bit, name, FLAG_MEANINGS.get(name, ""))
            for name, bit in sorted(flags.items(), key=lambda kv: kv[1])]
