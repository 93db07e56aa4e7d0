"""Where the global search looks: weight grids, samplers and the 0.01 refinement.

A search visits a fixed, ordered list of weight vectors (the *points*), so
that any row range ``[start, stop)`` can be regenerated on its own: that is
what makes the chunked runner resumable with a result identical to an
uninterrupted run.

- :class:`GridSpec`: a Cartesian product of per-weight ranges ``lo:hi:step``
  (the paper's grid is :func:`paper_grid`: 0 <= w1 <= 1, -1 <= w2..w4 <= 1,
  step 0.1, 11 x 21^3 = 101,871 throws).  Row-major order, the last weight
  varies fastest (as :func:`itertools.product`).
- :class:`SampleSpec`: ``n`` points in a box from a scrambled Sobol sequence
  or a uniform random stream (:mod:`scipy.stats.qmc`, :class:`numpy.random.PCG64`);
  both can jump to any row, so chunks do not depend on the chunk size.
- :class:`RefineSpec`: the paper's second pass at step 0.01.  The paper's
  text lost its bounds ("The step size is decreased to 0.01 for 0.0 <= w ...
  and 0.1 <= w2,3, ..."); our default, ``paper-fine``, refines the 0.1-wide box
  (+-0.05 per weight, shifted inward at the edge of the coarse range, 11^4 =
  14,641 points less the coarse ones in it) around the coarse throw
  nearest, under the paper's criterion J (eq. 9), to the base point
  (1.23 m/s, 195.0 deg, 868.4 deg/s).  Any other target can be given.

A :class:`SearchSpec` ties a first stage (grid or sample) to an optional
refinement (whose points depend on the first stage's results).

SPEC strings (``pitchbot search --grid SPEC``) give one axis per weight,
comma-separated::

    LO:HI:STEP     a grid axis (HI included when it lies on the grid)
    LO:HI          a range (sampling only: --samples N)
    VALUE          a fixed weight
    AXIS*K         the same axis for K weights in a row

e.g. ``0:1:0.1,-1:1:0.1*3`` is the paper's grid.  With ``--samples N`` the
ranges of the spec are sampled and any steps are ignored.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pitchbot.params import ParameterError

__all__ = [
    "BASE_POINT",
    "Axis",
    "GridSpec",
    "SampleSpec",
    "RefineSpec",
    "SearchSpec",
    "parse_spec",
    "paper_grid",
    "make_search_spec",
    "MAX_POINTS",
]

#: The paper's base point (Table 3): v m/s, d_b deg, omega deg/s (clockwise).
BASE_POINT: tuple[float, float, float] = (1.23, 195.0, 868.4)

#: Largest search the runner accepts (rows).
MAX_POINTS = 10**10

#: Largest K of AXIS*K (the torque family has at most 32 weights).
MAX_REPEAT = 32

_DECIMALS = 12  # grid values are rounded to this many decimals (0.30000000000000004 -> 0.3)
_MIN_STEP = 1e-9


@dataclass(frozen=True)
class Axis:
    """One weight's range.

    Parameters
    ----------
    lo, hi : float
        Range of the weight (dimensionless), ``lo <= hi``.
    step : float or None
        Grid step (> 0); None for a sampling range or a fixed value.
    """

    lo: float
    hi: float
    step: float | None = None

    def __post_init__(self) -> None:
        for name in ("lo", "hi"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ParameterError(f"axis {name} = {value!r}; allowed: a finite number")
        if self.hi < self.lo:
            raise ParameterError(f"empty range {self.lo:g}:{self.hi:g}; allowed: LO <= HI (e.g. -1:1:0.1)")
        if self.step is not None:
            if not math.isfinite(self.step) or self.step <= 0:
                raise ParameterError(
                    f"step {self.step!r} in {self.lo:g}:{self.hi:g}:{self.step:g}; allowed: a step > 0"
                )
            if self.step < _MIN_STEP:
                raise ParameterError(f"step {self.step!r}; allowed: a step >= {_MIN_STEP:g}")

    @property
    def n(self) -> int:
        """Number of grid values (1 for a fixed value or a sampling range)."""
        if self.step is None:
            return 1
        return int(math.floor((self.hi - self.lo) / self.step + 1e-9)) + 1

    def values_at(self, i: np.ndarray) -> np.ndarray:
        """Grid values at integer positions ``i``."""
        if self.step is None:
            return np.full(i.shape, float(self.lo))
        return np.round(self.lo + i * self.step, _DECIMALS)

    def values(self) -> np.ndarray:
        """All grid values of the axis."""
        return self.values_at(np.arange(self.n))

    def text(self) -> str:
        if self.step is None:
            return f"{self.lo:g}" if self.lo == self.hi else f"{self.lo:g}:{self.hi:g}"
        return f"{self.lo:g}:{self.hi:g}:{self.step:g}"

    def to_dict(self) -> dict[str, Any]:
        return {"lo": self.lo, "hi": self.hi, "step": self.step}


@dataclass(frozen=True)
class GridSpec:
    """A Cartesian grid of weight vectors, row-major (last weight fastest).

    Parameters
    ----------
    axes : tuple of Axis
        One per weight; an axis without a step is a fixed value ``lo``.
    name : str
        ``"paper"`` for the paper's grid, else ``"custom"``.
    """

    axes: tuple[Axis, ...]
    name: str = "custom"

    def __post_init__(self) -> None:
        if not self.axes:
            raise ParameterError("a grid needs at least one axis; allowed: e.g. 0:1:0.1,-1:1:0.1*3")
        for a in self.axes:
            if a.step is None and a.lo != a.hi:
                raise ParameterError(
                    f"axis {a.text()} has no step; allowed: LO:HI:STEP for a grid, or LO:HI with --samples N"
                )
        if self.n_points > MAX_POINTS:
            raise ParameterError(
                f"grid {self.text()} has {self.n_points:,} points; allowed: at most {MAX_POINTS:,} "
                "(use --samples N for larger families)"
            )

    @property
    def n_weights(self) -> int:
        return len(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.n for a in self.axes)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def points(self, start: int, stop: int) -> np.ndarray:
        """Weight vectors of rows ``start..stop-1``, shape (stop - start, n_weights)."""
        idx = np.arange(start, stop, dtype=np.int64)
        out = np.empty((idx.size, self.n_weights))
        for k in range(self.n_weights - 1, -1, -1):
            n = self.axes[k].n
            out[:, k] = self.axes[k].values_at(idx % n)
            idx //= n
        return out

    def text(self) -> str:
        return ",".join(a.text() for a in self.axes)

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "grid",
            "name": self.name,
            "spec": self.text(),
            "axes": [a.to_dict() for a in self.axes],
            "shape": list(self.shape),
            "n_points": self.n_points,
        }


SAMPLERS = ("sobol", "random")


@dataclass(frozen=True)
class SampleSpec:
    """``n`` weight vectors drawn in a box.

    Parameters
    ----------
    axes : tuple of Axis
        Ranges (steps ignored); a fixed axis stays fixed.
    n : int
        Number of samples.
    sampler : {"sobol", "random"}
        Scrambled Sobol sequence (scipy.stats.qmc.Sobol, seeded) or uniform
        random numbers (numpy PCG64, seeded).
    seed : int
        Same seed, same points.
    name : str
        Name of the box (``"paper"`` or ``"custom"``).
    """

    axes: tuple[Axis, ...]
    n: int
    sampler: str = "sobol"
    seed: int = 0
    name: str = "custom"

    def __post_init__(self) -> None:
        if not self.axes:
            raise ParameterError("sampling needs at least one axis; allowed: e.g. 0:1,-1:1*3")
        if self.sampler not in SAMPLERS:
            raise ParameterError(f"sampler {self.sampler!r}; allowed: {', '.join(SAMPLERS)}")
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or not 1 <= self.n:
            raise ParameterError(f"--samples {self.n!r}; allowed: an integer >= 1")
        if self.n > MAX_POINTS:
            raise ParameterError(f"--samples {self.n:,}; allowed: at most {MAX_POINTS:,}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError(f"--seed {self.seed!r}; allowed: an integer >= 0")

    @property
    def n_weights(self) -> int:
        return len(self.axes)

    @property
    def n_points(self) -> int:
        return int(self.n)

    def points(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start..stop-1`` of the sample, shape (stop - start, n_weights).

        The rows do not depend on how the sample is cut into chunks.
        """
        d = self.n_weights
        m = stop - start
        if self.sampler == "sobol":
            from scipy.stats import qmc

            eng = qmc.Sobol(d, scramble=True, seed=int(self.seed))
            if start:
                eng.fast_forward(start)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # balance warning for n not a power of 2
                u = eng.random(m)
        else:
            bitgen = np.random.PCG64(int(self.seed))
            bitgen.advance(start * d)  # one 64-bit draw per double
            u = np.random.Generator(bitgen).random((m, d))
        lo = np.array([a.lo for a in self.axes])
        hi = np.array([a.hi for a in self.axes])
        return lo + u * (hi - lo)

    def text(self) -> str:
        return ",".join(Axis(a.lo, a.hi).text() for a in self.axes)

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "sample",
            "name": self.name,
            "spec": self.text(),
            "axes": [{"lo": a.lo, "hi": a.hi} for a in self.axes],
            "sampler": self.sampler,
            "n_points": self.n_points,
            "seed": int(self.seed),
        }


