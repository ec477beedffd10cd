"""Compiling, solving and verifying from Python."""

import copy

import pytest

import dlrc
from conftest import REPO


def test_compile_returns_the_instances_of_a_sweep_with_their_values():
    found = dlrc.compile(REPO / "scenarios/paper/table3.dlr", set={"fleet.uavs": "sweep [1, 2, 3]"})
    assert len(found) == 3
    assert [i.ir["fleet"]["uavs"] for i in found] == [1, 2, 3]
    assert all(len(i.sweep) == 1 for i in found)
    assert found[0].scenario == "table3"


def test_a_compile_error_raises_with_its_location(tmp_path):
    p = tmp_path / "bad.dlr"
    p.write_text('import "std/paper/xie2026"\n\nscenario bad extends xie2026.baseline {\n  fleet { uavs 0 }\n}\n')
    with pytest.raises(dlrc.CompileError) as e:
        dlrc.compile(p)
    msg = str(e.value)
    assert f"{p}:4:" in msg and "E0401" in msg and "out of range" in msg


def test_a_bad_override_raises_with_its_location():
    with pytest.raises(dlrc.CompileError, match=r"--set fleet\.uavs:1:1"):
        dlrc.compile(REPO / "scenarios/quickstart.dlr", set={"fleet.uavs": "many"})
    with pytest.raises(ValueError):
        dlrc.compile(REPO / "scenarios/quickstart.dlr", set={"": 1})
    with pytest.raises(OSError):
        dlrc.compile(REPO / "no-such.dlr")


def test_solve_and_verify(quickstart):
    out = dlrc.solve(quickstart, method="greedy-offline")
    assert out["report"]["ok"], out["report"]["violations"]
    s = out["schedule"]
    assert s["summary"]["devices_collected"] == 8
    assert dlrc.verify(s, quickstart)["ok"]
    tampered = copy.deepcopy(s)
    tampered["uavs"][0]["slots"][5]["position_m"][0] += 500.0
    report = dlrc.verify(tampered)
    assert not report["ok"] and report["violations"]
    with pytest.raises(ValueError, match="unknown method"):
        dlrc.solve(quickstart, method="no-such-method")
    with pytest.raises(ValueError, match="instances"):
        dlrc.solve(REPO / "scenarios/paper/table3.dlr", set={"fleet.uavs": "sweep [1, 2]"})


def dlrc_binary():
    """The CLI (`DLRC_BIN`, which `.ci/run` sets, or the release build)."""
    import os
    import shutil

    for c in [os.environ.get("DLRC_BIN"), os.path.join(os.environ.get("CARGO_TARGET_DIR", REPO / "target"), "release", "dlrc")]:
        if c and os.path.isfile(c):
            return c
    return shutil.which("dlrc")


def test_a_python_policys_schedule_is_what_dlrc_verify_and_export_take(quickstart, tmp_path):
    import json
    import subprocess

    exe = dlrc_binary()
    if exe is None:
        pytest.skip("no dlrc binary: set DLRC_BIN (.ci/run does) or cargo build --release")
    env = dlrc.parallel_env(quickstart)
    # A random policy under the masks; the first episode that collects
    # every device (a `mappo` schedule must) is the one checked.
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, *_ = env.step({a: env.action_space(a).sample(mask=obs[a]["action_mask"]) for a in env.agents})
        if env.tally()["devices"] == 8:
            break
    assert env.tally()["devices"] == 8
    path = tmp_path / "schedule.json"
    path.write_text(json.dumps(env.schedule()))
    v = subprocess.run([exe, "verify", str(path), "--scenario", str(REPO / "scenarios/quickstart.dlr")], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    assert "satisfies every constraint" in v.stdout
    out = tmp_path / "plan"
    e = subprocess.run([exe, "export", str(path), "--to", "geojson", "--out", str(out)], capture_output=True, text=True)
    assert e.returncode == 0, e.stdout + e.stderr
    assert json.loads((out / "mission.geojson").read_text())["type"] == "FeatureCollection"
