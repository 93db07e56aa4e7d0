"""Joint friction (our addition, issue 11): viscous and Coulomb friction in the link's joint.

The joint torque on the link is the motor's command less the joint's losses,

    tau_j = tau - joint_damping * dtheta - joint_friction * s_j,

where ``s_j`` is the joint's state: +1 while the link turns counter-clockwise,
-1 while it turns clockwise, and 0 while it sticks.  ``tau_j`` replaces ``tau``
in the first (theta) equation of every mode, rolling and sliding, and in the
link alone after release; it is the generalised force ``-dR/d dtheta`` of the
Rayleigh function R = joint_damping dtheta^2 / 2 + joint_friction |dtheta|.

Rule at zero joint velocity (Coulomb, stick-slip):

- **stick**: with dtheta = 0 the joint passes whatever torque ``tau_hold``
  keeps ddtheta = 0 in the mode in force (the contact's other coordinates keep
  moving: a stuck link's disk can still roll along it).  The link stays stuck
  while ``|tau - tau_hold| <= joint_friction`` (the friction the joint has to
  supply is ``tau_hold - tau``).
- **break-away**: when ``|tau - tau_hold|`` exceeds ``joint_friction`` the link
  starts to turn in the direction of ``tau - tau_hold``, s_j = sign(tau - tau_hold).
- **stop**: while the link turns, ``s_j dtheta`` reaching 0 is an event located
  to the root; there dtheta is set to 0 and the stick rule decides (stuck, or
  turning the other way at once).

The throw starts at rest (t = 0, dtheta = 0), so the same rule decides whether
the first, small part of the command moves the link at all.  ``tau_hold`` is
found from the mode's accelerations, which are affine in the joint torque:
tau_hold = -a(0) / (a(1) - a(0)) with a(x) = ddtheta at joint torque x.
With joint_friction = 0 the state is never used; with both values 0 the
joint torque is the command itself, bit for bit.
"""

from numba import njit

from pitchbot.models.common import P_JDAMP, P_JFRIC


@njit(cache=True, error_model="numpy", inline="always")
def moving_torque(tau, dtheta, s_j, P):
    """Joint torque, N m, of a turning link: tau - joint_damping dtheta - joint_friction s_j."""
    return tau - P[P_JDAMP] * dtheta - P[P_JFRIC] * s_j


@njit(cache=True, error_model="numpy", inline="always")
def has_losses(P):
    """True when the joint has damping or friction (else the command is the joint torque)."""
    return P[P_JDAMP] != 0.0 or P[P_JFRIC] != 0.0


@njit(cache=True, error_model="numpy")
def decide(excess, P):
    """Joint state s_j at dtheta = 0 from excess = tau - tau_hold, N m: 0 stuck, else +-1."""
    if abs(excess) <= P[P_JFRIC]:
        return 0.0
    return 1.0 if excess > 0.0 else -1.0