@dataclass(frozen=True)
class RefineSpec:
    """A finer grid around the first-stage throws nearest a target.

    Parameters
    ----------
    target : (float, float, float)
        (v m/s, d_b deg, omega deg/s clockwise) to refine around.
    k : int
        Number of first-stage throws (nearest under J) whose boxes are refined.
    step : float
        Step of the fine grid (the paper's 0.01).
    half_width : float
        Half the box side per weight (0.05: a 0.1-wide box, one coarse cell).
    default : bool
        True when this is ``paper-fine``'s default box (target = base point).
    """

    target: tuple[float, float, float] = BASE_POINT
    k: int = 1
    step: float = 0.01
    half_width: float = 0.05
    default: bool = True

    def __post_init__(self) -> None:
        if len(self.target) != 3 or not all(math.isfinite(x) for x in self.target):
            raise ParameterError(f"--refine-near {self.target!r}; allowed: three finite numbers V,D,OMEGA")
        if isinstance(self.k, bool) or not isinstance(self.k, (int, np.integer)) or not 1 <= self.k <= 1000:
            raise ParameterError(f"--refine-k {self.k!r}; allowed: an integer from 1 to 1000")
        Axis(-self.half_width, self.half_width, self.step)  # validates the step

    def box_bounds(
        self, center: np.ndarray, lows: np.ndarray, highs: np.ndarray
    ) -> list[tuple[float, float]]:
        """Per-weight (lo, hi) of the box around one centre.

        The box is ``center +- half_width``; at the edge of the first stage's
        range it is shifted inward so that it keeps its width (and clipped
        only if the range itself is narrower).
        """
        out = []
        width = 2 * self.half_width
        for c, lo, hi in zip(center, lows, highs, strict=True):
            a, b = c - self.half_width, c + self.half_width
            if a < lo:
                a, b = lo, min(hi, lo + width)
            if b > hi:
                a, b = max(lo, hi - width), hi
            out.append((float(np.round(a, _DECIMALS)), float(np.round(b, _DECIMALS))))
        return out

    def box_points(
        self, centers: np.ndarray, lows: np.ndarray, highs: np.ndarray, coarse: np.ndarray
    ) -> np.ndarray:
        """The fine grid points of the boxes around ``centers``, sorted, without duplicates.

        Parameters
        ----------
        centers : (k, n_weights) weight vectors of the chosen first-stage throws
        lows, highs : (n_weights,) the first stage's range (boxes stay inside it)
        coarse : (m, n_weights) first-stage points to leave out (already simulated)
        """
        boxes = []
        for c in np.atleast_2d(centers):
            axes = [Axis(a, b, self.step).values() for a, b in self.box_bounds(c, lows, highs)]
            mesh = np.meshgrid(*axes, indexing="ij")
            boxes.append(np.stack([m.ravel() for m in mesh], axis=1))
        if not boxes:
            return np.zeros((0, len(lows)))
        pts = np.unique(np.concatenate(boxes), axis=0)  # sorted rows, no duplicates
        if coarse.size:
            seen = {tuple(row) for row in np.round(coarse, _DECIMALS)}
            keep = np.array([tuple(row) not in seen for row in pts], dtype=bool)
            pts = pts[keep]
        return pts

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "refine",
            "target": list(self.target),
            "k": int(self.k),
            "step": self.step,
            "half_width": self.half_width,
            "default": self.default,
            "rule": (
                f"step {self.step:g} over the {2 * self.half_width:g}-wide box (+-{self.half_width:g} per "
                f"weight, shifted inward at the edge of the first stage's range) around "
                + ("the first-stage throw" if self.k == 1 else f"each of the {self.k} first-stage throws")
                + f" nearest under J (eq. 9) to v={self.target[0]:g} m/s, d_b={self.target[1]:g} "
                f"deg, omega={self.target[2]:g} deg/s"
                + (
                    " (paper-fine default: the paper's bounds were lost from its text)"
                    if self.default
                    else ""
                )
            ),
        }


