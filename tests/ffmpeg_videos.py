"""Real codec test files written with the ffmpeg binary that imageio-ffmpeg bundles (H.264 with
B-frames and an AAC track, VP9), at small resolution so that decoding them takes seconds."""

from __future__ import annotations

import subprocess
from pathlib import Path

import imageio_ffmpeg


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
