"""The one-call functions of the public namespace: ``pitchbot.search``, ``pitchbot.plan``, ...

Each wraps the lower-level pieces (specs, seeds, options) the CLI also uses,
with the defaults a notebook user wants: the paper's grid, the cached atlas
of the parameters in force, the paper's base point.  Heavy modules (scipy,
pyarrow, OpenCV) are imported inside the functions, so ``import pitchbot``
stays cheap.

``pitchbot.search``, ``pitchbot.plan`` and ``pitchbot.measure`` are the
subpackages of those names, made callable (:func:`callable_package`):
``pitchbot.search("paper")`` calls :func:`search` here, while
``pitchbot.search.Atlas``, ``from pitchbot.search import run_search`` and
``import pitchbot.search.run as run`` keep working.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import json
import sys
import types
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pitchbot.params import ParameterError, RobotParams, check_plane, default_params

if TYPE_CHECKING:
    from pitchbot.flight import GoalBox
    from pitchbot.goal.planner import GoalOptions, GoalPlan
    from pitchbot.measure.calibration import Calibration
    from pitchbot.measure.pipeline import Measurement
    from pitchbot.plan.criterion import PlanResult, Seeds
    from pitchbot.search.atlas import Atlas
    from pitchbot.simulate import EngineOptions
    from pitchbot.studies import IndependentStudy

__all__ = ["callable_package", "measure", "plan", "plan_goal", "search", "seeds", "study_independent"]

#: The paper's base point: v 1.23 m/s, direction 195.0 deg, omega 868.4 deg/s (clockwise).
BASE_POINT: tuple[float, float, float] = (1.23, 195.0, 868.4)


class CallablePackage(types.ModuleType):
    """A subpackage that can be called: ``pitchbot.search(...)`` is ``pitchbot.api.search(...)``."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return getattr(importlib.import_module(__name__), self.__name__.rsplit(".", 1)[1])(*args, **kwargs)


def callable_package(module_name: str) -> None:
    """Make the package ``module_name`` (``pitchbot.search``, ...) call the function of this
    module with its last name, with that function's signature for ``help`` and Jupyter.

    Parameters
    ----------
    module_name : str
        A key of ``sys.modules``.
    """
    module = sys.modules[module_name]
    function = globals()[module_name.rsplit(".", 1)[1]]
    module.__class__ = CallablePackage
    module.__signature__ = inspect.signature(function)  # type: ignore[attr-defined]
    module.__doc__ = (
        f"{(module.__doc__ or '').rstrip()}\n\nCalling ``{module_name}(...)`` calls "
        f":func:`pitchbot.api.{function.__name__}` (the signature above; see its docstring).\n"
    )


def _robot(params: RobotParams | None, plane: str) -> RobotParams:
    check_plane(plane)
    return params if params is not None else default_params(plane)


def search(
    grid: str = "paper",
    params: RobotParams | None = None,
    plane: str = "horizontal",
    *,
    samples: int | None = None,
    sampler: str = "sobol",
    seed: int = 0,
    out: str | Path | None = None,
    progress: bool = False,
    options: EngineOptions | None = None,
) -> Atlas:
    """Map torque weights to release states (the paper's global search, section 4.3).

    Parameters
    ----------
    grid : str
        ``"paper"`` (0 <= w1 <= 1, -1 <= w2..w4 <= 1, step 0.1: 101,871 throws),
        ``"paper-fine"`` (plus the 0.01 refinement near the base point) or a SPEC
        ``LO:HI:STEP`` per weight, ``*K`` repeating (``"0:1:0.1,-1:1:0.1*3"``).
    params : RobotParams, optional
        Robot (default: the built-in robot of ``plane``).
    plane : {"horizontal", "vertical"}
    samples : int, optional
        Sample this many points of the grid's box instead of gridding it (SPEC
        without steps, e.g. ``"0:1,-1:1*3"``).
    sampler : {"sobol", "random"}
        How to sample (with ``samples``).
    seed : int
        Seed of the sampler (reproducible).
    out : str or Path, optional
        Parquet file to write.  Default: the cache folder (``$PITCHBOT_CACHE``,
        else ``~/.cache/pitchbot``), named by a hash of everything that decides
        the result, so the same call reuses the file.
    progress : bool
        Progress bar on stderr.
    options : EngineOptions, optional
        Integrator settings.

    Returns
    -------
    Atlas
        One row a throw; :meth:`~pitchbot.search.atlas.Atlas.to_pandas` gives a DataFrame.
    """
    from pitchbot.plan.cache import cache_dir, cached_atlas, default_spec
    from pitchbot.search.atlas import load_atlas
    from pitchbot.search.grids import make_search_spec
    from pitchbot.search.run import run_search, search_key
    from pitchbot.simulate import EngineOptions

    params = _robot(params, plane)
    spec = make_search_spec(grid, n_weights=params.n_weights, samples=samples, sampler=sampler, seed=seed)
    if out is None and options is None and spec == default_spec(params):
        return cached_atlas(params, plane, progress=progress)[0]  # the planners' cache: one atlas
    if out is None:
        key = search_key(spec, params, plane, options or EngineOptions())
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        out = cache_dir() / f"search-{digest}.parquet"
        out.parent.mkdir(parents=True, exist_ok=True)
    path = run_search(spec, params, plane, out, progress=progress, options=options)
    return load_atlas(path, params=params, plane=plane)


