"""Simulate throws: one weight vector -> :class:`ThrowResult`, many -> :class:`BatchResult`.

This is the public face of the engine.  A throw starts in the stopper mode
at ``theta0`` at rest, runs through the hybrid machine (:mod:`pitchbot.hybrid`)
and ends with a :class:`~pitchbot.hybrid.Status`.  Failures of a throw are
results, not exceptions; bad input raises :class:`~pitchbot.params.ParameterError`.

Reported release values follow MODEL.md section 1: speed ``v`` (m/s),
direction ``direction_deg`` = atan2(vy, vx) in [0, 360) deg, and angular
velocity ``omega_deg_s`` positive *clockwise* seen from above.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from pitchbot.engine import core
from pitchbot.hybrid import MAX_SEGMENTS, RELEASE_STATUS_OF_MODE, Mode, Status
from pitchbot.models import finger_link, fingertip, stopper
from pitchbot.models.common import (
    FINGER_LINK,
    FINGER_LINK_SLIDING,
    FINGERTIP,
    FREE_LINK,
    STOPPER,
    pack_params,
)
from pitchbot.params import ParameterError, RobotParams, check_plane
from pitchbot.torque import check_weights, make_basis, torque_profile

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

__all__ = [
    "EnergyAccount",
    "EngineOptions",
    "Release",
    "ThrowResult",
    "Trajectory",
    "BatchResult",
    "BatchSimulator",
    "simulate",
    "simulate_batch",
    "release_values",
    "throw_ending",
    "check_recontact",
    "ENDINGS",
]

TRAJECTORY_H_MAX = 2e-3  # s, step limit of the recorded trajectory
_NO_START = np.zeros(0)  # core.simulate_from from t = 0 (no hand-off state)
_NO_STARTS = np.zeros((0, core.N_RESUME))  # core.simulate_many with every throw from t = 0
ON_RECONTACT = ("continue", "flag")
BATCH_ENGINES = ("auto", "lockstep", "shared", "scalar")
ENDINGS = (
    "clean",
    "after-recontact",
    "recontact",
    "no-clean-release",
    "left-at-rest",
    "failed",
    "unchecked",
)
"""How a throw ended (:func:`throw_ending`): ``clean`` a release with no re-contact
and no candidate release where the disk stayed; ``after-recontact`` a release
reached only through re-contact impacts (``on_recontact="continue"``);
``recontact`` a release followed by a flagged re-contact (``"flag"``);
``no-clean-release``, ``left-at-rest``: those statuses; ``failed``: every other
status; ``unchecked``: a release (or a disk left at rest) whose post-release
re-contact check was not run (``EngineOptions(recontact=False)``, a search without
``--recontact``): its values hold only if the link never meets the disk again
(:func:`check_recontact` settles it)."""

#: Kinds of :meth:`ThrowResult.plot`.
PLOT_KINDS: tuple[str, ...] = ("all", "snapshots", "torque", "forces")


@dataclass(frozen=True)
class EngineOptions:
    """Numerical settings of the fast engine (defaults meet the issue's accuracy).

    Parameters
    ----------
    rtol, atol : float
        Local error tolerances of the DOP853 integrator.
    h_max : float, s
        Largest step.
    friction_floor : float
        Peak friction ratio is taken where f_n >= friction_floor * peak f_n.
    recontact_tol : float, m
        Penetration that counts as the link touching the disk again.
    recontact : bool
        Run the re-contact check after release (default).  False skips it
        (about a quarter of every throw) where nobody needs it, e.g. a search's
        atlas: the disk is then taken as free at its first separating release,
        and such rows are labelled unchecked (``recontact_checked`` False,
        ending ``"unchecked"``) until :func:`check_recontact` runs the check
        from their stored release state.
    on_recontact : {"continue", "flag"}
        ``"continue"`` (default): a re-contact after release, and a candidate
        release where the disk does not separate, go on through a plastic
        impact into contact again and on to the next release (the mode
        sequence shows a ``flight`` segment for each); ``"flag"``: a re-contact
        is only reported, and a disk that does not separate ends the throw
        with :attr:`~pitchbot.hybrid.Status.NO_CLEAN_RELEASE`.
    batch_engine : {"auto", "lockstep", "shared", "scalar"}
        How a batch is run: ``"lockstep"`` the blocked engine of
        :mod:`pitchbot.engine.lockstep` (throws that take the same step at the
        same time are stepped together; the scalar path finishes each throw
        from its first event; the scalar engine's numbers bit for bit, since
        both take the steps of the dyadic step grid, :func:`pitchbot.engine.core.grid_step`),
        ``"shared"`` the same (it used to share one step size in a block at the cost of
        the last digits; on the grid the steps a lane could share differ by 2x, more
        than ``lockstep.SHARE_FLOOR`` allows), ``"scalar"`` one throw after another
        (:func:`pitchbot.engine.core.simulate_many`), ``"auto"`` (default)
        lockstep for batches of at least ``lockstep.MIN_BATCH`` throws, else scalar.
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    h_max: float = 0.02
    friction_floor: float = 0.05
    recontact_tol: float = 1e-6
    recontact: bool = True
    on_recontact: str = "continue"
    batch_engine: str = "auto"

    def __post_init__(self) -> None:
        if self.on_recontact not in ON_RECONTACT:
            raise ParameterError(f"on_recontact = {self.on_recontact!r}; allowed: {', '.join(ON_RECONTACT)}")
        if self.batch_engine not in BATCH_ENGINES:
            raise ParameterError(f"batch_engine = {self.batch_engine!r}; allowed: {', '.join(BATCH_ENGINES)}")

    def as_array(self) -> np.ndarray:
        return core.default_options(
            self.rtol, self.atol, self.h_max, self.friction_floor, self.recontact_tol, self.recontact,
            self.on_recontact,
        )  # fmt: skip


@dataclass(frozen=True)
class Release:
    """State of the disk at release.

    Attributes
    ----------
    t : float, s
    v : float, m/s
    direction_deg : float, deg in [0, 360)
    omega_deg_s : float, deg/s, positive clockwise
    position : (float, float), m
    velocity : (float, float), m/s
    mode : Mode
        The contact mode the disk left from.
    link_angle : float, rad
    link_rate : float, rad/s
    """

    t: float
    v: float
    direction_deg: float
    omega_deg_s: float
    position: tuple[float, float]
    velocity: tuple[float, float]
    mode: Mode
    link_angle: float
    link_rate: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "v": self.v,
            "direction_deg": self.direction_deg,
            "omega_deg_s": self.omega_deg_s,
            "position": list(self.position),
            "velocity": list(self.velocity),
        }


