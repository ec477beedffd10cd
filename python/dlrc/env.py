"""The paper's multi-agent MDP (section IV) as a PettingZoo `ParallelEnv`
and as a vector of environments stepped in Rust.

The MDP is the one `dlrc train` trains in: the environment of `mappo`,
`drl-sc` (its separate radar) or `lane-greedy`, with the scenario's
options for that method (`solver mappo { ... }`). Each UAV's action has
three heads (device to collect, heading, speed), `MultiDiscrete`; the
observation is a dict with the `observation` vector and an `action_mask`
per head (a tuple of int8 arrays, what `MultiDiscrete.sample(mask=...)`
takes). The masks see the other UAVs where they are; the environment
then makes the moves safe in turn, as for every method.

The MDP is deterministic given the scenario (its channel draws are keyed
by the scenario's `seed`, which `dlrc.compile(..., set={"seed": ...})`
changes); `reset(seed=...)` seeds the action spaces' sampling.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any, Dict, List, Tuple, Union

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv as _ParallelEnv

from . import _dlrc

if TYPE_CHECKING:
    from . import Instance

#: What names an instance: an `Instance`, or a path that compiles to one.
InstanceLike = Union["Instance", str, "os.PathLike[str]"]
#: An agent's observation: a dict (`obs="dict"`) or one array (`"flat"`).
Obs = Any
Info = Dict[str, Any]

__all__ = ["ParallelEnv", "VecEnv", "parallel_env"]

#: The reward's terms, in the order `infos[agent]["reward_terms"]` lists them.
REWARD_TERMS = ("collect", "qos", "energy", "distance", "terminal")


def _as_instance(instance: InstanceLike) -> Instance:
    from . import Instance, _instance

    return instance if isinstance(instance, Instance) else _instance(instance)


def _raw_instance(instance: InstanceLike) -> _dlrc.Instance:
    return _as_instance(instance)._raw


class ParallelEnv(_ParallelEnv[str, Obs, npt.NDArray[np.int64]]):
    """The MDP of `method` on one compiled instance, one agent per UAV
    (`uav_1` ... `uav_M`). The reward is the team's, given to every UAV
    still flying; a UAV that lands is terminated; the budget running out
    truncates every UAV left. `state()` is the centralised critic's input,
    `render()` the trajectory map so far (RGB) with `render_mode="rgb_array"`
    (None, the default as in Gymnasium, renders nothing), and once the episode is
    over `schedule()` is its schedule, which `dlrc.verify` and
    `dlrc export` accept."""

    metadata = {"name": "dlrc_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(
        self,
        instance: InstanceLike,
        method: str = "mappo",
        seed: int | None = None,
        render_mode: str | None = None,
        obs: str = "dict",
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if obs not in ("dict", "flat"):
            raise ValueError(f"obs must be 'dict' or 'flat', got {obs!r}")
        #: `flat`: one Box per agent (the observation, then the three masks
        #: as 0/1), and every agent stays until the episode ends (the "black
        #: death" convention vector-env libraries need): a landed UAV's
        #: observation is zeros, its mask allows only hovering, its action
        #: is ignored and its reward is 0.
        self.obs_mode = obs
        self._instance = _as_instance(instance)
        self._raw = _dlrc.RawEnv(self._instance._raw, method)
        #: The joint actions of this episode so far: a pickle replays them.
        self._joints: list[np.ndarray] = []
        agents, heads, obs_dim, state_dim = self._raw.dims
        self.render_mode = render_mode
        self.method = method
        self.possible_agents = [f"uav_{u + 1}" for u in range(agents)]
        self.agents: list[str] = []
        self._index = {a: u for u, a in enumerate(self.possible_agents)}
        self.heads = tuple(heads)
        nd, nh, ns = self.heads
        flat = spaces.Box(-np.inf, np.inf, (obs_dim + nd + nh + ns,), np.float32)
        self._obs_spaces = {
            a: flat
            if obs == "flat"
            else spaces.Dict(
                {
                    "observation": spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32),
                    "action_mask": spaces.Tuple((spaces.MultiBinary(nd), spaces.MultiBinary(nh), spaces.MultiBinary(ns))),
                }
            )
            for a in self.possible_agents
        }
        self._act_spaces = {a: spaces.MultiDiscrete(list(self.heads)) for a in self.possible_agents}
        self.state_space = spaces.Box(-np.inf, np.inf, (state_dim,), np.float32)
        self._hover = np.array([nd - 1, 0, 0], dtype=np.int64)
        # A landed UAV's masks under `obs="flat"`: the hover action alone.
        self._dead_mask = np.zeros(nd + nh + ns, dtype=np.float32)
        self._dead_mask[[nd - 1, nd, nd + nh]] = 1.0
        self._obs_dim = obs_dim
        #: The UAVs still flying (under `flat`, `agents` keeps the others).
        self._live: list[str] = []
        self._seed = seed
        self._started = False

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's observation space (a `Dict`, or a `Box` under `obs="flat"`)."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.MultiDiscrete:
        """The agent's three heads: device, heading, speed."""
        return self._act_spaces[agent]

    def _observations(self) -> Dict[str, Obs]:
        obs, masks = self._raw.observe()
        nd, nh, _ = self.heads
        out: Dict[str, Obs] = {}
        for a in self.agents:
            u = self._index[a]
            if self.obs_mode == "flat":
                if a in self._live:
                    out[a] = np.concatenate([obs[u], masks[u].astype(np.float32)])
                else:
                    out[a] = np.concatenate([np.zeros(self._obs_dim, np.float32), self._dead_mask])
                continue
            m = masks[u].astype(np.int8)
            out[a] = {"observation": obs[u], "action_mask": (m[:nd], m[nd : nd + nh], m[nd + nh :])}
        return out

    def reset(
        self, seed: int | None = None, options: Dict[str, Any] | None = None
    ) -> Tuple[Dict[str, Obs], Dict[str, Info]]:
        """Starts an episode: every agent's observation and an empty info.
        `seed` seeds the spaces' sampling (each agent its own stream)."""
        seed = self._seed if seed is None and not self._started else seed
        if seed is not None:
            for a, s in zip(self.possible_agents, agent_seeds(seed, len(self.possible_agents))):
                self._act_spaces[a].seed(s)
                self._obs_spaces[a].seed(s)
        self._started = True
        self._raw.reset()
        self._joints = []
        self.agents = self.possible_agents[:]
        self._live = self.possible_agents[:]
        return self._observations(), {a: {} for a in self.agents}

    def step(
        self, actions: Dict[str, Any]
    ) -> Tuple[Dict[str, Obs], Dict[str, float], Dict[str, bool], Dict[str, bool], Dict[str, Info]]:
        """One slot: every live agent's action (3 integers within its
        masks); observations, rewards (the team's), terminations,
        truncations and infos (`reward_terms`; `live` under `obs="flat"`)."""
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() before step()")
        if not isinstance(actions, dict):
            raise TypeError(
                f"actions is a dict {{agent: action}} (an action is 3 integers), got {type(actions).__name__}"
            )
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions for agents not in the episode: {sorted(unknown)}")
        joint = np.tile(self._hover, (len(self.possible_agents), 1))
        for a in self._live:
            if a not in actions:
                raise ValueError(f"{a}: no action (every live agent acts each step)")
            x = np.asarray(actions[a])
            if x.shape != (3,) or not np.issubdtype(x.dtype, np.integer):
                raise ValueError(f"{a}: an action is 3 integers (device, heading, speed), got {actions[a]!r}")
            joint[self._index[a]] = x
        reward, terms, done, truncated = self._raw.step(joint)
        self._joints.append(joint)
        landed = self._raw.landed()
        live = self._live
        self._live = [a for a in live if not (done or truncated or landed[self._index[a]])]
        if self.obs_mode == "flat":
            # Every agent stays until the episode ends, then all end.
            over = not self._live
            obs = self._observations()
            rewards = {a: (reward if a in live else 0.0) for a in self.agents}
            terminations = {a: bool(over and not truncated) for a in self.agents}
            truncations = {a: bool(over and truncated) for a in self.agents}
            infos = {a: {"reward_terms": dict(zip(REWARD_TERMS, terms)), "live": a in live} for a in self.agents}
            if over:
                self.agents = []
            return obs, rewards, terminations, truncations, infos
        obs = self._observations()
        rewards = {a: reward for a in live}
        terminations = {a: bool(done or landed[self._index[a]]) for a in live}
        truncations = {a: bool(truncated) for a in live}
        infos = {a: {"reward_terms": dict(zip(REWARD_TERMS, terms))} for a in live}
        self.agents = list(self._live)
        return obs, rewards, terminations, truncations, infos

    def state(self) -> npt.NDArray[np.float32]:
        """The centralised critic's input."""
        return self._raw.state()

    def __getstate__(self) -> Dict[str, Any]:
        # The simulator is rebuilt from the instance and this episode's
        # joint actions (it is deterministic); the spaces carry their
        # sampling streams.
        keep = ("_instance", "method", "render_mode", "obs_mode", "_seed", "_started", "agents", "_live", "_joints")
        state = {k: self.__dict__[k] for k in keep}
        state["spaces"] = (self._act_spaces, self._obs_spaces)
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        ParallelEnv.__init__(
            self, state["_instance"], state["method"], state["_seed"], state["render_mode"], state["obs_mode"]
        )
        if state["_started"]:
            self._started = True
            self._raw.reset()
            for joint in state["_joints"]:
                self._raw.step(joint)
            self._joints = list(state["_joints"])
        self.agents = list(state["agents"])
        self._live = list(state["_live"])
        self._act_spaces, self._obs_spaces = state["spaces"]

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The trajectory map so far (RGB) under `render_mode="rgb_array"`; None otherwise."""
        if self.render_mode is None:
            return None
        return _dlrc.png_to_rgb(self._raw.render_png())

    def close(self) -> None:
        """Nothing to release (the environment holds no file or window)."""
        pass

    @property
    def over(self) -> bool:
        """The episode has ended (every UAV landed, or the budget ran out)."""
        return self._raw.over

    def tally(self) -> Dict[str, float]:
        """Devices collected, UAVs landed, energy (J) and return so far."""
        d, l, e, r = self._raw.tally()
        return {"devices": d, "landed": l, "energy_j": e, "return": r}

    def positions(self) -> npt.NDArray[np.float64]:
        """Every UAV's position (m), `M x 3`."""
        return self._raw.positions()

    def schedule(self) -> Dict[str, Any]:
        """The finished episode's schedule (`dlrc-schedule/2`): its moves
        replayed on a fresh simulator under the method's name, verified
        and stamped as a built-in learner's schedule is. Raises while the
        episode is still running."""
        text, _report = self._raw.schedule()
        out: Dict[str, Any] = json.loads(text)
        return out


