"""Symbolic derivation of the contact models (sympy), and checks of the paper's equations.

The models of :mod:`pitchbot.models` are hand-written numba code.  This module derives the
same models from first principles, from the geometry of MODEL.md section 1 and a Lagrangian,
so that the fast code can be tested against an independent derivation:

- **finger-link** (paper eqs. 1-3), q = (theta, l): ball centre p = l e + (r + d/2) n, spin
  (CCW) theta_dot - l_dot / r;
- **fingertip** (paper eqs. 4-6), q = (theta, phi): ball centre L e + (d/2) n + r u,
  u = (cos(theta + phi), sin(theta + phi)), spin theta_dot + phi_dot;
- **stopper** (our addition), q = (theta,): the finger-link geometry held at l = l0.

with e = (cos theta, sin theta), n = (-sin theta, cos theta).  For each model

    T = 1/2 (I1 + m1 r_g1^2) theta_dot^2 + 1/2 m2 |p_dot|^2 + 1/2 I2 spin^2,
    V = g (m1 r_g1 sin theta + m2 p_y),

and the Euler-Lagrange equations d/dt dT/dq_dot - dT/dq + dV/dq = (tau, 0) are written as
M(q) q_ddot + h(q, q_dot) + G(q) = (tau, 0): M is the Hessian of T in q_dot, h collects the
Coriolis and centrifugal terms (the q_ddot-free part of d/dt dT/dq_dot - dT/dq) and
G = dV/dq.  The contact forces on the ball follow from Newton's law,
F = m2 p_ddot + m2 g y_hat (the force of the link on the ball), resolved on the contact
normal and tangent; in the stopper mode the ball's rotation gives the face friction
(I2 spin_dot = r f_t, the stopper contact being frictionless) and the rest of the force
along the link is the stopper reaction.

Public functions
----------------
derive_finger_link, derive_fingertip, derive_stopper
    The derivations (:class:`Derivation`, sympy expressions), cached.
finger_link_functions, fingertip_functions, stopper_functions
    Numeric callables (:class:`ModelFunctions`), lambdified from the derivations, cached.
derive_finger_link_sliding, derive_fingertip_sliding, derive_stopper_sliding
    The sliding modes of finite Coulomb friction (:class:`SlidingDerivation`): the disk's
    rotation psi is a coordinate, the slip velocity is derived from the contact kinematics,
    friction enters as the generalised force f_t ds/dq_dot with f_t = -mu sign(s) f_n, and
    the equations are solved for q_ddot; ``*_sliding_functions`` lambdify them.
param_values
    The ``p`` mapping those callables take, from a :class:`~pitchbot.params.RobotParams`.
appendix_a, paper_equation_checks
    The paper's Appendix A condition and its printed eqs. 2, 3, 5, 6, 11, 12 against the
    derivation (:class:`AppendixAResult`, :class:`Check`).
latex_report, text_report
    The derived equations and the checks as LaTeX fragments or plain text.

All quantities are SI: m, kg, s, rad, N, N m.  ``python -m pitchbot.symbolic`` prints the
text report.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import sympy as sp

from pitchbot.params import RobotParams, check_plane

__all__ = [
    "PARAM_NAMES",
    "AppendixAResult",
    "Check",
    "Derivation",
    "ModelFunctions",
    "appendix_a",
    "derive_finger_link",
    "derive_fingertip",
    "derive_stopper",
    "derive_finger_link_sliding",
    "derive_fingertip_sliding",
    "derive_stopper_sliding",
    "finger_link_sliding_functions",
    "fingertip_sliding_functions",
    "stopper_sliding_functions",
    "SlidingDerivation",
    "SlidingFunctions",
    "finger_link_functions",
    "fingertip_functions",
    "latex_report",
    "paper_equation_checks",
    "param_values",
    "stopper_functions",
    "text_report",
]

# ----------------------------------------------------------------------------- symbols
m1, m2, L, d, r_g1, r, I1, I2, l0 = sp.symbols("m1 m2 L d r_g1 r I1 I2 l0", positive=True)
g = sp.Symbol("g", nonnegative=True)
tau = sp.Symbol("tau", real=True)
theta, l, phi = sp.symbols("theta l phi", real=True)
dtheta, dl, dphi = sp.symbols("dtheta dl dphi", real=True)
ddtheta, ddl, ddphi = sp.symbols("ddtheta ddl ddphi", real=True)
psi, dpsi, ddpsi = sp.symbols("psi dpsi ddpsi", real=True)
mu = sp.Symbol("mu", nonnegative=True)
sigma = sp.Symbol("sigma", real=True)  # sign of the slip velocity, +1 or -1
# joint friction (issue 11): viscous b_j (N m s/rad), Coulomb f_j (N m), joint state s_j = sign(dtheta)
b_j = sp.Symbol("joint_damping", nonnegative=True)
f_j = sp.Symbol("joint_friction", nonnegative=True)
s_j = sp.Symbol("s_j", real=True)

PARAM_NAMES: tuple[str, ...] = ("m1", "m2", "L", "d", "r_g1", "r", "I1", "I2", "l0", "g")
"""Keys of the parameter mapping the numeric callables take (see :func:`param_values`)."""

_PARAM_SYMBOLS: tuple[sp.Symbol, ...] = (m1, m2, L, d, r_g1, r, I1, I2, l0, g)

_LATEX_NAMES: dict[sp.Symbol, str] = {
    r_g1: r"r_{g1}",
    I1: r"I_1",
    I2: r"I_2",
    m1: r"m_1",
    m2: r"m_2",
    l0: r"l_0",
    dtheta: r"\dot{\theta}",
    dl: r"\dot{l}",
    dphi: r"\dot{\phi}",
    ddtheta: r"\ddot{\theta}",
    ddl: r"\ddot{l}",
    ddphi: r"\ddot{\phi}",
    dpsi: r"\dot{\psi}",
    ddpsi: r"\ddot{\psi}",
}


def _e(th: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.cos(th), sp.sin(th)])


def _n(th: sp.Expr) -> sp.Matrix:
    return sp.Matrix([-sp.sin(th), sp.cos(th)])


def _ddt(expr: sp.Expr | sp.Matrix, q, dq, ddq):
    """Total time derivative of an expression in (q, dq) along (dq, ddq)."""
    out = 0 * expr
    for qi, dqi, ddqi in zip(q, dq, ddq, strict=True):
        out = out + sp.diff(expr, qi) * dqi + sp.diff(expr, dqi) * ddqi
    return out


def _simp(expr: sp.Expr) -> sp.Expr:
    """Canonical simplified form: expand, merge sin^2 + cos^2, expand again."""
    return sp.expand(sp.trigsimp(sp.expand(expr)))


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    """True if ``a - b`` simplifies to zero."""
    diff = _simp(sp.expand_trig(a - b))
    if diff == 0:
        return True
    return sp.simplify(diff) == 0


# -------------------------------------------------------------------------- derivation
@dataclass(frozen=True)
class Derivation:
    """One contact model derived from its Lagrangian (sympy expressions).

    Attributes
    ----------
    name : str
        ``"finger_link"``, ``"fingertip"`` or ``"stopper"``.
    q, dq, ddq : tuple of sympy.Symbol
        Generalised coordinates (rad, m), their rates and accelerations.
    T, V : sympy.Expr, J
        Kinetic and potential energy.
    M : sympy.ImmutableMatrix
        Mass matrix M(q) (kg m^2, kg m, kg).
    h : sympy.ImmutableMatrix
        Coriolis/centrifugal terms h(q, dq) (N m, N).
    G : sympy.ImmutableMatrix
        Gravity terms dV/dq (N m, N).
    accelerations : sympy.ImmutableMatrix
        ddq solving M ddq + h + G = (tau, 0, ...), in (q, dq, tau).
    ball_position, ball_velocity, ball_acceleration : sympy.ImmutableMatrix
        Ball centre (m), its velocity (m/s) and acceleration (m/s^2; in q, dq, ddq).
    spin : sympy.Expr, rad/s
        Ball spin, counter-clockwise positive.
    force_names : tuple of str
        Names of the contact force components.
    contact_forces : sympy.ImmutableMatrix, N
        Contact force components on the ball, in (q, dq, ddq).
    """

    name: str
    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    ddq: tuple[sp.Symbol, ...]
    T: sp.Expr
    V: sp.Expr
    M: sp.ImmutableMatrix
    h: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    accelerations: sp.ImmutableMatrix
    ball_position: sp.ImmutableMatrix
    ball_velocity: sp.ImmutableMatrix
    ball_acceleration: sp.ImmutableMatrix
    spin: sp.Expr
    force_names: tuple[str, ...]
    contact_forces: sp.ImmutableMatrix

    @property
    def energy_rate(self) -> sp.Expr:
        """d(T + V)/dt along (dq, ddq), W (equals tau * dtheta on the equations of motion)."""
        return _ddt(self.T + self.V, self.q, self.dq, self.ddq)


def _lagrangian_terms(T: sp.Expr, V: sp.Expr, q, dq, ddq):
    """M, h, G of the Euler-Lagrange equations d/dt dT/ddq - dT/dq + dV/dq = Q."""
    n = len(q)
    p_mom = [sp.diff(T, dqi) for dqi in dq]
    M = sp.Matrix(n, n, lambda i, j: _simp(sp.diff(p_mom[i], dq[j])))
    zero_acc = dict.fromkeys(ddq, 0)
    h = sp.Matrix([_simp((_ddt(p_mom[i], q, dq, ddq) - sp.diff(T, q[i])).subs(zero_acc)) for i in range(n)])
    G = sp.Matrix([_simp(sp.diff(V, qi)) for qi in q])
    return M, h, G


def _mechanics(q, dq, ddq, position: sp.Matrix, spin: sp.Expr):
    """The disk centre's velocity and acceleration, T and V of link plus disk, and M, h, G.

    The link turns about the joint (inertia I1 + m1 r_g1^2); the disk's centre is at
    ``position`` and it turns at ``spin`` (CCW); gravity along -y in the vertical plane.
    """
    velocity = _ddt(position, q, dq, ddq)
    acceleration = _ddt(velocity, q, dq, ddq)
    T = _simp(
        sp.Rational(1, 2) * (I1 + m1 * r_g1**2) * dtheta**2
        + sp.Rational(1, 2) * m2 * (velocity.T * velocity)[0, 0]
        + sp.Rational(1, 2) * I2 * spin**2
    )
    V = g * (m1 * r_g1 * sp.sin(theta) + m2 * position[1])
    M, h, G = _lagrangian_terms(T, V, q, dq, ddq)
    return velocity, acceleration, T, V, M, h, G


def _derive(name: str, q, dq, ddq, position: sp.Matrix, spin: sp.Expr, force_rule) -> Derivation:
    velocity, acceleration, T, V, M, h, G = _mechanics(q, dq, ddq, position, spin)
    rhs = sp.Matrix([tau] + [0] * (len(q) - 1)) - h - G
    acc = M.adjugate() * rhs / M.det()
    # force of the link on the ball: m2 p_ddot = F - m2 g y_hat
    F = m2 * acceleration + sp.Matrix([0, m2 * g])
    names, forces = force_rule(F, spin)
    return Derivation(
        name=name,
        q=tuple(q),
        dq=tuple(dq),
        ddq=tuple(ddq),
        T=T,
        V=V,
        M=sp.ImmutableMatrix(M),
        h=sp.ImmutableMatrix(h),
        G=sp.ImmutableMatrix(G),
        accelerations=sp.ImmutableMatrix(acc),
        ball_position=sp.ImmutableMatrix(position.applyfunc(sp.expand)),
        ball_velocity=sp.ImmutableMatrix(velocity.applyfunc(sp.expand)),
        ball_acceleration=sp.ImmutableMatrix(acceleration.applyfunc(sp.expand)),
        spin=spin,
        force_names=tuple(names),
        contact_forces=sp.ImmutableMatrix([_simp(f) for f in forces]),
    )


@functools.cache
def derive_finger_link() -> Derivation:
    """Finger-link contact model, q = (theta, l), from its Lagrangian.

    The ball rolls without slip on the +n face: centre p = l e + (r + d/2) n, spin
    theta_dot - l_dot / r.  Contact forces: ``normal`` = F . n (the face pushing the ball),
    ``tangential`` = F . e (friction along the link), N.
    """
    position = l * _e(theta) + (r + d / 2) * _n(theta)

    def forces(F, spin):
        return ("normal", "tangential"), [(F.T * _n(theta))[0, 0], (F.T * _e(theta))[0, 0]]

    return _derive("finger_link", (theta, l), (dtheta, dl), (ddtheta, ddl), position, dtheta - dl / r, forces)


@functools.cache
def derive_fingertip() -> Derivation:
    """Fingertip contact model, q = (theta, phi), from its Lagrangian.

    The ball rolls without slip on the tip corner L e + (d/2) n: centre = corner + r u,
    u = (cos(theta + phi), sin(theta + phi)), spin theta_dot + phi_dot.  Contact forces:
    ``normal`` = F . u (the corner pushing the ball), ``tangential`` = F . u_perp with
    u_perp = (-sin(theta + phi), cos(theta + phi)), N.
    """
    u = _e(theta + phi)
    u_perp = _n(theta + phi)
    position = L * _e(theta) + (d / 2) * _n(theta) + r * u

    def forces(F, spin):
        return ("normal", "tangential"), [(F.T * u)[0, 0], (F.T * u_perp)[0, 0]]

    return _derive(
        "fingertip", (theta, phi), (dtheta, dphi), (ddtheta, ddphi), position, dtheta + dphi, forces
    )


@functools.cache
def derive_stopper() -> Derivation:
    """Stopper mode, q = (theta,): the finger-link ball held at l = l0.

    One degree of freedom; the inertia is M11 of the finger-link model at l0 (derived here
    from the constrained Lagrangian, not copied).  Contact forces, N: ``normal`` = F . n;
    ``face_friction`` f_t from the ball's rotation, I2 spin_dot = r f_t (frictionless
    stopper); ``stopper_reaction`` = F . e - f_t, along +e (outward push on the ball).
    """
    position = l0 * _e(theta) + (r + d / 2) * _n(theta)
    spin = dtheta  # the ball turns with the link

    def forces(F, spin_expr):
        f_t = I2 * _ddt(spin_expr, (theta,), (dtheta,), (ddtheta,)) / r
        along = (F.T * _e(theta))[0, 0]
        return ("normal", "face_friction", "stopper_reaction"), [(F.T * _n(theta))[0, 0], f_t, along - f_t]

    return _derive("stopper", (theta,), (dtheta,), (ddtheta,), position, spin, forces)


# ------------------------------------------------------------------ joint friction
def joint_rayleigh() -> sp.Expr:
    """Rayleigh dissipation function of the joint, W: R = b_j dtheta^2 / 2 + f_j |dtheta|.

    Written with |dtheta| = s_j dtheta (s_j = sign(dtheta), constant while the link turns).
    """
    return b_j * dtheta**2 / 2 + f_j * s_j * dtheta


def joint_torque() -> sp.Expr:
    """Generalised force on theta of the command and the joint's friction, N m:
    Q_theta = tau - dR/d dtheta = tau - b_j dtheta - f_j s_j (:mod:`pitchbot.models.joint`)."""
    return tau - sp.diff(joint_rayleigh(), dtheta)


def accelerations_with_joint(der) -> sp.ImmutableMatrix:
    """The accelerations of a (rolling or sliding) derivation with the joint's friction:
    tau replaced by :func:`joint_torque` (the Euler-Lagrange equations with the Rayleigh
    function, d/dt dT/dq_dot - dT/dq + dV/dq + dR/dq_dot = (tau, 0, ...))."""
    return sp.ImmutableMatrix(der.accelerations.subs(tau, joint_torque()))


def joint_accelerations_function(der) -> Callable[..., tuple]:
    """Numeric ``f(*q, *dq, tau, joint_damping, joint_friction, s_j, p)`` -> ddq of a rolling
    derivation with the joint's friction (s_j = +1 or -1: the direction the link turns)."""
    return _numeric(der.q + der.dq + (tau, b_j, f_j, s_j), list(accelerations_with_joint(der)))


