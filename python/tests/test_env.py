"""The PettingZoo environment and the vector environment: the API test,
random policies under the masks on the paper corridor, equality with the
Rust environment, and errors."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import dlrc
from conftest import REPO, fixture, table3


def test_parallel_api_test_passes(quickstart):
    parallel_api_test(dlrc.parallel_env(quickstart), num_cycles=1000)


def test_parallel_api_test_passes_on_the_paper_corridor():
    parallel_api_test(dlrc.parallel_env(table3(3)), num_cycles=1000)


def test_seeding_is_reset_seed(quickstart):
    """Two environments reset with one seed sample the same masked actions
    from their spaces and run the same episode (PettingZoo's
    `parallel_seed_test` samples without the masks, which this environment
    refuses)."""

    def episode(seed):
        env = dlrc.parallel_env(quickstart)
        obs, _ = env.reset(seed=seed)
        out = []
        while env.agents:
            acts = {a: env.action_space(a).sample(mask=obs[a]["action_mask"]) for a in env.agents}
            obs, r, *_ = env.step(acts)
            out.append((tuple(tuple(int(x) for x in acts[a]) for a in sorted(acts)), tuple(r.values())))
        return out, env.tally()

    assert episode(42) == episode(42)
    assert episode(42) != episode(43)


def test_spaces_and_state(quickstart):
    env = dlrc.parallel_env(quickstart, render_mode="rgb_array")
    obs, infos = env.reset(seed=1)
    assert env.agents == ["uav_1", "uav_2"]
    for a in env.agents:
        assert env.observation_space(a).contains(obs[a])
        assert env.action_space(a).nvec.tolist() == list(env.heads)
    s = env.state()
    assert s.shape == env.state_space.shape and s.dtype == np.float32
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.shape[0] > 200


def run_random(env, seed):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    steps = 0
    while env.agents:
        acts = {}
        for a in env.agents:
            acts[a] = np.array([rng.choice(np.flatnonzero(m)) for m in obs[a]["action_mask"]], dtype=np.int64)
        obs, rewards, term, trunc, infos = env.step(acts)
        steps += 1
    return steps


@pytest.mark.parametrize("uavs", [2, 3, 4])
def test_a_random_policy_under_the_masks_lands_and_its_schedule_verifies(uavs):
    """Every UAV lands within the budget, no link slot fails, and the
    verifier recomputes the episode: its only complaints may be the devices
    a random policy missed."""
    inst = table3(uavs)
    env = dlrc.parallel_env(inst)
    for seed in range(2):
        run_random(env, seed)
        tally = env.tally()
        assert tally["landed"] == uavs
        sched = env.schedule()
        assert sched["method"] == "mappo"
        assert sched["summary"]["infeasible_link_slots"] == 0
        assert sched["summary"]["devices_collected"] == tally["devices"]
        report = dlrc.verify(sched, inst)
        kinds = {v["kind"] for v in report["violations"]}
        assert kinds <= {"device-missed"}, report["violations"]
        assert (tally["devices"] == 30) == report["ok"]
        assert report["recomputed_energy_j"] == pytest.approx(tally["energy_j"], rel=1e-9)


def test_same_actions_give_the_rust_environments_trace(quickstart):
    """The file is written by the Rust test `tests/python_trace.rs`."""
    trace = fixture("trace-quickstart.json")
    env = dlrc.parallel_env(quickstart)
    obs, _ = env.reset()
    nd, nh, _ = env.heads
    for k, step in enumerate(trace["steps"]):
        for u, a in enumerate(env.possible_agents):
            want = step["masks"][u].split("|")
            if a in env.agents:
                got = ["".join(str(int(x)) for x in m) for m in obs[a]["action_mask"]]
                assert got == want, (k, a)
                if step["obs"] is not None:
                    assert np.array_equal(obs[a]["observation"], np.array(step["obs"][u], dtype=np.float32)), (k, a)
        acts = {a: np.array(step["actions"][u], dtype=np.int64) for u, a in enumerate(env.possible_agents) if a in env.agents}
        obs, rewards, term, trunc, infos = env.step(acts)
        for a in rewards:
            assert rewards[a] == step["reward"]
            assert list(infos[a]["reward_terms"].values()) == step["terms"]
        assert np.array_equal(env.positions(), np.array(step["positions"]))
        assert any(trunc.values()) == step["truncated"]
    assert not env.agents
    assert env.tally()["energy_j"] == trace["energy_j"]


def test_masked_actions_and_wrong_shapes_raise_naming_the_agent_and_head(quickstart):
    env = dlrc.parallel_env(quickstart)
    obs, _ = env.reset()
    masks = obs["uav_2"]["action_mask"]
    good = {a: env.action_space(a).sample(mask=obs[a]["action_mask"]) for a in env.agents}
    bad_heading = int(np.flatnonzero(masks[1] == 0)[0])
    acts = dict(good, uav_2=np.array([good["uav_2"][0], bad_heading, good["uav_2"][2]]))
    with pytest.raises(ValueError, match=r"uav_2.*heading.*masked"):
        env.step(acts)
    with pytest.raises(ValueError, match=r"uav_1.*speed"):
        env.step(dict(good, uav_1=np.array([good["uav_1"][0], good["uav_1"][1], 7])))
    with pytest.raises(ValueError, match="uav_1"):
        env.step(dict(good, uav_1=np.array([1, 2])))
    with pytest.raises(ValueError, match="uav_1"):
        env.step(dict(good, uav_1=np.array([0.5, 1.0, 1.0])))
    with pytest.raises(ValueError, match="uav_2"):
        env.step({"uav_1": good["uav_1"]})
    with pytest.raises(ValueError, match="uav_9"):
        env.step(dict(good, uav_9=good["uav_1"]))
    with pytest.raises(RuntimeError, match="not over"):
        env.schedule()
    # A refused step changes nothing: the episode goes on from where it was.
    obs2, *_ = env.step(good)
    assert set(obs2) == {"uav_1", "uav_2"}


def test_stepping_after_the_end_raises(quickstart):
    env = dlrc.parallel_env(quickstart)
    run_random(env, 3)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    assert env.schedule()["summary"]["devices_total"] == 8


def test_hostile_input_never_crashes_the_interpreter(quickstart):
    env = dlrc.parallel_env(quickstart)
    env.reset()
    for junk in [np.array([2**62, -(2**62), 0]), np.array([-1, 0, 0]), np.array([np.iinfo(np.int64).min, 0, 1])]:
        with pytest.raises(ValueError):
            env.step({"uav_1": junk, "uav_2": junk})
    with pytest.raises((TypeError, ValueError)):
        env.step({"uav_1": "north", "uav_2": None})
    with pytest.raises(ValueError):
        dlrc.parallel_env(quickstart, method="ga")
    with pytest.raises(ValueError):
        dlrc.parallel_env(quickstart, method="no-such-method")
    with pytest.raises(ValueError):
        dlrc.VecEnv(quickstart, 0)
    v = dlrc.VecEnv(quickstart, 2)
    v.reset()
    with pytest.raises(ValueError, match="shape"):
        v.step(np.zeros((2, 3, 3), dtype=np.int64))
    with pytest.raises(ValueError, match="environment 0: uav_1"):
        v.step(np.full((2, 2, 3), 99, dtype=np.int64))
    # Floats are refused, never truncated (0.9 added once read as 0; NaN
    # as the least int64).
    for junk in [np.full((2, 2, 3), 0.9), np.full((2, 2, 3), np.nan)]:
        with pytest.raises(ValueError, match="integer"):
            v.step(junk)
    for bad in [-1, 0, 2.5, True, 5000]:
        with pytest.raises(ValueError, match="n must be"):
            dlrc.VecEnv(quickstart, bad)
    with pytest.raises(ValueError):
        dlrc.isac.solve(np.full((4, 4), np.nan), np.ones(4), [0.0], 1e-12, 6.3, 0.4, 1.0)
    with pytest.raises(ValueError):
        dlrc.isac.solve(np.ones((4, 3)), np.ones(4), [0.0], 1e-12, 6.3, 0.4, 1.0)
    with pytest.raises(ValueError):
        dlrc.isac.solve(np.ones((0, 0)), np.ones(0), [0.0], 1e-12, 6.3, 0.4, 1.0)
    with pytest.raises(ValueError):
        dlrc.isac.solve(np.ones((4, 4)), np.ones(4), [0.0], -1.0, 6.3, 0.4, 1.0)
    with pytest.raises(ValueError):
        dlrc.isac.solve(np.ones((4, 4)), np.ones(4), [0.0], 1e-12, 6.3, 0.4, 1.0, method="sdp")
    with pytest.raises(ValueError):
        dlrc.verify("{not json")
    with pytest.raises(ValueError):
        dlrc.verify({"format": "dlrc-schedule/2"})


def test_the_vector_env_matches_single_environments_and_resets_itself(quickstart):
    n = 3
    v = dlrc.VecEnv(quickstart, n, seed=0)
    singles = [dlrc.parallel_env(quickstart) for _ in range(n)]
    obs, masks = v.reset()
    assert obs.shape == (n, 2, v.obs_dim) and masks.shape == (n, 2, sum(v.heads))
    for e in singles:
        e.reset()
    rng = np.random.default_rng(5)
    finished = 0
    returns = np.zeros(n)
    for _ in range(400):
        parts = v.split_masks(masks)
        acts = np.zeros((n, 2, 3), dtype=np.int64)
        for k in range(n):
            for u in range(2):
                acts[k, u] = [rng.choice(np.flatnonzero(p[k, u])) for p in parts]
        obs, masks, rewards, term, trunc, info = v.step(acts)
        for k, e in enumerate(singles):
            live = list(e.agents)
            o, r, te, tr, _ = e.step({a: acts[k, u] for u, a in enumerate(e.possible_agents) if a in live})
            returns[k] += next(iter(r.values()))
            assert rewards[k] == next(iter(r.values()))
            if term[k] or trunc[k]:
                finished += 1
                # The ended episode's last observation, as the single
                # environment returned it.
                assert info["_final_obs"][k]
                for u, a in enumerate(e.possible_agents):
                    if a in o:
                        assert np.array_equal(info["final_obs"][k, u], o[a]["observation"])
                assert info["episode_return"][k] == pytest.approx(returns[k])
                assert info["episode_energy_j"][k] == e.tally()["energy_j"]
                e.reset()
                returns[k] = 0.0
            else:
                assert np.isnan(info["episode_return"][k]) and not info["_final_obs"][k]
        for k, e in enumerate(singles):
            o, _ = (e._observations(), None)
            for u, a in enumerate(e.possible_agents):
                if a in e.agents:
                    assert np.array_equal(obs[k, u], o[a]["observation"])
    assert finished >= n
    assert v.state().shape == (n, v.state_dim)
