"""The post-release re-contact check as a second pass over stored release states.

The check (:func:`pitchbot.engine.core._check_recontact`: the link driven
alone after release, the gap to the free disk sampled and a penetration
located to the root) costs 18 % of a horizontal throw and 40 % of a vertical one
(the lockstep engine on each plane's default robot, ``benchmarks/engine.py``, stop 24).  A search that does
not need it runs the engine with ``OPT_RECONTACT = 0`` (the check then runs only
where the separation test needs its look-ahead, and only up to the separation)
and labels those rows unchecked; this module runs the check afterwards, for the rows somebody uses,
from what the first pass stored: release time, link angle and rate, disk
position and velocity.

It only answers "does the link meet the disk again?".  Where it does, the
throw's result depends on it (with ``on_recontact="continue"`` an impact, contact
again and a later release), so the caller re-runs those rows in full with the
check on: the second pass plus that re-run give the very numbers of a
one-pass run (:func:`pitchbot.simulate.check_recontact`, tested bit for bit).
The physics stays in :mod:`pitchbot.engine.core`; nothing here copies it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from pitchbot.engine.core import N_OUT, N_STATE, N_WORK, O_T_RECONTACT, _check_recontact

__all__ = ["recheck_many"]


@njit(parallel=True, cache=True, error_model="numpy")
def recheck_many(W, basis, P, opts, t_rel, th, dth, bx, by, bvx, bvy, t_hit):  # noqa: ANN001, ANN201
    """Re-contact check of each row from its stored release state, in parallel.

    Parameters
    ----------
    W : (N, n_weights) float64, the rows' weights
    basis, P, opts : the engine's torque table, packed parameters and options
        (as :func:`pitchbot.engine.core.simulate_many` takes them)
    t_rel : (N,) s;  th : (N,) rad;  dth : (N,) rad/s
        Release time, link angle and link rate at release.
    bx, by : (N,) m;  bvx, bvy : (N,) m/s
        Disk centre position and velocity at release.
    t_hit : (N,) float64, filled
        Time of the located re-contact, s, or -1.0 where the link never meets the disk.
    """
    n = W.shape[0]
    for i in prange(n):
        work = np.zeros((N_WORK, N_STATE))
        out = np.zeros(N_OUT)
        rec = np.zeros((0, 7))
        nrec = np.int64(0)  # not a literal 0: one compile of the check, shared with core.simulate_from
        until_sep = np.bool_(False)  # the whole check, not only the look-ahead up to the separation
        _check_recontact(
            t_rel[i], th[i], dth[i], bx[i], by[i], bvx[i], bvy[i], W[i], basis, P, opts, work, out, rec, nrec,
            until_sep,
        )  # fmt: skip
        t_hit[i] = out[O_T_RECONTACT]
