"""dlrc from Python: the scenario compiler, the paper's multi-agent
environment (PettingZoo), the ISAC lower layer and the verifier.

    import dlrc
    inst = dlrc.compile("scenarios/quickstart.dlr")[0]
    env = dlrc.parallel_env(inst, method="mappo")
    obs, infos = env.reset(seed=0)

Everything runs in dlrc's Rust core (the same code as the `dlrc` CLI);
schedules and reports are plain dicts, arrays are numpy arrays.
"""

from __future__ import annotations

import json as _json
import os as _os
import warnings as _warnings
from importlib.metadata import PackageNotFoundError as _NotFound
from importlib.metadata import version as _version
from typing import Any as _Any
from typing import Callable as _Callable
from typing import Dict as _Dict
from typing import List as _List
from typing import Mapping as _Mapping
from typing import Tuple as _Tuple
from typing import Union as _Union

from . import _dlrc
from ._dlrc import CompileError

# The future import's name is no part of the API (its effect is at compile time).
del annotations

try:
    #: The installed package's version (the Rust crates' version).
    __version__ = _version("dlrc")
except _NotFound:  # imported from a source tree, not installed
    __version__ = "0.1.0"

#: The optional features of this build: "sdp" (the lower layer's Clarabel
#: SDP forms, `isac.solve(method="span" | "full")`), "milp" (HiGHS:
#: `milp`, `milp-connected`). The cluster wheel (python/cluster-wheel)
#: has "milp" alone.
features: frozenset[str] = frozenset(_dlrc.FEATURES)

__all__ = [
    "__version__",
    "features",
    "CompileError",
    "CompileWarning",
    "Instance",
    "compile",
    "solve",
    "verify",
    "parallel_env",
    "ParallelEnv",
    "VecEnv",
    "isac",
]


class CompileWarning(UserWarning):
    """The compiler's warnings (rendered diagnostics), when it succeeded."""


class Instance:
    """One compiled instance of a scenario: its IR (a dict) and the sweep
    values that made it (a list of dicts; empty without a sweep)."""

    def __init__(self, raw: "_dlrc.Instance"):
        self._raw = raw
        self._ir: _Dict[str, _Any] | None = None

    def __reduce__(self) -> _Tuple[_Callable[[str], "Instance"], _Tuple[str]]:
        # Pickled as its IR (exact: floats round-trip), rebuilt in Rust.
        return (_instance_from_ir_json, (self._raw.ir_json(),))

    @property
    def ir(self) -> _Dict[str, _Any]:
        if self._ir is None:
            self._ir = _json.loads(self._raw.ir_json())
        return self._ir

    @property
    def sweep(self) -> _List[_Dict[str, _Any]]:
        out: _List[_Dict[str, _Any]] = _json.loads(self._raw.sweep_json())
        return out

    @property
    def name(self) -> str:
        return self._raw.name

    @property
    def scenario(self) -> str:
        return self._raw.scenario

    def __repr__(self) -> str:
        return f"dlrc.Instance({self.scenario!r}, {self.name!r})"


def _overrides(set: _Mapping[str, _Any] | None) -> list[str]:
    out: _List[str] = []
    for k, v in (set or {}).items():
        if isinstance(v, bool):
            raise ValueError(f"set[{k!r}]: write the value as the language does (a number, a word, `sweep [...]`)")
        out.append(f"{k}={v}")
    return out


def compile(path: _Union[str, "_os.PathLike[str]"], set: _Mapping[str, _Any] | None = None) -> list[Instance]:
    """Compiles a `.dlr` scenario, with `set` overrides as `dlrc --set`
    takes them (`{"fleet.uavs": 3, "isac.sinr": ">= 10 dB"}`): one
    `Instance` per point of its sweeps. Errors raise `CompileError`, whose
    message is the rendered diagnostics (file, line, column and label);
    warnings are issued as `CompileWarning`."""
    raws, rendered = _dlrc.compile(_os.fspath(path), _overrides(set))
    if rendered.strip():
        _warnings.warn(rendered, CompileWarning, stacklevel=2)
    return [Instance(r) for r in raws]


def _instance_from_ir_json(text: str) -> Instance:
    return Instance(_dlrc.Instance.from_ir_json(text))


def _instance(source: _Union[Instance, str, "_os.PathLike[str]"], set: _Mapping[str, _Any] | None = None) -> Instance:
    if isinstance(source, Instance):
        if set:
            raise ValueError("`set` applies to a path; compile the scenario with it instead")
        return source
    found = compile(source, set)
    if len(found) != 1:
        raise ValueError(
            f"{_os.fspath(source)} compiles to {len(found)} instances (a sweep): "
            "pick one from dlrc.compile(...) and pass it"
        )
    return found[0]


def _report(text: str) -> _Dict[str, _Any]:
    r: _Dict[str, _Any] = _json.loads(text)
    r["ok"] = not r["violations"]
    return r


def solve(
    source: _Union[Instance, str, "_os.PathLike[str]"],
    method: str = "greedy-offline",
    set: _Mapping[str, _Any] | None = None,
) -> _Dict[str, _Any]:
    """Solves one instance (an `Instance`, or a path that compiles to one)
    with `method`, as `dlrc solve` does: `{"schedule": dict, "report":
    dict}`, the report being the verifier's (`report["ok"]`)."""
    inst = _instance(source, set)
    schedule, report = _dlrc.solve(inst._raw, method)
    return {"schedule": _json.loads(schedule), "report": _report(report)}


def verify(schedule: _Union[_Dict[str, _Any], str], instance: Instance | None = None) -> _Dict[str, _Any]:
    """Re-checks a schedule (a dict, or its JSON text) constraint by
    constraint, as `dlrc verify` does, against `instance` when given: the
    verifier's report (`report["ok"]`, `report["violations"]`)."""
    text = schedule if isinstance(schedule, str) else _json.dumps(schedule)
    return _report(_dlrc.verify(text, None if instance is None else instance._raw))


from . import isac  # noqa: E402
from .env import ParallelEnv, VecEnv, parallel_env  # noqa: E402