@dataclass(frozen=True)
class EnergyAccount:
    """Where the motor's work went, from the start of a throw to its end (release), J.

    ``work = kinetic_release + potential_change + dissipated`` (to the
    integrator's tolerance; the throw starts at rest, so the kinetic energy at
    the start is zero).

    Attributes
    ----------
    work : float, J
        The motor's work, integral of tau dtheta dt (holding torque included).
    kinetic_release : float, J
        Kinetic energy of link and disk at the end (release).
    potential_change : float, J
        Gravity potential V(end) - V(0) (0 in the horizontal plane).
    dissipated : float, J
        Lost to sliding friction, integral of mu f_n |s| dt, plus ``impact_loss``.
    impact_loss : float, J
        Lost in plastic stopper impacts (part of ``dissipated``).
    """

    work: float
    kinetic_release: float
    potential_change: float
    dissipated: float
    impact_loss: float

    @property
    def residual(self) -> float:
        """work - (kinetic + potential + dissipated), J."""
        return self.work - (self.kinetic_release + self.potential_change + self.dissipated)

    def to_dict(self) -> dict[str, float]:
        """The ``energy`` object of ``simulate --json``."""
        return {
            "work_J": self.work,
            "kinetic_release_J": self.kinetic_release,
            "potential_change_J": self.potential_change,
            "dissipated_J": self.dissipated,
            "impact_loss_J": self.impact_loss,
        }


NO_SLIP_WINDOW = 1e-3
"""s: sliding that starts this close to release counts as the release's own last
instant (f_n falls to zero there while the friction rolling needs does not, so
every throw at a finite mu slides then); ``slip`` flags sliding before it."""


@dataclass
class Trajectory:
    """Accepted integrator steps of one throw, with derived quantities.

    Arrays have one entry per recorded point (events included, so a time may
    repeat across a mode switch).  ``mode`` uses :class:`~pitchbot.hybrid.Mode`
    ids; after release (``mode == Mode.FLIGHT``) the disk fields describe its
    free flight and the force fields are zero.

    Attributes
    ----------
    t : (n,) s;  mode : (n,) int;  theta, dtheta : (n,) rad, rad/s
    q2, dq2 : (n,) m or rad, the mode's second coordinate
    ball_x, ball_y, ball_vx, ball_vy : (n,) m, m/s
    spin : (n,) rad/s CCW;  ball_angle : (n,) rad CCW (orientation of a marker)
    torque : (n,) N m;  normal_force, friction_force : (n,) N
    slip_velocity : (n,) m/s, of the disk's contact point relative to the link (0 rolling)
    """

    t: np.ndarray
    mode: np.ndarray
    theta: np.ndarray
    q2: np.ndarray
    dtheta: np.ndarray
    dq2: np.ndarray
    ball_x: np.ndarray
    ball_y: np.ndarray
    ball_vx: np.ndarray
    ball_vy: np.ndarray
    spin: np.ndarray
    ball_angle: np.ndarray
    torque: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    slip_velocity: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def to_pandas(self) -> pd.DataFrame:
        """The recorded points as a :class:`pandas.DataFrame`, one row a point, a column a field
        (units as the attributes), ``mode`` as categorical labels (needs pandas)."""
        import pandas as pd

        data: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "mode":
                members = list(Mode)
                codes = np.searchsorted([int(m) for m in members], np.asarray(value))
                value = pd.Categorical.from_codes(codes, [m.label for m in members])
            data[f.name] = value
        return pd.DataFrame(data)


