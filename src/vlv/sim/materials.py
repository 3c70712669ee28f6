"""Room materials and procedural textures.

Floors and walls draw from colour *families* (light wood, stone tiles, carpet, warm paint, ...)
with room-type priors that overlap: bathrooms favour light tiles but kitchens and hallways use
them too, bedrooms favour carpet but offices and living rooms use it too. Each family gives a hue,
saturation and value range, so the cue a room's look gives is statistical, never a fixed colour.

`make_texture(name, rgba, seed, size)` turns a texture name into a numpy image (no files, no
pybullet); `vlv.sim.scene` caches it as a PNG and stretches it over the box face.
"""

from __future__ import annotations

import colorsys
from collections.abc import Sequence

import numpy as np

from vlv.sim.house import RGBA

TEXTURES: tuple[str, ...] = ("plain", "plaster", "wood", "tiles", "carpet", "marble", "wallpaper")

# family: (texture, hue range, saturation range, value range); hue in [0, 1).
Family = tuple[str, tuple[float, float], tuple[float, float], tuple[float, float]]
FLOOR_FAMILIES: dict[str, Family] = {
    "light_wood": ("wood", (0.07, 0.11), (0.25, 0.45), (0.68, 0.88)),
    "mid_wood": ("wood", (0.05, 0.09), (0.40, 0.62), (0.45, 0.66)),
    "dark_wood": ("wood", (0.03, 0.08), (0.45, 0.65), (0.25, 0.42)),
    "light_tiles": ("tiles", (0.0, 1.0), (0.02, 0.15), (0.76, 0.95)),
    "stone_tiles": ("tiles", (0.05, 0.13), (0.08, 0.35), (0.45, 0.72)),
    "terracotta": ("tiles", (0.02, 0.06), (0.45, 0.65), (0.48, 0.70)),
    "carpet": ("carpet", (0.0, 1.0), (0.10, 0.40), (0.40, 0.78)),
    "concrete": ("plain", (0.0, 1.0), (0.0, 0.06), (0.50, 0.72)),
    "marble": ("marble", (0.0, 1.0), (0.0, 0.08), (0.80, 0.95)),
}
WALL_FAMILIES: dict[str, Family] = {
    "white_paint": ("plaster", (0.0, 1.0), (0.0, 0.04), (0.86, 0.97)),
    "warm_paint": ("plaster", (0.07, 0.15), (0.08, 0.26), (0.78, 0.94)),
    "cool_paint": ("plaster", (0.40, 0.68), (0.06, 0.20), (0.74, 0.92)),
    "accent_paint": ("plain", (0.0, 1.0), (0.20, 0.42), (0.52, 0.80)),
    "wall_tiles": ("tiles", (0.0, 1.0), (0.02, 0.18), (0.78, 0.96)),
    "wallpaper": ("wallpaper", (0.0, 1.0), (0.08, 0.30), (0.68, 0.90)),
}
FLOOR_PRIORS: dict[str, dict[str, float]] = {
    "bathroom": {"light_tiles": 0.45, "stone_tiles": 0.2, "marble": 0.2, "terracotta": 0.05, "concrete": 0.1},
    "kitchen": {"light_tiles": 0.25, "stone_tiles": 0.2, "terracotta": 0.1, "light_wood": 0.15,
                "mid_wood": 0.15, "concrete": 0.1, "marble": 0.05},
    "bedroom": {"carpet": 0.4, "light_wood": 0.25, "mid_wood": 0.2, "dark_wood": 0.15},
    "living_room": {"light_wood": 0.3, "mid_wood": 0.3, "dark_wood": 0.15, "carpet": 0.1,
                    "stone_tiles": 0.1, "concrete": 0.05},
    "dining_room": {"light_wood": 0.3, "mid_wood": 0.3, "dark_wood": 0.2, "stone_tiles": 0.1,
                    "light_tiles": 0.1},
    "hallway": {"light_wood": 0.25, "mid_wood": 0.2, "stone_tiles": 0.25, "light_tiles": 0.15,
                "carpet": 0.15},
    "entrance": {"stone_tiles": 0.3, "terracotta": 0.15, "light_tiles": 0.2, "mid_wood": 0.2,
                 "concrete": 0.15},
    "office": {"carpet": 0.4, "light_wood": 0.25, "mid_wood": 0.2, "dark_wood": 0.15},
}
WALL_PRIORS: dict[str, dict[str, float]] = {
    "bathroom": {"wall_tiles": 0.55, "white_paint": 0.2, "cool_paint": 0.2, "warm_paint": 0.05},
    "kitchen": {"wall_tiles": 0.3, "white_paint": 0.35, "warm_paint": 0.2, "cool_paint": 0.15},
    "bedroom": {"white_paint": 0.25, "warm_paint": 0.25, "cool_paint": 0.2, "accent_paint": 0.15,
                "wallpaper": 0.15},
    "living_room": {"white_paint": 0.35, "warm_paint": 0.3, "cool_paint": 0.1, "accent_paint": 0.15,
                    "wallpaper": 0.1},
    "dining_room": {"white_paint": 0.3, "warm_paint": 0.3, "accent_paint": 0.2, "wallpaper": 0.2},
    "hallway": {"white_paint": 0.45, "warm_paint": 0.35, "cool_paint": 0.2},
    "entrance": {"white_paint": 0.45, "warm_paint": 0.35, "cool_paint": 0.2},
    "office": {"white_paint": 0.3, "cool_paint": 0.3, "warm_paint": 0.2, "accent_paint": 0.2},
}
PUBLIC_ROOMS = ("living_room", "dining_room", "hallway", "entrance")

