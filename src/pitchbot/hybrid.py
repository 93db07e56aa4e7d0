"""The hybrid machine of MODEL.md section 4: modes, guards, resets, outcomes.

This module holds the *table*; the compiled engine
(:mod:`pitchbot.engine.core`) executes it.  Guards are written as functions
that are >= 0 while a mode holds and cross below zero when it must be left:

=========== ============================== ================ =================================
mode        guard (event when < 0)         next             reset
=========== ============================== ================ =================================
stopper     normal force f_h               candidate        none (see below)
                                           release
stopper     stopper reaction               finger-link      l = l0, dl = 0
finger-link normal force f_h               candidate        none
                                           release
finger-link L - l                          fingertip        phi = pi/2, dphi = -dl / r
finger-link l - l0 (so dl < 0)             stopper          plastic impact: dl = 0, joint
                                                            momentum M11 dth + M12 dl kept
fingertip   normal force f_f               candidate        none
                                           release
fingertip   phi                            failed           (wrapped onto the end face)
fingertip   pi/2 - phi                     failed           (rolled back onto the face)
any         t reaches t_end                failed           (no release)
=========== ============================== ================ =================================

A *candidate release* (the normal force reaches zero) is a release only if
the disk separates (issue 17).  With the contact's forces gone, the free disk
and the free link (driven by the command alone) are followed: if the link
comes within the disk deeper than ``recontact_tol`` before the gap has ever
opened beyond ``recontact_tol``, the disk does not separate (at f_n = 0 the
rolling contact still needs a tangential force, which vanishes with the
contact, and the jump of the link's acceleration can drive the link into the
disk).  The gap's second derivative at the candidate instant,
:func:`pitchbot.engine.core.separation_acceleration`, is reported and screens.
After a real separation any later penetration deeper than ``recontact_tol``
is a re-contact.  The rows this adds (``on_recontact`` is
:class:`pitchbot.simulate.EngineOptions`' option, default ``continue``):

=========== ============================== ================ =================================
mode        condition                      next             reset
=========== ============================== ================ =================================
candidate   the disk separates, no         released         none (status RELEASED_<mode>)
            re-contact follows
candidate   the same at t = 0 from the     left at rest     none; not a release (LEFT_AT_REST)
            stopper (the command swings
            the link away)
candidate   no separation, ``flag``        no clean release none (NO_CLEAN_RELEASE)
candidate   re-contact after separation,   released         none; ``recontact`` flagged
            ``flag``
candidate   no separation or re-contact,   flight, then     plastic impact at the located
            ``continue``                   finger-link or   penetration: no rebound along the
                                           fingertip        normal, sticking along the tangent
                                           (where it hits)  (rolling resumes); the mode's
                                                            generalised momentum G^T M V kept;
                                                            the disk moved onto the surface
flight      the hit is on the back or end  no clean release (NO_CLEAN_RELEASE)
            face, or inside the stopper
=========== ============================== ================ =================================

After an impact the machine goes on from the contact mode entered (its
guards checked on entry, as always) to the next candidate release; the
mode sequence records a ``flight`` segment (from the candidate release) and
the contact mode (from the impact) for each.  A throw that switches more
than :data:`MAX_SEGMENTS` times ends with CHATTER.

With a finite ``mu`` (issue 10) three sliding modes join, and every rolling
mode gets a friction guard; a candidate release from a sliding mode goes
through the separation check above like any other (its status is that of its
contact, RELEASED_FINGERTIP for fingertip-sliding):

=================== ============================== =================== ==========================
mode                guard (event when < 0)         next                reset
=================== ============================== =================== ==========================
stopper,            mu_static f_n - |f_t|          the same contact,   dpsi = rolling spin;
finger-link,        (rolling needs more friction   sliding             sign(s) = -sign(f_t)
fingertip           than it has)
finger-link         l - l0 (so dl < 0)             stopper-sliding     plastic impact: dl = 0,
                                                   (stopper if s = 0)  dpsi kept, M11 dth + M12 dl
                                                                       of the sliding model kept
stopper-sliding     normal force f_h               released            none
stopper-sliding     stopper reaction               finger-link-sliding l = l0, dl = 0
stopper-sliding     sign(s) s                      stopper             none (s = 0: rolling)
finger-link-sliding normal force f_h               released            none
finger-link-sliding L - l                          fingertip-sliding   phi = pi/2, dphi = -dl / r,
                                                                       dpsi kept (s_tip = -s)
finger-link-sliding l - l0 (so dl < 0)             stopper-sliding     as the finite-mu impact
finger-link-sliding sign(s) s                      finger-link         none (s = 0: rolling)
fingertip-sliding   normal force f_f               released            none
fingertip-sliding   phi / pi/2 - phi               failed              (wrapped / rolled back)
fingertip-sliding   sign(s) s                      fingertip           none (s = 0: rolling)
any sliding         det(friction-coupled M) /      failed              (PAINLEVE: the slide has
                    det(M) - 1e-3                                      no solution ahead)
finger-link-sliding L - l, fingertip-sliding       failed              (PAINLEVE: the slip cannot
                    with the flipped slip has no                       go on round the tip)
                    solution
flight              Coulomb re-contact impact:     the sliding         tangential impulse
                    sticking needs |J_t| >         variant of the      mu J_n sign(J_t), J_n
                    mu_static J_n                  contact hit         plastic; dpsi its own
=================== ============================== =================== ==========================

Every guard is checked on entering a mode (the fingertip force jumps at
the transition and is often negative at once) and located to the root
inside a mode on the integrator's dense output.  A rolling mode entered
when the slip of a sliding one reached zero checks its friction guard at
once: if rolling would need more than mu_static f_n, the disk slides on
the other way (the slip reverses).  Stick-slip that switches more than
``MAX_SEGMENTS`` times ends with :attr:`Status.CHATTER`.  A release from a
sliding mode has the status of its contact (``released-finger-link`` for
finger-link-sliding, and so on); the mode sequence tells the two apart.

With mu = inf the friction guard is never negative and the machine is the
paper's (plus our stopper) exactly, on the same code path.

Joint friction (issue 11, :mod:`pitchbot.models.joint`): with ``joint_friction``
> 0 every mode (the link alone after release too) carries the joint state
s_j (+1 / -1 turning, 0 stuck) and one more guard; the contact mode stays:

=========== ============================== ================ =================================
joint       guard (event when < 0)         next             reset
=========== ============================== ================ =================================
turning     s_j dtheta (the link stops)    stuck, or        dtheta = 0; stuck if
                                           turning back     |tau - tau_hold| <= joint_friction
stuck       joint_friction - |tau -        turning          s_j = sign(tau - tau_hold)
            tau_hold| (break-away)
=========== ============================== ================ =================================

tau_hold is the joint torque that keeps ddtheta = 0 in the mode in force.  The
throw starts by the same rule at t = 0, and after an impact (stopper or
re-contact) s_j follows the new dtheta.  More than 10,000 joint events in one
throw end it with CHATTER.  A disk released from the stopper by a link stuck
since t = 0 was never moved: LEFT_AT_REST.
"""

