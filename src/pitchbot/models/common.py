"""Shared layout of the packed parameter vector and mode identifiers.

The compiled engine reads robot parameters from a float64 vector ``P``; the
indices below fix its layout (see :func:`pack_params`).
Every model function is a pure function of the state and ``P``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pitchbot.params import RobotParams


P_M1 = 0
P_M2 = 1
P_L = 2
P_D = 3
P_RG1 = 4
P_R = 5
P_I1 = 6
P_I2 = 7
P_THETA0 = 8
P_L0 = 9
P_GAIN = 10
P_G = 11  # gravity in force: 0 in the horizontal plane
P_TEND = 12
P_HOLD = 13  # holding torque in force, N m (0 when off or horizontal)
P_MU = 14
P_NPIECES = 15  # pieces of the torque basis expansion (pitchbot.torque.poly_layout)
P_INV_H = 16  # 1 / piece width, 1/s
P_MU_S = 17  # static friction coefficient mu_static
P_JDAMP = 18  # viscous joint friction, N m s/rad (torque -P_JDAMP * dtheta)
P_JFRIC = 19  # Coulomb joint friction, N m (torque -P_JFRIC * sign(dtheta); stick at rest)
P_SIZE = 20

# Contact modes (state vector y = [theta, q2, dtheta, dq2])
STOPPER = 0  # q2 = l0 fixed, dq2 = 0
FINGER_LINK = 1  # q2 = l, the disk's displacement along the link
FINGERTIP = 2  # q2 = phi, the disk centre's angle round the tip corner
FREE_LINK = 3  # after release: the link alone, q2 unused
# Sliding modes (finite mu): the state grows by the disk's own spin dpsi (and the
# energy account), y = [theta, q2, dtheta, dq2, dpsi, work, dissipated]
FINGER_LINK_SLIDING = 4  # q2 = l
FINGERTIP_SLIDING = 5  # q2 = phi
STOPPER_SLIDING = 6  # q2 = l0 fixed, dq2 = 0

MODE_NAMES = (
    "stopper", "finger-link", "fingertip", "flight",
    "finger-link-sliding", "fingertip-sliding", "stopper-sliding",
)  # fmt: skip
SLIDING_OF = {STOPPER: STOPPER_SLIDING, FINGER_LINK: FINGER_LINK_SLIDING, FINGERTIP: FINGERTIP_SLIDING}
ROLLING_OF = {v: k for k, v in SLIDING_OF.items()}


def pack_params(params: RobotParams, plane: str) -> np.ndarray:
    """Pack parameters into the float64 vector the compiled engine reads.

    The layout is fixed by the ``P_*`` indices above.
    """
    import pitchbot.models.common as c
    from pitchbot.torque import poly_layout

    p = np.zeros(c.P_SIZE)
    p[c.P_M1] = params.m1
    p[c.P_M2] = params.m2
    p[c.P_L] = params.L
    p[c.P_D] = params.d
    p[c.P_RG1] = params.r_g1
    p[c.P_R] = params.r
    p[c.P_I1] = params.I1_value
    p[c.P_I2] = params.I2_value
    p[c.P_THETA0] = params.theta0
    p[c.P_L0] = params.l0
    p[c.P_GAIN] = params.torque_gain
    p[c.P_G] = params.gravity(plane)
    p[c.P_TEND] = params.t_end
    p[c.P_HOLD] = params.hold_torque_value(plane)
    p[c.P_MU] = params.mu
    p[c.P_MU_S] = params.mu_static_value
    p[c.P_NPIECES], p[c.P_INV_H] = poly_layout(params)
    p[c.P_JDAMP] = params.joint_damping
    p[c.P_JFRIC] = params.joint_friction
    return p
