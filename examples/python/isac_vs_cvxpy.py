"""`dlrc.isac.solve` against the SDR of P2 written in CVXPY, on the
shipped link instances (python/tests/data/isac-links.json): the minimum
power each finds and the time per call.

    pip install cvxpy
    python examples/python/isac_vs_cvxpy.py

The CVXPY model is what a researcher writes for one slot: two Hermitian
PSD matrices, the beampattern rows (7), the SINR row (9), minimum total
power; it is rebuilt per call, as a per-slot loop does, and solved by
Clarabel (the solver dlrc's own SDP forms use). The last column is the
SINR the CVXPY solution achieves over the threshold: below 1 it breaks
(9), whatever its status says; dlrc's `p_lower` certifies its minimum.
"""

from __future__ import annotations

import json
import warnings
import pathlib
import time
from typing import Callable, Optional, Sequence, Tuple, TypeVar

import cvxpy as cp
import numpy as np
import numpy.typing as npt

import dlrc

DATA = pathlib.Path(__file__).resolve().parents[2] / "python/tests/data/isac-links.json"


T = TypeVar("T")


def steering(L: int, deg: float) -> npt.NDArray[np.complex128]:
    out: npt.NDArray[np.complex128] = np.exp(1j * np.pi * np.arange(L) * np.sin(np.deg2rad(deg)))
    return out


def cvxpy_sdr(
    H: npt.NDArray[np.complex128],
    f: npt.NDArray[np.complex128],
    angles: Sequence[float],
    sigma2: float,
    gamma: float,
    Gamma: float,
) -> Tuple[str, Optional[float], float]:
    L = len(f)
    g = H.conj().T @ f
    Rc = cp.Variable((L, L), hermitian=True)
    Rs = cp.Variable((L, L), hermitian=True)
    cons = [Rc >> 0, Rs >> 0]
    for deg in angles:
        a = steering(L, deg)
        cons.append(cp.real(a.conj() @ (Rc + Rs) @ a) >= Gamma)
    cons.append(cp.real(g.conj() @ Rc @ g) >= gamma * (cp.real(g.conj() @ Rs @ g) + sigma2))
    prob = cp.Problem(cp.Minimize(cp.real(cp.trace(Rc + Rs))), cons)
    prob.solve(solver=cp.CLARABEL)
    if Rc.value is None:
        return str(prob.status), None, float("nan")
    sinr = float((g.conj() @ Rc.value @ g).real / ((g.conj() @ Rs.value @ g).real + sigma2))
    return str(prob.status), float(prob.value), sinr / gamma


def timed(fn: Callable[[], T], reps: int) -> Tuple[T, float]:
    t = time.perf_counter()
    out = fn()
    for _ in range(reps - 1):
        out = fn()
    return out, (time.perf_counter() - t) / reps


def main() -> None:
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    print(f"{'link':8} {'L':>3} {'K':>2} {'dlrc p_min (W)':>16} {'cvxpy p_min (W)':>16} {'rel. diff':>10} {'dlrc us':>9} {'cvxpy ms':>9} {'cvxpy SINR/gamma':>16}")
    for x in json.loads(DATA.read_text()):
        H = np.array(x["H"]["re"]) + 1j * np.array(x["H"]["im"])
        f = np.array(x["f"]["re"]) + 1j * np.array(x["f"]["im"])
        ang, s2, gth, gbp = x["angles_deg"], x["sigma2_w"], x["gamma_th_lin"], x["Gamma_w"]
        r, t_dlrc = timed(lambda: dlrc.isac.solve(H, f, ang, s2, gth, gbp, x["p_max_w"]), 200)
        (status, value, sinr), t_cvx = timed(lambda: cvxpy_sdr(H, f, ang, s2, gth, gbp), 3)
        diff = (value - r.p_min) / r.p_min if value is not None and r.p_min else float("nan")
        print(
            f"{x['id']:8} {len(f):3d} {len(x['angles_deg']):2d} {r.p_min:16.9e} {value if value is not None else float('nan'):16.9e} "
            f"{diff:10.2e} {t_dlrc * 1e6:9.1f} {t_cvx * 1e3:9.1f} {sinr:16.4f}  ({r.status}; cvxpy {status})"
        )


if __name__ == "__main__":
    main()
