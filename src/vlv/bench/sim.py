"""`python -m vlv.bench sim`: simulator throughput, parallel scaling, generation time and memory.

On one generated house: (a) bare `p.getCameraImage` (RGB + depth + segmentation, shadow=0,
TinyRenderer) replaying the poses an env run visited, and (b) `ObjectNavEnv.step` with RGB-D
observations, interleaved in blocks of 20 frames, reported per wall second and per CPU second
(the latter less sensitive to other processes' load), at 64 / 128 / 224 px, in 1 process and in
2 processes at once (each with its own scene, started together behind a barrier). Also house
generation + World construction time (mean over several houses) and the resident memory one
environment adds. The last printed line is one JSON object (raw_fps_128, env_fps_128,
env_over_raw_128, parallel_speedup_128, gen_s_per_house, env_mem_mb, ...).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from typing import Any

import numpy as np
import pybullet as p
from tqdm import tqdm

from vlv.sim.agent import Pose
from vlv.sim.classes import CAMERA_HEIGHT, FORWARD, HFOV_DEG, LEFT, RIGHT
from vlv.sim.env import ObjectNavEnv
from vlv.sim.generate import generate_house
from vlv.sim.house import House
from vlv.sim.scene import _LIGHT, Scene, camera_vectors
from vlv.sim.world import World

SIZES = (64, 128, 224)
FRAMES = {64: 400, 128: 240, 224: 100}
ACTION_P = (0.6, 0.2, 0.2)   # forward, left, right (STOP would end the episode)


def rss_mb() -> float:
    """Resident set size of this process in MiB (Linux /proc)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def bench_house(seed: int) -> House:
    """The benchmark's generated house."""
    return generate_house(seed)


def run_pair(house: House, size: int, n: int, seed: int, block: int = 20) -> dict[str, float]:
    """Wall and CPU seconds of n env steps (random moves) and of n bare getCameraImage calls that
    replay the same poses, interleaved in blocks so that load changes hit both alike."""
    env = ObjectNavEnv(houses=[house], img_size=size, max_steps=10 ** 9)
    env.reset(seed=seed)
    scene = Scene(house, size)
    cid, proj = scene.client, scene.projection(size, HFOV_DEG)
    actions = np.random.default_rng(seed).choice([FORWARD, LEFT, RIGHT], size=n, p=ACTION_P)
    tot = {"env": 0.0, "env_cpu": 0.0, "raw": 0.0, "raw_cpu": 0.0}
    for start in range(0, n, block):
        poses: list[Pose] = []
        w0, c0 = time.perf_counter(), time.process_time()
        for a in actions[start:start + block]:
            _, _, term, trunc, _ = env.step(int(a))
            assert env.pose is not None  # set by reset()
            poses.append(env.pose)
            if term or trunc:
                env.reset()
        tot["env"] += time.perf_counter() - w0
        tot["env_cpu"] += time.process_time() - c0
        views = [p.computeViewMatrix(*camera_vectors(q.x, q.y, q.yaw, CAMERA_HEIGHT, 0.0, 0.0),
                                     physicsClientId=cid) for q in poses]
        w0, c0 = time.perf_counter(), time.process_time()
        for v in views:
            p.getCameraImage(size, size, v, proj, shadow=0, renderer=p.ER_TINY_RENDERER,
                             physicsClientId=cid, **_LIGHT)
        tot["raw"] += time.perf_counter() - w0
        tot["raw_cpu"] += time.process_time() - c0
    env.close()
    scene.close()
    return tot


def _worker(house: House, size: int, n: int, seed: int, barrier, queue) -> None:
    """One of the parallel processes: the interleaved env / raw run, started behind the barrier."""
    ObjectNavEnv(houses=[house], img_size=size).close()       # warm imports outside the timing
    barrier.wait()
    t = run_pair(house, size, n, seed)
    queue.put((t["env"], t["raw"]))


def run_parallel(house: House, size: int, n: int, seed: int, procs: int = 2) -> tuple[float, float]:
    """Aggregate (env fps, raw fps) of `procs` processes running at once (total frames / slowest time)."""
    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(procs), ctx.Queue()
    workers = [ctx.Process(target=_worker, args=(house, size, n, seed + k, barrier, queue))
               for k in range(procs)]
    for w in workers:
        w.start()
    res = [queue.get(timeout=600) for _ in workers]
    for w in workers:
        w.join()
    return procs * n / max(r[0] for r in res), procs * n / max(r[1] for r in res)


