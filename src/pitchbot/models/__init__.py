"""Contact models of the paper (section 3) and our stopper mode.

One module per mode; each gives the mass matrix, the bias (Coriolis and
centrifugal) and gravity terms, the accelerations for a joint torque, the
contact forces on the disk and the disk's position, velocity and spin.
All are numba-compiled pure functions of the state and the packed
parameter vector ``P`` (layout in :mod:`pitchbot.models.common`), callable
from Python too.
"""

from pitchbot.engine import announce_compiles

announce_compiles()  # before the first numba function is defined or called

from pitchbot.models import common, finger_link  # noqa: E402, fingertip, free_link, stopper

__all__ = ["common", "finger_link", "fingertip", "free_link", "stopper"]