@dataclass(frozen=True)
class SearchSpec:
    """A whole search: a first stage and an optional refinement.

    Parameters
    ----------
    first : GridSpec or SampleSpec
    refine : RefineSpec or None
    label : str
        What the user asked for (``paper``, ``paper-fine`` or the SPEC).
    """

    first: GridSpec | SampleSpec
    refine: RefineSpec | None = None
    label: str = field(default="custom")

    def __post_init__(self) -> None:
        if self.refine is not None and not isinstance(self.first, GridSpec):
            raise ParameterError("--refine-near works with a grid; allowed: no --samples with it")

    @property
    def n_weights(self) -> int:
        return self.first.n_weights

    def ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """(lows, highs) of the first stage, per weight."""
        return (np.array([a.lo for a in self.first.axes]), np.array([a.hi for a in self.first.axes]))

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "first": self.first.to_dict(),
            "refine": None if self.refine is None else self.refine.to_dict(),
        }


def paper_grid() -> GridSpec:
    """The paper's coarse grid: 0 <= w1 <= 1, -1 <= w2, w3, w4 <= 1, step 0.1 (101,871 points)."""
    return GridSpec((Axis(0.0, 1.0, 0.1),) + (Axis(-1.0, 1.0, 0.1),) * 3, name="paper")


