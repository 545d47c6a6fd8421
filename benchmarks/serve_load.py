"""Load and fault benchmark: the litellm backbone against an in-process navharness-serve.

    python benchmarks/serve_load.py --calls 64 --concurrency 16 --latency-ms 200 --fault-rate 0.2 --frames 8

Every call sends a long system prompt, `--frames` camera-like JPEG frames and a distinct last
message, so prefix caching and image counting are exercised. Reports wall time, throughput,
latency percentiles, retries, failures and the summed usage. Bounded: --calls requests at most
(times the retries), each attempt at most --timeout-s.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import statistics
import time
from dataclasses import dataclass

import cv2
import numpy as np

from navharness import registry
from navharness.backbone import BackboneError, Completion
from navharness.serve import serve_in_background
from navharness.usage import Usage


@dataclass
class _EchoConfig:
    name: str = "bench_echo"


class _Echo:
    model = "bench_echo"

    async def complete(self, messages, *, tools=None, temperature=None, seed=None):
        return Completion(text=json.dumps({"calls": [{"tool": "forward", "n": 2}], "seen": len(messages)}), usage=Usage())

    async def aclose(self):
        pass


registry.register("backbone", "bench_echo", config=_EchoConfig)(lambda cfg: _Echo())


def frame(seed: int) -> str:
    rng = np.random.default_rng(seed)
    img = np.repeat(np.linspace(40, 220, 640, dtype=np.uint8)[None, :, None], 480, 0).repeat(3, 2)
    for _ in range(8):
        x, y = rng.integers(0, 580), rng.integers(0, 420)
        img[y : y + 60, x : x + 60] = rng.integers(0, 255, 3)
    return "data:image/jpeg;base64," + base64.b64encode(cv2.imencode(".jpg", img)[1].tobytes()).decode()


async def run(args: argparse.Namespace) -> dict:
    system = {"role": "system", "content": " ".join(f"rule {i}: follow the corridor." for i in range(300))}
    frames = [{"type": "image_url", "image_url": {"url": frame(i)}} for i in range(args.frames)]
    async with serve_in_background(
        args.backbone, latency_ms=args.latency_ms, fault_rate=args.fault_rate, fault_timeout_s=args.timeout_s * 2,
        retry_after_s=0.2, seed=args.seed,
    ) as server:
        bb = registry.build("backbone", {
            "name": "litellm", "model": "hosted_vllm/bench", "api_base": server.url, "require_api_key": False,
            "concurrency": args.concurrency, "timeout_s": args.timeout_s, "max_retries": args.max_retries,
            "backoff_base_s": 0.1, "backoff_max_s": 1.0,
        })
        await bb.complete([{"role": "user", "content": "warm up"}])

        async def one(i: int):
            t0 = time.monotonic()
            msgs = [system, {"role": "user", "content": [{"type": "text", "text": "step"}] + frames},
                    {"role": "user", "content": f"call {i}"}]
            try:
                c = await bb.complete(msgs)
                return time.monotonic() - t0, c.retries, c.usage, None
            except BackboneError as err:
                return time.monotonic() - t0, err.retries, err.usage, str(err)[:120]

        t0 = time.monotonic()
        results = await asyncio.gather(*(one(i) for i in range(args.calls)))
        wall = time.monotonic() - t0
        await bb.aclose()
        stats = server.stats
    lat = sorted(r[0] for r in results)
    usage = sum((r[2] for r in results), Usage())
    return {
        "calls": args.calls, "wall_s": round(wall, 3), "calls_per_s": round(args.calls / wall, 2),
        "latency_p50_s": round(statistics.median(lat), 3), "latency_p95_s": round(lat[int(0.95 * (len(lat) - 1))], 3),
        "retries": sum(r[1] for r in results), "failures": sum(r[3] is not None for r in results),
        "server_requests": stats.requests, "server_max_in_flight": stats.max_in_flight, "faults": dict(stats.faults),
        "input_tokens": usage.input_tokens, "cached_tokens": usage.cached_tokens, "output_tokens": usage.output_tokens,
        "usage_complete": usage.complete,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--backbone", default="bench_echo", help="backbone behind the server (default: a trivial echo)")
    p.add_argument("--calls", type=int, default=64)
    p.add_argument("--concurrency", type=int, default=16)
    p.add_argument("--latency-ms", type=float, default=200.0)
    p.add_argument("--fault-rate", type=float, default=0.0)
    p.add_argument("--frames", type=int, default=8)
    p.add_argument("--timeout-s", type=float, default=2.0)
    p.add_argument("--max-retries", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    print(json.dumps(asyncio.run(run(p.parse_args())), indent=2))


if __name__ == "__main__":
    main()
