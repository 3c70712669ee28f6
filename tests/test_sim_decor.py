"""The v2 house style (`vlv.sim.decor`): the v1 house plus fixtures that never block the robot."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vlv.sim.agent import Pose
from vlv.sim.decor import UPPER_Z
from vlv.sim.generate import generate_house
from vlv.sim.grid import NavGrid
from vlv.sim.world import World

SEEDS = (3, 5, 8, 11)


@pytest.fixture(scope="module")
def pairs():
    return [(generate_house(s), generate_house(s, style="v2")) for s in SEEDS]


def test_a_v2_house_is_its_v1_house_plus_decor(pairs) -> None:
    """Same floor plan, finishes and v1 furniture (the decor has a random stream of its own), and only
    room types that have extras gain furniture."""
    for v1, v2 in pairs:
        assert v2.rooms == v1.rooms and v2.walls == v1.walls and v2.floors == v1.floors
        assert all(o in v2.objects for o in v1.objects)
        extra = [o for o in v2.objects if o not in v1.objects]
        assert {o.category for o in extra} <= {"cabinet", "rug", "wardrobe", "bookshelf"}
        assert v1.fixtures == [] and len(v2.fixtures) > 10
    assert generate_house(5, style="v2").fixtures == pairs[1][1].fixtures   # the seed alone decides


def test_fixtures_hang_on_walls_stand_on_furniture_or_sit_above_the_robot(pairs) -> None:
    """No fixture stands in the open below the camera: each is above UPPER_Z, within 0.5 m of a wall
    face of its room, or over a piece of furniture."""
    for _, house in pairs:
        for box in house.fixtures:
            x, y, z = box.center
            bottom = z - box.half_extents[2]
            assert bottom >= 0.0 and z + box.half_extents[2] <= house.wall_height + 1e-6
            if bottom >= UPPER_Z - 0.2:
                continue
            near_wall = any(x0 - 0.05 <= x <= x1 + 0.05 and y0 - 0.05 <= y <= y1 + 0.05
                            and min(x - x0, x1 - x, y - y0, y1 - y) <= 0.5
                            for x0, y0, x1, y1 in (r.rect for r in house.rooms))
            on_furniture = any(math.hypot(x - o.footprint[0], y - o.footprint[1])
                               <= math.hypot(o.footprint[2], o.footprint[3]) + 0.05 for o in house.objects)
            assert near_wall or on_furniture, f"house {house.seed}: a fixture in the open at {box.center}"


def test_fixtures_never_change_the_occupancy_grid(pairs) -> None:
    for _, house in pairs:
        bare = dataclasses.replace(house, fixtures=[])
        a, b = NavGrid.from_house(house), NavGrid.from_house(bare)
        np.testing.assert_array_equal(a.navigable, b.navigable)


def test_fixtures_render_as_structure_and_change_the_view(pairs) -> None:
    _, house = pairs[0]
    bare = dataclasses.replace(house, fixtures=[])
    with World(house, 64) as w, World(bare, 64) as wb:
        x, y = w.grid.sample_navigable(np.random.default_rng(0))
        changed = 0
        for yaw in np.linspace(0, 2 * math.pi, 8, endpoint=False):
            f, g = w.observe(Pose(x, y, float(yaw))), wb.observe(Pose(x, y, float(yaw)))
            # a fixture only covers: every pixel it changes becomes structure (0), never an object
            diff = f.seg != g.seg
            assert (f.seg[diff] == 0).all()
            changed += int((f.rgb != g.rgb).any())
        assert changed >= 1


def test_an_unknown_style_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown house style 'v3'"):
        generate_house(1, style="v3")
