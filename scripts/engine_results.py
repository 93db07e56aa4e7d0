"""Store the engine's raw results on seeded throws, or compare two stores bit for bit.

For engine changes that must not change a number (compile-time work, refactors):
store with the old code, store with the new, compare.  Covers the batch engine
(``core.simulate_many``: status, mode sequence and every output entry of 300 seeded
throws in each of 19 robot and option set-ups: both planes, the presets, mu = 0.3 and
1, joint damping and friction, on_recontact flag, no re-contact check, the lockstep
engine, a spline and a free-centre RBF family), ``core.simulate_from`` with a record
(3 throws each) and ``pitchbot.simulate(..., trajectory=True)`` (one each).

    python scripts/engine_results.py store OLD.npz      # with the old code
    python scripts/engine_results.py store NEW.npz      # with the new code
    python scripts/engine_results.py compare OLD.npz NEW.npz
    (--skip-lockstep: leave out the lockstep engine's set-ups, e.g. where it changed)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import pitchbot
from pitchbot.engine import core
from pitchbot.params import RobotParams, default_params
from pitchbot.simulate import MAX_SEGMENTS, BatchSimulator, EngineOptions, _engine_inputs

TRAJECTORY_FIELDS = ("t", "theta", "q2", "dtheta", "dq2", "ball_x", "ball_y", "ball_vx", "ball_vy",
                     "spin", "torque", "normal_force", "friction_force", "slip_velocity")  # fmt: skip


def weights(n: int, seed: int, k: int = 4) -> np.ndarray:
    """n weight vectors from the paper's ranges (w1 in [0, 1], the others in [-1, 1])."""
    rng = np.random.default_rng(seed)
    W = rng.uniform(-1.0, 1.0, (n, k))
    W[:, 0] = rng.uniform(0.0, 1.0, n)
    return W


def setups():
    """(name, params, plane, options, number of weights) of every set-up, in a fixed order."""
    for plane in ("horizontal", "vertical"):
        yield f"{plane}-default", RobotParams(), plane, EngineOptions(), 4
        yield f"{plane}-preset", default_params(plane), plane, EngineOptions(), 4
        for mu in (0.3, 1.0):
            yield f"{plane}-mu{mu}", default_params(plane).replace(mu=mu), plane, EngineOptions(), 4
        joint = RobotParams(joint_damping=3e-3, joint_friction=2e-3)
        yield f"{plane}-joint", joint, plane, EngineOptions(), 4
        yield f"{plane}-flag", RobotParams(), plane, EngineOptions(on_recontact="flag"), 4
        yield f"{plane}-norecontact", RobotParams(), plane, EngineOptions(recontact=False), 4
        yield f"{plane}-lockstep", RobotParams(), plane, EngineOptions(batch_engine="lockstep"), 4
    yield "h-spline8", RobotParams(torque_family="spline", spline_n=8), "horizontal", EngineOptions(), 8
    free = RobotParams(rbf_centers=(0.2, 0.5, 0.55), rbf_widths=(0.05, 0.1, 0.07))
    yield "h-rbf-free", free, "horizontal", EngineOptions(), 3
    sliding_joint = default_params("vertical").replace(mu=0.3, joint_damping=1e-3, joint_friction=1e-3)
    yield "v-mu0.3-joint", sliding_joint, "vertical", EngineOptions(), 4


def collect(n: int = 300, skip_lockstep: bool = False) -> dict[str, np.ndarray]:
    """Every raw result array, by name."""
    res = {}
    for i, (name, params, plane, opts, k) in enumerate(setups()):
        if skip_lockstep and "lockstep" in name:
            continue
        W = weights(n, 1000 + i, k)
        _, out, seq, seq_t = BatchSimulator(params, plane, opts, serial_below=0).run(W)
        res[f"{name}/out"], res[f"{name}/seq"], res[f"{name}/seq_t"] = out, seq, seq_t
        basis, P = _engine_inputs(params, plane)
        for j in range(3):
            o = np.zeros(core.N_OUT)
            s = np.full(MAX_SEGMENTS, -1, dtype=np.int64)
            st = np.zeros(MAX_SEGMENTS)
            rec = np.zeros((20000, 7))
            nrec = core.simulate_from(W[j], basis.table, P, opts.as_array(), o, s, st, rec, np.zeros(0))
            res[f"{name}/one{j}/out"], res[f"{name}/one{j}/seq"], res[f"{name}/one{j}/rec"] = o, s, rec[:nrec]
        tr = pitchbot.simulate(W[0], params=params, plane=plane, options=opts, trajectory=True).trajectory
        for f in TRAJECTORY_FIELDS:
            res[f"{name}/traj/{f}"] = np.asarray(getattr(tr, f), dtype=float)
    return res


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view(np.int64) if a.dtype == np.float64 else a


def compare(old_path: str, new_path: str) -> list[str]:
    """Names of the arrays of old_path that new_path lacks or holds with other bits (NaN included)."""
    old, new = np.load(old_path), np.load(new_path)

    def same(k: str) -> bool:
        a, b = old[k], new[k] if k in new.files else None
        return b is not None and a.shape == b.shape and np.array_equal(_bits(a), _bits(b))

    bad = [k for k in old.files if not same(k)]
    n_values = sum(old[k].size for k in old.files)
    print(f"compared {len(old.files)} arrays ({n_values} values): {len(bad)} differ")
    for k in bad[:20]:
        print("  differs:", k)
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=("store", "compare"))
    ap.add_argument("files", nargs="+", help="store: FILE.npz; compare: OLD.npz NEW.npz")
    ap.add_argument("--skip-lockstep", action="store_true", help="leave out the lockstep engine's set-ups")
    args = ap.parse_args()
    if args.command == "store":
        res = collect(skip_lockstep=args.skip_lockstep)
        np.savez(args.files[0], **res)
        print(f"stored {len(res)} arrays in {args.files[0]}")
    else:
        if len(args.files) != 2:
            ap.error("compare takes OLD.npz NEW.npz")
        sys.exit(1 if compare(*args.files) else 0)


if __name__ == "__main__":
    main()