from __future__ import annotations

from enum import IntEnum

from pitchbot.models.common import (
    FINGER_LINK,
    FINGER_LINK_SLIDING,
    FINGERTIP,
    FINGERTIP_SLIDING,
    FREE_LINK,
    MODE_NAMES,
    STOPPER,
    STOPPER_SLIDING,
)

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
    FINGER_LINK_SLIDING = FINGER_LINK_SLIDING
    FINGERTIP_SLIDING = FINGERTIP_SLIDING
    STOPPER_SLIDING = STOPPER_SLIDING

    @property
    def label(self) -> str:
        """The paper's name of the mode ("stopper", "finger-link", ...)."""
        return MODE_NAMES[int(self)]

    @property
    def sliding(self) -> bool:
        """True for the sliding modes (finite mu)."""
        return self in SLIDING_MODES

    @property
    def rolling(self) -> Mode:
        """The rolling mode of the same contact (itself when rolling)."""
        return ROLLING_OF_MODE.get(self, self)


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
    NO_CLEAN_RELEASE = 8
    LEFT_AT_REST = 9
    PAINLEVE = 10

    @property
    def released(self) -> bool:
        """True when the disk left the link (statuses 0-2); LEFT_AT_REST is not a release."""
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
    Status.CHATTER: f"failed: more than {MAX_SEGMENTS} mode switches (stopper impacts or stick-slip "
    "chatter)",
    Status.STEP_FAILURE: "failed: the integrator's step size underflowed",
    Status.NO_CLEAN_RELEASE: "no clean release: where the normal force reached zero the freed link "
    "moves into the disk (it does not separate), or the link met the disk again where the model "
    "cannot continue (its back or end face)",
    Status.LEFT_AT_REST: "left at rest: the first torque swings the link away from the disk at "
    "t = 0 and the disk stays where it lay (not a release)",
    Status.PAINLEVE: "failed: the sliding disk's equations lose their solution (Painleve's paradox of "
    "rigid Coulomb contact, only for mu above about 8): the slip cannot go on round the tip, or the "
    "friction-coupled equations became singular mid-slide; a lower mu, or mu = inf, avoids it",
}

SLIDING_MODES = frozenset({Mode.STOPPER_SLIDING, Mode.FINGER_LINK_SLIDING, Mode.FINGERTIP_SLIDING})
ROLLING_OF_MODE = {
    Mode.STOPPER_SLIDING: Mode.STOPPER,
    Mode.FINGER_LINK_SLIDING: Mode.FINGER_LINK,
    Mode.FINGERTIP_SLIDING: Mode.FINGERTIP,
}

RELEASE_STATUS_OF_MODE = {
    Mode.STOPPER: Status.RELEASED_STOPPER,
    Mode.FINGER_LINK: Status.RELEASED_FINGER_LINK,
    Mode.FINGERTIP: Status.RELEASED_FINGERTIP,
    Mode.STOPPER_SLIDING: Status.RELEASED_STOPPER,
    Mode.FINGER_LINK_SLIDING: Status.RELEASED_FINGER_LINK,
    Mode.FINGERTIP_SLIDING: Status.RELEASED_FINGERTIP,
}
