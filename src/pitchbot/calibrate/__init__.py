"""Calibration of the robot's unknown parameters (``pitchbot calibrate``).

:mod:`pitchbot.calibrate.paper` checks candidate robots against the paper's published numbers
(``calibrate --paper``).
"""