@dataclass
class ThrowResult:
    """Outcome of one simulated throw.

    Attributes
    ----------
    weights : (n_weights,) array
    plane : str
    status : Status
    modes : list of (Mode, float)
        Mode sequence with entry times, s; always starts with (STOPPER, 0).
    release : Release or None
    peak_friction_ratio : float
        Largest ``|f_t| / f_n`` the throw needs (see :class:`EngineOptions`); mu
        itself while it slides.
    slip : bool
        The disk slides before the last :data:`NO_SLIP_WINDOW` (1 ms) before
        release (finite mu), or, for a throw that is not released, at all.
        Always false at mu = inf.
    recontact : bool
        The link met the disk after a candidate release, before t_end: a re-contact
        after release (flagged, or continued through: ``impacts`` > 0) or a disk
        that never got free (``not_separated`` > 0).  Planners leave such throws out.
    recontact_time : float or None, s
    impacts : int
        Re-contacts the throw went on through (plastic impact, contact resumed).
    not_separated : int
        Candidate releases (normal force zero) where the freed link moved into the disk.
    on_recontact : {"continue", "flag"}
        The engine option the throw ran with (:class:`EngineOptions`).
    recontact_checked : bool
        False when the re-contact check was skipped (``EngineOptions(recontact=False)``)
        for a released throw or a disk left at rest: its ending is then ``unchecked``.
    end_time : float, s
        Release time, or when the throw failed.
    params : RobotParams
    trajectory : Trajectory or None
    energy : EnergyAccount or None
    slide_time : float, s
        Time spent in sliding modes.
    slide_start : float or None, s
        First entry into a sliding mode (None: never slid).
    """

    weights: np.ndarray
    plane: str
    status: Status
    modes: list[tuple[Mode, float]]
    release: Release | None
    peak_friction_ratio: float
    slip: bool
    recontact: bool
    recontact_time: float | None
    end_time: float
    params: RobotParams
    trajectory: Trajectory | None = field(default=None, repr=False)
    energy: EnergyAccount | None = None
    slide_time: float = 0.0
    slide_start: float | None = None
    impacts: int = 0
    not_separated: int = 0
    on_recontact: str = "continue"
    recontact_checked: bool = True

    @property
    def ending(self) -> str:
        """How the throw ended, one of :data:`ENDINGS`."""
        return ENDINGS[
            int(
                throw_ending(
                    int(self.status), self.recontact, self.impacts, self.not_separated, self.recontact_checked
                )
            )
        ]

    def __repr__(self) -> str:
        rel = self.release
        if rel is None:
            what = f"no release, ended at t = {self.end_time:.4f} s"
        else:
            what = (
                f"v = {rel.v:.4f} m/s, direction = {rel.direction_deg:.2f} deg, omega = "
                f"{rel.omega_deg_s:.1f} deg/s (cw), t = {rel.t:.4f} s"
            )
        modes = " > ".join(m.label for m, _ in self.modes)
        return f"<ThrowResult {self.status.label}: {what}; modes {modes}; {self.plane} plane>"

    @property
    def message(self) -> str:
        """A sentence saying how the throw ended."""
        return self.status.message

    @property
    def released(self) -> bool:
        """True when the disk left the link."""
        return self.release is not None

    def with_trajectory(self) -> ThrowResult:
        """This throw with its trajectory: ``self`` if it has one, else a re-simulation of the
        same weights, parameters and plane with ``trajectory=True``."""
        if self.trajectory is not None:
            return self
        return simulate(self.weights, self.params, self.plane, trajectory=True)

    def plot(self, ax: Any = None, kind: str = "all", **kwargs: Any) -> Any:
        """Draw the throw with the code of ``pitchbot simulate --plot``.

        Parameters
        ----------
        ax : matplotlib Axes, Figure or SubFigure, optional
            Where to draw: an Axes for one panel (``kind`` other than ``"all"``); a Figure or
            SubFigure for ``"all"``.  Default: for one panel, new pyplot axes (like
            ``DataFrame.plot``); for ``"all"``, a new bare Figure (not managed by pyplot), which
            Jupyter shows inline as a cell's last expression.
        kind : {"all", "snapshots", "torque", "forces"}
            ``"snapshots"``: link and disk poses in the x-y plane, m; ``"torque"``: the joint
            torque, N m, against time, s; ``"forces"``: the normal and friction forces on the
            disk, N; ``"all"``: the three panels of Figs. 10-14 (a).
        **kwargs
            ``snapshot_dt`` (s, default 0.025) and ``flight_time`` (s, default 0.15).

        Returns
        -------
        matplotlib.axes.Axes or matplotlib.figure.Figure
            The Axes drawn on, or the Figure for ``"all"``.

        Notes
        -----
        A result without a trajectory (``simulate(w)`` or ``BatchResult.row(i)``) is first
        re-simulated with ``trajectory=True``.
        """
        from pitchbot import plots

        if kind not in PLOT_KINDS:
            raise ValueError(f"kind {kind!r} is not allowed; allowed: {', '.join(PLOT_KINDS)}")
        throw = self.with_trajectory()
        if self.trajectory is None and throw is not self:
            self.trajectory = throw.trajectory  # keep it for the next plot
        flight = {k: kwargs.pop(k) for k in ("flight_time",) if k in kwargs}
        if kind == "all":
            if ax is not None and not hasattr(ax, "add_gridspec"):
                raise ValueError("kind='all' draws three panels: pass a Figure or SubFigure as ax, or None")
            fig = plots.throw_figure(throw, ax, **flight, **kwargs)
            return plots.shown(fig) if ax is None else fig
        if ax is None:
            import matplotlib.pyplot as plt

            size = (8.0, 5.0) if kind == "snapshots" else (6.5, 4.0)
            _, ax = plt.subplots(figsize=size, layout="constrained")
        if kind == "snapshots":
            plots.draw_snapshots(ax, throw, **flight, **kwargs)
        elif kwargs:
            raise TypeError(f"unexpected options for kind={kind!r}: {', '.join(kwargs)}")
        elif kind == "torque":
            plots.draw_torque(ax, throw, **flight)
        else:
            plots.draw_forces(ax, throw, **flight)
        return ax

    def to_dict(self, include_params: bool = True) -> dict[str, Any]:
        """The JSON object of ``pitchbot simulate --json``."""
        out: dict[str, Any] = {
            "status": self.status.label,
            "message": self.status.message,
            "modes": [m.label for m, _ in self.modes],
            "mode_times": [t for _, t in self.modes],
            "release": None if self.release is None else self.release.to_dict(),
            "flags": {
                "slip": self.slip,
                "recontact": self.recontact,
                "impacts": self.impacts,
                "not_separated": self.not_separated,
                "peak_friction_ratio": self.peak_friction_ratio,
            },
            "ending": self.ending,
            "on_recontact": self.on_recontact,
            "weights": [float(x) for x in self.weights],
            "plane": self.plane,
            "slide_time_s": self.slide_time,
            "slide_start_s": self.slide_start,
        }
        if self.energy is not None:
            out["energy"] = self.energy.to_dict()
        if include_params:
            out["params"] = self.params.to_dict()
        return out


def slipped(slide_start, t_release, status, params: RobotParams):
    """The ``slip`` flag: slid before the last NO_SLIP_WINDOW before release (arrays or scalars)."""
    if not params.sliding:
        return np.zeros(np.shape(slide_start), dtype=bool) if np.ndim(slide_start) else False
    start = np.asarray(slide_start, dtype=float)
    released = np.asarray(status) <= int(Status.RELEASED_FINGERTIP)
    early = (start >= 0.0) & (~released | (start < np.asarray(t_release) - NO_SLIP_WINDOW))
    return early if np.ndim(early) else bool(early)


def throw_ending(status, recontact, impacts, not_separated, checked=None):
    """Index into :data:`ENDINGS` of how each throw ended (scalars or arrays).

    Parameters
    ----------
    status : int or (N,) int, :class:`~pitchbot.hybrid.Status` values
    recontact : bool or (N,) bool, a re-contact after the final release (flagged)
    impacts, not_separated : int or (N,) int, the engine's counts
    checked : bool or (N,) bool, optional
        False where the re-contact check was skipped (ending ``unchecked``); default all True.
    """
    status = np.asarray(status, dtype=np.int64)
    released = status <= int(Status.RELEASED_FINGERTIP)
    out = np.full(status.shape, ENDINGS.index("failed"), dtype=np.int8)
    out[released] = ENDINGS.index("clean")
    out[released & (np.asarray(not_separated) > 0)] = ENDINGS.index("after-recontact")
    out[released & (np.asarray(recontact, dtype=bool))] = ENDINGS.index("recontact")
    out[released & (np.asarray(impacts) > 0)] = ENDINGS.index("after-recontact")
    out[status == int(Status.NO_CLEAN_RELEASE)] = ENDINGS.index("no-clean-release")
    out[status == int(Status.LEFT_AT_REST)] = ENDINGS.index("left-at-rest")
    if checked is not None:
        out[~np.asarray(checked, dtype=bool)] = ENDINGS.index("unchecked")
    return out if out.ndim else out[()]


