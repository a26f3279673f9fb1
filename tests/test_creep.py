"""Creep coefficient (CEB-FIP MC1990, fib MC2010) and the girder's prestress camber (issue 7)."""
import math

import numpy as np
import pytest

from master.excitation.creep import (GirderCreep, adjusted_age, curvature_camber, cylinder_mean_strength,
                          phi_mc1990, phi_mc2010)


def test_mc1990_worked_example_by_hand():
    """MC1990 2.1-64…71, RH 55 %, h0 500 mm, fcm 50 MPa, t0 10 d (cement N), t − t0 = 10000 d,
    step by step:
    φRH = 1 + 0.45/(0.46·5^(1/3)) = 1 + 0.45/(0.46·1.709976) = 1.572090
    β(fcm) = 5.3/√5 = 2.370232;  β(t0) = 1/(0.1 + 10^0.2) = 1/1.684893 = 0.593510
    φ0 = 1.572090·2.370232·0.593510 = 2.211547
    βH = 150·(1 + 0.66^18)·5 + 250 = 150·1.000566·5 + 250 = 1000.42
    βc = (10000/11000.42)^0.3 = 0.909056^0.3 = 0.971801;  φ = 2.211547·0.971801 = 2.149184
    """
    phi = float(phi_mc1990(10010.0, 10.0, rh=55.0, h0=500.0, fcm=50.0, cement="N"))
    assert phi == pytest.approx(2.149184, rel=1e-3), phi


def test_mc1990_against_published_ec2_value():
    """For fcm ≤ 35 MPa EN 1992-1-1 Annex B is MC1990 (α1 = α2 = α3 = 1). The structuralcodes
    package (fib, tests/test_ec2_2004/test_ec2_2004_annex_B_shrink_and_creep.py) gives
    φ(18263, 7) = 3.748 for h0 136.5 mm, fcm 28 MPa, RH 55 %, cement N."""
    phi = float(phi_mc1990(18263.0, 7.0, rh=55.0, h0=136.5, fcm=28.0, cement="N"))
    assert phi == pytest.approx(3.748, rel=0.01), phi


def test_mc2010_worked_example_by_hand():
    """MC2010 5.1-63…76, same concrete (RH 55 %, h0 500 mm, fcm 50 MPa, t0 = t0,adj = 10 d,
    t − t0 = 10000 d):
    βbc(fcm) = 1.8/50^0.7 = 1.8/15.4625 = 0.116410
    βbc(t,t0) = ln((30/10 + 0.035)²·10000 + 1) = ln(92113.25) = 11.430774;  φbc = 1.330656
    βdc(fcm) = 412/50^1.4 = 412/239.0921 = 1.723175;  β(RH) = 0.45/0.5^(1/3) = 0.566964
    βdc(t0) = 0.593510;  αfcm = √0.7 = 0.836660;  βh = 750 + 209.165 = 959.165
    γ = 1/(2.3 + 3.5/√10) = 0.293531;  βdc(t,t0) = (10000/10959.165)^0.293531 = 0.973473
    φdc = 1.723175·0.566964·0.593510·0.973473 = 0.564465;  φ = 1.895121
    """
    phi = float(phi_mc2010(10010.0, 10.0, rh=55.0, h0=500.0, fcm=50.0, cement="N"))
    assert phi == pytest.approx(1.895121, rel=1e-3), phi


def test_mc2010_against_published_values():
    """structuralcodes (fib, tests/test_mc2010/test_mc2010_creep_and_shrinkage.py): fcm 28 MPa,
    RH 40 %, h0 150 mm, t0 7 d, t0,adj 6.98687 d (20 °C maturity), t 14 d: φbc 0.853184 +
    φdc 0.85125 = 1.70443."""
    phi = float(phi_mc2010(14.0, 7.0, rh=40.0, h0=150.0, fcm=28.0, t0_adjusted=6.98687))
    assert phi == pytest.approx(1.70443, rel=0.01), phi


