"""A house as a pybullet world, and first-person RGB-D-segmentation rendering.

Each `Scene` owns its own `p.DIRECT` client (every pybullet call passes `physicsClientId`), so
several scenes live side by side in one process. Every box of the house (walls, floors, a ceiling,
object parts) is one visual-only multibody; a lookup table maps pybullet body ids to segmentation
ids (`vlv.sim.classes.seg_id`; 0 = structure and background).

Rendering always passes `shadow=0` and the renderer explicitly, because pybullet reuses the
previous call's values for omitted arguments.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import tempfile
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np
import pybullet as p

from vlv.fileio import atomic_write
from vlv.sim.classes import CAMERA_HEIGHT, HFOV_DEG, SEG_BACKGROUND, seg_id
from vlv.sim.egl import egl_available, egl_plugin_path
from vlv.sim.house import Box, House
from vlv.sim.materials import make_texture

NEAR = 0.05              # metres, near clipping plane
FAR = 30.0               # metres, far clipping plane (also the depth of "no hit" pixels)
TEXTURE_SIZE = 64        # pixels per side of procedural textures
RENDERERS = ("tiny", "egl")
_LIGHT = {"lightDirection": [0.35, 0.55, 1.0], "lightColor": [1.0, 1.0, 1.0], "lightDistance": 10.0,
          "lightAmbientCoeff": 0.65, "lightDiffuseCoeff": 0.4, "lightSpecularCoeff": 0.05}


class Frame(NamedTuple):
    """One camera image: rgb uint8 (S, S, 3), depth float32 (S, S) metres along the optical axis,
    seg int16 (S, S) segmentation ids."""

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray


def texture_cache_dir() -> Path:
    """Where texture PNGs are cached: $VLV_TEXTURE_CACHE, else the user's own cache folder
    ($XDG_CACHE_HOME/vlv/textures or ~/.cache/vlv/textures), not a folder in /tmp that another user
    could have created first and filled; without a home, <tmp>/vlv-textures-<uid>, private to the user."""
    if os.environ.get("VLV_TEXTURE_CACHE"):
        return Path(os.environ["VLV_TEXTURE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or (Path.home() / ".cache" if "HOME" in os.environ else None)
    if base:
        return Path(base) / "vlv" / "textures"
    return Path(tempfile.gettempdir()) / f"vlv-textures-{os.getuid()}"


def _private_dir(path: Path) -> Path:
    """`path` created with mode 0700; refuses one that someone else owns (their PNGs would be loaded)."""
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    if path.stat().st_uid != os.getuid():
        raise PermissionError(f"texture cache {path} belongs to another user; set VLV_TEXTURE_CACHE")
    return path


def _texture_png(name: str, rgba: tuple[float, ...], seed: int, size: int = TEXTURE_SIZE) -> Path:
    """Path of a cached PNG for `make_texture(name, rgba, seed, size)`."""
    key = hashlib.sha1(repr((name, tuple(round(float(v), 4) for v in rgba), seed, size)).encode()).hexdigest()
    path = _private_dir(texture_cache_dir()) / f"{name}_{key[:16]}.png"
    if not path.exists():
        img = np.asarray(make_texture(name, rgba, seed, size), dtype=np.uint8)
        ok, png = cv2.imencode(".png", cv2.cvtColor(img[..., :3], cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError(f"could not encode texture {name} as PNG")
        atomic_write(path, lambda f: f.write(png.tobytes()))  # a unique mkstemp name, then rename
    return path


def camera_vectors(x: float, y: float, yaw: float, height: float, pitch: float,
                   roll: float) -> tuple[list[float], list[float], list[float]]:
    """(eye, target, up) for a camera at (x, y, height) looking along yaw, tilted up by `pitch`
    (radians) and rotated about its viewing axis by `roll` (radians, positive = image rotates clockwise)."""
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    f = (cp * cy, cp * sy, sp)
    u0: tuple[float, ...] = (-sp * cy, -sp * sy, cp)
    if roll:
        left = (f[1] * u0[2] - f[2] * u0[1], f[2] * u0[0] - f[0] * u0[2], f[0] * u0[1] - f[1] * u0[0])
        cr, sr = math.cos(roll), math.sin(roll)
        u0 = tuple(a * cr + b * sr for a, b in zip(u0, left, strict=True))
    return [x, y, height], [x + f[0], y + f[1], height + f[2]], list(u0)


def linearize_depth(zbuf: np.ndarray, near: float = NEAR, far: float = FAR) -> np.ndarray:
    """Metric depth (float32, metres along the optical axis) from an OpenGL z-buffer in [0, 1]."""
    z = np.array(zbuf, dtype=np.float32)            # a copy, transformed in place
    z *= -(far - near)
    z += far
    np.divide(np.float32(far * near), z, out=z)
    return z


class Scene:
    """The pybullet world of one house, rendering square first-person frames.

    `Scene(house, img_size, renderer="tiny")`: renderer "tiny" is pybullet's TinyRenderer (CPU);
    "egl" loads pybullet's EGL plugin after probing it in a subprocess (RuntimeError if it cannot
    load). `ceiling=True` adds a ceiling slab over every room when the house has none.
    """

    def __init__(self, house: House, img_size: int, renderer: str = "tiny", ceiling: bool = True) -> None:
        if renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {renderer!r}; expected one of {RENDERERS}")
        if not isinstance(img_size, (int, np.integer)) or img_size <= 0:
            raise ValueError(f"img_size must be a positive integer, got {img_size!r}")
        self.house = house
        self.img_size = int(img_size)
        self.renderer = renderer
        self._proj: dict[tuple[int, float, int], list[float]] = {}
        self._textures: dict[tuple, int] = {}
        self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise RuntimeError("pybullet could not open a DIRECT client")
        try:
            if renderer == "egl":
                self._load_egl()
                self._renderer_flag = p.ER_BULLET_HARDWARE_OPENGL
            else:
                self._renderer_flag = p.ER_TINY_RENDERER
            self._build(ceiling)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ building
    def _load_egl(self) -> None:
        path = egl_plugin_path()
        if path is None or not egl_available():
            raise RuntimeError("renderer='egl' requested but pybullet's EGL plugin cannot load here "
                               "(probed in a subprocess); use renderer='tiny'")
        if p.loadPlugin(path, "_eglRendererPlugin", physicsClientId=self.client) < 0:
            raise RuntimeError(f"pybullet failed to load the EGL plugin {path}")

    def _texture(self, name: str, rgba: tuple[float, ...]) -> int | None:
        key = (name, tuple(rgba))
        if key not in self._textures:
            png = _texture_png(name, rgba, self.house.seed)
            self._textures[key] = -1 if png is None else p.loadTexture(str(png), physicsClientId=self.client)
        tex = self._textures[key]
        return None if tex < 0 else tex

    def _add_box(self, box: Box, seg: int) -> int:
        cid = self.client
        if box.shape == "cylinder":
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=box.half_extents[0],
                                      length=2 * box.half_extents[2], rgbaColor=box.rgba, physicsClientId=cid)
        elif box.shape == "box":
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=box.half_extents, rgbaColor=box.rgba,
                                      physicsClientId=cid)
        else:
            raise ValueError(f"unknown box shape {box.shape!r}; expected 'box' or 'cylinder'")
        orn = p.getQuaternionFromEuler([0.0, 0.0, box.yaw])
        body = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis, basePosition=box.center,
                                 baseOrientation=orn, physicsClientId=cid)
        if box.texture is not None:
            tex = self._texture(box.texture, box.rgba)
            if tex is not None:
                p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1],
                                    physicsClientId=cid)
        self._seg[body] = seg
        return body

    def _build(self, ceiling: bool) -> None:
        self._seg: dict[int, int] = {}
        h = self.house
        for box in h.walls:
            self._add_box(box, SEG_BACKGROUND)
        for box in h.floors:
            self._add_box(box, SEG_BACKGROUND)
        has_ceiling = any(b.center[2] - b.half_extents[2] > 1.0 for b in h.floors)
        if ceiling and not has_ceiling:
            t = 0.05
            for room in h.rooms:
                x0, y0, x1, y1 = room.rect
                self._add_box(Box(((x0 + x1) / 2, (y0 + y1) / 2, h.wall_height + t),
                                  ((x1 - x0) / 2 + 0.2, (y1 - y0) / 2 + 0.2, t), (0.93, 0.93, 0.9, 1.0)),
                              SEG_BACKGROUND)
        for obj in h.objects:
            sid = seg_id(obj.category)
            for part in obj.parts:
                self._add_box(part, sid)
        for box in h.fixtures:
            self._add_box(box, SEG_BACKGROUND)
        n = max(self._seg) + 2 if self._seg else 1
        self._lut = np.zeros(n + 1, dtype=np.int16)   # index = pybullet id + 1 (background -1 -> 0)
        for body, sid in self._seg.items():
            self._lut[body + 1] = sid
        self.num_bodies = len(self._seg)

    # ------------------------------------------------------------------ rendering
    def projection(self, size: int, hfov: float, rows: int | None = None) -> list[float]:
        """The (cached) projection matrix for images `size` wide and `rows` high (default: square) with
        horizontal FOV `hfov` degrees. pybullet's fov is the vertical one: a wide image's is narrower,
        so its rows are the middle `rows` rows of the square image."""
        r = size if rows is None else rows
        key = (size, float(hfov), r)
        if key not in self._proj:
            half = math.tan(math.radians(hfov) / 2.0) * r / size
            vfov = hfov if r == size else math.degrees(2.0 * math.atan(half))
            self._proj[key] = list(p.computeProjectionMatrixFOV(fov=vfov, aspect=size / r, nearVal=NEAR,
                                                                farVal=FAR, physicsClientId=self.client))
        return self._proj[key]

    def render(self, x: float, y: float, yaw: float, *, height: float = CAMERA_HEIGHT, pitch: float = 0.0,
               roll: float = 0.0, hfov: float = HFOV_DEG, size: int | None = None,
               rows: int | None = None) -> Frame:
        """Render the view from (x, y, height) along yaw (radians); pitch/roll in radians, hfov in degrees.

        The image is `size` pixels square, or `rows` high (<= size) and `size` wide: the middle rows of
        the square view, rendered without the rest (what a wide video frame needs)."""
        if self.client < 0:
            raise RuntimeError("render() on a closed Scene")
        s = self.img_size if size is None else size
        if not isinstance(s, (int, np.integer)) or s <= 0:
            raise ValueError(f"size must be a positive integer, got {size!r}")
        r = s if rows is None else rows
        if not isinstance(r, (int, np.integer)) or not 0 < r <= s:
            raise ValueError(f"rows must be a positive integer <= size ({s}), got {rows!r}")
        if not 0 < hfov < 180:
            raise ValueError(f"hfov must be in (0, 180) degrees, got {hfov}")
        eye, target, up = camera_vectors(x, y, yaw, height, pitch, roll)
        view = p.computeViewMatrix(eye, target, up, physicsClientId=self.client)
        _, _, rgba, zbuf, seg = p.getCameraImage(
            s, r, view, self.projection(int(s), hfov, None if r == s else int(r)), shadow=0,
            renderer=self._renderer_flag, physicsClientId=self.client, **_LIGHT)
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(r, s, 4)[..., :3])
        depth = linearize_depth(np.asarray(zbuf, dtype=np.float32).reshape(r, s))
        raw = np.asarray(seg, dtype=np.int32).reshape(r, s) + 1   # body id + 1 (background -1 -> 0)
        return Frame(rgb, depth, np.take(self._lut, raw, mode="clip"))

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if getattr(self, "client", -1) >= 0:
            with contextlib.suppress(p.error):
                p.disconnect(physicsClientId=self.client)
            self.client = -1

    def __del__(self) -> None:
        with contextlib.suppress(Exception):   # pybullet may already be torn down at interpreter exit
            self.close()

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
