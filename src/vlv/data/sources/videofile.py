"""Writing video files: an atomic mp4 writer and a fast synthetic test-pattern video.

`Mp4Writer` writes through OpenCV (`mp4v` fourcc by default) to a hidden temporary name in the
target folder and renames it into place on `close()`, so a crash never leaves a truncated file
under the final name (ingestion ignores hidden files).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np


class Mp4Writer:
    """Context manager writing RGB uint8 frames (H, W, 3) of a fixed size to a video file."""

    def __init__(self, path: str | os.PathLike[str], fps: float, size: tuple[int, int], fourcc: str = "mp4v"):
        self.path = Path(path)
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.size = (int(size[0]), int(size[1]))  # (width, height)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp{self.path.suffix}")
        # cv2's stubs lack the VideoWriter_fourcc alias of VideoWriter.fourcc
        fourcc_code = cv2.VideoWriter_fourcc(*fourcc)  # type: ignore[attr-defined]
        self._vw = cv2.VideoWriter(str(self.tmp), fourcc_code, float(fps), self.size)
        if not self._vw.isOpened():
            raise ValueError(f"OpenCV cannot write {fourcc!r} video to {self.tmp}")
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        if rgb.shape != (self.size[1], self.size[0], 3) or rgb.dtype != np.uint8:
            raise ValueError(
                f"frame {rgb.shape} {rgb.dtype}, expected ({self.size[1]}, {self.size[0]}, 3) uint8"
            )
        self._vw.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file and move it to its final name."""
        self._vw.release()
        with open(self.tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        self._vw.release()
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def pattern_frames(seconds: float, fps: float, width: int, height: int, seed: int = 0):
    """Yield RGB frames of a textured pattern panning steadily (cheap: slices of one big texture)."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * fps))
    b = max(height // 15, 4)  # texture block size in pixels (about 15 blocks per frame height)
    small = rng.integers(0, 256, size=(height // b + 2, (width + n * 2) // b + 2, 3), dtype=np.uint8)
    tex = cv2.resize(small, (small.shape[1] * b, small.shape[0] * b), interpolation=cv2.INTER_LINEAR)
    for t in range(n):
        x0 = 2 * t
        yield np.ascontiguousarray(tex[:height, x0 : x0 + width])


def write_pattern_video(
    path: str | os.PathLike[str],
    seconds: float,
    fps: float = 30.0,
    size: tuple[int, int] = (854, 480),
    seed: int = 0,
    fourcc: str = "mp4v",
) -> Path:
    """Write a synthetic panning-texture video of `seconds` at `fps` and `size` (width, height)."""
    with Mp4Writer(path, fps, size, fourcc) as w:
        for f in pattern_frames(seconds, fps, size[0], size[1], seed):
            w.write(f)
    return Path(path)