def test_adjusted_age_cement_classes():
    """MC2010 5.1-73, t0 = 7 d: 32.5 N (α = −1) 4.04647 d, 42.5 R (α = 1) 12.10932 d (same
    published test values as above); normal cement leaves the age."""
    assert adjusted_age(7.0, "S") == pytest.approx(4.04647, rel=1e-5)
    assert adjusted_age(7.0, "R") == pytest.approx(12.10932, rel=1e-5)
    assert adjusted_age(7.0, "N") == 7.0
    with pytest.raises(ValueError):
        adjusted_age(7.0, "X")


def test_creep_grows_and_vanishes_at_loading():
    t = np.array([10.0, 11.0, 100.0, 1000.0, 10000.0, 36500.0])
    for fun in (phi_mc1990, phi_mc2010):
        phi = fun(t, 10.0)
        assert phi[0] == 0.0 and np.all(np.diff(phi) > 0), (fun.__name__, phi)


def test_elastic_prestress_camber_against_closed_form():
    """A straight tendon gives a constant hogging curvature P·e/EI: integrating it twice on the
    simply supported span gives P·e·L²/(8EI) at mid-span (Table 5: P = 1100 MPa × 0.043 m²
    = 47.3 MN, e = 1.32 m, L = 32.5 m, EI = 3.45e10 × 10.811 → 22.10 mm) and a parabola."""
    g = GirderCreep()
    assert g.prestress_force == pytest.approx(47.3e6, rel=1e-12)
    EI = g.E * g.I
    x, w = curvature_camber(lambda x: g.prestress_force * g.e / EI, g.span)
    mid = w[len(w) // 2]
    closed = g.prestress_camber()
    assert closed == pytest.approx(47.3e6 * 1.32 * 32.5 ** 2 / (8 * 3.45e10 * 10.811), rel=1e-12)
    assert mid == pytest.approx(closed, rel=0.01), (mid, closed)
    assert mid == pytest.approx(0.02210, rel=1e-3)
    parabola = closed * 4 * x / g.span * (1 - x / g.span)
    assert np.max(np.abs(w - parabola)) < 0.01 * closed
    # self-weight: sagging curvature q·x(L − x)/(2EI) gives −5qL⁴/(384EI)
    q = g.rho * 9.81 * g.A
    _, ws = curvature_camber(lambda x: -q * x * (g.span - x) / (2 * EI), g.span)
    assert ws[len(ws) // 2] == pytest.approx(-g.self_weight_deflection(), rel=0.01)


def test_girder_creep_camber_of_table5():
    """The Table 5 girder: h0 = 2·8.705/35.7 = 488 mm, fcm = 0.8·52.5 + 8 = 50 MPa; creep
    camber after track laying = net elastic camber × (φ(t) − φ(t_track)); printed for the
    report."""
    g = GirderCreep()
    assert g.h0_mm == pytest.approx(2 * 8.705 / 35.7 * 1e3, rel=1e-12)
    assert cylinder_mean_strength(52.5) == 50.0
    for model in ("mc1990", "mc2010"):
        dphi = float(g.phi(model, g.age_service) - g.phi(model, g.age_track))
        c = float(g.creep_camber(model))
        assert c == pytest.approx(g.elastic_camber() * dphi, rel=1e-12)
        assert 0.003 < c < 0.03, (model, c)
        print(f"{model}: phi(track) {float(g.phi(model, g.age_track)):.3f}, phi(service) "
              f"{float(g.phi(model, g.age_service)):.3f}, creep camber {1e3 * c:.2f} mm")
    # a superimposed dead load laid with the track creeps downward and reduces it
    g2 = GirderCreep(superimposed_load=60e3)
    assert g2.creep_camber("mc2010") < g.creep_camber("mc2010")
    assert not math.isnan(g2.creep_camber("mc1990"))
