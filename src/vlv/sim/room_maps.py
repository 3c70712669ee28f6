"""Per-pixel maps of what a view sees, from the simulator: the room type of each pixel's surface.

The ceiling measurements (`vlv.studies.ceiling`) ask whether a camera that knew which room every pixel
looks into could tell the way to a target. `room_type_map` answers that per pixel: it back-projects
the depth image with the camera's intrinsics (square images, HFOV_DEG both ways, the camera at
CAMERA_HEIGHT looking level along the pose's yaw, as `vlv.sim.scene.camera_vectors` with pitch 0),
steps each point `step_back` metres back along its ray so that a point on a wall's face lands in
the room it is seen from rather than inside the wall, and labels it with the kind of the room whose
interior rectangle holds it. Points in no rectangle (door openings, grazing wall hits) take the
nearest room within `tolerance` metres; anything further, and rays that hit nothing, are NONE.

Pixel convention (pybullet's): row 0 is the top of the image, column 0 its left; the image's left
is the camera's left, i.e. counter-clockwise of the yaw. TinyRenderer's rays pass through pixel
corners rather than centres (`pixel_rays`); the tests check the back-projection against the
fixture's known floor and walls.
"""

from __future__ import annotations

import math

import numpy as np

from vlv.sim.classes import CAMERA_HEIGHT, HFOV_DEG, ROOM_TYPES
from vlv.sim.house import House
from vlv.sim.scene import FAR

NONE = len(ROOM_TYPES)            # the label of pixels that see no room (and its channel index)
NUM_ROOM_LABELS = NONE + 1


def pixel_rays(size: int, hfov: float = HFOV_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel (right, up) offsets (size, size) of the ray direction forward + right*r + up*u,
    scaled so that depth along the optical axis multiplies them directly."""
    t = math.tan(math.radians(hfov) / 2.0)   # square images: the same half-extent both ways
    k = np.arange(size, dtype=np.float64)
    # TinyRenderer samples pixel corners, not centres: column j looks along ndc 2j/S - 1 and row i
    # along 1 - 2(i+1)/S (measured: floor pixels then back-project to z = 0, wall pixels onto the wall)
    right = np.broadcast_to((2.0 * k / size - 1.0)[None, :] * t, (size, size))
    up = np.broadcast_to((1.0 - 2.0 * (k + 1.0) / size)[:, None] * t, (size, size))
    return right, up


def back_project(depth: np.ndarray, x: float, y: float, yaw: float, height: float = CAMERA_HEIGHT,
                 hfov: float = HFOV_DEG) -> np.ndarray:
    """World points (S, S, 3) of a level camera's depth image (S, S), depth along the optical axis."""
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2 or depth.shape[0] != depth.shape[1]:
        raise ValueError(f"depth must be a square (S, S) image, got shape {depth.shape}")
    r, u = pixel_rays(depth.shape[0], hfov)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # forward (cy, sy, 0), right (sy, -cy, 0), up (0, 0, 1)
    px = x + depth * (cy + r * sy)
    py = y + depth * (sy - r * cy)
    pz = height + depth * u
    return np.stack([px, py, pz], axis=-1)


def room_rects(house: House) -> np.ndarray:
    """(R, 4) float array of the rooms' interior rectangles (x0, y0, x1, y1)."""
    return np.asarray([r.rect for r in house.rooms], dtype=np.float64).reshape(-1, 4)


def room_of_points(house: House, xy: np.ndarray, tolerance: float = 0.3) -> np.ndarray:
    """Room index (N,) of each point (N, 2): the room whose rectangle holds it, else the nearest
    room within `tolerance` metres, else -1."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    rects = room_rects(house)
    dx = np.maximum.reduce([rects[None, :, 0] - xy[:, :1], np.zeros((len(xy), len(rects))),
                            xy[:, :1] - rects[None, :, 2]])
    dy = np.maximum.reduce([rects[None, :, 1] - xy[:, 1:], np.zeros((len(xy), len(rects))),
                            xy[:, 1:] - rects[None, :, 3]])
    dist = np.hypot(dx, dy)                                      # (N, R): 0 inside the rectangle
    best = np.argmin(dist, axis=1)
    return np.where(dist[np.arange(len(xy)), best] <= tolerance, best, -1)


def room_type_map(house: House, depth: np.ndarray, x: float, y: float, yaw: float,
                  step_back: float = 0.05, tolerance: float = 0.3) -> np.ndarray:
    """int8 (S, S): ROOM_TYPES index of the room each pixel's surface belongs to, NONE for none."""
    pts = back_project(depth, x, y, yaw)
    r, u = pixel_rays(depth.shape[0])
    cy, sy = math.cos(yaw), math.sin(yaw)
    ray = np.stack([cy + r * sy, sy - r * cy, u], axis=-1)
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    pts = pts - step_back * ray                                  # back toward the camera
    rooms = room_of_points(house, pts[..., :2].reshape(-1, 2), tolerance).reshape(depth.shape)
    kinds = np.asarray([ROOM_TYPES.index(room.kind) for room in house.rooms] + [NONE], dtype=np.int8)
    labels = kinds[rooms]                                        # -1 indexes the trailing NONE
    labels[np.asarray(depth) >= 0.999 * FAR] = NONE              # the ray hit nothing
    return labels


def room_of_pose(house: House, x: float, y: float, tolerance: float = 0.3) -> int:
    """Index of the room the point (x, y) stands in (nearest within `tolerance`), -1 if none."""
    return int(room_of_points(house, np.array([[x, y]]), tolerance)[0])
