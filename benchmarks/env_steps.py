"""Primitive steps per second: the embedded env against stock MiniWorld, in the same process.

    /work/venv/bin/python benchmarks/env_steps.py [--width 640 --height 480 --steps 1000]

Each step renders one observation in both (the embedded env with one primitive per step() call;
longer batches render only once, shown separately). The rows run in short alternating chunks so
that load from other processes hits them alike.
"""

from __future__ import annotations

import argparse
import sys
import time

import pyglet

pyglet.options["headless"] = True  # before miniworld is imported


def stock_steps(env, steps: int, rng) -> float:
    """Seconds for `steps` random primitives in a stock MiniWorld env (each renders a frame)."""
    actions = [env.actions.turn_left, env.actions.turn_right, env.actions.move_forward, env.actions.move_forward]
    t = time.perf_counter()
    for _ in range(steps):
        env.step(actions[rng.randrange(4)])
    return time.perf_counter() - t


class EmbeddedWalker:
    """Random primitives in open embedded episodes, `batch` per step() call, episodes interleaved."""

    def __init__(self, environment, episodes, batch: int):
        from navharness.types import Action

        self.actions = [Action.LEFT, Action.RIGHT, Action.FORWARD, Action.FORWARD]
        self.envs = [environment.open(e) for e in episodes]
        for e in self.envs:
            e.reset()
        self.batch, self.calls = batch, 0

    def steps(self, steps: int, rng) -> float:
        t = time.perf_counter()
        for _ in range(steps // self.batch):
            e = self.envs[self.calls % len(self.envs)]
            if e.step([self.actions[rng.randrange(4)] for _ in range(self.batch)])[1].terminated:
                e.reset()
            self.calls += 1
        return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--steps", type=int, default=1000, help="steps per row")
    ap.add_argument("--stock", default="MiniWorld-Hallway-v0")
    a = ap.parse_args(argv)

    import contextlib
    import io
    import random

    import gymnasium as gym
    import miniworld  # noqa: F401 - registers the gym ids

    from navharness.plugins.envs.embedded.environment import EmbeddedEnvConfig, EmbeddedEnvironment

    rng = random.Random(0)
    with contextlib.redirect_stdout(io.StringIO()):
        stock = gym.make(a.stock, obs_width=a.width, obs_height=a.height).unwrapped
        stock.reset(seed=0)
    environment = EmbeddedEnvironment(EmbeddedEnvConfig(width=a.width, height=a.height, num_houses=2, episodes_per_house=3,
                                                        move_budget=10**9))
    episodes = environment.episodes()
    mixed = [episodes[0], episodes[3], episodes[1]]  # two of them in house 0, one in house 1

    walkers = {"embedded": EmbeddedWalker(environment, episodes[:1], 1),
               "embedded x3": EmbeddedWalker(environment, mixed, 1),
               "embedded batch 8": EmbeddedWalker(environment, episodes[:1], 8)}
    for w in walkers.values():
        w.steps(40, rng)  # build the houses' display lists, warm the GL pipeline
    stock_steps(stock, 40, rng)
    # Short alternating chunks, so that load from other processes hits all rows alike.
    chunk = 50
    seconds = {"stock": 0.0, **{k: 0.0 for k in walkers}}
    for _ in range(max(1, a.steps // chunk)):
        seconds["stock"] += stock_steps(stock, chunk, rng)
        for k, w in walkers.items():
            seconds[k] += w.steps(chunk, rng)
    total = max(1, a.steps // chunk) * chunk
    rate = {k: total / v for k, v in seconds.items()}
    print(f"primitive steps/s at {a.width}x{a.height} ({total} steps each, in alternating chunks of {chunk})")
    rows = [(f"stock MiniWorld ({a.stock})", "stock"), ("embedded, 1 episode, 1 primitive per step()", "embedded"),
            ("embedded, 3 interleaved episodes (2 houses)", "embedded x3"), ("embedded, batches of 8 (one frame per batch)", "embedded batch 8")]
    for label, key in rows:
        ratio = f"  ({rate[key] / rate['stock']:.2f}x stock)" if key != "stock" else ""
        print(f"  {label:46s} {rate[key]:7.1f}{ratio}")
    environment.close()
    stock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
