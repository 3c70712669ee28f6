"""Real codec test files written with the ffmpeg binary that imageio-ffmpeg bundles (H.264 with
B-frames and an AAC track, VP9, variable-frame-rate H.264 from frames made here), at small resolution
so that decoding them takes seconds."""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from pathlib import Path

import imageio_ffmpeg
import numpy as np


def ffmpeg(*args: str) -> None:
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-y", *args],
                   check=True, timeout=120)


def h264_with_bframes_and_audio(path: Path, seconds: float, size: str = "160x120") -> Path:
    ffmpeg("-f", "lavfi", "-i", f"testsrc2=size={size}:rate=30", "-f", "lavfi", "-i",
           "sine=frequency=440:sample_rate=22050", "-t", str(seconds), "-c:v", "libx264", "-preset",
           "veryfast", "-bf", "3", "-g", "250", "-pix_fmt", "yuv420p", "-c:a", "aac", "-b:a", "32k",
           "-shortest", str(path))
    return path


def vp9(path: Path, seconds: float, size: str = "160x120") -> Path:
    ffmpeg("-f", "lavfi", "-i", f"testsrc2=size={size}:rate=30", "-t", str(seconds), "-c:v", "libvpx-vp9",
           "-deadline", "realtime", "-cpu-used", "8", "-b:v", "150k", str(path))
    return path


def acceptance_folder(d: Path, h264_s: float = 180, vp9_s: float = 60) -> Path:
    """The issue's folder: H.264 (B-frames, audio), VP9, a truncated copy, an empty file, a text file
    named .mp4."""
    d.mkdir(parents=True, exist_ok=True)
    h = h264_with_bframes_and_audio(d / "tour_h264.mp4", h264_s)
    vp9(d / "tour_vp9.webm", vp9_s)
    data = h.read_bytes()
    (d / "tour_h264_truncated.mp4").write_bytes(data[: len(data) // 3])
    (d / "empty.mp4").write_bytes(b"")
    (d / "notes.mp4").write_text("a text file with a video's name\n" * 40)
    return d


def encode_frames(path: Path, frames: Sequence[np.ndarray], setpts: str | None = None, fps: int = 30) -> Path:
    """H.264 (B-frames) of RGB `frames` (each (H, W, 3) uint8), frame N shown at N / fps or, with
    `setpts`, at the time (in seconds) that expression of N gives; the timestamps are kept as they
    are (`-fps_mode passthrough`, a 1/90000 time base), so the file is variable-frame-rate when the
    expression is."""
    h, w = frames[0].shape[:2]
    pts = f"settb=1/90000,setpts='({setpts})/TB'" if setpts else "null"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-y",
                    "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", str(fps), "-i", "-",
                    "-vf", pts, "-fps_mode", "passthrough", "-enc_time_base:v", "1/90000",
                    "-c:v", "libx264", "-preset", "veryfast", "-crf", "18", "-bf", "3", "-pix_fmt", "yuv420p",
                    str(path)], input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames),
                   check=True, timeout=120)
    return path
