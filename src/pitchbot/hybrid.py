"""The hybrid machine of MODEL.md section 4: modes, guards, resets, outcomes.

This module holds the *table*; the compiled engine
(:mod:`pitchbot.engine.core`) executes it.  Guards are written as functions
that are >= 0 while a mode holds and cross below zero when it must be left:

========== ============================== ============ =================================
mode       guard (event when < 0)         next         reset
========== ============================== ============ =================================
stopper    normal force f_h               released     none
stopper    stopper reaction               finger-link  l = l0, dl = 0
finger-link normal force f_h              released     none
finger-link L - l                         fingertip    phi = pi/2, dphi = -dl / r
finger-link l - l0 (so dl < 0)            stopper      plastic impact: dl = 0, joint
                                                       momentum M11 dth + M12 dl kept
fingertip  normal force f_f               released     none
fingertip  phi                            failed       (wrapped onto the end face)
fingertip  pi/2 - phi                     failed       (rolled back onto the face)
any        t reaches t_end                failed       (no release)
========== ============================== ============ =================================

Every guard is checked on entering a mode (the fingertip force jumps at
the transition and is often negative at once) and located to the root
inside a mode on the integrator's dense output.
"""

from __future__ import annotations

from enum import IntEnum

from pitchbot.models.common import FINGER_LINK, FINGERTIP, FREE_LINK, MODE_NAMES, STOPPER

__all__ = ["Mode", "Status", "MODE_NAMES", "STATUS_MESSAGES", "MAX_SEGMENTS"]

# Longest mode sequence the engine records; a throw that switches more often
# ends with Status.CHATTER.
MAX_SEGMENTS = 32


class Mode(IntEnum):
    """Contact modes of the hybrid system (paper Fig. 6); values are the engine's mode ids.

    ``.label`` is the paper's name (``"stopper"``, ``"finger-link"``, ``"fingertip"``,
    ``"flight"``), used in JSON, tables and DataFrames.
    """

    STOPPER = STOPPER
    FINGER_LINK = FINGER_LINK
    FINGERTIP = FINGERTIP
    FLIGHT = FREE_LINK

    @property
    def label(self) -> str:
        """The paper's name of the mode ("stopper", "finger-link", ...)."""
        return MODE_NAMES[int(self)]


class Status(IntEnum):
    """How a throw ended: ``ThrowResult.status``; ``BatchResult.status`` holds the values.

    ``.label`` is the name used in JSON, tables and DataFrames (``"released-fingertip"``),
    ``.message`` a sentence, ``.released`` whether the disk left the link.
    """

    RELEASED_STOPPER = 0
    RELEASED_FINGER_LINK = 1
    RELEASED_FINGERTIP = 2
    NO_RELEASE = 3
    WRAPPED = 4
    ROLLED_BACK = 5
    CHATTER = 6
    STEP_FAILURE = 7

    @property
    def released(self) -> bool:
        """True when the disk left the link (statuses 0-2)."""
        return self <= Status.RELEASED_FINGERTIP

    @property
    def message(self) -> str:
        """A human-readable sentence."""
        return STATUS_MESSAGES[self]

    @property
    def label(self) -> str:
        """Short lower-case name used in JSON and tables."""
        return self.name.lower().replace("_", "-")


STATUS_MESSAGES: dict[Status, str] = {
    Status.RELEASED_STOPPER: "released from the stopper: the face's normal force reached zero "
    "before the disk began to roll",
    Status.RELEASED_FINGER_LINK: "released from the finger-link contact: the face's normal "
    "force reached zero",
    Status.RELEASED_FINGERTIP: "released from the fingertip: the tip's normal force reached zero",
    Status.NO_RELEASE: "no release before the torque command ended",
    Status.WRAPPED: "failed: the disk rolled round the tip onto the end face (phi < 0)",
    Status.ROLLED_BACK: "failed: the disk rolled back from the tip onto the face (phi > pi/2)",
    Status.CHATTER: f"failed: more than {MAX_SEGMENTS} mode switches (stopper impacts chatter)",
    Status.STEP_FAILURE: "failed: the integrator's step size underflowed",
}

RELEASE_STATUS_OF_MODE = {
    Mode.STOPPER: Status.RELEASED_STOPPER,
    Mode.FINGER_LINK: Status.RELEASED_FINGER_LINK,
    Mode.FINGERTIP: Status.RELEASED_FINGERTIP,
}
