"""A short, self-contained multi-agent PPO in PyTorch (CleanRL style) on
dlrc's vector environment, judged by dlrc's verifier.

    pip install ./python torch
    python examples/python/ppo_torch.py --iterations 60

One actor is shared by the UAVs (the agent id is in the observation), with
a masked categorical per action head (device, heading, speed); the critic
reads the centralised state and learns the team's return. After training,
the greedy policy flies one episode in `dlrc.parallel_env`; its schedule is
verified by `dlrc.verify` exactly as a built-in method's, and compared with
the scripted lane policy (`lane-greedy`).
"""

from __future__ import annotations

import argparse
import pathlib
import time
from typing import List, Optional, Sequence, Tuple

import numpy as np
import torch
import torch.nn as nn

import dlrc

REPO = pathlib.Path(__file__).resolve().parents[2]


def layer(i: int, o: int, std: float = float(np.sqrt(2))) -> nn.Linear:
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.zeros_(lin.bias)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim: int, state_dim: int, heads: Sequence[int], hidden: int = 128) -> None:
        super().__init__()
        self.heads = list(heads)
        self.actor = nn.Sequential(layer(obs_dim, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(), layer(hidden, sum(heads), 0.01))
        self.critic = nn.Sequential(layer(state_dim, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(), layer(hidden, 1, 1.0))

    def value(self, state: torch.Tensor) -> torch.Tensor:
        v: torch.Tensor = self.critic(state).squeeze(-1)
        return v

    def dist(self, obs: torch.Tensor, masks: torch.Tensor) -> List[torch.distributions.Categorical]:
        """One masked categorical per head."""
        logits = torch.split(self.actor(obs), self.heads, dim=-1)
        ms = torch.split(masks, self.heads, dim=-1)
        return [torch.distributions.Categorical(logits=lg.masked_fill(~m, -1e9)) for lg, m in zip(logits, ms)]

    def act(
        self, obs: torch.Tensor, masks: torch.Tensor, action: Optional[torch.Tensor] = None, greedy: bool = False
    ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        ds = self.dist(obs, masks)
        if action is None:
            action = torch.stack([d.probs.argmax(-1) if greedy else d.sample() for d in ds], dim=-1)
        logp = torch.stack([d.log_prob(action[..., k]) for k, d in enumerate(ds)]).sum(0)
        ent = torch.stack([d.entropy() for d in ds]).sum(0)
        return action, logp, ent


def greedy_episode(agent: Agent, inst: dlrc.Instance) -> dlrc.ParallelEnv:
    env = dlrc.parallel_env(inst, method="mappo")
    obs, _ = env.reset(seed=0)
    while env.agents:
        o = torch.tensor(np.stack([obs[a]["observation"] for a in env.agents]))
        m = torch.tensor(np.stack([np.concatenate(obs[a]["action_mask"]) for a in env.agents]).astype(bool))
        with torch.no_grad():
            a, _, _ = agent.act(o, m, greedy=True)
        obs, *_ = env.step({ag: a[k].numpy() for k, ag in enumerate(env.agents)})
    return env


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(REPO / "scenarios/quickstart.dlr"))
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=128, help="rollout length per environment")
    p.add_argument("--iterations", type=int, default=60)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatches", type=int, default=4)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--entropy", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()

    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    inst = dlrc.compile(args.scenario)[0]
    env = dlrc.VecEnv(inst, args.envs, seed=args.seed)
    n, M, T = env.num_envs, env.num_agents, args.steps
    agent = Agent(env.obs_dim, env.state_dim, env.heads)
    opt = torch.optim.Adam(agent.parameters(), lr=args.lr, eps=1e-5)

    obs_b = torch.zeros(T, n, M, env.obs_dim)
    mask_b = torch.zeros(T, n, M, sum(env.heads), dtype=torch.bool)
    state_b = torch.zeros(T, n, env.state_dim)
    act_b = torch.zeros(T, n, M, 3, dtype=torch.long)
    logp_b = torch.zeros(T, n, M)
    rew_b = torch.zeros(T, n)
    done_b = torch.zeros(T, n)
    val_b = torch.zeros(T, n)

    obs0, masks0 = env.reset()
    obs, masks = torch.tensor(obs0), torch.tensor(masks0.astype(bool))
    state = torch.tensor(env.state())
    energies: List[float] = []
    start = time.time()
    for it in range(1, args.iterations + 1):
        for t in range(T):
            obs_b[t], mask_b[t], state_b[t] = obs, masks, state
            with torch.no_grad():
                a, logp, _ = agent.act(obs, masks)
                val_b[t] = agent.value(state)
            act_b[t], logp_b[t] = a, logp
            o, m, r, term, trunc, info = env.step(a.numpy())
            rew_b[t] = torch.tensor(r, dtype=torch.float32)
            done_b[t] = torch.tensor(term | trunc, dtype=torch.float32)
            energies += [float(e) for e in info["episode_energy_j"] if not np.isnan(e)]
            obs, masks, state = torch.tensor(o), torch.tensor(m.astype(bool)), torch.tensor(env.state())
        with torch.no_grad():
            nxt = agent.value(state)
            adv = torch.zeros(T, n)
            last = torch.zeros(n)
            for t in reversed(range(T)):
                v_next = nxt if t == T - 1 else val_b[t + 1]
                live = 1.0 - done_b[t]
                delta = rew_b[t] + args.gamma * v_next * live - val_b[t]
                last = delta + args.gamma * args.gae_lambda * live * last
                adv[t] = last
            ret = adv + val_b
        # Every agent-step is a sample; the team's advantage is each UAV's.
        b_obs, b_mask, b_act, b_logp = (x.reshape(T * n * M, *x.shape[3:]) for x in (obs_b, mask_b, act_b, logp_b))
        b_adv = adv.unsqueeze(-1).expand(T, n, M).reshape(-1)
        b_state, b_ret = state_b.reshape(T * n, -1), ret.reshape(-1)
        size = T * n * M
        for _ in range(args.epochs):
            perm = torch.randperm(size)
            for mb in perm.chunk(args.minibatches):
                _, logp, ent = agent.act(b_obs[mb], b_mask[mb], b_act[mb])
                ratio = (logp - b_logp[mb]).exp()
                a = b_adv[mb]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg = -torch.min(ratio * a, ratio.clamp(1 - args.clip, 1 + args.clip) * a).mean()
                sv = mb // M  # the (slot, env) row of each agent-step
                v_loss = 0.5 * (agent.value(b_state[sv]) - b_ret[sv]).pow(2).mean()
                loss = pg - args.entropy * ent.mean() + 0.5 * v_loss
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                opt.step()
        recent = energies[-2 * n :]
        shown = f"{np.mean(recent) / 1e3:.2f} kJ over the last {len(recent)} episodes" if recent else "no episode ended yet"
        print(f"iteration {it:3d}: {len(energies)} episodes, {shown}, {time.time() - start:.0f} s", flush=True)

    flown = greedy_episode(agent, inst)
    schedule = flown.schedule()
    report = dlrc.verify(schedule, inst)
    lane = dlrc.solve(inst, method="lane-greedy")["schedule"]["summary"]["total_energy_j"]
    s = schedule["summary"]
    print(
        f"greedy policy: {s['total_energy_j'] / 1e3:.2f} kJ, {s['devices_collected']}/{s['devices_total']} devices, "
        f"verified: {'ok' if report['ok'] else report['violations'][:3]}; lane-greedy: {lane / 1e3:.2f} kJ"
    )
    return 0 if float(report["recomputed_energy_j"]) > 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