# ------------------------------------------------------------------ sliding models
@dataclass(frozen=True)
class SlidingDerivation:
    """A sliding contact model (finite Coulomb friction) derived from its Lagrangian.

    The disk's rotation angle psi (CCW, absolute) is a coordinate of its own.  The
    friction pair (f_t on the disk at its contact point, -f_t on the link at the same
    place) does the virtual work f_t delta s, where s is the slip velocity of the disk's
    contact point relative to the link along the tangent, so its generalised force is
    f_t ds/dq_dot.  The normal force comes from Newton's law for the disk's centre.
    With f_t = -mu sigma f_n (sigma = sign(s)) the equations of motion

        M q_ddot + h + G = (tau, 0, ...) + f_t ds/dq_dot

    are linear in q_ddot and solved here.

    Attributes
    ----------
    name : str
    q, dq, ddq : tuple of sympy.Symbol
    T, V : sympy.Expr, J
    M, h, G : sympy.ImmutableMatrix
    slip : sympy.Expr, m/s
        Slip velocity s of the disk's contact point relative to the link.
    friction_jacobian : sympy.ImmutableMatrix
        ds/dq_dot, the generalised direction of the friction force.
    normal_force : sympy.Expr, N
        In (q, dq, ddq).
    accelerations : sympy.ImmutableMatrix
        q_ddot in (q, dq, tau, mu, sigma).
    ball_position, ball_velocity : sympy.ImmutableMatrix
    spin : sympy.Expr, rad/s (= dpsi)
    """

    name: str
    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    ddq: tuple[sp.Symbol, ...]
    T: sp.Expr
    V: sp.Expr
    M: sp.ImmutableMatrix
    h: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    slip: sp.Expr
    friction_jacobian: sp.ImmutableMatrix
    normal_force: sp.Expr
    accelerations: sp.ImmutableMatrix
    ball_position: sp.ImmutableMatrix
    ball_velocity: sp.ImmutableMatrix
    spin: sp.Expr