def release_values(vx: np.ndarray, vy: np.ndarray, spin: np.ndarray):
    """(v m/s, direction deg in [0, 360), omega deg/s clockwise) from velocity and CCW spin."""
    v = np.hypot(vx, vy)
    d = np.degrees(np.arctan2(vy, vx)) % 360.0
    return v, d, -np.degrees(spin)


def _engine_inputs(params: RobotParams, plane: str):
    check_plane(plane)
    basis = make_basis(params)
    return basis, pack_params(params, plane)


def simulate(
    weights: Sequence[float] | np.ndarray,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    options: EngineOptions | None = None,
    trajectory: bool = False,
) -> ThrowResult:
    """Simulate one throw with the fast engine.

    Parameters
    ----------
    weights : sequence of float, shape (n_weights,)
        RBF weights W (dimensionless; torque = torque_gain [N m] * sum w_i psi_i(t)).
    params : RobotParams, optional
        Robot parameters, SI units (default: the built-in robot).
    plane : {"horizontal", "vertical"}
        The air table (no gravity) or a vertical plane (gravity g along -y).
    options : EngineOptions, optional
        Integrator settings (tolerances, largest step in s).
    trajectory : bool
        Also record the accepted steps (for plots and animations).

    Returns
    -------
    ThrowResult
        Status, mode sequence with entry times (s), release (``v`` m/s, ``direction_deg``
        deg, ``omega_deg_s`` deg/s clockwise, position m, velocity m/s) or None, flags;
        ``.plot()`` draws it, ``.to_dict()`` is the JSON of ``pitchbot simulate --json``.

    Raises
    ------
    ParameterError
        A weight that is not finite, or the wrong number of weights.

    Examples
    --------
    >>> r = simulate([0.451, 0.364, 0.628, 0.170])
    >>> r.status.label, round(r.release.v, 4)
    ('released-fingertip', 1.2395)
    """
    params = params or RobotParams()
    options = options or EngineOptions()
    basis, P = _engine_inputs(params, plane)
    w = check_weights(weights, basis.size)
    if w.ndim != 1:
        raise ValueError("simulate() takes one weight vector; use simulate_batch() for many")
    out = np.zeros(core.N_OUT)
    seq = np.full(MAX_SEGMENTS, -1, dtype=np.int64)
    seq_t = np.zeros(MAX_SEGMENTS)
    core.simulate_from(w, basis.table, P, options.as_array(), out, seq, seq_t, np.zeros((0, 7)), _NO_START)
    result = _result_from_row(w, plane, params, out, seq, seq_t)
    result.on_recontact = options.on_recontact
    result.recontact_checked = bool(options.recontact or not _needs_check(np.array([int(result.status)]))[0])
    if trajectory:
        # a second run with short steps gives a smooth record for plots; the
        # result above stays the one the batch engine gives for these weights
        fine = replace(options, h_max=min(options.h_max, TRAJECTORY_H_MAX))
        rec = np.zeros((200_000, 7))
        out2, seq2, seq_t2 = np.zeros_like(out), np.zeros_like(seq), np.zeros_like(seq_t)
        nrec = core.simulate_from(w, basis.table, P, fine.as_array(), out2, seq2, seq_t2, rec, _NO_START)
        result.trajectory = _trajectory(rec[:nrec], w, params, plane, result)
    return result


def _result_from_row(w, plane, params, out, seq, seq_t) -> ThrowResult:
    status = Status(int(out[core.O_STATUS]))
    nseg = int(out[core.O_N_SEG])
    modes = [(Mode(int(seq[i])), float(seq_t[i])) for i in range(nseg)]
    release = None
    if status.released:
        v, d, om = release_values(out[core.O_VX], out[core.O_VY], out[core.O_SPIN])
        release = Release(
            t=float(out[core.O_T_RELEASE]),
            v=float(v),
            direction_deg=float(d),
            omega_deg_s=float(om),
            position=(float(out[core.O_X]), float(out[core.O_Y])),
            velocity=(float(out[core.O_VX]), float(out[core.O_VY])),
            mode=modes[-1][0],
            link_angle=float(out[core.O_THETA_REL]),
            link_rate=float(out[core.O_DTHETA_REL]),
        )
        assert RELEASE_STATUS_OF_MODE[release.mode] == status
    peak = float(out[core.O_PEAK_RATIO])
    t_hit = float(out[core.O_T_RECONTACT])
    t_slide = float(out[core.O_T_SLIDE])
    return ThrowResult(
        weights=np.array(w, dtype=float),
        plane=plane,
        status=status,
        modes=modes,
        release=release,
        peak_friction_ratio=peak,
        slip=slipped(t_slide, out[core.O_T_RELEASE], int(status), params),
        recontact=bool(out[core.O_RECONTACT] != 0.0),
        recontact_time=t_hit if t_hit >= 0 else None,
        end_time=float(out[core.O_T_RELEASE]),
        params=params,
        impacts=int(out[core.O_N_IMPACTS]),
        not_separated=int(out[core.O_N_NONSEP]),
        energy=_energy_from_row(out),
        slide_time=float(out[core.O_SLIDE_TIME]),
        slide_start=t_slide if t_slide >= 0 else None,
    )


def _energy_from_row(out: np.ndarray) -> EnergyAccount:
    return EnergyAccount(
        work=float(out[core.O_WORK]),
        kinetic_release=float(out[core.O_KINETIC]),
        potential_change=float(out[core.O_POTENTIAL]),
        dissipated=float(out[core.O_DISSIPATED]),
        impact_loss=float(out[core.O_IMPACT_LOSS]),
    )