# Object materials: (hue range, saturation range, value range) per material name.
OBJECT_MATERIALS: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "wood": ((0.04, 0.11), (0.30, 0.65), (0.28, 0.85)),
    "paint": ((0.0, 1.0), (0.0, 0.35), (0.35, 0.95)),
    "fabric": ((0.0, 1.0), (0.10, 0.60), (0.25, 0.80)),
    "linen": ((0.0, 1.0), (0.0, 0.25), (0.75, 0.98)),
    "white": ((0.0, 1.0), (0.0, 0.05), (0.85, 0.98)),
    "metal": ((0.0, 1.0), (0.0, 0.08), (0.45, 0.85)),
    "dark": ((0.0, 1.0), (0.0, 0.20), (0.05, 0.25)),
    "leaf": ((0.22, 0.40), (0.40, 0.80), (0.25, 0.60)),
    "glass": ((0.50, 0.60), (0.08, 0.25), (0.75, 0.92)),
    "bright": ((0.0, 1.0), (0.45, 0.85), (0.45, 0.90)),
}


def hsv_rgba(h: float, s: float, v: float, alpha: float = 1.0) -> RGBA:
    """An RGBA tuple (rounded to 4 decimals) from hue, saturation, value in [0, 1]."""
    r, g, b = colorsys.hsv_to_rgb(h % 1.0, min(max(s, 0.0), 1.0), min(max(v, 0.0), 1.0))
    return (round(r, 4), round(g, 4), round(b, 4), alpha)


def _sample_range(rng: np.random.Generator, hr: tuple[float, float], sr: tuple[float, float],
                  vr: tuple[float, float]) -> RGBA:
    return hsv_rgba(rng.uniform(*hr), rng.uniform(*sr), rng.uniform(*vr))


