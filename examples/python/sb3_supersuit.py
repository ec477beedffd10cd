"""dlrc's environment in a standard training library: Stable-Baselines3's
PPO through SuperSuit's vector environments, judged by dlrc's verifier.

    pip install ./python torch stable-baselines3 supersuit
    python examples/python/sb3_supersuit.py --iterations 20

`dlrc.parallel_env(..., obs="flat")` gives every UAV one `Box` observation
(its observation, then the three action masks as 0/1) and keeps every UAV
until the episode ends, which is what SuperSuit's
`pettingzoo_env_to_vec_env_v1` needs; `concat_vec_envs_v1` stacks copies of
it into one Stable-Baselines3 `VecEnv` (the agents share one policy, the
usual parameter sharing). SB3's PPO has no action masks, and dlrc refuses a
masked action, so `MaskProjected` replaces each head's masked choice by the
allowed entry nearest to it (read from the mask in the observation the
choice was made on): the policy learns through the projection, as it would
through any environment constraint. After training, the deterministic
policy flies one episode; its schedule is verified by `dlrc.verify` exactly
as a built-in method's, and compared with the scripted lane policy
(`lane-greedy`). A few iterations learn little: this shows the plumbing,
not a result.
"""

from __future__ import annotations

import argparse
import pathlib
import time
from typing import Any, Dict, Tuple

import numpy as np
import numpy.typing as npt
import supersuit as ss
from pettingzoo.utils import BaseParallelWrapper
from stable_baselines3 import PPO
from stable_baselines3.common.utils import set_random_seed

import dlrc

REPO = pathlib.Path(__file__).resolve().parents[2]

Actions = Dict[str, npt.NDArray[np.int64]]


def project(action: npt.ArrayLike, mask: npt.NDArray[np.float32], heads: Tuple[int, ...]) -> npt.NDArray[np.int64]:
    """Each head's choice if its mask allows it, else the allowed entry
    nearest to it (the lower one on a tie)."""
    out = np.asarray(action, dtype=np.int64).reshape(len(heads)).copy()
    off = 0
    for h, n in enumerate(heads):
        allowed = np.flatnonzero(mask[off : off + n] > 0.5)
        if allowed.size and not mask[off + int(np.clip(out[h], 0, n - 1))] > 0.5:
            out[h] = allowed[np.argmin(np.abs(allowed - out[h]))]
        off += n
    return out


class MaskProjected(BaseParallelWrapper):  # type: ignore[misc]
    """A flat `dlrc.parallel_env` whose masked action choices are projected
    onto the masks (`project`), for learners without action masks."""

    def __init__(self, env: dlrc.ParallelEnv) -> None:
        super().__init__(env)
        self._heads: Tuple[int, ...] = tuple(env.heads)
        self._last: Dict[str, npt.NDArray[np.float32]] = {}

    def _masks_of(self, agent: str) -> npt.NDArray[np.float32]:
        return self._last[agent][-sum(self._heads) :]

    def reset(self, seed: int | None = None, options: Dict[str, Any] | None = None) -> Tuple[Any, Any]:
        obs, infos = self.env.reset(seed=seed, options=options)
        self._last = dict(obs)
        return obs, infos

    def step(self, actions: Dict[str, Any]) -> Tuple[Any, Any, Any, Any, Any]:
        fixed: Actions = {a: project(x, self._masks_of(a), self._heads) for a, x in actions.items()}
        obs, rewards, terms, truncs, infos = self.env.step(fixed)
        self._last = dict(obs)
        return obs, rewards, terms, truncs, infos


def make(inst: dlrc.Instance) -> MaskProjected:
    return MaskProjected(dlrc.parallel_env(inst, obs="flat"))


def fly(model: PPO, inst: dlrc.Instance) -> dlrc.ParallelEnv:
    """One episode of the deterministic policy; the environment, with its
    schedule."""
    env = make(inst)
    obs, _ = env.reset(seed=0)
    while env.agents:
        acts = {a: model.predict(obs[a], deterministic=True)[0] for a in env.agents}
        obs, *_ = env.step(acts)
    flown: dlrc.ParallelEnv = env.unwrapped
    return flown


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=str(REPO / "scenarios/quickstart.dlr"))
    p.add_argument("--iterations", type=int, default=20, help="PPO rollouts of --steps steps per environment copy")
    p.add_argument("--copies", type=int, default=2, help="environment copies stacked by concat_vec_envs_v1")
    p.add_argument("--steps", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    inst = dlrc.compile(args.scenario)[0]
    venv = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(make(inst)), args.copies, num_cpus=0, base_class="stable_baselines3"
    )
    # Seeded here, not through `PPO(seed=...)`: that calls the vector
    # env's `seed()`, which SuperSuit's concatenated env no longer has (the
    # environment itself is deterministic; its seed only keys the spaces'
    # sampling).
    set_random_seed(args.seed)
    model = PPO("MlpPolicy", venv, n_steps=args.steps, batch_size=64, n_epochs=4, verbose=0)
    start = time.time()
    model.learn(total_timesteps=args.iterations * args.steps * venv.num_envs)
    print(f"trained {model.num_timesteps} agent-steps in {time.time() - start:.1f} s", flush=True)

    flown = fly(model, inst)
    schedule = flown.schedule()
    report = dlrc.verify(schedule, inst)
    lane = dlrc.solve(inst, method="lane-greedy")["schedule"]["summary"]["total_energy_j"]
    s = schedule["summary"]
    print(
        f"deterministic policy: {s['total_energy_j'] / 1e3:.2f} kJ, {s['devices_collected']}/{s['devices_total']} devices, "
        f"verified: {'ok' if report['ok'] else report['violations'][:3]}; lane-greedy: {lane / 1e3:.2f} kJ"
    )
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