def _number(text: str, spec: str) -> float:
    from pitchbot.validate import WEIGHT_RANGE, normalize_number_text

    try:
        value = float(normalize_number_text(text))
    except ValueError:
        raise ParameterError(
            f"malformed SPEC {spec!r}: {text!r} is not a number; allowed: LO:HI:STEP axes "
            "separated by commas, e.g. 0:1:0.1,-1:1:0.1*3"
        ) from None
    if not math.isfinite(value):
        raise ParameterError(f"malformed SPEC {spec!r}: {text!r}; allowed: finite numbers")
    if not WEIGHT_RANGE.lo <= value <= WEIGHT_RANGE.hi:
        raise ParameterError(f"SPEC {spec!r}: {text!r} is out of range; allowed: weights {WEIGHT_RANGE.text}")
    return value


def parse_spec(spec: str, sampling: bool = False) -> tuple[Axis, ...]:
    """Parse a SPEC string into axes (see the module docs for the syntax).

    Parameters
    ----------
    spec : str
        e.g. ``"0:1:0.1,-1:1:0.1*3"``.
    sampling : bool
        Ranges are to be sampled: ``LO:HI`` is allowed and steps are dropped.

    Raises
    ------
    ParameterError
        Malformed spec, empty range, zero or negative step.
    """
    text = spec.strip()
    if not text:
        raise ParameterError("empty SPEC; allowed: LO:HI:STEP axes separated by commas, e.g. 0:1:0.1")
    axes: list[Axis] = []
    for item in text.split(","):
        item = item.strip()
        body, star, count = item.partition("*")
        repeat = 1
        if star:
            try:
                repeat = int(count) if len(count.strip()) <= 6 else -1
            except ValueError:
                raise ParameterError(
                    f"malformed SPEC {spec!r}: repeat {count!r} in {item!r}; allowed: AXIS*K, K >= 1"
                ) from None
            if not 1 <= repeat <= MAX_REPEAT:
                raise ParameterError(
                    f"SPEC {spec!r}: repeat {count.strip()[:20]!r} in {item[:40]!r}; allowed: AXIS*K with "
                    f"K from 1 to {MAX_REPEAT}"
                )
        parts = [p.strip() for p in body.split(":")]
        if not body.strip() or len(parts) > 3 or any(p == "" for p in parts):
            raise ParameterError(
                f"malformed SPEC {spec!r}: axis {item!r}; allowed: LO:HI:STEP, LO:HI (with --samples), "
                "VALUE, each optionally *K"
            )
        nums = [_number(p, spec) for p in parts]
        if len(nums) == 1:
            axis = Axis(nums[0], nums[0], None)
        elif len(nums) == 2:
            if not sampling:
                raise ParameterError(
                    f"axis {item!r} has no step; allowed: LO:HI:STEP for a grid, or LO:HI with --samples N"
                )
            axis = Axis(nums[0], nums[1], None)
        else:
            if nums[2] == 0:
                raise ParameterError(f"zero step in axis {item!r}; allowed: a step > 0, e.g. -1:1:0.1")
            axis = Axis(nums[0], nums[1], nums[2])
            if sampling:
                axis = Axis(nums[0], nums[1], None)
        axes.extend([axis] * repeat)
    return tuple(axes)