def _trajectory(rec: np.ndarray, w, params: RobotParams, plane: str, result: ThrowResult) -> Trajectory:
    P = pack_params(params, plane)
    basis = make_basis(params)
    t = rec[:, 0].copy()
    raw_mode = rec[:, 1].astype(np.int64)
    mode = np.where(raw_mode >= core.SLIP_NEG, raw_mode - core.SLIP_NEG, raw_mode)
    th, q2, dth, dq2 = (rec[:, k].copy() for k in range(2, 6))
    n = len(t)
    bx = np.zeros(n)
    by = np.zeros(n)
    bvx = np.zeros(n)
    bvy = np.zeros(n)
    spin = np.zeros(n)
    fn = np.zeros(n)
    ft = np.zeros(n)
    slip = np.zeros(n)
    tau = torque_profile(w, params, t, plane)
    ws = np.asarray(w, dtype=float)
    g = params.gravity(plane)
    # joint losses (pitchbot.models.joint): the joint torque on the link, a stuck link (dtheta = 0
    # with joint friction) the torque that holds it
    s_j = np.where(dth > 0, 1.0, np.where(dth < 0, -1.0, 0.0 if params.joint_friction else 1.0))
    if params.joint_damping or params.joint_friction:
        for i in range(n):
            if mode[i] in (STOPPER, FINGER_LINK, FINGERTIP):
                state = np.zeros(core.N_STATE)
                state[:4] = th[i], q2[i], dth[i], dq2[i]
                state[core.J_STATE] = s_j[i]
                tau[i] = core.joint_torque(int(mode[i]), state, float(tau[i]), P)[0]
    free0 = None  # (t, x, y, vx, vy, spin) of the disk where it last left the link
    for i in range(n):
        m = mode[i]
        if m != FREE_LINK:
            free0 = None
        if m == STOPPER:
            ddth = stopper.acceleration(th[i], dth[i], tau[i], P)
            bx[i], by[i], bvx[i], bvy[i], spin[i] = stopper.ball_state(th[i], dth[i], P)
            fn[i], ft[i], _ = stopper.contact_forces(th[i], dth[i], ddth, P)
        elif m == FINGER_LINK:
            ddth, ddl = finger_link.accelerations(th[i], q2[i], dth[i], dq2[i], tau[i], P)
            bx[i], by[i], bvx[i], bvy[i], spin[i] = finger_link.ball_state(th[i], q2[i], dth[i], dq2[i], P)
            fn[i], ft[i] = finger_link.contact_forces(th[i], q2[i], dth[i], dq2[i], ddth, ddl, P)
        elif m == FINGERTIP:
            ddth, ddp = fingertip.accelerations(th[i], q2[i], dth[i], dq2[i], tau[i], P)
            bx[i], by[i], bvx[i], bvy[i], spin[i] = fingertip.ball_state(th[i], q2[i], dth[i], dq2[i], P)
            fn[i], ft[i] = fingertip.contact_forces(th[i], q2[i], dth[i], dq2[i], ddth, ddp, P)
        elif m >= FINGER_LINK_SLIDING:
            state = np.zeros(core.N_STATE)
            state[:5] = rec[i, 2:7]  # theta, q2, dtheta, dq2, dpsi
            state[core.J_STATE] = s_j[i]
            bx[i], by[i], bvx[i], bvy[i], spin[i], fn[i], ft[i], slip[i] = core.point_values(
                raw_mode[i], t[i], state, ws, basis.table, P
            )
        elif m == FREE_LINK and i > 0:
            if free0 is None:
                # the disk leaves with the state of the last contact row
                free0 = (t[i - 1], bx[i - 1], by[i - 1], bvx[i - 1], bvy[i - 1], spin[i - 1])
            s = t[i] - free0[0]
            bx[i] = free0[1] + free0[3] * s
            by[i] = free0[2] + free0[4] * s - 0.5 * g * s * s
            bvx[i] = free0[3]
            bvy[i] = free0[4] - g * s
            spin[i] = free0[5]
    # disk orientation: integrate the spin exactly from the rolling constraints
    angle = np.zeros(n)
    r = params.r
    for i in range(1, n):
        m = mode[i]
        if m == mode[i - 1] and m == FINGER_LINK:
            angle[i] = angle[i - 1] + (th[i] - th[i - 1]) - (q2[i] - q2[i - 1]) / r
        elif m == mode[i - 1] and m == FINGERTIP:
            angle[i] = angle[i - 1] + (th[i] - th[i - 1]) + (q2[i] - q2[i - 1])
        elif m == mode[i - 1] and m == STOPPER:
            angle[i] = angle[i - 1] + (th[i] - th[i - 1])
        elif m == mode[i - 1] and m >= FINGER_LINK_SLIDING:
            angle[i] = angle[i - 1] + 0.5 * (spin[i] + spin[i - 1]) * (t[i] - t[i - 1])
        elif m == FREE_LINK and mode[i - 1] == FREE_LINK:
            angle[i] = angle[i - 1] + spin[i] * (t[i] - t[i - 1])
        else:
            angle[i] = angle[i - 1]  # a switch: same instant, same orientation
    return Trajectory(
        t=t, mode=mode, theta=th, q2=q2, dtheta=dth, dq2=dq2,
        ball_x=bx, ball_y=by, ball_vx=bvx, ball_vy=bvy, spin=spin, ball_angle=angle,
        torque=tau, normal_force=fn, friction_force=ft, slip_velocity=slip,
    )  # fmt: skip


