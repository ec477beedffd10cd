"""`dlrc.isac.solve` against `dlrc isac` on the shipped link instances
(the expected file is what the CLI writes: `tests/python_trace.rs`)."""

import numpy as np
import pytest

import dlrc
from conftest import fixture


def args(x):
    H = np.array(x["H"]["re"]) + 1j * np.array(x["H"]["im"])
    f = np.array(x["f"]["re"]) + 1j * np.array(x["f"]["im"])
    return H, f, x["angles_deg"], x["sigma2_w"], x["gamma_th_lin"], x["Gamma_w"], x["p_max_w"]


def test_isac_solve_is_dlrc_isac():
    links = fixture("isac-links.json")
    expected = {r["id"]: r for r in fixture("isac-expected.json")}
    assert len(links) == len(expected) >= 8
    for x in links:
        r = dlrc.isac.solve(*args(x))
        e = expected[x["id"]]
        assert r.status == e["status"]
        assert r.feasible == e["feasible"] and r.beam_ok == e["beam_ok"]
        assert r.p_min == e["p_min_w"] and r.p_lower == e["p_lower_w"]
        assert r.iterations == e["iterations"] and r.rank1_ratio == e["rank1_ratio"]


def test_the_recovered_beam_meets_p2():
    """Recheck the design in numpy: power, SINR and beampattern."""
    for x in fixture("isac-links.json"):
        H, f, angles, sigma2, gamma, Gamma, pmax = args(x)
        r = dlrc.isac.solve(H, f, angles, sigma2, gamma, Gamma, pmax)
        if not r.beam_ok:
            assert not r.feasible or r.status != "optimal"
            continue
        L = len(f)
        g = H.conj().T @ f
        R = r.R
        assert np.allclose(R, R.conj().T)
        assert np.linalg.eigvalsh(r.Rs).min() >= -1e-9 * np.trace(R).real
        power = np.trace(R).real
        assert power == pytest.approx(r.p_min, rel=1e-6) and power <= pmax * (1 + 1e-6)
        signal = abs(g.conj() @ r.w) ** 2
        interference = (g.conj() @ r.Rs @ g).real
        assert signal / (interference + sigma2) >= gamma * (1 - 1e-6)
        for phi in np.deg2rad(angles):
            a = np.exp(1j * np.pi * np.arange(L) * np.sin(phi))
            assert (a.conj() @ R @ a).real >= Gamma * (1 - 1e-6)


@pytest.mark.skipif("sdp" not in dlrc.features, reason="the SDP forms need the `sdp` feature (not in the cluster wheel)")
def test_every_form_agrees_on_the_minimum():
    x = fixture("isac-links.json")[2]
    r = dlrc.isac.solve(*args(x))
    for form in ("span", "full"):
        s = dlrc.isac.solve(*args(x), method=form)
        assert s.p_min == pytest.approx(r.p_min, rel=1e-4)
        assert s.p_lower <= r.p_min * (1 + 1e-6)
