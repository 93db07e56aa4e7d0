"""Shared layout of the packed parameter vector and mode identifiers.

The compiled engine reads robot parameters from a float64 vector ``P``; the
indices below fix its layout (see :func:`pitchbot.params.as_array`).
Every model function is a pure function of the state and ``P``.
"""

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
P_SIZE = 18

# Contact modes (state vector y = [theta, q2, dtheta, dq2])
STOPPER = 0  # q2 = l0 fixed, dq2 = 0
FINGER_LINK = 1  # q2 = l, the disk's displacement along the link
FINGERTIP = 2  # q2 = phi, the disk centre's angle round the tip corner
FREE_LINK = 3  # after release: the link alone, q2 unused

MODE_NAMES = ("stopper", "finger-link", "fingertip", "flight")
