"""Measuring real throws from overhead camera video (the paper's image processing).

A camera above the air table films the throw; :func:`measure_video` finds the
disk and its marker in every frame, detects where the disk leaves the link and
fits its speed ``v`` [m/s], direction ``d_b`` [deg] and spin ``omega`` [deg/s,
positive clockwise] over the free flight, with standard errors.
:func:`render_throw` makes synthetic video of a simulated throw to test the
measurement; :func:`compare_throws` builds the paper's Table 2.

Modules: :mod:`~.calibration` (pixels <-> metres; conventions), :mod:`~.video`
(reading and writing), :mod:`~.detect` (disk and marker in one frame),
:mod:`~.fit` (release detection, least squares), :mod:`~.pipeline`
(:func:`measure_video`), :mod:`~.render`, :mod:`~.compare`, :mod:`~.plots`.
"""

from pitchbot.measure.calibration import Calibration
from pitchbot.measure.compare import ComparisonRow, compare_throws, read_release
from pitchbot.measure.fit import FlightFit
from pitchbot.measure.pipeline import Measurement, MeasureOptions, measure_video
from pitchbot.measure.render import RenderOptions, RenderResult, render_throw, simulate_for_render

__all__ = [
    "Calibration",
    "ComparisonRow",
    "FlightFit",
    "MeasureOptions",
    "Measurement",
    "RenderOptions",
    "RenderResult",
    "compare_throws",
    "measure_video",
    "read_release",
    "render_throw",
    "simulate_for_render",
]

from pitchbot.api import callable_package  # noqa: E402

callable_package(__name__)  # pitchbot.measure(...) calls pitchbot.api.measure(...)
