"""A small hand-made house whose ground-truth answers are known by hand (used by the tests).

Layout (metres, z up, walls 0.1 m thick lie outside the room rectangles)::

    y=4.1 +----------------------------+----------------------------+
          | bed [0,2]x[2.3,3.7]        |        dining table (rot.) |
          |                            |        centre (6, 3)       |
    y=2.5 |                          door (x=4..4.1, y=1.5..2.5)     |
          |                            |   rug (flat, not obstacle) |
    y=1.5 |                            |                            |
          |              chair (3,0.8) |                 toilet     |
    y=0   +----------------------------+-------- [7.5,8.1]x[.15,.65]+
          x=0                    x=4  x=4.1                      x=8.1

Room 0 (bedroom) is [0, 4] x [0, 4], room 1 (bathroom) is [4.1, 8.1] x [0, 4]; one door of width
1.0 m centred at (4.05, 2.0) in the wall between them. Known answers:
- the straight line y = 2 from (1, 2) to (7, 2) is free, so that geodesic is 6.0 m;
- the toilet footprint's west edge is x = 7.5 and nothing lies between it and (x, 0.4) for
  x in [6.5, 7.4], so distance_to_class((x, 0.4), toilet) = 7.5 - x;
- the bed's east edge is x = 2.0, so distance_to_class((x, 3.0), bed) = x - 2.0 for x in [2.2, 3.9];
- without the door (`two_room_house(door=False)`) the rooms are disconnected.
"""

from __future__ import annotations

import math

from vlv.sim.house import Box, Door, House, Room, SceneObject

WALL_T = 0.1
HEIGHT = 2.6


def _wall(x0: float, y0: float, x1: float, y1: float, rgba) -> Box:
    """A wall box covering [x0, x1] x [y0, y1] from the floor to the house height."""
    return Box(((x0 + x1) / 2, (y0 + y1) / 2, HEIGHT / 2), ((x1 - x0) / 2, (y1 - y0) / 2, HEIGHT / 2), rgba)


def _obj(category: str, room: int, fp: tuple[float, float, float, float, float], height: float,
         rgba, extra: tuple[Box, ...] = (), obstacle: bool = True) -> SceneObject:
    """An object whose main part is a box filling its footprint up to `height`."""
    cx, cy, hx, hy, yaw = fp
    body = Box((cx, cy, height / 2), (hx, hy, height / 2), rgba, yaw=yaw)
    return SceneObject(category, room, fp, (body, *extra), obstacle)


def two_room_house(door: bool = True, seed: int = 0) -> House:
    """The two-room fixture described in the module docstring (`door=False` closes the doorway)."""
    wall_rgba = (0.85, 0.82, 0.75, 1.0)
    rooms = [
        Room("bedroom", (0.0, 0.0, 4.0, 4.0), (0.55, 0.4, 0.25, 1.0), wall_rgba, "wood", "plaster"),
        Room("bathroom", (4.1, 0.0, 8.1, 4.0), (0.8, 0.8, 0.85, 1.0), (0.7, 0.8, 0.9, 1.0), "tiles", None),
    ]
    walls = [
        _wall(-WALL_T, -WALL_T, 8.1 + WALL_T, 0.0, wall_rgba),           # south
        _wall(-WALL_T, 4.0, 8.1 + WALL_T, 4.0 + WALL_T, wall_rgba),      # north
        _wall(-WALL_T, 0.0, 0.0, 4.0, wall_rgba),                        # west
        _wall(8.1, 0.0, 8.1 + WALL_T, 4.0, wall_rgba),                   # east
    ]
    doors = []
    if door:
        walls += [_wall(4.0, 0.0, 4.1, 1.5, wall_rgba), _wall(4.0, 2.5, 4.1, 4.0, wall_rgba)]
        doors.append(Door(0, 1, 4.05, 2.0, 1.0, "y"))
    else:
        walls.append(_wall(4.0, 0.0, 4.1, 4.0, wall_rgba))
    floors = [
        Box((2.0, 2.0, -0.05), (2.0 + WALL_T, 2.0 + WALL_T, 0.05), rooms[0].floor_rgba, texture="wood"),
        Box((6.1, 2.0, -0.05), (2.0, 2.0 + WALL_T, 0.05), rooms[1].floor_rgba, texture="tiles"),
    ]
    bed_fp = (1.0, 3.0, 1.0, 0.7, 0.0)
    toilet_fp = (7.8, 0.4, 0.3, 0.25, 0.0)
    table_fp = (6.0, 3.0, 0.6, 0.4, math.pi / 6)
    objects = [
        _obj("bed", 0, bed_fp, 0.5, (0.3, 0.35, 0.6, 1.0),
             (Box((0.25, 3.0, 0.6), (0.2, 0.5, 0.1), (0.95, 0.95, 0.95, 1.0)),)),
        _obj("chair", 0, (3.0, 0.8, 0.25, 0.25, 0.0), 0.45, (0.5, 0.3, 0.15, 1.0),
             (Box((3.0, 1.02, 0.75), (0.25, 0.03, 0.3), (0.5, 0.3, 0.15, 1.0)),)),
        _obj("toilet", 1, toilet_fp, 0.4, (0.97, 0.97, 0.97, 1.0),
             (Box((8.0, 0.4, 0.6), (0.08, 0.22, 0.2), (0.97, 0.97, 0.97, 1.0)),)),
        _obj("dining_table", 1, table_fp, 0.75, (0.45, 0.28, 0.12, 1.0)),
        _obj("rug", 1, (6.0, 2.0, 0.5, 0.4, 0.0), 0.01, (0.7, 0.1, 0.1, 1.0), obstacle=False),
    ]
    return House(seed=seed, rooms=rooms, doors=doors, walls=walls, floors=floors, objects=objects,
                 wall_height=HEIGHT)