GRID_NAMES = ("paper", "paper-fine")


def make_search_spec(
    grid: str = "paper",
    n_weights: int = 4,
    samples: int | None = None,
    sampler: str = "sobol",
    seed: int = 0,
    refine_near: tuple[float, float, float] | None = None,
    refine_k: int = 1,
) -> SearchSpec:
    """Build a :class:`SearchSpec` from the CLI's choices.

    Parameters
    ----------
    grid : str
        ``paper``, ``paper-fine`` or a SPEC string.
    n_weights : int
        Number of torque weights of the robot's torque family (must match the spec).
    samples : int, optional
        Sample this many points in the spec's box instead of gridding it.
    sampler, seed : see :class:`SampleSpec`
    refine_near : (v, d, omega), optional
        Refine (step 0.01) around the first-stage throws nearest this target;
        ``paper-fine`` defaults to the base point.
    refine_k : int
        Number of first-stage throws to refine around.
    """
    sampling = samples is not None
    if grid in GRID_NAMES:
        axes = paper_grid().axes
        name = "paper"
    else:
        axes = parse_spec(grid, sampling=sampling)
        name = "custom"
    if len(axes) != n_weights:
        raise ParameterError(
            f"grid {grid!r} has {len(axes)} weights but the torque family has {n_weights} "
            f"(rbf_centers); allowed: exactly {n_weights} axes, or set rbf_centers/rbf_widths"
        )
    if sampling:
        if grid == "paper-fine" or refine_near is not None:
            raise ParameterError("--samples cannot be combined with paper-fine or --refine-near")
        first: GridSpec | SampleSpec = SampleSpec(
            tuple(Axis(a.lo, a.hi) for a in axes), int(samples), sampler, int(seed), name=name
        )
    else:
        first = GridSpec(axes, name=name)
    refine = None
    if refine_near is not None:
        refine = RefineSpec(tuple(float(x) for x in refine_near), k=refine_k, default=False)
    elif grid == "paper-fine":
        refine = RefineSpec(BASE_POINT, k=refine_k, default=True)
    return SearchSpec(first, refine, label=grid)