def _derive_sliding(name, q, dq, ddq, position, normal_dir, contact_offset, tangent) -> SlidingDerivation:
    """Sliding model: the disk's centre at ``position``, its contact point at
    ``position + contact_offset`` (a point the link shares), normal ``normal_dir`` and
    tangent ``tangent`` (unit vectors) there; psi is ``q[-1]``."""
    spin = dq[-1]
    velocity, acceleration, T, V, M, h, G = _mechanics(q, dq, ddq, position, spin)
    # velocity of the disk's material point at the contact, and of the link's point there
    point = position + contact_offset
    disk_point = velocity + spin * sp.Matrix([-contact_offset[1], contact_offset[0]])
    link_point = dtheta * sp.Matrix([-point[1], point[0]])
    slip = _simp(((disk_point - link_point).T * tangent)[0, 0])
    J = sp.Matrix([sp.diff(slip, dqi) for dqi in dq])
    F = m2 * acceleration + sp.Matrix([0, m2 * g])
    fn = _simp((F.T * normal_dir)[0, 0])
    ft = -mu * sigma * fn
    eqs = M * sp.Matrix(ddq) + h + G - sp.Matrix([tau] + [0] * (len(q) - 1)) - ft * J
    A, b = sp.linear_eq_to_matrix(list(eqs), list(ddq))
    acc = A.LUsolve(b)
    return SlidingDerivation(
        name=name, q=tuple(q), dq=tuple(dq), ddq=tuple(ddq), T=T, V=V,
        M=sp.ImmutableMatrix(M), h=sp.ImmutableMatrix(h), G=sp.ImmutableMatrix(G),
        slip=slip, friction_jacobian=sp.ImmutableMatrix(J), normal_force=fn,
        accelerations=sp.ImmutableMatrix(acc),
        ball_position=sp.ImmutableMatrix(position.applyfunc(sp.expand)),
        ball_velocity=sp.ImmutableMatrix(velocity.applyfunc(sp.expand)), spin=spin,
    )  # fmt: skip