def _memory_worker(house: House, size: int, queue) -> None:
    queue.put(env_memory_here(house, size))


def env_memory(house: House, size: int = 128) -> float:
    """MiB of resident memory one environment adds after reset and 50 steps, measured in a fresh
    (spawned) process so that memory freed by earlier work cannot hide it."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_memory_worker, args=(house, size, queue))
    proc.start()
    mem = queue.get(timeout=300)
    proc.join()
    return mem


def env_memory_here(house: House, size: int = 128) -> float:
    """MiB of resident memory one environment adds to this process after reset and 50 steps."""
    before = rss_mb()
    env = ObjectNavEnv(houses=[house], img_size=size)
    env.reset(seed=0)
    for a in np.random.default_rng(0).choice(3, size=50):
        env.step(int(a))
    after = rss_mb()
    env.close()
    return after - before


def gen_time(first_seed: int, n: int, size: int = 128) -> float:
    """Mean seconds per house for generate_house + World construction (grid and scene)."""
    t0 = time.perf_counter()
    for s in tqdm(range(first_seed, first_seed + n), desc="generate + World"):
        World(bench_house(s), img_size=size).close()
    return (time.perf_counter() - t0) / n


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench sim", description=__doc__.splitlines()[0])
    ap.add_argument("--house-seed", type=int, default=0, help="seed of the benchmark house")
    ap.add_argument("--frames", type=float, default=1.0, help="scale the number of frames per size")
    ap.add_argument("--gen-houses", type=int, default=10, help="houses timed for generation")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    args = ap.parse_args(argv)
    if args.frames <= 0 or args.gen_houses <= 0 or min(args.sizes) <= 0:
        raise SystemExit("--frames, --gen-houses and --sizes must be positive")
    house = bench_house(args.house_seed)
    mem = env_memory(house)
    print(f"house seed {house.seed}: {len(house.rooms)} rooms, {len(house.objects)} objects; "
          f"one env adds {mem:.1f} MiB RSS")
    out: dict[str, Any] = {"bench": "sim", "env_mem_mb": round(mem, 2)}
    run_pair(house, 32, 20, 0)                                  # warm-up
    for size in tqdm(args.sizes, desc="sizes"):
        n = max(int(FRAMES.get(size, 100) * args.frames), 10)
        t = run_pair(house, size, n, args.house_seed)
        env2, raw2 = run_parallel(house, size, n, args.house_seed)
        env1, raw1 = n / t["env"], n / t["raw"]
        raw_cpu, env_cpu = n / t["raw_cpu"], n / t["env_cpu"]
        print(f"{size:4d} px, per CPU second: raw {raw_cpu:7.1f} fps, env {env_cpu:7.1f} fps")
        print(f"{size:4d} px: raw {raw1:7.1f} fps, env {env1:7.1f} fps (env/raw {env1 / raw1:.2f}); "
              f"2 procs: raw {raw2:7.1f} fps ({raw2 / raw1:.2f}x), env {env2:7.1f} fps ({env2 / env1:.2f}x)")
        out.update({
            f"raw_fps_{size}": round(raw1, 1), f"env_fps_{size}": round(env1, 1),
            f"env_over_raw_{size}": round(env1 / raw1, 3), f"raw_fps_2proc_{size}": round(raw2, 1),
            f"env_fps_2proc_{size}": round(env2, 1), f"parallel_speedup_{size}": round(env2 / env1, 3),
            f"raw_parallel_speedup_{size}": round(raw2 / raw1, 3),
            f"raw_cpu_fps_{size}": round(raw_cpu, 1), f"env_cpu_fps_{size}": round(env_cpu, 1),
        })
    gen = gen_time(args.house_seed + 1000, args.gen_houses)
    print(f"house generation + World construction: {gen:.3f} s per house (mean of {args.gen_houses})")
    out["gen_s_per_house"] = round(gen, 4)
    print(json.dumps(out, sort_keys=True))
    return out


if __name__ == "__main__":
    main()
