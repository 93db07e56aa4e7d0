"""Read a video file or a folder of frames as grayscale images, and write them.

A *frame folder* holds one image per frame (png, jpg, jpeg, bmp, tif, tiff),
taken in natural order of the file names (``frame2.png`` before
``frame10.png``).  A video file is anything OpenCV's FFMPEG backend reads.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pitchbot.params import ParameterError

__all__ = ["FRAME_EXTENSIONS", "VideoSource", "open_video", "VideoOut", "open_writer"]

FRAME_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
# extension -> fourcc that this OpenCV build writes and reads back
WRITE_FOURCC = {".avi": "MJPG", ".mp4": "mp4v", ".mkv": "MJPG"}


def _cv2():
    import cv2

    return cv2


def _natural_key(path: Path) -> list:
    return [int(tok) if tok.isdigit() else tok.lower() for tok in re.split(r"(\d+)", path.name)]


@dataclass
class VideoSource:
    """A readable sequence of frames.

    Attributes
    ----------
    path : str
    kind : {"video", "folder"}
    n_frames : int
        Frame count (for a video, OpenCV's estimate until the frames are read).
    width, height : int, px
    metadata_fps : float or None
        Frame rate stored in the video file (None for frame folders or when absent).
    """

    path: str
    kind: str
    n_frames: int
    width: int
    height: int
    metadata_fps: float | None
    _files: list[Path] | None = None

    def frames(self) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, gray)`` with ``gray`` a (height, width) uint8 image."""
        cv2 = _cv2()
        if self.kind == "folder":
            for k, f in enumerate(self._files or []):
                img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
                if img is None:
                    raise ParameterError(
                        f"cannot read frame {f.name!r} in {self.path!r}; allowed: image files "
                        f"({', '.join(FRAME_EXTENSIONS)})"
                    )
                if img.shape != (self.height, self.width):
                    raise ParameterError(
                        f"frame {f.name!r} is {img.shape[1]}x{img.shape[0]} px but the first frame is "
                        f"{self.width}x{self.height}; allowed: frames of one size"
                    )
                yield k, img
            return
        cap = cv2.VideoCapture(self.path)
        try:
            k = 0
            while True:
                ok, img = cap.read()
                if not ok:
                    break
                if img.ndim == 3:
                    img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
                yield k, img
                k += 1
        finally:
            cap.release()


def open_video(path: str | Path) -> VideoSource:
    """Open a video file or a frame folder for reading.

    Raises
    ------
    ParameterError
        Missing path, an empty folder, or a file OpenCV cannot decode.
    """
    cv2 = _cv2()
    p = Path(path)
    if not p.exists():
        raise ParameterError(
            f"video {str(path)!r} does not exist; allowed: a video file or a folder of frames"
        )
    if p.is_dir():
        files = sorted((f for f in p.iterdir() if f.suffix.lower() in FRAME_EXTENSIONS), key=_natural_key)
        if not files:
            raise ParameterError(
                f"folder {str(path)!r} holds no frames; allowed: image files ({', '.join(FRAME_EXTENSIONS)})"
            )
        first = cv2.imread(str(files[0]), cv2.IMREAD_GRAYSCALE)
        if first is None:
            raise ParameterError(
                f"cannot read frame {files[0].name!r} in {str(path)!r}; allowed: image files"
            )
        return VideoSource(str(p), "folder", len(files), first.shape[1], first.shape[0], None, files)
    cap = cv2.VideoCapture(str(p))
    try:
        ok, img = cap.read() if cap.isOpened() else (False, None)
        if not ok or img is None:
            raise ParameterError(
                f"cannot read video {str(path)!r}: not a video OpenCV can decode; allowed: a "
                "video file (e.g. .avi, .mp4) or a folder of frames"
            )
        fps = cap.get(cv2.CAP_PROP_FPS)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()
    meta = float(fps) if fps and math.isfinite(fps) and fps > 0 else None
    return VideoSource(str(p), "video", max(n, 1), img.shape[1], img.shape[0], meta)


class VideoOut:
    """Frame sink: a video file via ``cv2.VideoWriter`` or a folder of PNG frames."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        cv2 = _cv2()
        self.path = path
        self.size = size
        self.count = 0
        self.writer = None
        ext = path.suffix.lower()
        if ext in WRITE_FOURCC:
            self.kind = "video"
            self.writer = cv2.VideoWriter(
                str(path), cv2.VideoWriter_fourcc(*WRITE_FOURCC[ext]), fps, size, True
            )
            if not self.writer.isOpened():
                raise ParameterError(
                    f"cannot write video {str(path)!r} with codec {WRITE_FOURCC[ext]}; allowed: "
                    "a frame folder (a path without a video extension)"
                )
        else:
            self.kind = "folder"
            path.mkdir(parents=True, exist_ok=True)

    def write(self, gray: np.ndarray) -> None:
        cv2 = _cv2()
        if self.writer is not None:
            self.writer.write(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
        else:
            cv2.imwrite(str(self.path / f"frame{self.count:05d}.png"), gray)
        self.count += 1

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()
            self.writer = None


def open_writer(path: str | Path, fps: float, size: tuple[int, int]) -> VideoOut:
    """A :class:`VideoOut` for ``path``: ``.avi``/``.mkv`` (MJPG), ``.mp4`` (mp4v), else a PNG folder.

    Parameters
    ----------
    path : str or Path
    fps : float, frames/s
    size : (width, height), px
    """
    p = Path(path)
    if p.suffix.lower() not in WRITE_FOURCC and p.suffix and p.suffix.lower() in FRAME_EXTENSIONS:
        raise ParameterError(
            f"--out {str(path)!r} looks like one image; allowed: a .avi, .mp4 or .mkv video, or "
            "a folder path for PNG frames"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(
            f"--out {str(path)!r}: folder {str(parent)!r} does not exist; allowed: a path in an "
            "existing folder"
        )
    return VideoOut(p, fps, size)
