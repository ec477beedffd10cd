"""Agent-steps per second of `dlrc.VecEnv` from Python, beside the Rust
bench of the same MDP (`cargo bench --bench learn -- "mappo env"`).

    RAYON_NUM_THREADS=1 python examples/python/throughput.py --envs 8

The paper corridor (30 MDs, the reduced lower layer on every chain link),
3 UAVs, uniform actions under the masks drawn in numpy; one agent-step is
one UAV in one slot (the Rust bench's element).
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np
import numpy.typing as npt

import dlrc

REPO = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--uavs", type=int, default=3)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--headings", default="tour", help="the learners' heading head: tour (default), targets or compass")
    args = p.parse_args()
    inst = dlrc.compile(
        REPO / "scenarios/paper/table3.dlr",
        set={"fleet.uavs": args.uavs, "devices.count.seed": 7, "solver.mappo.headings": args.headings},
    )[0]
    env = dlrc.VecEnv(inst, args.envs)
    rng = np.random.default_rng(0)
    obs, masks = env.reset()
    cuts = np.cumsum(env.heads)[:-1]

    def sample(masks: npt.NDArray[np.uint8]) -> npt.NDArray[np.int64]:
        # A uniform draw among the allowed entries of every head, vectorised.
        parts = np.split(masks, cuts, axis=-1)
        out: npt.NDArray[np.int64] = np.stack([np.argmax(rng.random(m.shape) * m, axis=-1) for m in parts], axis=-1)
        return out

    for _ in range(50):
        obs, masks, *_ = env.step(sample(masks))
    t = time.perf_counter()
    for _ in range(args.steps):
        obs, masks, *_ = env.step(sample(masks))
    dt = time.perf_counter() - t
    n = args.steps * env.num_envs * env.num_agents
    print(f"{n / dt:,.0f} agent-steps/s ({args.envs} envs x {env.num_agents} UAVs, {args.steps} steps, headings {args.headings})")


if __name__ == "__main__":
    main()