@functools.cache
def derive_finger_link_sliding() -> SlidingDerivation:
    """Finger-link sliding, q = (theta, l, psi): the disk slides along the +n face.

    Centre p = l e + (r + d/2) n, contact point p - r n on the face; slip along e
    (derived: s = dl + r (dpsi - dtheta)).
    """
    position = l * _e(theta) + (r + d / 2) * _n(theta)
    return _derive_sliding(
        "finger_link_sliding", (theta, l, psi), (dtheta, dl, dpsi), (ddtheta, ddl, ddpsi),
        position, _n(theta), -r * _n(theta), _e(theta),
    )  # fmt: skip


@functools.cache
def derive_fingertip_sliding() -> SlidingDerivation:
    """Fingertip sliding, q = (theta, phi, psi): the disk slides round the tip edge.

    Centre L e + (d/2) n + r u, contact point the corner (-r u from the centre); slip
    along u_perp (derived: s = r (dtheta + dphi - dpsi)).
    """
    u = _e(theta + phi)
    position = L * _e(theta) + (d / 2) * _n(theta) + r * u
    return _derive_sliding(
        "fingertip_sliding", (theta, phi, psi), (dtheta, dphi, dpsi), (ddtheta, ddphi, ddpsi),
        position, u, -r * u, _n(theta + phi),
    )  # fmt: skip


@functools.cache
def derive_stopper_sliding() -> SlidingDerivation:
    """Stopper sliding, q = (theta, psi): the disk held at l = l0 turns against the face.

    Contact point p - r n on the face; slip along e (derived: s = r (dpsi - dtheta)).
    """
    position = l0 * _e(theta) + (r + d / 2) * _n(theta)
    return _derive_sliding(
        "stopper_sliding", (theta, psi), (dtheta, dpsi), (ddtheta, ddpsi),
        position, _n(theta), -r * _n(theta), _e(theta),
    )  # fmt: skip


@dataclass(frozen=True)
class SlidingFunctions:
    """Numeric callables of a :class:`SlidingDerivation` (parameter mapping ``p`` last).

    With the coordinates without psi, ``x = (theta, q2)`` (or ``(theta,)`` on the stopper)
    and ``dx`` their rates:

    - ``accelerations(*x, *dx, dpsi, tau, mu, sigma, p)`` -> (ddtheta, [ddq2,] ddpsi);
    - ``normal_force(*x, *dx, ddtheta, [ddq2,] p)`` -> (f_n,), N;
    - ``slip(*x, *dx, dpsi, p)`` -> (s,), m/s;
    - ``energy(*x, *dx, dpsi, p)`` -> (T, V), J;
    - ``ball_state(*x, *dx, dpsi, p)`` -> (x, y, vx, vy, spin_ccw).
    """

    name: str
    accelerations: Callable[..., tuple]
    normal_force: Callable[..., tuple]
    slip: Callable[..., tuple]
    energy: Callable[..., tuple]
    ball_state: Callable[..., tuple]


def _sliding_functions(der: SlidingDerivation) -> SlidingFunctions:
    x, dx = der.q[:-1], der.dq[:-1]
    spin = der.dq[-1]
    ball = list(der.ball_position) + list(der.ball_velocity) + [der.spin]
    return SlidingFunctions(
        name=der.name,
        accelerations=_numeric(x + dx + (spin, tau, mu, sigma), list(der.accelerations)),
        normal_force=_numeric(x + dx + der.ddq[:-1], [der.normal_force]),
        slip=_numeric(x + dx + (spin,), [der.slip]),
        energy=_numeric(x + dx + (spin,), [der.T, der.V]),
        ball_state=_numeric(x + dx + (spin,), ball),
    )


@functools.cache
def finger_link_sliding_functions() -> SlidingFunctions:
    """Numeric finger-link sliding model, state (theta, l, dtheta, dl, dpsi)."""
    return _sliding_functions(derive_finger_link_sliding())


@functools.cache
def fingertip_sliding_functions() -> SlidingFunctions:
    """Numeric fingertip sliding model, state (theta, phi, dtheta, dphi, dpsi)."""
    return _sliding_functions(derive_fingertip_sliding())


@functools.cache
def stopper_sliding_functions() -> SlidingFunctions:
    """Numeric stopper sliding model, state (theta, dtheta, dpsi); the disk is at l = l0."""
    return _sliding_functions(derive_stopper_sliding())


_DERIVERS: dict[str, Callable[[], Derivation]] = {
    "finger_link": derive_finger_link,
    "fingertip": derive_fingertip,
    "stopper": derive_stopper,
}


# ------------------------------------------------------------------ numeric callables
def param_values(params: RobotParams | None = None, plane: str = "horizontal") -> dict[str, float]:
    """Parameter mapping for the numeric callables, from robot parameters and a plane.

    Parameters
    ----------
    params : RobotParams, optional
        Robot parameters (default: ``RobotParams()``); I1 and I2 are resolved.
    plane : {"horizontal", "vertical"}
        The horizontal plane has g = 0, the vertical one ``params.g``.

    Returns
    -------
    dict of str to float
        Keys :data:`PARAM_NAMES` (SI units: kg, m, kg m^2, m/s^2).
    """
    params = params or RobotParams()
    check_plane(plane)
    return {
        "m1": params.m1,
        "m2": params.m2,
        "L": params.L,
        "d": params.d,
        "r_g1": params.r_g1,
        "r": params.r,
        "I1": params.I1_value,
        "I2": params.I2_value,
        "l0": params.l0,
        "g": params.gravity(plane),
    }


