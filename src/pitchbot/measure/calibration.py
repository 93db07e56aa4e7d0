"""Camera calibration: pixels <-> world metres for a camera looking straight down.

Conventions
-----------
The camera looks straight down on the plane of the throw (the air table).
Image columns ``u`` grow to the right, image rows ``v`` grow downwards.  With
the default calibration the image x axis runs along world x and image rows
grow toward world -y (seen from above, world y points "up" in the image), so
that

    x_world = (u - u0) / scale
    y_world = -(v - v0) / scale

where ``(u0, v0)`` is the pixel of the joint (the world origin, ``--origin``)
and ``scale`` is in pixels per metre (``--scale``).  Because rows grow
downwards, an angle that is counter-clockwise in the world is clockwise on the
screen; the formulas above take care of the flip, and all angles this package
returns are world angles (CCW positive), spins are reported in the paper's
convention (positive clockwise seen from above, MODEL.md section 1).

A calibration from two known points (:meth:`Calibration.from_two_points`)
gives the scale, the origin and, in addition, the rotation ``psi`` of the
camera about the vertical axis (the angle from world x to the image's
"x right, y up" axis, CCW); with ``psi`` the map becomes

    (x, y)_world = R(psi) [(u - u0) / scale, -(v - v0) / scale]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pitchbot.params import ParameterError, finite_number

__all__ = ["Calibration"]

# largest camera rotation a two-point calibration may imply before we call it a mistake, deg
MAX_ROTATION_DEG = 20.0


@dataclass(frozen=True)
class Calibration:
    """Map between image pixels and world metres (see the module docs).

    Parameters
    ----------
    scale : float, px/m
        Pixels per metre, > 0.
    u0, v0 : float, px
        Pixel position of the joint (the world origin).
    psi : float, rad
        Rotation of the camera about the vertical axis (0: image x along world x).
    """

    scale: float
    u0: float = 0.0
    v0: float = 0.0
    psi: float = 0.0

    def __post_init__(self) -> None:
        s = finite_number("--scale", self.scale)
        if s <= 0:
            raise ParameterError(f"--scale = {self.scale!r} px/m; allowed: a number > 0 (pixels per metre)")
        finite_number("--origin u0", self.u0)
        finite_number("--origin v0", self.v0)
        finite_number("camera rotation", self.psi)

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_two_points(
        cls, pixels: Sequence[Sequence[float]], world: Sequence[Sequence[float]], rotation: bool = True
    ) -> Calibration:
        """Calibration from two points whose pixel and world positions are known.

        Parameters
        ----------
        pixels : ((u1, v1), (u2, v2)), px
        world : ((x1, y1), (x2, y2)), m
        rotation : bool
            Estimate the camera rotation ``psi`` too (otherwise the axes are
            assumed aligned and only scale and origin are fitted).

        Raises
        ------
        ParameterError
            Coincident points, or an implied camera rotation beyond 20 deg
            (more likely swapped coordinates than a real camera).
        """
        p = np.array([[finite_number("--points pixel", c) for c in row] for row in pixels], dtype=float)
        w = np.array([[finite_number("--points world", c) for c in row] for row in world], dtype=float)
        if p.shape != (2, 2) or w.shape != (2, 2):
            raise ParameterError("--points needs two points, each U V X Y (pixels, then metres)")
        m = np.column_stack([p[:, 0], -p[:, 1]])  # image "x right, y up" coordinates
        dm = m[1] - m[0]
        dw = w[1] - w[0]
        if np.hypot(*dw) < 1e-9 or np.hypot(*dm) < 1e-9:
            raise ParameterError("--points: the two points coincide; allowed: two distinct points")
        scale = float(np.hypot(*dm) / np.hypot(*dw))
        psi = 0.0
        if rotation:
            psi = math.atan2(dw[1], dw[0]) - math.atan2(dm[1], dm[0])
            psi = (psi + math.pi) % (2 * math.pi) - math.pi
            if abs(math.degrees(psi)) > MAX_ROTATION_DEG:
                raise ParameterError(
                    f"--points imply the camera is rotated by {math.degrees(psi):.1f} deg about the "
                    f"vertical; allowed: at most {MAX_ROTATION_DEG:g} deg (check the order of U V X Y "
                    "and that "
                    "image rows grow toward world -y)"
                )
        c, s = math.cos(-psi), math.sin(-psi)
        rot_inv = np.array([[c, -s], [s, c]])
        m0 = m - scale * (rot_inv @ w.T).T  # each point gives the origin; average them
        m0 = m0.mean(axis=0)
        return cls(scale=scale, u0=float(m0[0]), v0=float(-m0[1]), psi=psi)

    # ------------------------------------------------------------------ maps
    def to_world(self, u: np.ndarray | float, v: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """World position, m, of pixel positions ``(u, v)``, px."""
        a = (np.asarray(u, dtype=float) - self.u0) / self.scale
        b = -(np.asarray(v, dtype=float) - self.v0) / self.scale
        c, s = math.cos(self.psi), math.sin(self.psi)
        return c * a - s * b, s * a + c * b

    def to_pixel(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Pixel position ``(u, v)``, px, of world positions ``(x, y)``, m."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        c, s = math.cos(self.psi), math.sin(self.psi)
        a = c * x + s * y
        b = -s * x + c * y
        return self.u0 + a * self.scale, self.v0 - b * self.scale

    def image_angle_to_world(self, alpha: np.ndarray | float) -> np.ndarray:
        """World angle (CCW, rad) of an image-plane angle measured CCW in "x right, y up" axes."""
        return np.asarray(alpha, dtype=float) + self.psi

    def to_dict(self) -> dict[str, float]:
        return {
            "scale_px_per_m": self.scale,
            "origin_px": [self.u0, self.v0],
            "rotation_deg": math.degrees(self.psi),
        }
