"""The geometry of a generated house: rooms, doors, wall and floor boxes, furniture made of boxes.

A `House` is plain data (no pybullet): `vlv.sim.scene` turns it into a pybullet world,
`vlv.sim.grid` into a navigable occupancy grid, `vlv.sim.topdown` into a map picture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

RGBA = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned (in its own frame) box primitive, rotated by `yaw` about z.

    `center` and `half_extents` are in metres; `texture` names a procedural texture
    (`vlv.sim.materials.make_texture`) or is None for a flat colour.
    """

    center: Vec3
    half_extents: Vec3
    rgba: RGBA
    yaw: float = 0.0
    texture: str | None = None
    shape: str = "box"  # "box" or "cylinder" (radius = half_extents[0], half height = half_extents[2])


@dataclass(frozen=True)
class SceneObject:
    """One piece of furniture: a category (target or context class), parts, and a 2D footprint.

    The footprint is an oriented rectangle `(cx, cy, hx, hy, yaw)` covering every part; it is an
    obstacle in the occupancy grid (except flat objects such as rugs) and, for target classes,
    the set that "reaching" is measured to.
    """

    category: str
    room: int
    footprint: tuple[float, float, float, float, float]
    parts: tuple[Box, ...]
    obstacle: bool = True


@dataclass(frozen=True)
class Room:
    """A rectangular room `(x0, y0, x1, y1)` in metres, interior (walls lie outside it)."""

    kind: str
    rect: tuple[float, float, float, float]
    floor_rgba: RGBA
    wall_rgba: RGBA
    floor_texture: str | None = None
    wall_texture: str | None = None


@dataclass(frozen=True)
class Door:
    """An opening between rooms `a` and `b` (indices), centred at `(x, y)`, `width` metres wide,
    in a wall running along `axis` ("x" or "y")."""

    a: int
    b: int
    x: float
    y: float
    width: float
    axis: str


@dataclass
class House:
    """A generated house. `seed` alone determines every field."""

    seed: int
    rooms: list[Room]
    doors: list[Door]
    walls: list[Box]          # wall segments with thickness, door openings cut out
    floors: list[Box]         # floor slabs (and ceilings when present)
    objects: list[SceneObject] = field(default_factory=list)
    wall_height: float = 2.6
    fixtures: list[Box] = field(default_factory=list)   # decor (vlv.sim.decor): rendered as structure,
                                                         # never an obstacle

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the whole house including walls."""
        xs0 = [r.rect[0] for r in self.rooms]
        ys0 = [r.rect[1] for r in self.rooms]
        xs1 = [r.rect[2] for r in self.rooms]
        ys1 = [r.rect[3] for r in self.rooms]
        pad = 0.3
        return min(xs0) - pad, min(ys0) - pad, max(xs1) + pad, max(ys1) + pad

    def instances(self, category: str) -> list[SceneObject]:
        return [o for o in self.objects if o.category == category]