@dataclass
class BatchResult:
    """Outcomes of N throws as arrays (row i = weights[i]).

    Attributes
    ----------
    weights : (N, n_weights)
    status : (N,) int8, :class:`~pitchbot.hybrid.Status` values
    t_release : (N,) s (end time when not released)
    v, direction_deg, omega_deg_s : (N,) m/s, deg, deg/s clockwise (NaN if not released)
    x, y, vx, vy : (N,) m, m/s release position and velocity (NaN if not released)
    final_mode : (N,) int8, last contact mode
    n_modes : (N,) int8;  modes : (N, MAX_SEGMENTS) int8 (-1 unused);  mode_times : (N, MAX_SEGMENTS) s
    peak_friction_ratio : (N,);  slip, recontact : (N,) bool
    work, kinetic_release, potential_change, dissipated, impact_loss : (N,) J
        The energy account (:class:`EnergyAccount`) of each throw.
    slide_time : (N,) s;  slide_start : (N,) s (-1: never slid)
    impacts, not_separated : (N,) int16, re-contacts continued through and candidate
        releases where the disk did not separate
    ending : (N,) int8, index into :data:`ENDINGS` (how each throw ended)
    link_angle, link_rate : (N,) rad, rad/s, the link at release (NaN if not released)
    recontact_checked : (N,) bool, the re-contact check ran after the final release
        (False only with ``EngineOptions(recontact=False)``, for released and left-at-rest
        throws; :func:`check_recontact` completes them)
    """

    weights: np.ndarray
    plane: str
    status: np.ndarray
    t_release: np.ndarray
    v: np.ndarray
    direction_deg: np.ndarray
    omega_deg_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    final_mode: np.ndarray
    n_modes: np.ndarray
    modes: np.ndarray
    mode_times: np.ndarray
    peak_friction_ratio: np.ndarray
    slip: np.ndarray
    recontact: np.ndarray
    params: RobotParams
    work: np.ndarray
    kinetic_release: np.ndarray
    potential_change: np.ndarray
    dissipated: np.ndarray
    impact_loss: np.ndarray
    slide_time: np.ndarray
    slide_start: np.ndarray
    impacts: np.ndarray | None = None
    not_separated: np.ndarray | None = None
    link_angle: np.ndarray | None = None
    link_rate: np.ndarray | None = None
    recontact_checked: np.ndarray | None = None
    on_recontact: str = "continue"

    def __post_init__(self) -> None:
        n = self.status.shape[0]
        if self.impacts is None:
            self.impacts = np.zeros(n, dtype=np.int16)
        if self.not_separated is None:
            self.not_separated = np.zeros(n, dtype=np.int16)
        if self.recontact_checked is None:
            self.recontact_checked = np.ones(n, dtype=bool)

    @property
    def ending(self) -> np.ndarray:
        """(N,) int8 index into :data:`ENDINGS`."""
        return throw_ending(
            self.status, self.recontact, self.impacts, self.not_separated, self.recontact_checked
        )

    @property
    def clean(self) -> np.ndarray:
        """(N,) bool: released with no re-contact and no non-separating candidate release."""
        return self.ending == ENDINGS.index("clean")

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def __repr__(self) -> str:
        n = len(self)
        counts = np.bincount(np.asarray(self.status, dtype=np.int64), minlength=1) if n else np.zeros(0)
        parts = ", ".join(f"{Status(k).label} {c}" for k, c in enumerate(counts.tolist()) if c)
        return f"<BatchResult: {n} throws, {self.plane} plane, n_weights={self.weights.shape[1]}" + (
            f"; {parts}>" if parts else ">"
        )

    @property
    def released(self) -> np.ndarray:
        """(N,) bool: the disk left the link."""
        return self.status <= int(Status.RELEASED_FINGERTIP)

    def to_arrow(self) -> pa.Table:
        """The batch as a :class:`pyarrow.Table`, one row a throw.

        Columns ``w1`` .. ``wn``, then every array field in order (``status`` and
        ``final_mode`` as dictionary columns of their labels, ``modes`` as the mode
        sequence ``"stopper > finger-link > fingertip"``, ``mode_times`` as a list, s);
        the plane and the parameters are in the schema metadata (key ``pitchbot``).
        See :mod:`pitchbot.columns`.
        """
        from pitchbot.columns import to_arrow

        return to_arrow(self)

    def to_pandas(self) -> pd.DataFrame:
        """The batch as a :class:`pandas.DataFrame`, one row a throw (needs pandas).

        Columns as :meth:`to_arrow`, units as the attributes: ``v`` m/s, ``direction_deg``
        deg, ``omega_deg_s`` deg/s clockwise, ``t_release`` s, ``x``/``y`` m, ``vx``/``vy``
        m/s; ``status``, ``final_mode`` and ``modes`` are categorical with string labels;
        ``df.attrs["pitchbot"]`` holds the plane and the parameters.
        """
        from pitchbot.columns import to_pandas

        return to_pandas(self)

    def to_parquet(self, path: str | Path) -> Path:
        """Write :meth:`to_arrow` to a Parquet file (complete or not at all); returns the Path.

        Parameters
        ----------
        path : str or Path
            Output file (``.parquet``; ``.csv`` and ``.jsonl`` work too, see
            :func:`pitchbot.columns.write_batch`).
        """
        from pitchbot.columns import write_batch

        return write_batch(self, path)

    def row(self, i: int) -> ThrowResult:
        """Row i as a :class:`ThrowResult` (no trajectory; the re-contact time is not
        kept by the batch engine: None)."""
        status = Status(int(self.status[i]))
        n_modes = int(self.n_modes[i])
        modes = [(Mode(int(self.modes[i, k])), float(self.mode_times[i, k])) for k in range(n_modes)]
        release = None
        if status.released:
            release = Release(
                t=float(self.t_release[i]), v=float(self.v[i]), direction_deg=float(self.direction_deg[i]),
                omega_deg_s=float(self.omega_deg_s[i]), position=(float(self.x[i]), float(self.y[i])),
                velocity=(float(self.vx[i]), float(self.vy[i])), mode=modes[-1][0],
                link_angle=math.nan if self.link_angle is None else float(self.link_angle[i]),
                link_rate=math.nan if self.link_rate is None else float(self.link_rate[i]),
            )  # fmt: skip
        energy = None
        if self.work is not None:
            energy = EnergyAccount(
                work=float(self.work[i]), kinetic_release=float(self.kinetic_release[i]),
                potential_change=float(self.potential_change[i]), dissipated=float(self.dissipated[i]),
                impact_loss=float(self.impact_loss[i]),
            )  # fmt: skip
        start = None if self.slide_start is None or self.slide_start[i] < 0 else float(self.slide_start[i])
        return ThrowResult(
            weights=np.array(self.weights[i], dtype=float),
            plane=self.plane,
            status=status,
            modes=modes,
            release=release,
            peak_friction_ratio=float(self.peak_friction_ratio[i]),
            slip=bool(self.slip[i]),
            recontact=bool(self.recontact[i]),
            recontact_time=None,
            end_time=float(self.t_release[i]),
            params=self.params,
            energy=energy,
            slide_time=0.0 if self.slide_time is None else float(self.slide_time[i]),
            slide_start=start,
            impacts=int(self.impacts[i]),
            not_separated=int(self.not_separated[i]),
            on_recontact=self.on_recontact,
            recontact_checked=bool(self.recontact_checked[i]),
        )


