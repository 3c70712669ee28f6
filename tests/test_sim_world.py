"""Ground truth of the sim core on the hand-made two-room fixture: grid, geodesics, agent, scene, world."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from vlv.sim.agent import Pose, greedy_action, step_pose, wrap_angle
from vlv.sim.classes import FORWARD, LEFT, RIGHT, STOP, SUCCESS_DISTANCE, class_index, seg_id
from vlv.sim.fixtures import two_room_house
from vlv.sim.grid import NavGrid
from vlv.sim.scene import Scene
from vlv.sim.world import World

BED, CHAIR, COUCH, TOILET = (class_index(n) for n in ("bed", "chair", "couch", "toilet"))


@pytest.fixture(scope="module")
def grid() -> NavGrid:
    return NavGrid.from_house(two_room_house())


@pytest.fixture(scope="module")
def world():
    with World(two_room_house(), img_size=48) as w:
        yield w


def dijkstra(free: np.ndarray, src: tuple[int, int], res: float) -> np.ndarray:
    """8-connected shortest paths with sqrt(2) diagonals (the reference the FMM must agree with)."""
    dist = np.full(free.shape, np.inf)
    dist[src] = 0.0
    heap = [(0.0, src)]
    steps = [(di, dj, math.hypot(di, dj) * res) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di, dj, w in steps:
            a, b = i + di, j + dj
            if 0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b] and d + w < dist[a, b]:
                dist[a, b] = d + w
                heapq.heappush(heap, (d + w, (a, b)))
    return dist


def test_grid_geometry(grid: NavGrid) -> None:
    # the wall between the rooms is x in [4, 4.1]; the agent centre stays AGENT_RADIUS away from it
    assert grid.is_navigable(3.85, 1.0) and not grid.is_navigable(3.95, 1.0)
    assert grid.is_navigable(4.05, 2.0) and not grid.is_navigable(4.05, 1.0)   # doorway vs wall
    assert not grid.is_navigable(1.0, 3.0)          # inside the bed
    assert grid.is_navigable(6.0, 2.0)              # the rug is flat: not an obstacle
    assert not grid.is_navigable(-5.0, 0.0)         # outside the grid
    i, j = grid.world_to_cell(2.0, 1.0)
    x, y = grid.cell_to_world(i, j)
    assert abs(x - 2.0) <= grid.resolution / 2 + 1e-9 and abs(y - 1.0) <= grid.resolution / 2 + 1e-9


def test_door_connectivity() -> None:
    open_grid = NavGrid.from_house(two_room_house(door=True))
    closed = NavGrid.from_house(two_room_house(door=False))
    assert open_grid.geodesic((1.0, 2.0), (7.0, 2.0)) == pytest.approx(6.0, abs=0.06)
    assert math.isinf(closed.geodesic((1.0, 2.0), (7.0, 2.0)))
    assert closed.geodesic((1.0, 2.0), (3.0, 2.0)) == pytest.approx(2.0, abs=0.06)
    # around the door jambs (corners (4, 1.5) and (4.1, 1.5), kept AGENT_RADIUS away): between the
    # polyline through the corners (6.33 m) and the one 0.1 m above them (6.40 m)
    assert 6.33 - 0.02 < open_grid.geodesic((1.0, 0.5), (7.0, 0.5)) < 6.40 + 0.05


def test_geodesic_at_least_euclidean(grid: NavGrid) -> None:
    rng = np.random.default_rng(0)
    pts = [grid.sample_navigable(rng) for _ in range(12)]
    for a, b in zip(pts[:6], pts[6:], strict=True):
        assert grid.is_navigable(*a) and grid.is_navigable(*b)
        g = grid.geodesic(a, b)
        assert g >= math.dist(a, b) - grid.resolution


def test_fmm_matches_bfs_on_hand_grid() -> None:
    free = np.ones((30, 40), dtype=bool)
    free[:22, 20] = False                       # a wall with a gap at the top
    res = 0.1
    g = NavGrid(free, resolution=res, origin=(0.0, 0.0))
    src = (5, 5)
    field = g.distance_field(*g.cell_to_world(*src))
    ref = dijkstra(free, src, res)
    assert np.array_equal(np.isinf(field), np.isinf(ref))
    fin = np.isfinite(ref) & (ref > 0.5)
    # 8-connected paths overestimate euclidean lengths by up to 8.2 %; FMM is close to euclidean
    assert (field[fin] <= ref[fin] + 0.5 * res).all()     # FMM errs most just around the wall end
    assert (field[fin] >= 0.90 * ref[fin]).all()
    ii, jj = np.nonzero(fin & (np.arange(40)[None, :] < 20))        # same side as the source
    euclid = np.hypot(ii - src[0], jj - src[1]) * res
    assert np.abs(field[ii, jj] - euclid).max() <= 0.3 * res
    # straight along a free row both are exact
    assert field[5, 15] == pytest.approx(1.0, abs=0.02) and ref[5, 15] == pytest.approx(1.0)
    # the far side of the wall must go around it
    target = g.cell_to_world(5, 35)
    around = 2 * math.hypot(22 - 5, 20 - 5) * res          # via the wall end at cell (22, 20)
    assert around <= g.geodesic(g.cell_to_world(*src), target) <= around + 2 * res


def test_class_distance_and_reached(grid: NavGrid) -> None:
    for x in (6.5, 6.8, 7.1, 7.3):                # toilet's west edge is x = 7.5
        assert grid.distance_to_class(x, 0.4, TOILET) == pytest.approx(7.5 - x, abs=0.04)
    for x in (2.3, 2.8, 3.4):                     # bed's east edge is x = 2.0
        assert grid.distance_to_class(x, 3.0, BED) == pytest.approx(x - 2.0, abs=0.04)
    assert grid.reached(6.7, 0.4, TOILET) and not grid.reached(6.3, 0.4, TOILET)
    assert grid.reached(2.8, 3.0, BED) and not grid.reached(3.3, 3.0, BED)
    # the bed seen from the other room: through the door, so more than the straight line
    assert grid.distance_to_class(5.0, 3.0, BED) > 3.0 + 0.1
    assert math.isinf(grid.distance_to_class(1.0, 1.0, COUCH)) and not grid.reached(1.0, 1.0, COUCH)
    with pytest.raises(ValueError, match="target class"):
        grid.class_distance(7)


def test_agent_cannot_pass_walls(grid: NavGrid) -> None:
    pose = Pose(3.7, 1.0, 0.0)
    new, collided = step_pose(grid, pose, FORWARD)     # 3.95 is inside the wall's margin
    assert collided and new == pose
    # driving east along y = 2 goes through the door and stops at the east wall (x <= 8.0)
    pose, free_steps = Pose(1.0, 2.0, 0.0), 0
    for _ in range(40):
        pose, collided = step_pose(grid, pose, FORWARD)
        if collided:
            break
        free_steps += 1
    assert collided and free_steps == 27 and pose.x == pytest.approx(7.75)
    # along y = 1.3 (north of the chair) the wall between the rooms blocks
    pose = Pose(1.0, 1.3, 0.0)
    for _ in range(20):
        pose, _ = step_pose(grid, pose, FORWARD)
    assert pose.x == pytest.approx(3.75) and grid.is_navigable(pose.x, pose.y)


def test_turns_and_stop(grid: NavGrid) -> None:
    pose = Pose(2.0, 2.0, 0.0)
    p1, c = step_pose(grid, pose, LEFT)
    assert not c and p1.yaw == pytest.approx(math.pi / 6)
    p2, _ = step_pose(grid, pose, RIGHT)
    assert p2.yaw == pytest.approx(-math.pi / 6)
    p = pose
    for _ in range(6):
        p, _ = step_pose(grid, p, LEFT)
    assert p.yaw == pytest.approx(math.pi) and -math.pi < p.yaw <= math.pi
    p, _ = step_pose(grid, p, LEFT)
    assert p.yaw == pytest.approx(-5 * math.pi / 6)
    assert step_pose(grid, pose, STOP) == (pose, False)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="unknown action"):
        step_pose(grid, pose, 9)


def test_greedy_action_follows_shortest_paths(grid: NavGrid) -> None:
    goal = (7.0, 0.5)
    field = grid.distance_field(*goal)
    pose, moved = Pose(1.0, 0.5, 0.0), 0.0
    for _ in range(200):
        a = greedy_action(grid, pose, field, stop_distance=0.15)
        if a == STOP:
            break
        pose, collided = step_pose(grid, pose, a)
        assert not collided
        moved += 0.25 if a == FORWARD else 0.0
    assert a == STOP and math.dist((pose.x, pose.y), goal) <= 0.25
    # through the door: within 5 % of the geodesic even on 30-degree headings
    assert grid.geodesic((1.0, 0.5), goal) <= moved + 0.1 <= 1.05 * grid.geodesic((1.0, 0.5), goal) + 0.1
    pose, field = Pose(7.0, 0.5, math.pi / 2), grid.class_distance(BED)
    for _ in range(100):
        a = greedy_action(grid, pose, field, stop_distance=SUCCESS_DISTANCE)
        if a == STOP:
            break
        pose, _ = step_pose(grid, pose, a)
    assert a == STOP and grid.reached(pose.x, pose.y, BED)


def test_render_depth_seg_and_visibility(world: World) -> None:
    f = world.observe(Pose(3.0, 2.0, 0.0))           # through the door to the east wall (x = 8.1)
    assert f.rgb.shape == (48, 48, 3) and f.rgb.dtype == np.uint8
    assert f.depth.dtype == np.float32 and f.seg.dtype == np.int16
    assert f.depth[24, 23:25].mean() == pytest.approx(5.1, abs=0.1)
    back = world.observe(Pose(3.0, 2.0, math.pi))    # the west wall is at x = 0
    assert back.depth[24, 23:25].mean() == pytest.approx(3.0, abs=0.1)
    vis = world.visible(back)
    assert vis[BED] and not vis[TOILET]
    assert seg_id("bed") in np.unique(back.seg)
    toilet_view = world.observe(Pose(6.0, 1.0, 0.0))
    assert world.visible(toilet_view)[TOILET]
    up = world.observe(Pose(3.0, 2.0, 0.0), pitch=math.pi / 2 - 0.01)
    assert up.depth[24, 24] == pytest.approx(2.6 - 1.25, abs=0.05)   # looking at the ceiling
    big = world.observe(Pose(3.0, 2.0, 0.0), size=64)
    assert big.rgb.shape == (64, 64, 3)


def test_same_house_same_frames_and_independent_scenes() -> None:
    a = Scene(two_room_house(), 48)
    b = Scene(two_room_house(), 48)
    c = Scene(two_room_house(door=False), 48)
    try:
        assert a.client != b.client
        fa, fb, fc = (s.render(3.0, 2.0, 0.0) for s in (a, b, c))
        for x, y in zip(fa, fb, strict=True):
            assert np.array_equal(x, y)
        assert not np.array_equal(fa.depth, fc.depth)        # the closed wall is in view
        assert fc.depth[24, 23:25].mean() == pytest.approx(1.0, abs=0.1)
    finally:
        for s in (a, b, c):
            s.close()
    with pytest.raises(RuntimeError, match="closed"):
        a.render(3.0, 2.0, 0.0)


def test_generated_houses_differ_by_seed() -> None:
    from vlv.sim.generate import generate_house

    h0, h0b, h1 = generate_house(0), generate_house(0), generate_house(1)
    with World(h0, 48) as w0, World(h0b, 48) as w0b, World(h1, 48) as w1:
        rng = np.random.default_rng(0)
        x, y = w0.grid.sample_navigable(rng)
        f0, f0b = w0.observe(Pose(x, y, 0.3)), w0b.observe(Pose(x, y, 0.3))
        for u, v in zip(f0, f0b, strict=True):
            assert np.array_equal(u, v)
        x1, y1 = w1.grid.sample_navigable(np.random.default_rng(0))
        f1 = w1.observe(Pose(x1, y1, 0.3))
        assert not np.array_equal(f0.rgb, f1.rgb)


def test_bad_arguments() -> None:
    h = two_room_house()
    with pytest.raises(ValueError, match="renderer"):
        Scene(h, 48, renderer="vulkan")
    with pytest.raises(ValueError, match="img_size"):
        Scene(h, -4)
    with pytest.raises(ValueError, match="resolution"):
        NavGrid.from_house(h, resolution=0.0)
    with pytest.raises(ValueError, match="not within"):
        NavGrid.from_house(h).distance_field(-30.0, -30.0)
    with Scene(h, 32) as s, pytest.raises(ValueError, match="size"):
        s.render(1.0, 1.0, 0.0, size=-1)


def test_show_writes_map_and_views(tmp_path) -> None:
    from vlv.sim import show

    show.main(["--fixture", "--out", str(tmp_path), "--size", "48"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["house_0_0_map.png", "house_0_0_views.png"]
    assert all((tmp_path / n).stat().st_size > 5000 for n in names)
    with pytest.raises(SystemExit):   # argparse names the unknown flag on stderr
        show.parse_args(["--colour", "red"])
    with pytest.raises(ValueError, match="size"):
        show.main(["--fixture", "--out", str(tmp_path), "--size", "-3"])


def test_egl_renderer_agrees_with_tiny_or_fails_clearly() -> None:
    from vlv.sim.egl import egl_available

    h = two_room_house()
    if not egl_available():
        with pytest.raises(RuntimeError, match="EGL"):
            Scene(h, 48, renderer="egl")
        return
    with Scene(h, 48, renderer="egl") as egl, Scene(h, 48) as tiny:
        a, b = egl.render(3.0, 2.0, 0.0), tiny.render(3.0, 2.0, 0.0)
    assert a.rgb.shape == b.rgb.shape == (48, 48, 3)
    assert a.depth[24, 23:25].mean() == pytest.approx(5.1, abs=0.1)
    assert (a.seg == b.seg).mean() > 0.95
    assert np.abs(a.depth - b.depth).mean() < 0.2


def test_a_wide_render_is_the_middle_rows_of_the_square_one():
    """`rows=`: a 64 x 48 frame (the walkthrough's 4:3) is the square 64 x 64 view's middle 48 rows,
    rendered on its own: the same pixels but a rare few on edges, the same depth and segmentation."""
    with Scene(two_room_house(), 64) as scene:
        n_same, n_px = 0, 0
        for yaw, pitch, hfov in [(0.3, 0.0, 90.0), (2.0, -0.15, 75.0), (-1.2, 0.05, 100.0)]:
            sq = scene.render(1.0, 1.0, yaw, pitch=pitch, hfov=hfov)
            wide = scene.render(1.0, 1.0, yaw, pitch=pitch, hfov=hfov, rows=48)
            assert wide.rgb.shape == (48, 64, 3) and wide.depth.shape == wide.seg.shape == (48, 64)
            mid = slice(8, 56)
            n_same += int((wide.rgb == sq.rgb[mid]).all(axis=2).sum())
            n_px += 48 * 64
            assert np.mean(wide.seg == sq.seg[mid]) > 0.99
            assert np.allclose(wide.depth, sq.depth[mid], atol=0.05)
        assert n_same / n_px > 0.99
        with pytest.raises(ValueError, match="rows"):
            scene.render(1.0, 1.0, 0.0, rows=65)
