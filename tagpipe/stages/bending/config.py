"""Settings of the bending stage (:func:`tagpipe.stages.bending.core.estimate_bending`)."""

from __future__ import annotations

from dataclasses import dataclass

from tagpipe.errors import ConfigError
from tagpipe.model.checks import check_fields

__all__ = ["BendingConfig", "AMPLITUDE_SOURCES"]

#: Values of ``[bending] amplitude_source``.
AMPLITUDE_SOURCES = ("auto", "gait-law", "tag")


@dataclass(frozen=True)
class BendingConfig:
    """Settings of :func:`estimate_bending`.

    Attributes
    ----------
    max_rate_hz : float
        Highest rate of the kinematics' time base (the fused base is decimated by an integer) [Hz].
    transition_fraction : float
        Width of the frequency transition between touching strokes, fraction of the shorter [-].
    edge_fraction : float
        Ramp of frequency and amplitude inside a bout's first and last stroke, fraction of it [-].
    touch_tolerance_s : float
        Strokes closer than this count as touching (one bout) [s].
    target_smoothing_s : float
        Centred moving average applied to the fused speed and pitch (the controllers track cycle
        means) [s], for strokes at ``target_smoothing_frequency_hz``; a record of slower median
        strokes gets it lengthened by ``target_smoothing_frequency_hz / f`` (never shortened).
    target_smoothing_frequency_hz : float
        The stroke frequency the smoothing is set for (2 s are 3 strokes at 1.5 Hz; a whale's
        0.1–0.3 Hz strokes are averaged over as many) [Hz].
    min_speed_mps : float
        Lower bound of the target speed [m/s] (0.2 L/s of the 2.5-m default animal; in m/s, not
        L/s, because routine swimming speeds do not grow with body size: 1–2 m/s from seabirds
        to sperm whales, Sato et al. 2007 Proc R Soc B 274:471).
    calibration_speed_step_mps : float
        Calibration speeds are rounded to this grid (so that tables are reused) and kept within
        1–7.5 m/s (0.4–3 L/s of the default animal) [m/s].
    amplitude_source : {"auto", "gait-law", "tag"}
        Where the per-stroke amplitude comes from: the gait law at the fused speed, corrected by
        the driven run's speed loop, or the tag's own record of each stroke combined with the
        speed balance (:mod:`tagpipe.stages.bending.amplitude_estimate`; the speed loop is then
        off, and an outer loop carries the deployment's drag factor instead,
        ``drag_factor_loop``).  ``auto`` (the default): the tag when it leads the estimate of at
        least ``auto_min_tag_share`` of the strokes, else the gait law (a record sampled too
        slowly for a stroke's pitch fit, e.g. 1 Hz, tells the amplitude nothing the speed loop
        does not); the choice is in the kinematics' meta ``amplitude`` (``source``,
        ``requested``, ``tag_share``) and the summary.
    auto_min_tag_share : float
        Share of strokes the tag must lead for ``auto`` to choose it [-].
    amplitude_prior_std : float
        Prior σ of the amplitude scale around the gait law (tag source) [-].
    amplitude_stroke_correlation : float
        Stroke-to-stroke AR(1) coefficient of the amplitude scale (tag source) [-].
    speed_balance_std : float
        σ of the speed balance as a measurement of one stroke's amplitude scale, before the
        speed's own relative σ is added (tag source) [-].
    tag_model_std : float
        Relative σ of the observation model (tag source) [-].  Calibration: model-driven
        synthetic deployment, 30 min, ``--amplitude-variation 0.3``, seed 11 (never the
        acceptance seeds 1–3), with and without a speed sensor: among 0.04, 0.025 and 0.015 the
        value whose joint-power ±1σ band covers the truth nearest 68 % while ±3σ stays ≥ 97 %:
        0.025 (0.684 / 0.784; ±3σ 0.972 / 0.976; 0.04: 0.797 / 0.857; 0.015: ±3σ 0.945).
    amplitude_iterations : int
        Driven runs that refine the tag source's amplitude with the model as its own
        observation model, after the first (:mod:`tagpipe.stages.bending.amplitude_refine`) [-].
    drag_factor_loop : bool
        Tag source: between these runs, an outer loop scales the body's resistive drag by a
        deployment drag factor until the model's median speed over the strokes is the fused
        speed's (the amplitude stays the tag's; the speed balance and the prior centre on the
        amplitude the scaled model needs).  Off: the parameter set's drag, and the factor is
        only reported.
    """

    max_rate_hz: float = 25.0
    transition_fraction: float = 0.25
    edge_fraction: float = 0.25
    touch_tolerance_s: float = 1e-3
    target_smoothing_s: float = 2.0
    target_smoothing_frequency_hz: float = 1.5
    min_speed_mps: float = 0.5
    calibration_speed_step_mps: float = 0.5
    amplitude_source: str = "auto"
    auto_min_tag_share: float = 0.5
    amplitude_prior_std: float = 0.3
    amplitude_stroke_correlation: float = 0.5
    speed_balance_std: float = 0.3
    tag_model_std: float = 0.025
    amplitude_iterations: int = 3
    drag_factor_loop: bool = True

    def __post_init__(self):
        if self.amplitude_source not in AMPLITUDE_SOURCES:
            raise ConfigError(f"unknown amplitude source {self.amplitude_source!r} (choose from "
                              f"{AMPLITUDE_SOURCES})", field="bending.amplitude_source")
        check_fields(self, {
            **dict.fromkeys(("amplitude_prior_std", "speed_balance_std", "tag_model_std",
                             "max_rate_hz", "target_smoothing_s", "target_smoothing_frequency_hz",
                             "min_speed_mps", "calibration_speed_step_mps"), "> 0"),
            "amplitude_iterations": "integer >= 0", "auto_min_tag_share": "[0, 1]",
            "amplitude_stroke_correlation": "[0, 1)", "transition_fraction": "(0, 0.5]",
            "edge_fraction": "(0, 0.5]"}, table="bending", error=ConfigError)
