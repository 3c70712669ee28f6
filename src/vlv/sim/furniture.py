"""Furniture shapes: every category built from several box and cylinder primitives.

Objects are built in a local frame: x runs along the object's width `w`, y along its depth `d`,
the back lies at y = -d/2 (against a wall) and the front faces +y. Every part stays inside the
`w` x `d` rectangle, so the footprint `(cx, cy, w/2, d/2, yaw)` covers all parts. Sizes and
colours vary per instance; classes differ in shape (a bed has a headboard and pillows, a chair
four legs and a back, a toilet a round bowl and a tank), not in a fixed colour.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vlv.sim.classes import CONTEXT_CLASSES, TARGET_CLASSES
from vlv.sim.house import RGBA, Box, SceneObject
from vlv.sim.materials import object_colour

# (shape, cx, cy, z0, z1, hx, hy, rgba) in the local frame; cylinders use hx as the radius.
Part = tuple[str, float, float, float, float, float, float, RGBA]

# Sampled (width range, depth range) per category, metres.
SIZES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "bed": ((0.9, 1.8), (2.0, 2.2)), "chair": ((0.42, 0.52), (0.46, 0.56)),
    "couch": ((1.5, 2.3), (0.8, 0.95)), "dining_table": ((1.1, 1.8), (0.8, 1.0)),
    "toilet": ((0.38, 0.46), (0.62, 0.72)), "sink": ((0.5, 0.9), (0.42, 0.55)),
    "bathtub": ((1.5, 1.75), (0.7, 0.8)), "shower": ((0.8, 1.0), (0.8, 1.0)),
    "nightstand": ((0.4, 0.55), (0.35, 0.45)), "wardrobe": ((0.9, 1.8), (0.55, 0.65)),
    "counter": ((0.8, 2.4), (0.6, 0.62)), "fridge": ((0.6, 0.8), (0.62, 0.75)),
    "stove": ((0.6, 0.76), (0.6, 0.62)), "tv_stand": ((1.0, 1.8), (0.38, 0.5)),
    "rug": ((1.2, 2.6), (0.8, 1.9)), "bookshelf": ((0.6, 1.4), (0.3, 0.4)),
    "plant": ((0.35, 0.6), (0.35, 0.6)), "desk": ((1.0, 1.5), (0.55, 0.75)),
    "coffee_table": ((0.8, 1.3), (0.45, 0.7)), "cabinet": ((0.6, 1.5), (0.36, 0.5)),
}


class _Parts:
    """Collects parts in the local frame."""

    def __init__(self) -> None:
        self.items: list[Part] = []

    def box(self, cx: float, cy: float, z0: float, z1: float, hx: float, hy: float, rgba: RGBA) -> None:
        self.items.append(("box", cx, cy, z0, z1, hx, hy, rgba))

    def span(self, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, rgba: RGBA) -> None:
        """A box from corner ranges rather than centre and half extents."""
        self.box((x0 + x1) / 2, (y0 + y1) / 2, z0, z1, (x1 - x0) / 2, (y1 - y0) / 2, rgba)

    def cyl(self, cx: float, cy: float, z0: float, z1: float, r: float, rgba: RGBA) -> None:
        self.items.append(("cylinder", cx, cy, z0, z1, r, r, rgba))

    def legs(self, w: float, d: float, inset: float, t: float, z1: float, rgba: RGBA) -> None:
        """Four square legs of side 2t at the corners of a w x d rectangle, inset from its edges."""
        for sx in (-1, 1):
            for sy in (-1, 1):
                self.box(sx * (w / 2 - inset - t), sy * (d / 2 - inset - t), 0.0, z1, t, t, rgba)


def _bed(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, frame, linen = _Parts(), object_colour(rng, "wood"), object_colour(rng, "linen")
    hb = 0.07
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + hb, 0.0, rng.uniform(0.85, 1.2), frame)           # headboard
    p.span(-w / 2, w / 2, -d / 2 + hb, d / 2, 0.0, rng.uniform(0.25, 0.35), frame)           # frame
    m0 = p.items[-1][4]
    p.span(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + hb + 0.02, d / 2 - 0.03, m0, m0 + 0.2, linen)  # mattress
    top = m0 + 0.2
    cover = object_colour(rng, rng.choice(["fabric", "linen", "bright"]))
    p.span(-w / 2 + 0.01, w / 2 - 0.01, -d / 2 + d * 0.42, d / 2 - 0.01, top - 0.12, top + 0.03, cover)
    n = 1 if w < 1.3 else 2
    pw = (w - 0.2) / n
    for i in range(n):
        x = -w / 2 + 0.1 + pw * (i + 0.5)
        p.box(x, -d / 2 + hb + 0.25, top, top + 0.12, pw / 2 - 0.04, 0.17, object_colour(rng, "linen"))
    return p.items


def _chair(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, wood = _Parts(), object_colour(rng, rng.choice(["wood", "paint", "metal"]))
    seat_z = rng.uniform(0.42, 0.48)
    seat = object_colour(rng, "fabric") if rng.uniform() < 0.5 else wood
    p.legs(w, d, 0.01, 0.02, seat_z - 0.04, wood)
    p.span(-w / 2, w / 2, -d / 2, d / 2, seat_z - 0.04, seat_z, seat)                           # seat
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + 0.05, seat_z, rng.uniform(0.82, 1.0), wood)          # back
    return p.items


def _couch(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, cloth = _Parts(), object_colour(rng, "fabric")
    cush = cloth if rng.uniform() < 0.6 else object_colour(rng, "fabric")
    arm, back = rng.uniform(0.12, 0.22), rng.uniform(0.16, 0.24)
    arm_h, back_h, base_h = rng.uniform(0.55, 0.68), rng.uniform(0.75, 0.92), rng.uniform(0.36, 0.42)
    p.span(-w / 2, -w / 2 + arm, -d / 2, d / 2, 0.0, arm_h, cloth)                                 # arms
    p.span(w / 2 - arm, w / 2, -d / 2, d / 2, 0.0, arm_h, cloth)
    p.span(-w / 2 + arm, w / 2 - arm, -d / 2, d / 2, 0.06, base_h, cloth)                          # base
    p.span(-w / 2 + arm, w / 2 - arm, -d / 2, -d / 2 + back, base_h, back_h, cloth)                # back
    n = 2 if w < 1.9 else 3
    cw = (w - 2 * arm) / n
    for i in range(n):
        x = -w / 2 + arm + cw * (i + 0.5)
        p.box(x, (back - 0.02) / 2, base_h, base_h + 0.1, cw / 2 - 0.01, (d - back - 0.04) / 2, cush)
    return p.items


def _dining_table(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, wood = _Parts(), object_colour(rng, rng.choice(["wood", "wood", "paint", "white"]))
    top = rng.uniform(0.72, 0.78)
    if rng.uniform() < 0.25:                                   # pedestal table with a round-ended top
        p.span(-w / 2 + d / 2, w / 2 - d / 2, -d / 2, d / 2, top - 0.04, top, wood)
        for s in (-1, 1):
            p.cyl(s * (w / 2 - d / 2), 0.0, top - 0.04, top, d / 2, wood)
        p.cyl(0.0, 0.0, 0.0, top - 0.04, 0.07, wood)
        p.span(-min(0.3, w / 2), min(0.3, w / 2), -0.3, 0.3, 0.0, 0.04, wood)
    else:
        p.span(-w / 2, w / 2, -d / 2, d / 2, top - 0.04, top, wood)
        p.legs(w, d, 0.04, 0.03, top - 0.04, object_colour(rng, "wood") if rng.uniform() < 0.3 else wood)
    return p.items


def _toilet(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, cer = _Parts(), object_colour(rng, "ceramic")
    r = w / 2 - 0.01
    by = d / 2 - r - 0.01
    tank = rng.uniform(0.16, 0.21)
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + tank, 0.36, rng.uniform(0.72, 0.82), cer)           # tank
    p.span(-0.1, 0.1, -d / 2 + tank - 0.02, by, 0.0, 0.36, cer)                                # neck
    p.box(0.0, by - r * 0.2, 0.0, 0.3, r * 0.55, r * 0.7, cer)                                   # pedestal
    p.cyl(0.0, by, 0.28, 0.4, r, cer)                                                          # bowl
    seat = cer if rng.uniform() < 0.6 else object_colour(rng, rng.choice(["white", "wood", "dark"]))
    p.cyl(0.0, by, 0.4, 0.43, r, seat)                                                         # seat
    return p.items


def _sink(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, cer = _Parts(), object_colour(rng, "ceramic")
    top = rng.uniform(0.8, 0.88)
    if rng.uniform() < 0.6:                                                    # vanity unit
        p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.0, top - 0.04, object_colour(rng, "paint"))
        p.span(-w / 2, w / 2, -d / 2, d / 2, top - 0.04, top, cer)
    else:                                                                      # pedestal sink
        p.cyl(0.0, 0.0, 0.0, top - 0.05, 0.09, cer)
        p.span(-w / 2, w / 2, -d / 2, d / 2, top - 0.16, top, cer)
    r = min(w, d) / 2 - 0.08
    p.cyl(0.0, 0.04, top, top + 0.03, r, object_colour(rng, "white"))                           # basin rim
    p.span(-0.025, 0.025, -d / 2 + 0.02, -d / 2 + 0.12, top, top + 0.2, object_colour(rng, "metal"))
    p.span(-w / 2 + 0.05, w / 2 - 0.05, -d / 2, -d / 2 + 0.02, top + 0.3, top + 0.95,
           object_colour(rng, "glass"))                                                       # mirror
    return p.items


def _bathtub(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, cer, h, t = _Parts(), object_colour(rng, "ceramic"), rng.uniform(0.5, 0.6), 0.07
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.0, 0.12, cer)                                      # bottom
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + t, 0.12, h, cer)
    p.span(-w / 2, w / 2, d / 2 - t, d / 2, 0.12, h, cer)
    p.span(-w / 2, -w / 2 + t, -d / 2 + t, d / 2 - t, 0.12, h, cer)
    p.span(w / 2 - t, w / 2, -d / 2 + t, d / 2 - t, 0.12, h, cer)
    p.span(-w / 2 + 0.1, -w / 2 + 0.18, -d / 2, -d / 2 + 0.04, h, h + 0.25, object_colour(rng, "metal"))
    return p.items


def _shower(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, glass, metal = _Parts(), object_colour(rng, "glass"), object_colour(rng, "metal")
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.0, 0.08, object_colour(rng, "ceramic"))            # tray
    p.span(-w / 2, w / 2, d / 2 - 0.02, d / 2, 0.08, 1.95, glass)                              # front glass
    side = -1 if rng.uniform() < 0.5 else 1
    p.span(side * w / 2 - (0.02 if side > 0 else 0), side * w / 2 + (0.02 if side < 0 else 0),
           -d / 2, d / 2 - 0.02, 0.08, 1.95, glass)                                           # side glass
    p.span(-0.015, 0.015, -d / 2, -d / 2 + 0.03, 0.9, 2.0, metal)                             # pole
    p.cyl(0.0, -d / 2 + 0.14, 1.95, 2.0, 0.1, metal)                                          # head
    return p.items


def _nightstand(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, body, h = _Parts(), object_colour(rng, rng.choice(["wood", "paint", "white"])), rng.uniform(0.45, 0.62)
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.0, h, body)
    p.span(-w / 2 + 0.03, w / 2 - 0.03, d / 2 - 0.02, d / 2, h * 0.55, h - 0.05, object_colour(rng, "paint"))
    p.box(0.0, -0.03, h, h + 0.25, 0.015, 0.015, object_colour(rng, "metal"))                  # lamp stem
    p.cyl(0.0, -0.03, h + 0.22, h + 0.4, min(0.12, w / 2 - 0.02), object_colour(rng, "linen"))  # shade
    return p.items


def _wardrobe(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, body, h = _Parts(), object_colour(rng, rng.choice(["wood", "paint", "white"])), rng.uniform(1.85, 2.2)
    front = body if rng.uniform() < 0.6 else object_colour(rng, "paint")
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.0, h, body)
    for s in (-1, 1):
        p.span(min(0, s) * (w / 2 - 0.02) + 0.005 * s, max(0, s) * (w / 2 - 0.02) + 0.005 * s,
               d / 2 - 0.02, d / 2, 0.08, h - 0.04, front)                                    # doors
        p.span(s * 0.04 - 0.012, s * 0.04 + 0.012, d / 2 - 0.02, d / 2, h * 0.45, h * 0.55,
               object_colour(rng, "metal"))                                                   # handles
    return p.items


def _counter(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, body = _Parts(), object_colour(rng, rng.choice(["wood", "paint", "white"]))
    top = object_colour(rng, rng.choice(["white", "dark", "metal", "wood"]))
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.05, 0.1, 0.86, body)
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.08, 0.0, 0.1, object_colour(rng, "dark"))        # plinth
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.86, 0.9, top)
    if w > 1.0 and rng.uniform() < 0.5:                                                      # sink basin
        p.span(-0.25, 0.25, -0.2, 0.15, 0.9, 0.92, object_colour(rng, "metal"))
    if rng.uniform() < 0.7:                                                                  # wall units
        p.span(-w / 2, w / 2, -d / 2, -d / 2 + 0.35, 1.45, 2.1, body)
    return p.items


def _fridge(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, body, h = _Parts(), object_colour(rng, rng.choice(["white", "metal", "dark"])), rng.uniform(1.7, 1.95)
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.03, 0.0, h, body)
    p.span(-w / 2, w / 2, d / 2 - 0.03, d / 2, h * 0.63, h * 0.64, object_colour(rng, "dark"))  # door gap
    m = object_colour(rng, "metal")
    p.span(w / 2 - 0.07, w / 2 - 0.05, d / 2 - 0.03, d / 2, h * 0.68, h * 0.85, m)
    p.span(w / 2 - 0.07, w / 2 - 0.05, d / 2 - 0.03, d / 2, h * 0.4, h * 0.58, m)
    return p.items


def _stove(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, dark = _Parts(), object_colour(rng, "dark")
    body = object_colour(rng, rng.choice(["white", "metal", "dark"]))
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.0, 0.88, body)
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.88, 0.9, dark)                                     # hob
    p.span(-w / 2 + 0.06, w / 2 - 0.06, d / 2 - 0.02, d / 2, 0.2, 0.7, dark)                 # oven door
    r = min(w, d) / 4 - 0.04
    for sx in (-1, 1):
        for sy in (-1, 1):
            p.box(sx * w / 4, sy * d / 4, 0.9, 0.915, r, r, object_colour(rng, "metal"))  # burners
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + 0.05, 0.9, 1.0, body)                              # back panel
    return p.items


def _tv_stand(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, h = _Parts(), rng.uniform(0.4, 0.6)
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.0, h, object_colour(rng, rng.choice(["wood", "paint", "dark"])))
    tw = min(w - 0.1, rng.uniform(0.9, 1.5))
    th = tw * 0.58
    screen = object_colour(rng, "dark")
    p.span(-0.12, 0.12, -0.12, 0.08, h, h + 0.03, screen)                                     # foot
    p.span(-0.03, 0.03, -0.06, -0.02, h, h + 0.12, screen)                                    # neck
    p.span(-tw / 2, tw / 2, -0.07, -0.03, h + 0.1, h + 0.1 + th, screen)                      # screen
    return p.items


def _rug(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p = _Parts()
    p.span(-w / 2, w / 2, -d / 2, d / 2, 0.0, 0.008, object_colour(rng, rng.choice(["fabric", "bright"])))
    b = rng.uniform(0.08, 0.2)
    p.span(-w / 2 + b, w / 2 - b, -d / 2 + b, d / 2 - b, 0.008, 0.012, object_colour(rng, "fabric"))
    return p.items


def _bookshelf(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, wood = _Parts(), object_colour(rng, rng.choice(["wood", "white", "paint"]))
    h, t = rng.uniform(1.2, 2.0), 0.03
    p.span(-w / 2, w / 2, -d / 2, -d / 2 + 0.02, 0.0, h, wood)                                # back
    for s in (-1, 1):
        p.span(s * w / 2 - (t if s > 0 else 0), s * w / 2 + (t if s < 0 else 0), -d / 2, d / 2, 0.0, h, wood)
    n = int(rng.integers(3, 6))
    for i in range(n):
        z = i * (h - t) / (n - 1)
        p.span(-w / 2 + t, w / 2 - t, -d / 2 + 0.02, d / 2, z, z + t, wood)                    # shelves
        if i < n - 1 and rng.uniform() < 0.8:                                                 # a row of books
            bw = rng.uniform(0.3, 0.9) * (w - 2 * t)
            x0 = -w / 2 + t + rng.uniform(0, w - 2 * t - bw)
            gap = (h - t) / (n - 1) - t
            p.span(x0, x0 + bw, -d / 2 + 0.03, d / 2 - 0.04, z + t, z + t + gap * rng.uniform(0.55, 0.85),
                   object_colour(rng, "bright"))
    return p.items


def _plant(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, r = _Parts(), min(w, d) / 2
    pot_r, pot_h = r * rng.uniform(0.45, 0.65), rng.uniform(0.22, 0.4)
    p.cyl(0.0, 0.0, 0.0, pot_h, pot_r, object_colour(rng, rng.choice(["paint", "ceramic", "dark"])))
    leaf = object_colour(rng, "leaf")
    if rng.uniform() < 0.5:                                                                   # bush
        p.cyl(0.0, 0.0, pot_h, pot_h + rng.uniform(0.3, 0.6), r, leaf)
        p.box(0.0, 0.0, p.items[-1][4], p.items[-1][4] + 0.2, r * 0.45, r * 0.45, object_colour(rng, "leaf"))
    else:                                                                                     # small tree
        top = pot_h + rng.uniform(0.6, 1.1)
        p.box(0.0, 0.0, pot_h, top, 0.02, 0.02, object_colour(rng, "wood"))
        p.cyl(0.0, 0.0, top, top + rng.uniform(0.35, 0.6), r, leaf)
    return p.items


def _desk(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, wood = _Parts(), object_colour(rng, rng.choice(["wood", "white", "paint"]))
    top = rng.uniform(0.72, 0.76)
    p.span(-w / 2, w / 2, -d / 2, d / 2, top - 0.03, top, wood)
    if rng.uniform() < 0.5:
        p.legs(w, d, 0.02, 0.025, top - 0.03, object_colour(rng, rng.choice(["metal", "dark"])))
    else:
        p.span(-w / 2, -w / 2 + 0.03, -d / 2, d / 2, 0.0, top - 0.03, wood)
        p.span(w / 2 - 0.4, w / 2, -d / 2, d / 2 - 0.02, 0.0, top - 0.03, wood)              # drawer block
    if rng.uniform() < 0.6:                                                                   # monitor
        dark = object_colour(rng, "dark")
        p.span(-0.1, 0.1, -d / 2 + 0.08, -d / 2 + 0.2, top, top + 0.02, dark)
        p.span(-0.3, 0.3, -d / 2 + 0.12, -d / 2 + 0.15, top + 0.1, top + 0.45, dark)
    return p.items


def _coffee_table(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, wood = _Parts(), object_colour(rng, rng.choice(["wood", "glass", "dark", "white"]))
    h = rng.uniform(0.36, 0.46)
    p.span(-w / 2, w / 2, -d / 2, d / 2, h - 0.04, h, wood)
    p.legs(w, d, 0.02, 0.025, h - 0.04, object_colour(rng, rng.choice(["wood", "metal"])))
    if rng.uniform() < 0.4:
        p.span(-w / 2 + 0.04, w / 2 - 0.04, -d / 2 + 0.04, d / 2 - 0.04, 0.1, 0.12, wood)   # lower shelf
    return p.items


def _cabinet(rng: np.random.Generator, w: float, d: float) -> list[Part]:
    p, body, h = _Parts(), object_colour(rng, rng.choice(["wood", "paint", "white"])), rng.uniform(0.7, 1.1)
    p.span(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.06, h, body)
    p.span(-w / 2 + 0.04, w / 2 - 0.04, -d / 2, d / 2 - 0.06, 0.0, 0.06, object_colour(rng, "dark"))
    front = object_colour(rng, "paint")
    for s in (-1, 1):
        p.span(min(0, s) * (w / 2 - 0.03) + 0.005 * s, max(0, s) * (w / 2 - 0.03) + 0.005 * s,
               d / 2 - 0.02, d / 2, 0.1, h - 0.04, front)
    return p.items


BUILDERS: dict[str, Callable[[np.random.Generator, float, float], list[Part]]] = {
    "bed": _bed, "chair": _chair, "couch": _couch, "dining_table": _dining_table, "toilet": _toilet,
    "sink": _sink, "bathtub": _bathtub, "shower": _shower, "nightstand": _nightstand, "wardrobe": _wardrobe,
    "counter": _counter, "fridge": _fridge, "stove": _stove, "tv_stand": _tv_stand, "rug": _rug,
    "bookshelf": _bookshelf, "plant": _plant, "desk": _desk, "coffee_table": _coffee_table,
    "cabinet": _cabinet,
}
FLAT = ("rug",)   # categories that are not obstacles


def sample_size(rng: np.random.Generator, category: str) -> tuple[float, float]:
    """A (width, depth) for one instance of `category`."""
    if category not in SIZES:
        raise ValueError(f"unknown furniture category {category!r}; expected one of {tuple(SIZES)}")
    (w0, w1), (d0, d1) = SIZES[category]
    return float(rng.uniform(w0, w1)), float(rng.uniform(d0, d1))


def make_object(category: str, room: int, rng: np.random.Generator, x: float, y: float, yaw: float,
                w: float, d: float) -> SceneObject:
    """Build `category` of size w x d centred at (x, y), its front facing local +y rotated by `yaw`."""
    if category not in BUILDERS:
        raise ValueError(f"unknown furniture category {category!r}; expected one of {tuple(BUILDERS)}")
    assert category in TARGET_CLASSES or category in CONTEXT_CLASSES
    c, s = math.cos(yaw), math.sin(yaw)
    parts = []
    for shape, px, py, z0, z1, hx, hy, rgba in BUILDERS[category](rng, w, d):
        parts.append(Box((x + c * px - s * py, y + s * px + c * py, (z0 + z1) / 2), (hx, hy, (z1 - z0) / 2),
                         rgba, yaw=yaw, shape=shape))
    return SceneObject(category, room, (x, y, w / 2, d / 2, yaw), tuple(parts), category not in FLAT)