def agent_seeds(seed: int, agents: int) -> List[int]:
    """One seed per agent, spawned from `numpy.random.SeedSequence(seed)`:
    no two (seed, agent) pairs share a stream (seeding agent `u` with
    `seed + u` gave seed 0's second agent seed 1's first agent's stream)."""
    children = np.random.SeedSequence(int(seed)).spawn(agents)
    return [int(c.generate_state(2, np.uint64)[0] >> np.uint64(1)) for c in children]


def parallel_env(
    instance: InstanceLike,
    method: str = "mappo",
    seed: int | None = None,
    render_mode: str | None = None,
    obs: str = "dict",
) -> ParallelEnv:
    """The MDP of `method` on `instance` (an `Instance`, or a path that
    compiles to one) as a PettingZoo `ParallelEnv`."""
    return ParallelEnv(instance, method=method, seed=seed, render_mode=render_mode, obs=obs)


class VecEnv:
    """`n` environments of one MDP stepped together in Rust (rayon), with
    no Python object per agent-step. Arrays are environment-major:
    observations `n x M x obs_dim` (float32), masks `n x M x sum(heads)`
    (uint8: device, heading and speed masks side by side; `split_masks`
    cuts them), actions `n x M x 3` (int64). An environment whose episode
    ends is reset within the step; its row of `info` then holds the
    finished episode's return, energy, devices and landings."""

    def __init__(self, instance: InstanceLike, n: int, seed: int | None = None, method: str = "mappo") -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 4096:
            raise ValueError(f"n must be a whole number of environments from 1 to 4096, got {n!r}")
        self._raw = _dlrc.RawVecEnv(_raw_instance(instance), method, int(n))
        self.num_envs = self._raw.num_envs
        self.num_agents, heads, self.obs_dim, self.state_dim = self._raw.dims
        self.heads = tuple(heads)
        #: For the caller's own sampling (the MDP itself is deterministic).
        self.seed = seed
        self._cuts = np.cumsum(self.heads)[:-1]

    def reset(self) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
        """`(obs, masks)` of every environment's first slot."""
        return self._raw.reset()

    def step(
        self, actions: npt.ArrayLike
    ) -> Tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.uint8],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        Dict[str, npt.NDArray[Any]],
    ]:
        """`(obs, masks, rewards, terminated, truncated, info)`; `info` is a
        dict of `n`-arrays `episode_return`, `episode_energy_j`,
        `episode_devices`, `episode_landed` (NaN where no episode ended),
        `final_obs` (`n x M x obs_dim`: the ended episode's last
        observation, for bootstrapping at truncation; zeros elsewhere) and
        `_final_obs` (which rows hold one). Actions must be integers: a
        float array is refused, never truncated."""
        a = np.asarray(actions)
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions are integer indices (device, heading, speed), got dtype {a.dtype}")
        a = np.ascontiguousarray(a, dtype=np.int64)
        obs, masks, rewards, term, trunc, fin, last = self._raw.step(a)
        ended = ~np.isnan(fin[:, 0])
        info: Dict[str, npt.NDArray[Any]] = {
            "episode_return": fin[:, 0],
            "episode_energy_j": fin[:, 1],
            "episode_devices": fin[:, 2],
            "episode_landed": fin[:, 3],
            # Gymnasium's same-step autoreset convention: the ended
            # episode's last observation (its row of `obs` is the next
            # episode's first), with the mask of the rows that hold one.
            "final_obs": last,
            "_final_obs": ended,
        }
        return obs, masks, rewards, term, trunc, info

    def state(self) -> npt.NDArray[np.float32]:
        """Every environment's centralised state, `n x state_dim`."""
        return self._raw.state()

    def split_masks(self, masks: npt.NDArray[np.uint8]) -> Tuple[npt.NDArray[np.uint8], ...]:
        """The masks cut into the three heads' (device, heading, speed)."""
        return tuple(np.split(masks, self._cuts, axis=-1))