def seeds(
    params: RobotParams | None = None,
    plane: str = "horizontal",
    atlas: Atlas | str | Path | None = None,
    allow_recontact: bool = False,
    allow_slip: bool = True,
) -> Seeds:
    """Starting throws for the planners, from an atlas (default: the cached paper-grid atlas).

    Parameters
    ----------
    params : RobotParams, optional
    plane : {"horizontal", "vertical"}
    atlas : Atlas, str or Path, optional
        An atlas or its Parquet file; it must match ``params`` and ``plane``.
    allow_recontact, allow_slip : bool
        Also seed from throws the link touches again after release, or that slip.
        allow_slip (default true, as the CLI without ``--no-slip``): accept throws that slide
        (with a finite ``mu``) earlier than 1 ms before release; false asks for throws that
        never slide before their last millisecond.

    Returns
    -------
    Seeds
    """
    from pitchbot.plan import seeds_from_atlas
    from pitchbot.search.atlas import Atlas, load_atlas

    params = _robot(params, plane)
    if atlas is None:
        atlas = search("paper", params, plane)
    elif not isinstance(atlas, Atlas):
        atlas = load_atlas(atlas, params=params, plane=plane)
    found = seeds_from_atlas(atlas, allow_recontact, allow_slip)
    if len(found) == 0:
        raise ParameterError("the atlas has no usable released throws; allowed: an atlas with some")
    return found


def plan(
    v: float | None = BASE_POINT[0],
    direction_deg: float | None = BASE_POINT[1],
    omega_deg_s: float | None = BASE_POINT[2],
    *,
    method: str = "exact",
    params: RobotParams | None = None,
    plane: str = "horizontal",
    atlas: Atlas | str | Path | None = None,
    seed: int = 0,
    allow_recontact: bool = False,
    allow_slip: bool = True,
    **kwargs: Any,
) -> PlanResult:
    """Plan the torque weights of a wanted release state (paper section 4.3, eq. 9).

    Parameters
    ----------
    v : float or None, m/s
        Wanted speed (None: free).  Default: the paper's base point, 1.23 m/s.
    direction_deg : float or None, deg
        Wanted direction atan2(vy, vx) in [0, 360) (None: free); default 195.0 deg.
    omega_deg_s : float or None, deg/s
        Wanted spin, positive clockwise (None: free); default 868.4 deg/s.
    method : {"exact", "anneal"}
        The exact solver of the three release equations, or the paper's
        simulated annealing on J.
    params : RobotParams, optional
    plane : {"horizontal", "vertical"}
    atlas : Atlas, str or Path, optional
        Seeds from this atlas (default: the cached paper-grid atlas, built once).
    seed : int
        Seed of the annealing (reproducible).
    allow_recontact : bool
        Accept throws whose disk the link touches again after release (default false).
    allow_slip : bool
        Accept throws that slide (with a finite ``mu``) earlier than 1 ms before release
        (default true, as the CLI without ``--no-slip``).
    **kwargs
        Passed to :func:`pitchbot.plan.plan` (``bounds``, ``tolerance``,
        ``schedule``, ``exact``, ``family``,
        ``limits``, ...).  With a ``family`` (:mod:`pitchbot.families`) other than the
        robot's own, the seeds are the atlas's nearest throws projected into the family
        plus 2,000 random vectors of its box (:func:`pitchbot.plan.family_seeds`, ``seed``).

    Returns
    -------
    PlanResult
        ``.ok``, ``.weights``, ``.achieved``, ``.errors``; ``.plot()``, ``.to_dict()``;
        ``.params`` is the robot of the planned command (its basis included).
    """
    from pitchbot.families import family_of
    from pitchbot.plan import Target, family_seeds
    from pitchbot.plan import plan as _plan

    family = kwargs.get("family")
    params = _robot(params if family is None else family.base, plane)
    target = Target(v, direction_deg, omega_deg_s)
    s = seeds(params, plane, atlas, allow_recontact, allow_slip)
    if family is not None and (not family.fixed_basis or repr(family) != repr(family_of(params))):
        s = family_seeds(family, plane, target, s, seed=seed, limits=kwargs.get("limits"),
                         allow_recontact=allow_recontact, allow_slip=allow_slip)  # fmt: skip
    return _plan(target, s, method, params, plane, seed=seed, allow_recontact=allow_recontact,
                 allow_slip=allow_slip, **kwargs)  # fmt: skip