def _numeric(args: tuple[sp.Symbol, ...], exprs: list[sp.Expr]) -> Callable[..., tuple]:
    """Lambdify ``exprs`` in ``args`` + the parameters; the result broadcasts over the inputs."""
    raw = sp.lambdify(list(args) + list(_PARAM_SYMBOLS), list(exprs), modules="numpy", cse=True)

    def call(*values, p: Mapping[str, float] | None = None):
        if p is None and values and isinstance(values[-1], Mapping):
            *values, p = values
        if p is None:
            raise TypeError("missing the parameter mapping p (see pitchbot.symbolic.param_values)")
        if len(values) != len(args):
            raise TypeError(f"expected {len(args)} state arguments ({', '.join(map(str, args))})")
        pv = [p[k] for k in PARAM_NAMES]
        out = raw(*values, *pv)
        shape = np.broadcast_shapes(*(np.shape(v) for v in values))
        if shape == ():
            return tuple(float(o) for o in out)
        return tuple(np.broadcast_to(np.asarray(o, dtype=float), shape).copy() for o in out)

    call.__doc__ = f"({', '.join(map(str, args))}, p) -> tuple"
    return call


@dataclass(frozen=True)
class ModelFunctions:
    """Numeric (numpy-vectorised) callables lambdified from a :class:`Derivation`.

    Every callable takes the state values positionally (scalars or broadcastable arrays)
    and the parameter mapping ``p`` (:func:`param_values`) last, positionally or as
    ``p=...``, and returns a tuple of floats (or of arrays of the broadcast shape).  With
    ``q = (theta, q2)`` for the two-DOF models (q2 = l in m or phi in rad) and
    ``q = (theta,)`` for the stopper:

    - ``mass_matrix(*q, p)`` -> upper triangle (M11, M12, M22) or (M11,), kg m^2, kg m, kg;
    - ``bias(*q, *dq, p)`` -> (h1, h2) or (h1,), N m, N;
    - ``gravity(*q, p)`` -> (G1, G2) or (G1,), N m, N;
    - ``accelerations(*q, *dq, tau, p)`` -> ddq, rad/s^2, m/s^2;
    - ``contact_forces(*q, *dq, *ddq, p)`` -> the components ``force_names``, N;
    - ``ball_state(*q, *dq, p)`` -> (x, y, vx, vy, spin_ccw), m, m/s, rad/s;
    - ``energy(*q, *dq, p)`` -> (T, V), J;
    - ``energy_rate(*q, *dq, *ddq, p)`` -> (d(T + V)/dt,), W.
    """

    name: str
    force_names: tuple[str, ...]
    mass_matrix: Callable[..., tuple]
    bias: Callable[..., tuple]
    gravity: Callable[..., tuple]
    accelerations: Callable[..., tuple]
    contact_forces: Callable[..., tuple]
    ball_state: Callable[..., tuple]
    energy: Callable[..., tuple]
    energy_rate: Callable[..., tuple]


def _functions(der: Derivation) -> ModelFunctions:
    q, dq, ddq = der.q, der.dq, der.ddq
    n = len(q)
    upper = [der.M[i, j] for i in range(n) for j in range(i, n)]
    ball = list(der.ball_position) + list(der.ball_velocity) + [der.spin]
    return ModelFunctions(
        name=der.name,
        force_names=der.force_names,
        mass_matrix=_numeric(q, upper),
        bias=_numeric(q + dq, list(der.h)),
        gravity=_numeric(q, list(der.G)),
        accelerations=_numeric(q + dq + (tau,), list(der.accelerations)),
        contact_forces=_numeric(q + dq + ddq, list(der.contact_forces)),
        ball_state=_numeric(q + dq, ball),
        energy=_numeric(q + dq, [der.T, der.V]),
        energy_rate=_numeric(q + dq + ddq, [der.energy_rate]),
    )


@functools.cache
def finger_link_functions() -> ModelFunctions:
    """Numeric finger-link model, state (theta [rad], l [m], dtheta [rad/s], dl [m/s])."""
    return _functions(derive_finger_link())


@functools.cache
def fingertip_functions() -> ModelFunctions:
    """Numeric fingertip model, state (theta [rad], phi [rad], dtheta, dphi [rad/s])."""
    return _functions(derive_fingertip())


@functools.cache
def stopper_functions() -> ModelFunctions:
    """Numeric stopper model, state (theta [rad], dtheta [rad/s]); the ball is at l = l0."""
    return _functions(derive_stopper())


# ------------------------------------------------------------------------- paper checks
@dataclass(frozen=True)
class Check:
    """One printed equation of the paper compared with the derivation.

    Attributes
    ----------
    name : str
        The paper's equation number and what it gives, e.g. ``"eq. 2a M11"``.
    holds : bool
        True if the printed form (as written in ``printed``) equals the derived one.
    note : str
        What was compared and, when it does not hold, what differs.
    printed, derived : sympy.Expr or sympy.Matrix
        The paper's form as transcribed here and the derived expression.
    """

    name: str
    holds: bool
    note: str
    printed: sp.Basic
    derived: sp.Basic


@dataclass(frozen=True)
class AppendixAResult:
    """The paper's Appendix A condition d(q_dot^T M q_dot)/dq2 for one model.

    Attributes
    ----------
    model : str
        ``"finger_link"`` or ``"fingertip"``.
    expression : sympy.Expr
        d(q_dot^T M q_dot)/dq2 as derived (J/m or J/rad).
    expected : sympy.Expr
        The closed form it should equal (the paper's eq. 11 or 12 result, with L for the
        paper's "l" in eq. 12).
    nonzero : bool
        True if the expression is not identically zero (the partial-integrability condition
        fails, so the model is second-order nonholonomic).
    matches_expected : bool
        True if ``expression`` equals ``expected`` identically.
    """

    model: str
    expression: sp.Expr
    expected: sp.Expr
    nonzero: bool
    matches_expected: bool


