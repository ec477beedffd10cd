"""Shared paths and instances of the Python binding's tests."""

import json
import pathlib

import pytest

import dlrc

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = pathlib.Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def quickstart():
    return dlrc.compile(REPO / "scenarios/quickstart.dlr")[0]


def table3(uavs, seed=7):
    """The paper corridor (Table III) with `uavs` UAVs and layout seed `seed`."""
    return dlrc.compile(REPO / "scenarios/paper/table3.dlr", set={"fleet.uavs": uavs, "devices.count.seed": seed})[0]


def fixture(name):
    return json.loads((DATA / name).read_text())