def study_independent(
    params: RobotParams | None = None,
    plane: str = "horizontal",
    *,
    method: str = "exact",
    atlas: Atlas | str | Path | None = None,
    ranges: bool = True,
    **kwargs: Any,
) -> IndependentStudy:
    """The paper's three-variable study: the base point and throws 1-6 (Table 3, Fig. 9).

    Parameters
    ----------
    params : RobotParams, optional
    plane : {"horizontal", "vertical"}
    method : {"exact", "anneal"}
    atlas : Atlas, str or Path, optional
        Seeds from this atlas (default: the cached paper-grid atlas).
    ranges : bool
        Also measure the widest independent change of each variable (m/s, deg, deg/s).
    **kwargs
        Passed to :func:`pitchbot.studies.study_independent` (``base``, ``dv`` m/s,
        ``dd`` deg, ``domega`` deg/s, ``seed``, ...).

    Returns
    -------
    IndependentStudy
        ``.table()``, ``.plot()``, ``.to_dict()``.
    """
    from pitchbot.studies import study_independent as _study

    params = _robot(params, plane)
    s = seeds(params, plane, atlas)
    return _study(s, params, plane, method, ranges=ranges, **kwargs)


def plan_goal(
    goal: GoalBox | Sequence[float],
    params: RobotParams | None = None,
    plane: str = "vertical",
    *,
    pick: str = "fastest",
    atlas: Any = None,
    options: GoalOptions | None = None,
) -> GoalPlan:
    """Plan a throw into an open-top box in the vertical plane (paper section 6).

    Parameters
    ----------
    goal : GoalBox or (x, y)
        The box, or the centre of its opening (x, y) in m at the rim level, with
        the default width, wall height and thickness.
    params : RobotParams, optional
        Robot (default: the vertical-plane defaults).
    plane : {"vertical", "horizontal"}
    pick : {"fastest", "slowest", "safest"}
        Which of the distinct solutions to keep.
    atlas : Atlas or BatchResult, optional
        Throws to seed from (default: the cached paper-grid atlas of the robot).
    options : GoalOptions, optional

    Returns
    -------
    GoalPlan
        ``.ok``, ``.chosen``; ``.plot()``, ``.to_dict()``.
    """
    from pitchbot.flight import GoalBox
    from pitchbot.goal import plan_goal as _plan_goal

    params = _robot(params, plane)
    box = goal if isinstance(goal, GoalBox) else GoalBox(*(float(x) for x in goal))
    if atlas is None:
        atlas = search("paper", params, plane)
    return _plan_goal(box, params, plane, atlas, pick, options)


def measure(
    video: str | Path,
    fps: float,
    scale: float | Calibration,
    origin: tuple[float, float] = (0.0, 0.0),
    **options: Any,
) -> Measurement:
    """Measure a thrown disk's v, direction and spin from overhead camera video (section 5.1).

    Parameters
    ----------
    video : str or Path
        Video file (anything OpenCV reads, e.g. the AVI of ``pitchbot render``) or a folder of
        frames.
    fps : float, frames/s
        Frame rate of the camera.
    scale : float (px/m) or Calibration
        Pixels per metre of the image, or a whole calibration (e.g. ``render_throw(...).calibration``
        or ``Calibration.from_two_points``); then ``origin`` is not used.
    origin : (u, v), px
        Pixel of the joint (the world origin).
    **options
        Other :class:`~pitchbot.measure.pipeline.MeasureOptions` fields
        (``disk_radius`` m, ``roi`` px, ``polarity``, ``window`` s, ...).

    Returns
    -------
    Measurement
        ``.fit.v`` m/s, ``.fit.direction_deg`` deg, ``.fit.omega_deg_s`` deg/s (clockwise) with
        standard errors; ``.plot()``, ``.to_dict()``.
    """
    from pitchbot.measure import Calibration, MeasureOptions, measure_video

    cal = scale if isinstance(scale, Calibration) else Calibration(scale, *origin)
    opt = MeasureOptions(fps=fps, calibration=cal, **options)
    return measure_video(str(video), opt)
