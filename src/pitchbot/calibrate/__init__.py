"""Calibration of the robot's unknown parameters (``pitchbot calibrate``).

- :mod:`pitchbot.calibrate.throws`: weighted least squares of chosen parameters against measured
  throws (``calibrate --throws FILE.csv``).
- :mod:`pitchbot.calibrate.paper`: candidate robots checked against the paper's published numbers
  (``calibrate --paper``).
"""