@functools.cache
def _appendix_a() -> tuple[AppendixAResult, ...]:
    out = []
    expected = {
        "finger_link": 2 * m2 * dtheta**2 * l,
        "fingertip": m2 * r * d * dtheta * (dtheta + dphi) * sp.cos(phi)
        - 2 * m2 * r * L * dtheta * (dtheta + dphi) * sp.sin(phi),
    }
    for der in (derive_finger_link(), derive_fingertip()):
        qd = sp.Matrix(der.dq)
        quad = (qd.T * der.M * qd)[0, 0]
        expr = sp.factor(_simp(sp.diff(quad, der.q[1])))
        out.append(
            AppendixAResult(
                model=der.name,
                expression=expr,
                expected=expected[der.name],
                nonzero=_simp(expr) != 0,
                matches_expected=_same(expr, expected[der.name]),
            )
        )
    return tuple(out)


def appendix_a() -> tuple[AppendixAResult, AppendixAResult]:
    """The paper's Appendix A: d(q_dot^T M q_dot)/dq2 for both models (eqs. 10-12).

    Returns
    -------
    tuple of AppendixAResult
        Finger-link (q2 = l; derived: 2 m2 l theta_dot^2) and fingertip (q2 = phi; derived:
        m2 r theta_dot (theta_dot + phi_dot) (d cos phi - 2 L sin phi)).  Both are non-zero,
        so the kinetic energy depends on the unactuated coordinate.
    """
    a, b = _appendix_a()
    return a, b


def _paper_forms() -> dict[str, sp.Expr]:
    """The paper's printed equations, transcribed as sympy expressions.

    The PDF text lost layout, dots and minus signs; each form is the reading that matches
    the surviving tokens.  Eq. 5a keeps its printed ``cos(theta)``; eq. 6 keeps its
    printed X, Y (no d term); eq. 12 uses ``L`` where the paper prints "l".
    """
    half = sp.Rational(1, 2)
    a = d * half + r
    s, c = sp.sin(theta), sp.cos(theta)
    su, cu = sp.sin(theta + phi), sp.cos(theta + phi)
    w = dtheta + dphi
    return {
        "2a": m1 * r_g1**2 + m2 * (r**2 + d**2 / 4 + r * d + l**2) + I1 + I2,
        "2b": -(m2 * (r + d / 2) + I2 / r),
        "2c": -(m2 * (r + d / 2) + I2 / r),
        "2d": m2 + I2 / r**2,
        "2e": 2 * m2 * l * dtheta * dl,
        "2f": -m2 * l * dtheta**2,
        # eq. 3a as extracted: the offset of the ball centre appears as r (d lost or left out)
        "3a_literal": sp.sqrt(dl**2 + l**2 * dtheta**2 + r**2 * dtheta**2 - 2 * dl * r * dtheta),
        "3a": sp.sqrt(dl**2 + l**2 * dtheta**2 + a**2 * dtheta**2 - 2 * dl * a * dtheta),
        # eq. 3b: d_b = arctan(num / den) + pi, with (num, den) = (vy, vx)
        "3b_num": dl * s + dtheta * (l * c - a * s),
        "3b_den": dl * c - dtheta * (l * s + a * c),
        "3c": dl / r - dtheta,
        "5a": m1 * r_g1**2
        + m2 * (r**2 + d**2 / 4 + r * d * sp.sin(phi) + L**2 + 2 * L * r * sp.cos(theta))
        + I1
        + I2,
        "5c": m2 * (L * r * sp.cos(phi) + d / 2 * sp.sin(phi) * r + r**2) + I2,
        "5d": m2 * (L * r * sp.cos(phi) + d / 2 * sp.sin(phi) * r + r**2) + I2,
        "5e": m2 * r**2 + I2,
        "5f": m2 * (d * r * sp.cos(phi) - 2 * L * r * sp.sin(phi)) * dtheta * dphi
        + m2 * (half * d * r * sp.cos(phi) - L * r * sp.sin(phi)) * dphi**2,
        "5g": m2 * r * (L * sp.sin(phi) - half * d * sp.cos(phi)) * dtheta**2,
        "6X": -(L * s * dtheta + r * su * w),
        "6Y": L * c * dtheta + r * cu * w,
        "6c": -dphi - dtheta,
        "11": (I1 + I2 + m2 * r**2 + m2 * d**2 / 4 + m2 * d * r + m1 * r_g1**2) * dtheta**2
        + m2 * l**2 * dtheta**2
        - (2 * m2 * r + m2 * d + 2 * I2 / r) * dtheta * dl
        + (m2 + I2 / r**2) * dl**2,
        "12": w * m2 * r * d * dtheta * sp.sin(phi)
        + w * 2 * m2 * r * L * dtheta * sp.cos(phi)
        + (I2 + m2 * r**2) * (dtheta**2 + 2 * dtheta * dphi + dphi**2)
        + (m2 * d**2 / 4 + m1 * r_g1**2 + m2 * L**2 + I1) * dtheta**2,
    }


