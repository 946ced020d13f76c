"""Effectiveness-NTU relations of truckcool.thermal.exchangers against the `ht` package.

The model's forms are rewritten (through phi(z) = (1 - exp(-z)) / z) to stay finite at Cr = 1
(counterflow) and Cr = 0 (crossflow); these tests evaluate the CasADi expressions numerically and
compare them with ht's textbook forms over a grid of NTU and Cr, including the limits, and check
that value and slope are continuous where the rewrite switches to its series branch.
"""

from __future__ import annotations

import casadi as ca
import ht
import numpy as np
import pytest

from truckcool.thermal import exchangers as ex

NTU_GRID = (1e-4, 1e-3, 0.01, 0.1, 0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
CR_GRID = (1e-6, 1e-3, 0.05, 0.2, 0.5, 0.8, 0.95, 0.999, 1 - 1e-6)


def _function(expr_of) -> ca.Function:
    """eps(ntu, cr) and its gradient as a numeric CasADi function of the lead's expression."""
    ntu, cr = ca.SX.sym("ntu"), ca.SX.sym("cr")
    eps = expr_of(ntu, cr)
    return ca.Function("eps", [ntu, cr], [eps, ca.gradient(eps, ca.vertcat(ntu, cr))])


COUNTER = _function(ex.effectiveness_counterflow)
CROSS = _function(ex.effectiveness_crossflow_unmixed)


def _eps(fun: ca.Function, ntu: float, cr: float) -> float:
    return float(fun(ntu, cr)[0])


def _grad(fun: ca.Function, ntu: float, cr: float) -> np.ndarray:
    return np.asarray(fun(ntu, cr)[1]).ravel()


@pytest.mark.parametrize("cr", CR_GRID)
@pytest.mark.parametrize("ntu", NTU_GRID)
def test_counterflow_matches_ht(ntu, cr):
    ref = ht.effectiveness_from_NTU(ntu, cr, subtype="counterflow")
    # ht's textbook form loses digits to cancellation as Cr -> 1 (1 - exp(-z) with z tiny).
    z = ntu * (1 - cr)
    rtol = 1e-12 + 4e-16 / max(z, 1e-300)
    assert _eps(COUNTER, ntu, cr) == pytest.approx(ref, rel=min(rtol, 1e-6))


@pytest.mark.parametrize("ntu", NTU_GRID)
def test_counterflow_at_cr_one_is_the_limit(ntu):
    ref = ht.effectiveness_from_NTU(ntu, 1.0, subtype="counterflow")  # ht's Cr == 1 branch
    assert ref == pytest.approx(ntu / (1 + ntu), rel=1e-14)
    assert _eps(COUNTER, ntu, 1.0) == pytest.approx(ref, rel=1e-13)
    # Approaching from below gives the same value (continuity through the rewrite).
    assert _eps(COUNTER, ntu, 1 - 1e-9) == pytest.approx(ref, rel=1e-7)
    assert np.all(np.isfinite(_grad(COUNTER, ntu, 1.0)))


@pytest.mark.parametrize("ntu", NTU_GRID)
def test_counterflow_at_cr_zero_is_single_stream(ntu):
    assert _eps(COUNTER, ntu, 0.0) == pytest.approx(-np.expm1(-ntu), rel=1e-13)


@pytest.mark.parametrize("cr", (*CR_GRID, 1.0))
@pytest.mark.parametrize("ntu", NTU_GRID)
def test_crossflow_unmixed_matches_ht_approximate(ntu, cr):
    # ht 'crossflow approximate' is eps = 1 - exp((1/Cr) NTU^0.22 (exp(-Cr NTU^0.78) - 1)),
    # the relation of paper Eq. 24 and SPEC 4. Its exp(..) - 1 cancels as Cr NTU^0.78 -> 0.
    ref = ht.effectiveness_from_NTU(ntu, cr, subtype="crossflow approximate")
    z = cr * ntu**0.78
    rtol = 1e-12 + 4e-16 / z
    assert _eps(CROSS, ntu, cr) == pytest.approx(ref, rel=min(rtol, 1e-6))


@pytest.mark.parametrize("ntu", NTU_GRID)
def test_crossflow_at_cr_zero_is_single_stream(ntu):
    # Cr -> 0 (one stream's capacity rate much larger, e.g. a strong coolant flow against a
    # weak air flow): every exchanger tends to 1 - exp(-NTU), ht's 'boiler' case.
    ref = ht.effectiveness_from_NTU(ntu, 0.0, subtype="boiler")
    assert _eps(CROSS, ntu, 0.0) == pytest.approx(ref, rel=1e-13)
    assert _eps(CROSS, ntu, 1e-9) == pytest.approx(ref, rel=1e-7)
    assert np.all(np.isfinite(_grad(CROSS, ntu, 0.0)))


@pytest.mark.parametrize("cr", (0.1, 0.5, 0.9, 1.0))
@pytest.mark.parametrize("ntu", (0.1, 0.5, 1.0, 2.0, 3.0, 5.0))
def test_crossflow_correlation_is_close_to_exact_unmixed_solution(ntu, cr):
    # The paper's correlation is an approximation of the exact double-unmixed solution
    # (ht 'crossflow', a Bessel-function integral); over the radiator's range it is within ~1 %.
    exact = ht.effectiveness_from_NTU(ntu, cr, subtype="crossflow")
    assert abs(_eps(CROSS, ntu, cr) - exact) < 0.015


@pytest.mark.parametrize("fun", (COUNTER, CROSS), ids=("counterflow", "crossflow"))
def test_series_branch_switch_is_continuous_in_value_and_slope(fun):
    # phi switches to its series below |z| = 1e-4; the switch must not show in eps or its
    # gradient (a gradient-based optimizer would see a kink or a jump).
    thr = ex._PHI_SERIES_BELOW
    for ntu in (0.5, 2.0):
        if fun is COUNTER:
            cr_lo, cr_hi = 1 - thr * 1.0001 / ntu, 1 - thr * 0.9999 / ntu
        else:
            cr_lo, cr_hi = thr * 0.9999 / ntu**0.78, thr * 1.0001 / ntu**0.78
        assert _eps(fun, ntu, cr_lo) == pytest.approx(_eps(fun, ntu, cr_hi), rel=1e-8)
        np.testing.assert_allclose(_grad(fun, ntu, cr_lo), _grad(fun, ntu, cr_hi), rtol=1e-4,
                                   atol=1e-8)


@pytest.mark.parametrize("fun", (COUNTER, CROSS), ids=("counterflow", "crossflow"))
def test_gradient_matches_finite_differences(fun):
    rng = np.random.default_rng(7)
    for ntu, cr in zip(rng.uniform(0.05, 8, 20), rng.uniform(0.01, 0.99, 20), strict=True):
        h = 1e-6
        fd = [(_eps(fun, ntu + h, cr) - _eps(fun, ntu - h, cr)) / (2 * h),
              (_eps(fun, ntu, cr + h) - _eps(fun, ntu, cr - h)) / (2 * h)]
        np.testing.assert_allclose(_grad(fun, ntu, cr), fd, rtol=1e-6, atol=1e-9)


def test_effectiveness_is_bounded_and_monotone_in_ntu():
    ntu = np.linspace(1e-3, 40, 400)
    for fun in (COUNTER, CROSS):
        for cr in (0.0, 0.3, 1.0):
            eps = np.array([_eps(fun, n, cr) for n in ntu])
            assert np.all((eps > 0) & (eps <= 1))
            assert np.all(np.diff(eps) >= -2e-16)  # one ulp of rounding at eps = 1
            assert np.all(np.diff(eps[ntu < 10]) > 0)  # above, eps = 1 to double precision
    # Counterflow is the best single-pass arrangement.
    for n in (0.5, 2, 5):
        for cr in (0.2, 0.7, 1.0):
            assert _eps(COUNTER, n, cr) >= _eps(CROSS, n, cr)


def test_phi_series_and_closed_form_agree():
    z = ca.SX.sym("z")
    phi = ca.Function("phi", [z], [ex.phi(z)])
    for zv in (0.0, 1e-8, 5e-5, 2e-4, 0.1, 3.0):
        ref = 1.0 if zv == 0 else -np.expm1(-zv) / zv
        assert float(phi(zv)) == pytest.approx(ref, rel=1e-13)


def test_capacity_rates_and_series_conductance():
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    cap = ca.Function("cap", [a, b], list(ex.capacity_rates(a, b)))
    c_min, cr = (float(v) for v in cap(3.0, 12.0))
    assert (c_min, cr) == (3.0, 0.25)
    c_min, cr = (float(v) for v in cap(12.0, 3.0))
    assert (c_min, cr) == (3.0, 0.25)
    g = ca.Function("g", [a, b], [ex.series_conductance(a, b, 6.0)])
    assert float(g(2.0, 3.0)) == pytest.approx(1.0, rel=1e-15)  # 1/2 + 1/3 + 1/6 = 1
