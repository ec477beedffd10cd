"""The environment in vector-env libraries: `obs="flat"` (one Box per
agent, the masks in it, every agent until the episode ends) through
SuperSuit's `pettingzoo_env_to_vec_env_v1` and `concat_vec_envs_v1`."""

import numpy as np
import pytest
import dlrc

ss = pytest.importorskip("supersuit")


def test_flat_observations_lie_in_their_spaces(quickstart):
    """(PettingZoo's `parallel_api_test` samples actions without the
    masks, which this environment refuses in either mode; it runs on the
    dict mode in test_env.py.)"""
    env = dlrc.parallel_env(quickstart, obs="flat")
    obs, _ = env.reset(seed=1)
    od = env.observation_space("uav_1").shape[0] - sum(env.heads)
    rng = np.random.default_rng(1)
    while env.agents:
        for a in env.agents:
            assert env.observation_space(a).contains(obs[a]), a
        acts = {a: masked_actions(rng, obs[a][None], od, env.heads)[0] for a in env.agents}
        obs, *_ = env.step(acts)


def masked_actions(rng, obs, obs_dim, heads):
    """One action per row of `obs` (flat observations), each head drawn
    from the mask at the end of the row."""
    cuts = np.cumsum((obs_dim,) + tuple(heads))
    return np.array(
        [[rng.choice(np.flatnonzero(row[lo:hi])) for lo, hi in zip(cuts[:-1], cuts[1:])] for row in obs],
        dtype=np.int64,
    )


def test_supersuit_concat_vec_envs_steps_1000_times(quickstart):
    env = dlrc.parallel_env(quickstart, obs="flat")
    od, heads = env.observation_space("uav_1").shape[0] - sum(env.heads), env.heads
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2, num_cpus=0, base_class="gymnasium")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2 * len(env.possible_agents), od + sum(heads))
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(1000):
        obs, rewards, term, trunc, infos = venv.step(masked_actions(rng, obs, od, heads))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
        ended += int(np.sum(term | trunc))
    assert ended > 0, "no episode ended in 1,000 steps"


def test_a_flat_episode_keeps_every_agent_and_verifies(quickstart):
    env = dlrc.parallel_env(quickstart, obs="flat")
    obs, _ = env.reset(seed=2)
    od = env.observation_space("uav_1").shape[0] - sum(env.heads)
    rng = np.random.default_rng(2)
    while env.agents:
        assert env.agents == env.possible_agents
        acts = {a: masked_actions(rng, obs[a][None], od, env.heads)[0] for a in env.agents}
        obs, r, te, tr, infos = env.step(acts)
        for a in r:
            if not infos[a]["live"]:
                assert r[a] == 0.0
    report = dlrc.verify(env.schedule(), quickstart)
    assert report["ok"], report["violations"]
