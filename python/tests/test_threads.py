"""Environments are usable from any thread, one at a time: an environment
made on the main thread and stepped from a worker runs the same episode,
and nothing raises PyO3's PanicException (a BaseException that
`except Exception` misses)."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

import dlrc


def episode(env, seed):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = []
    while env.agents:
        acts = {}
        for a in env.agents:
            m = obs[a]["action_mask"]
            acts[a] = np.array([rng.choice(np.flatnonzero(h)) for h in m], dtype=np.int64)
        obs, r, *_ = env.step(acts)
        out.append(tuple(sorted(r.items())))
    return out, env.tally()


def test_an_env_made_here_steps_on_a_worker_thread(quickstart):
    here = episode(dlrc.parallel_env(quickstart), 5)
    env = dlrc.parallel_env(quickstart)
    with ThreadPoolExecutor(max_workers=2) as pool:
        there = pool.submit(episode, env, 5).result()
        # Back and forth: the same env, another thread each time.
        again = pool.submit(episode, env, 5).result()
    assert here == there == again
    assert episode(env, 5) == here


def test_a_vec_env_steps_on_worker_threads(quickstart):
    """The same steps from worker threads and from the main thread give
    the same rewards."""

    def run(step):
        venv = dlrc.VecEnv(quickstart, 3, seed=1)
        _, masks = venv.reset()
        out = []
        for _ in range(6):
            # Each head's first allowed action, for every env and UAV.
            a = np.stack([np.argmax(m, axis=-1) for m in venv.split_masks(masks)], axis=-1)
            obs, masks, r, *_ = step(venv, a)
            out.append(r.tolist())
        return out

    with ThreadPoolExecutor(max_workers=2) as pool:
        there = run(lambda v, a: pool.submit(v.step, a).result())
    assert there == run(lambda v, a: v.step(a))