@functools.cache
def _paper_equation_checks() -> tuple[Check, ...]:
    fl, ft = derive_finger_link(), derive_fingertip()
    P = _paper_forms()
    checks: list[Check] = []

    def add(name: str, printed: sp.Expr, derived: sp.Expr, note: str, note_bad: str = "") -> bool:
        holds = _same(printed, derived)
        checks.append(Check(name, holds, note if holds or not note_bad else note_bad, printed, derived))
        return holds

    # eq. 2: finger-link mass matrix and bias
    add("eq. 2a M11", P["2a"], fl.M[0, 0], "confirmed: (r + d/2)^2 = r^2 + r d + d^2/4")
    add("eq. 2b M12", P["2b"], fl.M[0, 1], "confirmed")
    add("eq. 2c M21", P["2c"], fl.M[1, 0], "confirmed (M symmetric)")
    add("eq. 2d M22", P["2d"], fl.M[1, 1], "confirmed")
    add("eq. 2e h1", P["2e"], fl.h[0], "confirmed")
    add("eq. 2f h2", P["2f"], fl.h[1], "confirmed")

    # eq. 3: finger-link release
    vx, vy = fl.ball_velocity
    speed = sp.sqrt(_simp(vx**2 + vy**2))
    add(
        "eq. 3a v",
        P["3a"],
        speed,
        "confirmed with the ball-centre offset r + d/2 (as in eq. 3b)",
    )
    lit = _same(P["3a_literal"], speed)
    lit_d0 = _same(P["3a_literal"], speed.subs(d, 0))
    checks.append(
        Check(
            "eq. 3a v (extracted text, offset r)",
            lit,
            "holds"
            if lit
            else "the extracted text shows r where the derivation has r + d/2 (the offset of the ball "
            "centre from the link axis); "
            + ("this reading holds for d = 0 only" if lit_d0 else "it differs even for d = 0"),
            P["3a_literal"],
            speed,
        )
    )
    num_ok = _same(P["3b_num"], vy) and _same(P["3b_den"], vx)
    checks.append(
        Check(
            "eq. 3b d_b",
            num_ok,
            "confirmed: d_b = arctan(vy / vx) + pi with the derived (vx, vy); the +pi branch is "
            "atan2(vy, vx) for vx < 0 (the paper's throws, d_b near 195 deg)"
            if num_ok
            else "numerator/denominator differ from the derived (vy, vx)",
            P["3b_num"] / P["3b_den"],
            vy / vx,
        )
    )
    add("eq. 3c omega", P["3c"], -fl.spin, "confirmed: omega clockwise-positive = -(theta_dot - l_dot/r)")

    # eq. 5: fingertip mass matrix and bias
    add(
        "eq. 5a M11 (as printed)",
        P["5a"],
        ft.M[0, 0],
        "holds",
        "typo: the printed 2 L r cos(theta) must be 2 L r cos(phi); the derived M11 depends on phi only",
    )
    add(
        "eq. 5a M11 with cos(theta) -> cos(phi)",
        P["5a"].subs(sp.cos(theta), sp.cos(phi)),
        ft.M[0, 0],
        "confirmed after correcting the typo",
    )
    add("eq. 5c M12", P["5c"], ft.M[0, 1], "confirmed")
    add("eq. 5d M21", P["5d"], ft.M[1, 0], "confirmed (M symmetric)")
    add("eq. 5e M22", P["5e"], ft.M[1, 1], "confirmed")
    add("eq. 5f h1", P["5f"], ft.h[0], "confirmed")
    add("eq. 5g h2", P["5g"], ft.h[1], "confirmed")

    # eq. 6: fingertip release
    vx, vy = ft.ball_velocity
    missing = -(d / 2) * dtheta * _e(theta)
    holds_x, holds_y = _same(P["6X"], vx), _same(P["6Y"], vy)
    omission = _same(vx - P["6X"], missing[0]) and _same(vy - P["6Y"], missing[1])
    checks.append(
        Check(
            "eq. 6a-6b X, Y (as printed)",
            holds_x and holds_y,
            "omission: derived velocity = printed (X, Y) - (d/2) theta_dot e exactly"
            if omission and not (holds_x and holds_y)
            else ("holds" if holds_x and holds_y else "differs from the derived velocity"),
            sp.Matrix([P["6X"], P["6Y"]]),
            sp.Matrix([vx, vy]),
        )
    )
    zero_d = {d: 0}
    ok0 = _same(P["6X"], vx.subs(zero_d)) and _same(P["6Y"], vy.subs(zero_d))
    checks.append(
        Check(
            "eq. 6a-6b X, Y with d = 0",
            ok0,
            "confirmed: the printed velocity is the derived one for a link of zero width",
            sp.Matrix([P["6X"], P["6Y"]]),
            sp.Matrix([vx, vy]).subs(zero_d),
        )
    )
    add("eq. 6c omega", P["6c"], -ft.spin, "confirmed: omega clockwise-positive = -(theta_dot + phi_dot)")

    # Appendix A, eqs. 11-12: the quadratic forms q_dot^T M q_dot
    for key, der, note in (
        ("11", fl, "confirmed"),
        ("12", ft, "confirmed, reading the paper's 'l' in the cos(phi) term as L"),
    ):
        qd = sp.Matrix(der.dq)
        add(f"eq. {key} q_dot^T M q_dot", P[key], (qd.T * der.M * qd)[0, 0], note)
    for res in appendix_a():
        eq = "11" if res.model == "finger_link" else "12"
        checks.append(
            Check(
                f"eq. {eq} d(q_dot^T M q_dot)/dq2",
                res.matches_expected and res.nonzero,
                f"confirmed, not identically zero: {sp.sstr(res.expression)}"
                + (" (the paper prints l for L)" if eq == "12" else ""),
                res.expected,
                res.expression,
            )
        )
    return tuple(checks)


def paper_equation_checks() -> tuple[Check, ...]:
    """The paper's printed eqs. 2a-2f, 3a-3c, 5a-5g, 6 and 11-12 against the derivation.

    Returns
    -------
    tuple of Check
        One entry per comparison.  Expected outcome: eqs. 2, 3b, 3c, 5b-5g, 6c, 11, 12 hold;
        eq. 5a as printed does not (typo cos(theta) for cos(phi)) and holds after the
        correction; eq. 6's (X, Y) omit the -(d/2) theta_dot e term (holds for d = 0);
        eq. 3a holds with the offset r + d/2 (the extracted text shows only r).
    """
    return _paper_equation_checks()


# ---------------------------------------------------------------------------- reports
def _tex(expr) -> str:
    return sp.latex(expr, symbol_names=_LATEX_NAMES)


_TEX_TEXT_ESCAPES = {
    "\\": r"\textbackslash{}",
    "_": r"\_",
    "^": r"\^{}",
    "&": r"\&",
    "%": r"\%",
    "#": r"\#",
    "$": r"\$",
    "{": r"\{",
    "}": r"\}",
    "<": r"$<$",
    ">": r"$>$",
}


def _tex_text(text: str) -> str:
    """Escape plain text for a LaTeX text-mode cell."""
    return "".join(_TEX_TEXT_ESCAPES.get(ch, ch) for ch in text)


def _lagrange_rows(der: Derivation | SlidingDerivation) -> list[tuple[str, str, sp.Expr]]:
    """(plain name, LaTeX name, expression) of M (upper triangle), h and G of a model."""
    n = len(der.q)
    rows: list[tuple[str, str, sp.Expr]] = []
    for i in range(n):
        for j in range(i, n):
            rows.append((f"M{i + 1}{j + 1}", f"M_{{{i + 1}{j + 1}}}", sp.collect(der.M[i, j], m2)))
    for i in range(n):
        rows.append((f"h{i + 1}", f"h_{{{i + 1}}}", sp.factor(der.h[i]) if der.h[i] != 0 else der.h[i]))
    for i in range(n):
        rows.append((f"G{i + 1}", f"G_{{{i + 1}}}", sp.collect(der.G[i], g)))
    return rows


