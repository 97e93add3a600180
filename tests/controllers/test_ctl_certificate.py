"""Lee 2010 / seed 003 sufficient conditions: bounds where the matrices lose definiteness, pass and fail cases."""

import numpy as np
import pytest

from flatpilot.control import HoverPD, SE3Controller
from flatpilot.control.certificate import lee_certificate, reference_force_bound
from flatpilot.control.se3 import LEE2010_GAINS
from flatpilot.errors import InvalidInput
from flatpilot.sim import Hover
from flatpilot.vehicles import preset

P = preset("lee2010")
B = 1.2 * P.weight


def test_c_bounds_are_where_W1_and_W2_stop_being_positive_definite():
    ctrl = SE3Controller(P, **LEE2010_GAINS)
    cert = lee_certificate(ctrl, B=B, psi1=0.5)
    a, m = cert.alpha, P.mass
    kx, kv, kR, kW, _ = ctrl.gains_vector()
    j = np.linalg.eigvalsh(P.inertia)
    c1_pd = 4 * m * kx * kv * (1 - a) / (kv**2 * (1 + a) ** 2 + 4 * m * kx)
    c2_pd = 4 * kW * kR * j[0] ** 2 / (kW**2 * j[-1] + 4 * kR * j[0] ** 2)
    W1 = lambda c: [[c * kx / m, -c * kv * (1 + a) / (2 * m)], [-c * kv * (1 + a) / (2 * m), kv * (1 - a) - c]]
    W2 = lambda c: [[c * kR / j[-1], -c * kW / (2 * j[0])], [-c * kW / (2 * j[0]), kW - c]]
    for W, c in ((W1, c1_pd), (W2, c2_pd)):
        assert np.linalg.det(W(0.999 * c)) > 0 > np.linalg.det(W(1.001 * c))
    assert 0 < cert.c1 < cert.c1_bound <= c1_pd and 0 < cert.c2 < cert.c2_bound <= c2_pd
    assert cert.lambda_min_W1 > 0 and cert.lambda_min_W2 > 0


def test_the_paper_gains_are_not_certified_and_the_failing_condition_is_named():
    cert = lee_certificate(SE3Controller(P, **LEE2010_GAINS), B=B, psi1=0.5)
    assert not cert and cert.failed.startswith("lambda_min(W2) >")
    assert cert.margin < 0 and cert.required > cert.lambda_min_W2


def test_stiff_attitude_gains_are_certified():
    cert = lee_certificate(SE3Controller(P, k_x=50, k_v=200, k_R=1e5, k_Omega=1e4), B=B, psi1=0.1)
    assert cert and cert.failed is None and cert.margin > 0
    assert cert.e_vmax == pytest.approx(B / (200 * (1 - cert.alpha)))
    worse = lee_certificate(SE3Controller(P, k_x=50, k_v=200, k_R=1e5, k_Omega=1e4), B=3 * B, psi1=0.1)
    assert worse.required > cert.required


def test_force_bound_of_hover_is_the_weight():
    assert reference_force_bound(Hover([0, 0, 1.0], duration=2.0), P.mass) == pytest.approx(P.weight)


@pytest.mark.parametrize("kwargs, match", [({"B": 0.0, "psi1": 0.5}, "B"), ({"B": 10.0, "psi1": 1.0}, "psi1"),
                                           ({"B": 10.0, "psi1": 0.5, "e_v0": -1.0}, "e_v0")])
def test_bad_input(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        lee_certificate(SE3Controller(P), **kwargs)
    with pytest.raises(InvalidInput, match="controller"):
        lee_certificate(HoverPD(P), B=10.0, psi1=0.5)