def _choose(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = list(weights)
    p = np.array([weights[n] for n in names], dtype=float)
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def object_colour(rng: np.random.Generator, material: str) -> RGBA:
    """A colour for an object part made of `material` (a key of OBJECT_MATERIALS), varied per call.

    "ceramic" (toilets, sinks, bathtubs) is mostly white but sometimes tinted, grey or black.
    """
    if material == "ceramic":
        u = rng.uniform()
        if u < 0.7:
            return _sample_range(rng, (0.0, 1.0), (0.0, 0.06), (0.86, 0.98))
        if u < 0.9:
            return _sample_range(rng, (0.05, 0.6), (0.05, 0.18), (0.65, 0.85))
        return _sample_range(rng, (0.0, 1.0), (0.0, 0.1), (0.1, 0.3))
    if material not in OBJECT_MATERIALS:
        raise ValueError(f"unknown object material {material!r}; expected one of "
                         f"{(*OBJECT_MATERIALS, 'ceramic')}")
    return _sample_range(rng, *OBJECT_MATERIALS[material])


def sample_room_materials(rng: np.random.Generator, kinds: Sequence[str]
                          ) -> list[tuple[str, RGBA, str, str, RGBA, str]]:
    """Per room: (floor family, floor rgba, floor texture, wall family, wall rgba, wall texture).

    Public rooms share one floor with probability 0.5 (an open ground floor), otherwise each room
    draws its own family from its room-type prior, with the colour sampled inside the family.
    """
    for k in kinds:
        if k not in FLOOR_PRIORS:
            raise ValueError(f"unknown room type {k!r}; expected one of {tuple(FLOOR_PRIORS)}")
    shared_floor = None
    if rng.uniform() < 0.5:
        fam = _choose(rng, FLOOR_PRIORS["living_room"])
        shared_floor = (fam, _sample_range(rng, *FLOOR_FAMILIES[fam][1:]))
    out = []
    for k in kinds:
        if shared_floor is not None and k in PUBLIC_ROOMS:
            ffam, frgba = shared_floor
        else:
            ffam = _choose(rng, FLOOR_PRIORS[k])
            frgba = _sample_range(rng, *FLOOR_FAMILIES[ffam][1:])
        wfam = _choose(rng, WALL_PRIORS[k])
        wrgba = _sample_range(rng, *WALL_FAMILIES[wfam][1:])
        out.append((ffam, frgba, FLOOR_FAMILIES[ffam][0], wfam, wrgba, WALL_FAMILIES[wfam][0]))
    return out


def uniform_finish(rng: np.random.Generator, kinds: Sequence[str]
                   ) -> list[tuple[str, RGBA, str, str, RGBA, str]]:
    """One floor and one wall finish for every room (a house done up throughout in one style).

    Both are drawn from the living-room priors, so a view of a wall or a floor alone no longer says
    which room it is in: only the furniture does.
    """
    ffam = _choose(rng, FLOOR_PRIORS["living_room"])
    frgba = _sample_range(rng, *FLOOR_FAMILIES[ffam][1:])
    wfam = _choose(rng, WALL_PRIORS["living_room"])
    wrgba = _sample_range(rng, *WALL_FAMILIES[wfam][1:])
    return [(ffam, frgba, FLOOR_FAMILIES[ffam][0], wfam, wrgba, WALL_FAMILIES[wfam][0]) for _ in kinds]


# ---------------------------------------------------------------------------- textures
def _smooth_noise(rng: np.random.Generator, size: int, cells: int) -> np.ndarray:
    """Periodic value noise in [0, 1]: a random `cells` x `cells` lattice, bilinearly upsampled."""
    lattice = rng.uniform(size=(cells, cells))
    t = np.arange(size) * cells / size
    i0 = np.floor(t).astype(int)
    f = t - i0
    i1 = (i0 + 1) % cells
    f = f * f * (3 - 2 * f)
    rows = lattice[i0] * (1 - f)[:, None] + lattice[i1] * f[:, None]
    return rows[:, i0] * (1 - f)[None, :] + rows[:, i1] * f[None, :]


def _blur(a: np.ndarray) -> np.ndarray:
    """A periodic 3 x 3 box blur of a 2D array."""
    out = np.zeros_like(a)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out += np.roll(np.roll(a, dy, 0), dx, 1)
    return out / 9.0


def _shade(name: str, rng: np.random.Generator, s: int) -> np.ndarray:
    """A brightness factor image (s, s) around 1 for texture `name`."""
    yy, xx = np.mgrid[0:s, 0:s]
    if name == "plain":
        return 1.0 + rng.normal(0.0, 0.012, (s, s))
    if name == "plaster":
        return 1.0 + 0.05 * (_smooth_noise(rng, s, 8) - 0.5) + rng.normal(0.0, 0.01, (s, s))
    if name == "carpet":
        return 1.0 + 0.45 * (_blur(rng.uniform(size=(s, s))) - 0.5) + 0.06 * (_smooth_noise(rng, s, 4) - 0.5)
    if name == "wood":
        planks = int(rng.integers(5, 9))
        ph = s / planks
        idx = np.floor(yy / ph).astype(int)
        tone = rng.uniform(0.82, 1.12, planks)[idx]
        grain = 0.05 * np.sin(2 * np.pi * (xx / s * rng.uniform(2, 5) + 3.0 * _smooth_noise(rng, s, 4)
                                           + yy / ph))
        seam = (np.mod(yy, ph) < 1.0) * -0.35
        offs = rng.uniform(0, s, planks)[idx]
        seam = seam - 0.3 * (np.mod(xx + offs, s) < 1.0)
        return tone + grain + seam
    if name == "tiles":
        n = int(rng.choice([4, 6, 8]))
        ts = s / n
        tile = rng.uniform(0.94, 1.06, (n, n))[np.floor(yy / ts).astype(int), np.floor(xx / ts).astype(int)]
        grout = (np.mod(yy, ts) < 1.0) | (np.mod(xx, ts) < 1.0)
        return np.where(grout, rng.choice([0.7, 1.15]), tile) + rng.normal(0.0, 0.01, (s, s))
    if name == "marble":
        turb = _smooth_noise(rng, s, 4) + 0.5 * _smooth_noise(rng, s, 8)
        veins = np.abs(np.sin(2 * np.pi * (xx + yy) / s * 2 + 4.0 * turb))
        return 1.0 - 0.3 * (1.0 - veins) ** 4 + 0.03 * (_smooth_noise(rng, s, 16) - 0.5)
    if name == "wallpaper":
        period = s / int(rng.choice([8, 12, 16]))
        stripes = np.where(np.mod(xx, period) < period / 2, 1.04, 0.96)
        dots = ((np.mod(xx + period / 4, period) - period / 4) ** 2 + (np.mod(yy, period) - period / 2) ** 2
                < (period / 6) ** 2)
        return stripes - 0.06 * dots
    raise ValueError(f"unknown texture {name!r}; expected one of {TEXTURES}")


def make_texture(name: str, rgba: Sequence[float], seed: int, size: int = 64) -> np.ndarray:
    """A (size, size, 3) uint8 image of procedural texture `name` in colour `rgba` (components in [0, 1]).

    The pattern is periodic so that it tiles; the same arguments always give the same image.
    """
    if name not in TEXTURES:
        raise ValueError(f"unknown texture {name!r}; expected one of {TEXTURES}")
    if not isinstance(size, (int, np.integer)) or size < 8:
        raise ValueError(f"texture size must be an integer >= 8, got {size!r}")
    if len(rgba) not in (3, 4) or not all(0.0 <= float(c) <= 1.0 for c in rgba):
        raise ValueError(f"texture rgba must hold 3 or 4 components in [0, 1], got {tuple(rgba)}")
    rng = np.random.default_rng(np.random.SeedSequence([abs(int(seed)), TEXTURES.index(name)]))
    shade = _shade(name, rng, int(size))
    base = np.asarray(rgba[:3], dtype=float) * 255.0
    img = base[None, None, :] * shade[:, :, None]
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
