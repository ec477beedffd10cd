"""The ISAC lower layer on one link: the SDR of problem P2 for a fixed
receive beamformer, solved by dlrc's exact reduced form (or the Clarabel
span and full SDR forms), with the rank-one beam recovered and re-checked.
It is the code of `dlrc isac` (docs/isac.md)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Optional

import numpy as np
import numpy.typing as npt

from . import _dlrc

__all__ = ["LinkSolution", "solve"]


@dataclass(frozen=True)
class LinkSolution:
    """One link's solution. `p_min` is the minimum total transmit power
    (W) achieved by the recovered design, `p_lower` a certified lower bound
    on it; `beam_ok` says the recovered design (`w`, `Rs`) meets every
    constraint of the unrelaxed P2, the power cap included."""

    status: str
    feasible: bool
    p_min: Optional[float]
    p_lower: Optional[float]
    margin: Optional[float]
    rank1_ratio: Optional[float]
    beam_ok: bool
    iterations: int
    #: The communication beam, `L` (complex).
    w: Optional[np.ndarray]
    #: The sensing covariance, `L x L` (complex, Hermitian PSD).
    Rs: Optional[np.ndarray]

    @property
    def Rc(self) -> Optional[np.ndarray]:
        """The communication covariance `w w^H`."""
        return None if self.w is None else np.outer(self.w, self.w.conj())

    @property
    def R(self) -> Optional[np.ndarray]:
        """The whole transmit covariance `w w^H + Rs`."""
        if self.w is None or self.Rs is None:
            return None
        r: np.ndarray = np.outer(self.w, self.w.conj()) + self.Rs
        return r


# `dlrc isac`'s JSON fields, as this function's arguments are named.
_NAMES = {
    "p_max_w": "p_max",
    "sigma2_w": "sigma2",
    "gamma_th_lin": "gamma_th",
    "Gamma_w": "Gamma",
    "angles_deg": "angles_deg",
    "h": "H",
}


def _python_names(message: str) -> str:
    """A message of `dlrc isac`'s validation in this function's terms: no
    "instance 0:" prefix (one link is solved), arguments by their Python
    names."""
    message = message.removeprefix("instance 0: ")
    for field, name in _NAMES.items():
        message = message.replace(f"`{field}`", f"`{name}`")
    return message


def solve(
    H: npt.ArrayLike,
    f: npt.ArrayLike,
    angles_deg: npt.ArrayLike,
    sigma2: float,
    gamma_th: float,
    Gamma: float,
    p_max: float,
    method: str = "reduced",
) -> LinkSolution:
    """Minimises the transmit power of one link subject to its SINR
    (`gamma_th`, linear) and the beampattern towards every sensing
    direction (`Gamma`, W), within `p_max` (W). `H` is the `L x L` channel
    (receive x transmit), `f` the receive beamformer (`L`), `sigma2` the
    noise power (W). `method` is `reduced` (exact, microseconds), `span` or
    `full` (Clarabel). Bad input raises `ValueError`."""
    H = np.ascontiguousarray(np.asarray(H, dtype=np.complex128))
    f = np.ascontiguousarray(np.asarray(f, dtype=np.complex128))
    angles = np.ascontiguousarray(np.asarray(angles_deg, dtype=np.float64))
    if H.ndim != 2 or H.shape[0] != H.shape[1]:
        raise ValueError(f"H must be a square L x L array, got shape {H.shape}")
    if f.shape != (H.shape[0],):
        raise ValueError(f"f must be a vector of L = {H.shape[0]} entries (H is {H.shape}), got shape {f.shape}")
    if angles.ndim > 1:
        raise ValueError(f"angles_deg must be a number or a vector of angles, got shape {angles.shape}")
    angles = angles.reshape(-1)
    try:
        text, w, rs = _dlrc.isac_solve(
            H, f, angles, float(sigma2), float(gamma_th), float(Gamma), float(p_max), method
        )
    except ValueError as e:
        raise ValueError(_python_names(str(e))) from None
    r = json.loads(text)
    return LinkSolution(
        status=r["status"],
        feasible=r["feasible"],
        p_min=r["p_min_w"],
        p_lower=r["p_lower_w"],
        margin=r["margin"],
        rank1_ratio=r["rank1_ratio"],
        beam_ok=r["beam_ok"],
        iterations=r["iterations"],
        w=w,
        Rs=rs,
    )
