"""Python's conventions: seeds that share no stream between agents,
`render_mode=None` by default, `FileNotFoundError` for a missing scenario,
and a `CompileError` that says where."""

import errno

import pytest

import dlrc
from dlrc.env import agent_seeds
from conftest import REPO


def test_no_two_seed_agent_pairs_share_a_stream(quickstart):
    pairs = {(s, u): v for s in range(50) for u, v in enumerate(agent_seeds(s, 5))}
    assert len(set(pairs.values())) == len(pairs)
    # The old rule (agent u seeded with seed + u) made these two equal.
    a, b = dlrc.parallel_env(quickstart), dlrc.parallel_env(quickstart)
    a.reset(seed=0)
    b.reset(seed=1)
    draws = lambda env, agent: [tuple(env.action_space(agent).sample()) for _ in range(8)]
    assert draws(a, "uav_2") != draws(b, "uav_1")


def test_render_mode_defaults_to_none(quickstart):
    env = dlrc.parallel_env(quickstart)
    assert env.render_mode is None
    env.reset(seed=0)
    assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        dlrc.parallel_env(quickstart, render_mode="human")


def test_a_missing_scenario_is_file_not_found(tmp_path):
    missing = tmp_path / "nowhere.dlr"
    with pytest.raises(FileNotFoundError) as e:
        dlrc.compile(missing)
    assert e.value.errno == errno.ENOENT and e.value.filename == str(missing)


def test_a_compile_error_says_where(tmp_path):
    bad = tmp_path / "bad.dlr"
    text = (REPO / "scenarios/quickstart.dlr").read_text()
    assert "uavs" in text
    lines = text.splitlines()
    k = next(i for i, l in enumerate(lines) if "uavs" in l)
    lines[k] = lines[k].split("uavs")[0] + "uavs 0"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(dlrc.CompileError) as e:
        dlrc.compile(bad)
    err = e.value
    assert err.file.endswith("bad.dlr") and err.line == k + 1 and err.column >= 1
    assert err.code.startswith("E") and err.label
    assert f"bad.dlr:{k + 1}:" in str(err)


def test_the_package_names_its_version_and_nothing_it_imports():
    assert dlrc.__version__ == "0.1.0"
    public = {n for n in dir(dlrc) if not n.startswith("_")}
    for leaked in ["Any", "Mapping", "Union", "annotations", "json", "os", "warnings"]:
        assert leaked not in public, leaked
    assert set(dlrc.__all__) - {"__version__"} <= public


def test_errors_name_python_arguments(quickstart):
    import numpy as np

    env = dlrc.parallel_env(quickstart)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="dict"):
        env.step([[0, 0, 0], [0, 0, 0]])
    good = dict(H=np.eye(4), f=np.ones(4), angles_deg=[0.0], sigma2=1e-12, gamma_th=6.3, Gamma=0.4, p_max=1.0)
    assert dlrc.isac.solve(**good).status
    # f of shape (3, 4) once passed as L = 12.
    with pytest.raises(ValueError, match="f must be a vector of L = 4"):
        dlrc.isac.solve(**{**good, "f": np.ones((3, 4))})
    with pytest.raises(ValueError, match="H must be a square"):
        dlrc.isac.solve(**{**good, "H": np.ones((4, 3))})
    for arg in ["p_max", "sigma2", "gamma_th", "Gamma"]:
        with pytest.raises(ValueError) as e:
            dlrc.isac.solve(**{**good, arg: float("nan")})
        msg = str(e.value)
        assert not msg.startswith("instance 0") and "_w`" not in msg and "_lin`" not in msg, msg


def test_envs_and_instances_pickle_and_deepcopy(quickstart):
    import copy
    import pickle

    import numpy as np

    inst = pickle.loads(pickle.dumps(quickstart))
    assert inst.ir == quickstart.ir and inst.name == quickstart.name
    fresh = dlrc.parallel_env(quickstart)
    for clone in [pickle.loads(pickle.dumps(fresh)), copy.deepcopy(fresh)]:
        assert clone.possible_agents == fresh.possible_agents and clone.agents == []
    # Mid-episode: the copy goes on exactly as the original does.
    env = dlrc.parallel_env(quickstart)
    obs, _ = env.reset(seed=3)
    for _ in range(7):
        obs, *_ = env.step({a: env.action_space(a).sample(mask=obs[a]["action_mask"]) for a in env.agents})
    twins = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]

    def rest(e):
        o, out = e._observations(), []
        while e.agents:
            acts = {a: e.action_space(a).sample(mask=o[a]["action_mask"]) for a in e.agents}
            o, r, *_ = e.step(acts)
            out.append((sorted((a, tuple(int(x) for x in v)) for a, v in acts.items()), sorted(r.items())))
        return out, e.tally()

    for t in twins:
        assert np.array_equal(t.state(), env.state())
    mine = rest(env)
    assert all(rest(t) == mine for t in twins)


def test_features_say_what_runs(quickstart):
    """`dlrc.features` names this build's optional features, and a method
    runs exactly where its feature is there (the cluster wheel has no
    `sdp`)."""
    assert isinstance(dlrc.features, frozenset)
    assert dlrc.features <= {"sdp", "milp", "tch"}
    if "milp" in dlrc.features:
        assert dlrc.solve(quickstart, method="milp")["schedule"]["summary"]["devices_collected"] > 0
    else:
        with pytest.raises(ValueError, match="milp"):
            dlrc.solve(quickstart, method="milp")
