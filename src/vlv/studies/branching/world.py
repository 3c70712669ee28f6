"""The branching environment of the paper's "Is action pseudo-labeling necessary?" as a small grid world.

Fallback noted in the design: `vlv.sim.scene` (pybullet) was not available when this was written, so the
world is a corridor map whose observations are *rendered images of the agent's egocentric neighbourhood*
(a 7 x 7-cell window, heading up; every wall and floor cell has its own colour, so images identify the
state, as distinct landmarks do in a house; goal cells show the same red object). The agent has the
robot's 3 move actions with 90 degree turns (LEFT counter-clockwise), and 4 headings.

Map (x right, y down; S start cells, B branch point, J junction, N = G_near, F = G_far)::

    #############
    #######.....#      T1 (sub-optimal to G_near): at the cell before N it turns north
    #######.###.#      and takes this loop, entering N from the east
    #######.###.#
    #######.###.#
    #######.###.#
    #####J..N...#      T3 (optimal to G_near): J -> east -> N; T1 and T3 share J -> the cell before N
    #####.#######
    #####.#######
    #SSSSB#######      all videos start in S heading east
    #####.#######
          ...          T2 (to G_far): B -> south along a long corridor -> F
    #####F#######

T1 and T3 differ by one action (FORWARD into N versus LEFT into the loop), so Q-learning needs the
rare T3 videos only for that transition; policy evaluation averages it away.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vlv.sim.classes import FORWARD, LEFT, NUM_CLASSES, RIGHT

HEADINGS = ((0, -1), (1, 0), (0, 1), (-1, 0))  # N, E, S, W as (dx, dy); LEFT = -1 (counter-clockwise)
NORTH, EAST, SOUTH, WEST = range(4)
VIEW = 3  # cells seen each side of the agent (7 x 7 window)
GOAL_RGB = (230, 20, 30)


def _layout(far: int) -> list[str]:
    rows = ["#############", "#######.....#"] + ["#######.###.#"] * 4 + [
        "#####J..N...#", "#####.#######", "#####.#######", "#SSSSB#######"]
    rows += ["#####.#######"] * (far - 1) + ["#####F#######", "#############"]
    return rows


@dataclass
class BranchingWorld:
    """The grid, its dynamics, and the renderer of egocentric observations."""

    far: int = 14                 # corridor cells from B to G_far (G_near is 6 moves from B)
    image_size: int = 35
    goal_class: int = 0           # the class whose reward the goals give (bed)
    rows: list[str] = field(init=False)

    def __post_init__(self) -> None:
        if self.far < 2:
            raise ValueError(f"branching.far must be >= 2 cells, got {self.far}")
        if self.image_size < 2 * VIEW + 1:
            raise ValueError(f"branching.image_size must be >= {2 * VIEW + 1} pixels, got {self.image_size}")
        self.rows = _layout(self.far)
        self.h, self.w = len(self.rows), len(self.rows[0])
        self.free = np.array([[ch != "#" for ch in r] for r in self.rows])
        self.cells = {ch: [(x, y) for y, r in enumerate(self.rows) for x, c in enumerate(r) if c == ch]
                      for ch in "SBJNF"}
        self.near, self.far_goal = self.cells["N"][0], self.cells["F"][0]
        self.branch, self.junction = self.cells["B"][0], self.cells["J"][0]
        self.starts = self.cells["S"]
        rng = np.random.default_rng(12345)  # fixed colours: part of the world, like its textures
        self.wall_rgb = rng.integers(30, 140, size=(self.h, self.w, 3)).astype(np.uint8)
        self.floor_rgb = rng.integers(150, 250, size=(self.h, self.w, 3)).astype(np.uint8)

    # ---- dynamics --------------------------------------------------------------------------------
    def is_free(self, x: int, y: int) -> bool:
        return 0 <= x < self.w and 0 <= y < self.h and bool(self.free[y, x])

    def step(self, state: tuple[int, int, int], action: int) -> tuple[int, int, int]:
        """(x, y, heading) after FORWARD (blocked by walls), LEFT or RIGHT."""
        x, y, h = state
        if action == FORWARD:
            dx, dy = HEADINGS[h]
            return (x + dx, y + dy, h) if self.is_free(x + dx, y + dy) else state
        if action == LEFT:
            return (x, y, (h - 1) % 4)
        if action == RIGHT:
            return (x, y, (h + 1) % 4)
        raise ValueError(f"unknown action {action}; expected FORWARD, LEFT or RIGHT")

    @staticmethod
    def turns_to(heading: int, want: int) -> list[int]:
        """The shortest list of LEFT / RIGHT actions that turns `heading` into `want`."""
        d = (want - heading) % 4
        return [RIGHT] if d == 1 else [LEFT] if d == 3 else [LEFT, LEFT] if d == 2 else []

    def goal_at(self, state: tuple[int, int, int]) -> str | None:
        xy = state[:2]
        return "near" if xy == self.near else "far" if xy == self.far_goal else None

    def reward(self, state: tuple[int, int, int]) -> np.ndarray:
        r = np.zeros(NUM_CLASSES, np.float32)
        r[self.goal_class] = float(self.goal_at(state) is not None)
        return r

    # ---- rendering -------------------------------------------------------------------------------
    def render(self, state: tuple[int, int, int]) -> np.ndarray:
        """uint8 (3, S, S): the 7 x 7 cells around the agent, heading up (egocentric), top-down."""
        x, y, h = state
        fx, fy = HEADINGS[h]
        rx, ry = HEADINGS[(h + 1) % 4]
        win = np.zeros((2 * VIEW + 1, 2 * VIEW + 1, 3), np.uint8)
        for i in range(2 * VIEW + 1):        # window row: i = 0 is furthest ahead
            for j in range(2 * VIEW + 1):    # window column: j = 0 is furthest left
                ahead, right = VIEW - i, j - VIEW
                cx, cy = x + ahead * fx + right * rx, y + ahead * fy + right * ry
                if not (0 <= cx < self.w and 0 <= cy < self.h):
                    continue
                if not self.free[cy, cx]:
                    win[i, j] = self.wall_rgb[cy, cx]
                elif (cx, cy) in (self.near, self.far_goal):
                    win[i, j] = GOAL_RGB
                else:
                    win[i, j] = self.floor_rgb[cy, cx]
        px = self.image_size // (2 * VIEW + 1)
        img = np.zeros((self.image_size, self.image_size, 3), np.uint8)
        big = np.kron(win, np.ones((px, px, 1), np.uint8))
        img[: big.shape[0], : big.shape[1]] = big
        c = VIEW * px + px // 2                # the agent: a dark dot in the centre cell
        img[c - max(1, px // 4) : c + max(1, px // 4) + 1, c - max(1, px // 4) : c + max(1, px // 4) + 1] = 0
        return img.transpose(2, 0, 1).copy()

    # ---- the three kinds of video ------------------------------------------------------------------
    def _route(self, kind: str) -> list[tuple[int, int]]:
        """Cells visited after B, in order, by trajectory kind T1, T2 or T3."""
        bx, by = self.branch
        jx, jy = self.junction
        nx, _ = self.near
        up = [(bx, y) for y in range(by - 1, jy - 1, -1)]
        if kind == "T3":
            return up + [(x, jy) for x in range(jx + 1, nx + 1)]
        if kind == "T2":
            return [(bx, y) for y in range(by + 1, self.far_goal[1] + 1)]
        if kind == "T1":
            east = [(x, jy) for x in range(jx + 1, nx)]                   # to the cell before N
            loop_x, top, right = nx - 1, 1, self.w - 2
            north = [(loop_x, y) for y in range(jy - 1, top - 1, -1)]
            across = [(x, top) for x in range(loop_x + 1, right + 1)]
            south = [(right, y) for y in range(top + 1, jy + 1)]
            back = [(x, jy) for x in range(right - 1, nx - 1, -1)]
            return up + east + north + across + south + back
        raise ValueError(f"unknown trajectory kind {kind!r}; expected T1, T2 or T3")

    def video(self, kind: str, rng: np.random.Generator, look_prob: float = 0.0) -> list[tuple[tuple, int]]:
        """[(state, action taken from it)] from a random start in S to the goal of `kind` (last action -1).

        With probability `look_prob` per cell the videographer looks sideways and back (LEFT, RIGHT or
        RIGHT, LEFT), so frames facing the side walls are in the data too.
        """
        start = self.starts[int(rng.integers(len(self.starts)))]
        cells = [c for c in self.starts if c[0] > start[0]] + [self.branch] + self._route(kind)
        state = (*start, EAST)
        out: list[tuple[tuple, int]] = []

        def do(a: int) -> None:
            nonlocal state
            out.append((state, a))
            state = self.step(state, a)

        for nxt in cells:
            if rng.random() < look_prob:
                first = LEFT if rng.random() < 0.5 else RIGHT
                do(first)
                do(RIGHT if first == LEFT else LEFT)
            want = HEADINGS.index((nxt[0] - state[0], nxt[1] - state[1]))
            for a in self.turns_to(state[2], want):
                do(a)
            do(FORWARD)
            assert state[:2] == nxt, (state, nxt)
        out.append((state, -1))
        return out