def _pretty_terms(der: Derivation) -> list[tuple[str, str, sp.Expr]]:
    """(plain name, LaTeX name, expression) of the derived equations, factored for reading."""
    rows = _lagrange_rows(der)
    rows.append(("x", "x_b", der.ball_position[0]))
    rows.append(("y", "y_b", der.ball_position[1]))
    rows.append(("vx", r"\dot{x}_b", sp.collect(der.ball_velocity[0], der.dq)))
    rows.append(("vy", r"\dot{y}_b", sp.collect(der.ball_velocity[1], der.dq)))
    rows.append(("spin", r"\omega_{\mathrm{ccw}}", der.spin))
    for name, f in zip(der.force_names, der.contact_forces, strict=True):
        tex = r"f_{\mathrm{" + name.replace("_", r"\ ") + "}}"
        rows.append((f"f_{name}", tex, sp.collect(f, [m2 * g, *der.ddq])))
    return rows


def _pretty_sliding_terms(der: SlidingDerivation) -> list[tuple[str, str, sp.Expr]]:
    """(plain name, LaTeX name, expression) of a sliding model: M, h, G, the slip s, the
    friction's generalised direction ds/dq_dot, the normal force and the friction law.

    The equations of motion are M q_ddot + h + G = (tau, 0, ...) + f_t ds/dq_dot with
    f_t = -mu sigma f_n (sigma = sign(s), fixed while sliding); f_n is linear in q_ddot,
    so they are one linear system (solved in :func:`derive_finger_link_sliding` and the
    others; its solution is too long to print usefully).
    """
    n = len(der.q)
    rows = _lagrange_rows(der)
    rows.append(("s", "s", der.slip))
    for i in range(n):
        tex = rf"\partial s / \partial \dot{{q}}_{{{i + 1}}}"
        rows.append((f"ds/d{der.dq[i]}", tex, der.friction_jacobian[i]))
    rows.append(("f_normal", r"f_{n}", sp.collect(der.normal_force, [m2 * g, *der.ddq])))
    rows.append(("f_friction", r"f_{t}", -mu * sigma * sp.Symbol("f_n")))
    return rows


_TITLES = {
    "finger_link": "Finger-link contact model, q = (theta, l)",
    "fingertip": "Fingertip contact model, q = (theta, phi)",
    "stopper": "Stopper mode, q = (theta), ball held at l = l0",
    "finger_link_sliding": "Finger-link sliding (finite mu), q = (theta, l, psi); "
    "M qdd + h + G = (tau, 0, 0) + f_t ds/dqdot",
    "fingertip_sliding": "Fingertip sliding (finite mu), q = (theta, phi, psi); "
    "M qdd + h + G = (tau, 0, 0) + f_t ds/dqdot",
    "stopper_sliding": "Stopper sliding (finite mu), q = (theta, psi), disk held at l = l0; "
    "M qdd + h + G = (tau, 0) + f_t ds/dqdot",
}
_SLIDING_DERIVERS: dict[str, Callable[[], SlidingDerivation]] = {
    "finger_link_sliding": derive_finger_link_sliding,
    "fingertip_sliding": derive_fingertip_sliding,
    "stopper_sliding": derive_stopper_sliding,
}


def _all_pretty_terms():
    """(key, rows) of every model, rolling then sliding."""
    for key, derive in _DERIVERS.items():
        yield key, _pretty_terms(derive())
    for key, derive in _SLIDING_DERIVERS.items():
        yield key, _pretty_sliding_terms(derive())


def latex_report() -> dict[str, str]:
    """The derived equations and the paper checks as LaTeX fragments.

    Returns
    -------
    dict of str to str
        Keys ``"finger_link"``, ``"fingertip"``, ``"stopper"`` (an ``align*`` block of
        M, h, G, ball state and contact forces each), ``"finger_link_sliding"``,
        ``"fingertip_sliding"``, ``"stopper_sliding"`` (M, h, G, the slip, its
        generalised direction, the normal force and the friction law), ``"appendix_a"`` and
        ``"paper_checks"`` (a ``tabular``).  No preamble; needs ``amsmath``.  Join the
        values with blank lines for the whole report.
    """
    out: dict[str, str] = {}
    for key, terms in _all_pretty_terms():
        lines = [rf"{lhs} &= {_tex(expr)}" for _, lhs, expr in terms]
        out[key] = f"% {_TITLES[key]}\n\\begin{{align*}}\n" + " \\\\\n".join(lines) + "\n\\end{align*}"
    rows = []
    for res in appendix_a():
        q2 = r"l" if res.model == "finger_link" else r"\phi"
        rows.append(
            rf"\frac{{\partial(\dot{{q}}^T M \dot{{q}})}}{{\partial {q2}}} &= {_tex(res.expression)}"
            + (r" \neq 0" if res.nonzero else r" = 0")
            + rf" & &\text{{({res.model.replace('_', '-')})}}"
        )
    out["appendix_a"] = "\\begin{align*}\n" + " \\\\\n".join(rows) + "\n\\end{align*}"
    body = [
        f"{_tex_text(c.name)} & {'yes' if c.holds else 'no'} & {_tex_text(c.note)} \\\\"
        for c in paper_equation_checks()
    ]
    out["paper_checks"] = (
        "\\begin{tabular}{p{0.28\\linewidth}cp{0.55\\linewidth}}\n"
        "equation & holds & note \\\\\n\\hline\n" + "\n".join(body) + "\n\\end{tabular}"
    )
    return out


def text_report() -> str:
    """The derived equations, Appendix A and the paper checks as plain text."""
    lines: list[str] = []
    for key, terms in _all_pretty_terms():
        lines.append(_TITLES[key])
        lines.append("-" * len(_TITLES[key]))
        for name, _, expr in terms:
            lines.append(f"  {name} = {sp.sstr(expr)}")
        lines.append("")
    lines.append("Appendix A: d(q_dot^T M q_dot)/dq2")
    for res in appendix_a():
        status = "non-zero" if res.nonzero else "ZERO"
        match = "matches" if res.matches_expected else "DOES NOT match"
        lines.append(f"  {res.model}: {sp.sstr(res.expression)}  ({status}; {match} the expected form)")
    lines.append("")
    lines.append("Paper equations against the derivation")
    for c in paper_equation_checks():
        lines.append(f"  [{'holds ' if c.holds else 'differs'}] {c.name}: {c.note}")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Print :func:`text_report` (``python -m pitchbot.symbolic``)."""
    print(text_report(), end="")


if __name__ == "__main__":
    main()