class BatchSimulator:
    """The batch engine with its inputs prepared once, for callers that simulate
    a few throws at a time many times over (the planners).

    Batches below ``serial_below`` throws run on one numba thread: waking the
    thread pool costs more than a few throws, and on a loaded machine a
    parallel region waits for a busy core.  Rows are independent, so the
    results do not depend on it.

    Parameters
    ----------
    params : RobotParams
    plane : {"horizontal", "vertical"}
    options : EngineOptions, optional
    serial_below : int
    """

    def __init__(
        self,
        params: RobotParams,
        plane: str = "horizontal",
        options: EngineOptions | None = None,
        serial_below: int = 128,
    ) -> None:
        self.params = params
        self.plane = plane
        self.options = options or EngineOptions()
        basis, self._P = _engine_inputs(params, plane)
        self._table = basis.table
        self._n_w = basis.size
        self._opts = self.options.as_array()
        self.serial_below = serial_below
        self.n_throws = 0
        # lockstep per-throw statistics of the last run (N x lockstep.N_STATS)
        self.last_stats: np.ndarray | None = None
        # and the wall time of its two passes, s: the blocks and the second pass (lockstep.run_lockstep)
        self.last_pass_times: np.ndarray | None = None
        self._starts: np.ndarray | None = None  # the lockstep engine's hand-off buffer, reused between runs

    @property
    def engine_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(basis table, packed parameters, packed options): the arrays the compiled engine takes.

        The ``basis``, ``P`` and ``opts`` arguments of :func:`pitchbot.engine.core.simulate_many`
        and :func:`pitchbot.engine.lockstep.simulate_many_lockstep` (SI units; layouts of
        :mod:`pitchbot.models.common` and ``core.OPT_*``), for code that calls the engine
        directly (benchmarks, the tests' compile warm-up).  The simulator's own arrays: do
        not modify them.
        """
        return self._table, self._P, self._opts

    def uses_lockstep(self, n: int) -> bool:
        """Whether a batch of n throws runs on the lockstep engine (see ``EngineOptions.batch_engine``)."""
        engine = self.options.batch_engine
        if self.params.joint_friction != 0.0:
            return False  # the joint's stick state starts in the scalar path only (lockstep.py)
        if engine == "auto":
            from pitchbot.engine import lockstep

            return lockstep.AUTO_USES_LOCKSTEP and n >= lockstep.MIN_BATCH
        return engine in ("lockstep", "shared")

    def run(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Raw engine rows for weights (N, n_weights): (W, out, seq, seq_t).

        ``out`` rows are laid out by the ``O_*`` indices of :mod:`pitchbot.engine.core`.
        """
        W = np.ascontiguousarray(np.atleast_2d(weights), dtype=np.float64)
        if W.ndim != 2 or W.shape[1] != self._n_w or not np.all(np.isfinite(W)):
            W = np.ascontiguousarray(check_weights(W, self._n_w), dtype=np.float64)  # raises
        n = W.shape[0]
        # every entry is written by the engine (core.simulate_in resets a row's out, and its seq and
        # seq_t unless lockstep.run_block did), so no fill here: 13 MB of memset for 50,000 rows
        out = np.empty((n, core.N_OUT))
        seq = np.empty((n, MAX_SEGMENTS), dtype=np.int64)
        seq_t = np.empty((n, MAX_SEGMENTS))
        if n:
            serial = n < self.serial_below
            old = numba.get_num_threads()
            if serial:
                numba.set_num_threads(1)
            try:
                if self.uses_lockstep(n):
                    from pitchbot.engine import lockstep

                    self.last_stats = np.zeros((n, lockstep.N_STATS))
                    engine = self.options.batch_engine
                    shared = engine == "shared" or (engine == "auto" and lockstep.AUTO_SHARES_STEPS)
                    floor = lockstep.SHARE_FLOOR if shared else 1.0
                    stats = self.last_stats
                    self.last_pass_times = np.zeros(2)
                    self._starts = lockstep.run_lockstep(
                        W, self._table, self._P, self._opts, out, seq, seq_t, stats, lockstep.LANES, floor,
                        self._starts, self.last_pass_times,
                    )  # fmt: skip
                else:
                    core.simulate_many(W, self._table, self._P, self._opts, out, seq, seq_t, _NO_STARTS)
            finally:
                if serial:
                    numba.set_num_threads(old)
        self.n_throws += n
        return W, out, seq, seq_t


def simulate_batch(
    weights: np.ndarray,
    params: RobotParams | None = None,
    plane: str = "horizontal",
    options: EngineOptions | None = None,
) -> BatchResult:
    """Simulate many throws in parallel on all cores (numba threads).

    Parameters
    ----------
    weights : array, shape (N, n_weights)
        One weight vector (dimensionless) a row.
    params : RobotParams, optional
        Robot parameters, SI units (default: the built-in robot).
    plane : {"horizontal", "vertical"}
    options : EngineOptions, optional
        Integrator settings.

    Returns
    -------
    BatchResult
        Arrays, one entry a throw (``v`` m/s, ``direction_deg`` deg, ``omega_deg_s`` deg/s
        clockwise, ...); row i is identical to ``simulate(weights[i])``.  ``.to_pandas()``,
        ``.to_arrow()`` and ``.to_parquet(path)`` convert it.
    """
    params = params or RobotParams()
    options = options or EngineOptions()
    W, out, seq, seq_t = BatchSimulator(params, plane, options).run(weights)
    n = W.shape[0]
    status = out[:, core.O_STATUS].astype(np.int8)
    released = status <= int(Status.RELEASED_FINGERTIP)
    v, d, om = release_values(out[:, core.O_VX], out[:, core.O_VY], out[:, core.O_SPIN])
    nseg = out[:, core.O_N_SEG].astype(np.int8)
    final_mode = seq[np.arange(n), np.maximum(nseg.astype(np.int64) - 1, 0)].astype(np.int8)
    peak = out[:, core.O_PEAK_RATIO].copy()
    return BatchResult(
        weights=W,
        plane=plane,
        status=status,
        t_release=out[:, core.O_T_RELEASE].copy(),
        v=v,
        direction_deg=d,
        omega_deg_s=om,
        x=out[:, core.O_X].copy(),
        y=out[:, core.O_Y].copy(),
        vx=out[:, core.O_VX].copy(),
        vy=out[:, core.O_VY].copy(),
        final_mode=final_mode,
        n_modes=nseg,
        modes=seq.astype(np.int8),
        mode_times=seq_t,
        peak_friction_ratio=peak,
        slip=slipped(out[:, core.O_T_SLIDE], out[:, core.O_T_RELEASE], status, params),
        recontact=out[:, core.O_RECONTACT] != 0.0,
        params=params,
        work=out[:, core.O_WORK].copy(),
        kinetic_release=out[:, core.O_KINETIC].copy(),
        potential_change=out[:, core.O_POTENTIAL].copy(),
        dissipated=out[:, core.O_DISSIPATED].copy(),
        impact_loss=out[:, core.O_IMPACT_LOSS].copy(),
        slide_time=out[:, core.O_SLIDE_TIME].copy(),
        slide_start=out[:, core.O_T_SLIDE].copy(),
        impacts=out[:, core.O_N_IMPACTS].astype(np.int16),
        not_separated=out[:, core.O_N_NONSEP].astype(np.int16),
        link_angle=np.where(released, out[:, core.O_THETA_REL], np.nan),
        link_rate=np.where(released, out[:, core.O_DTHETA_REL], np.nan),
        recontact_checked=np.ones(n, dtype=bool) if options.recontact else ~_needs_check(status),
        on_recontact=options.on_recontact,
    )


def _needs_check(status: np.ndarray) -> np.ndarray:
    """(N,) bool: the rows whose result the post-release re-contact check can change.

    Released throws (statuses 0-2) and disks left at rest (9), the only endings a
    skipped check reaches early; every other status came through candidate releases
    that the separation test's look-ahead already checked.
    """
    status = np.asarray(status)
    return (status <= int(Status.RELEASED_FINGERTIP)) | (status == int(Status.LEFT_AT_REST))


def recheck_rows(
    weights: np.ndarray,
    status: np.ndarray,
    t_release: np.ndarray,
    link_angle: np.ndarray,
    link_rate: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    params: RobotParams,
    plane: str,
    options: EngineOptions | None = None,
) -> np.ndarray:
    """The second pass: which of these rows must be re-run with the re-contact check on.

    The check runs from each released row's stored release state
    (:func:`pitchbot.engine.recontact.recheck_many`); a row where the link meets
    the disk again, and every row left at rest (its release state is not stored),
    must be re-run in full (``on_recontact="continue"`` changes its result; with
    ``"flag"`` the flag and the re-contact time do).  Every other row's one-pass
    result is its first-pass result with ``recontact_checked`` True.

    Parameters
    ----------
    weights : (N, n_weights);  status : (N,) Status values;  t_release : (N,) s
    link_angle, link_rate : (N,) rad, rad/s at release
    x, y : (N,) m;  vx, vy : (N,) m/s, the disk at release
    params, plane, options : as the first pass ran them

    Returns
    -------
    (N,) bool
        True where the row must be re-run with the check on.
    """
    from pitchbot.engine.recontact import recheck_many

    options = dataclasses.replace(options or EngineOptions(), recontact=True)
    status = np.asarray(status)
    rerun = np.asarray(status) == int(Status.LEFT_AT_REST)
    rel = np.flatnonzero(status <= int(Status.RELEASED_FINGERTIP))
    if rel.size:
        basis, P = _engine_inputs(params, plane)
        cols = [np.ascontiguousarray(np.asarray(a, dtype=np.float64)[rel]) for a in (
            t_release, link_angle, link_rate, x, y, vx, vy)]  # fmt: skip
        if not all(np.all(np.isfinite(c)) for c in cols):
            raise ParameterError(
                "the re-contact check needs each released row's release state (t_release, link angle "
                "and rate, x, y, vx, vy), and some are missing; allowed: rows from a batch or an atlas "
                "written by this version"
            )
        W = np.ascontiguousarray(np.asarray(weights, dtype=np.float64)[rel])
        t_hit = np.empty(rel.size)
        recheck_many(W, basis.table, P, options.as_array(), *cols, t_hit)
        rerun[rel[t_hit >= 0.0]] = True
    return rerun


def check_recontact(batch: BatchResult, options: EngineOptions | None = None) -> BatchResult:
    """Complete a batch simulated without the re-contact check (the second pass).

    Rows with ``recontact_checked`` False are checked from their stored release
    state; those where the link meets the disk again (and disks left at rest) are
    re-run in full with the check on.  The result equals
    ``simulate_batch(batch.weights, options=EngineOptions(recontact=True, ...))`` row
    for row; checked rows are not touched.

    Parameters
    ----------
    batch : BatchResult
    options : EngineOptions, optional
        The options of the first pass (default: ``EngineOptions(on_recontact=batch.on_recontact)``);
        the check runs with ``recontact=True``.

    Returns
    -------
    BatchResult
        A new batch, every row checked.
    """
    if options is None:
        options = EngineOptions(on_recontact=batch.on_recontact)
    options = dataclasses.replace(options, recontact=True)
    todo = np.flatnonzero(~np.asarray(batch.recontact_checked, dtype=bool))
    fields = {f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}
    n = len(batch)
    new = {
        k: v.copy() if isinstance(v, np.ndarray) and v.shape[:1] == (n,) else v for k, v in fields.items()
    }
    if todo.size:
        rerun = recheck_rows(
            batch.weights[todo], batch.status[todo], batch.t_release[todo], batch.link_angle[todo],
            batch.link_rate[todo], batch.x[todo], batch.y[todo], batch.vx[todo], batch.vy[todo],
            batch.params, batch.plane, options,
        )  # fmt: skip
        rows = todo[rerun]
        if rows.size:
            again = simulate_batch(batch.weights[rows], batch.params, batch.plane, options)
            for k, v in new.items():
                if isinstance(v, np.ndarray) and v.shape[:1] == (n,):
                    v[rows] = getattr(again, k)
        new["recontact_checked"][todo] = True
    new["on_recontact"] = options.on_recontact
    return BatchResult(**new)
