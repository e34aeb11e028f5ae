"""Bessel functions J0 and J1 of the first kind, written for numba (which cannot call scipy.special).

J0 is one of the article's candidate activation functions ("Variable Activation Functions"); its
derivative is dJ0/dx = -J1(x), which the Kalman filter and quickprop need, so both are computed
together. Two classical methods, each accurate to about 1e-15 absolute on the real line
(tests compare with ``scipy.special.j0``/``j1``):

* |x| <= 25: Miller's backward recurrence J_{n-1} = (2n/x) J_n - J_{n+1}, started from an even
  order N well above |x| with J_N = 0, J_{N-1} = tiny, normalised by the identity
  J_0 + 2 (J_2 + J_4 + ...) = 1 (Abramowitz & Stegun 9.1.46). Backward recurrence is stable for
  the decreasing solution, and rescaling keeps it from overflowing.
* |x| > 25: Hankel's asymptotic expansion (A&S 9.2.5-9.2.10). Its terms shrink until k ~ 2|x|,
  so at |x| > 25 the series reaches machine precision long before it starts to diverge.
* |x| < 1e-4: the first two terms of the power series (the error is below 1e-17).
"""

from __future__ import annotations

import math

import numba

_HANKEL_THRESHOLD = 25.0
_SERIES_THRESHOLD = 1.0e-4
_RESCALE_ABOVE = 1.0e100
_MAX_HANKEL_TERMS = 60


@numba.njit(cache=True)
def _hankel_pq(order: float, x: float) -> tuple[float, float]:
    """P_nu(x) and Q_nu(x) of Hankel's expansion J_nu = sqrt(2/(pi x)) (P cos chi - Q sin chi)."""
    mu = 4.0 * order * order
    p_sum = 0.0
    q_sum = 0.0
    term = 1.0  # a_k(nu) / x^k, a_0 = 1
    sign_p = 1.0
    sign_q = 1.0
    for k in range(_MAX_HANKEL_TERMS):
        if k % 2 == 0:
            p_sum += sign_p * term
            sign_p = -sign_p
        else:
            q_sum += sign_q * term
            sign_q = -sign_q
        odd = 2.0 * k + 1.0
        nxt = term * (mu - odd * odd) / (8.0 * (k + 1.0) * x)
        if abs(nxt) < 1.0e-17 * abs(p_sum) or abs(nxt) > abs(term):
            break
        term = nxt
    return p_sum, q_sum


@numba.njit(cache=True)
def _miller_j0_j1(x: float) -> tuple[float, float]:
    """J0(x), J1(x) for 0 < x <= 25 by Miller's normalised backward recurrence."""
    start = 2 * int((x + 20.0 + 3.0 * math.sqrt(x)) / 2.0)
    j_above = 0.0  # J_{n+1}, on the running scale
    j_here = 1.0e-30  # J_n, arbitrary starting scale
    even_sum = 0.0  # 2 (J_2 + J_4 + ...), on the running scale
    two_over_x = 2.0 / x
    for n in range(start, 0, -1):
        j_above, j_here = j_here, (n * two_over_x) * j_here - j_above
        if abs(j_here) > _RESCALE_ABOVE:
            j_here /= _RESCALE_ABOVE
            j_above /= _RESCALE_ABOVE
            even_sum /= _RESCALE_ABOVE
        if n > 2 and n % 2 == 1:  # j_here now holds J_{n-1}, an even order >= 2
            even_sum += 2.0 * j_here
    scale = j_here + even_sum  # after the loop j_here = J_0 and j_above = J_1
    return j_here / scale, j_above / scale


@numba.njit(cache=True)
def bessel_j0_j1(x: float) -> tuple[float, float]:
    """Return (J0(x), J1(x)) for any finite real x (J0 is even, J1 is odd)."""
    ax = abs(x)
    if ax < _SERIES_THRESHOLD:
        q = 0.25 * ax * ax
        j0, j1 = 1.0 - q, 0.5 * ax * (1.0 - 0.5 * q)
    elif ax <= _HANKEL_THRESHOLD:
        j0, j1 = _miller_j0_j1(ax)
    else:
        amp = math.sqrt(2.0 / (math.pi * ax))
        p0, q0 = _hankel_pq(0.0, ax)
        p1, q1 = _hankel_pq(1.0, ax)
        chi0 = ax - 0.25 * math.pi
        chi1 = ax - 0.75 * math.pi
        j0 = amp * (p0 * math.cos(chi0) - q0 * math.sin(chi0))
        j1 = amp * (p1 * math.cos(chi1) - q1 * math.sin(chi1))
    if x < 0.0:
        j1 = -j1
    return j0, j1


@numba.njit(cache=True)
def bessel_j0(x: float) -> float:
    """J0(x), the Bessel function of the first kind of order zero."""
    return bessel_j0_j1(x)[0]


@numba.vectorize(["float64(float64)"], cache=True)
def j0(x: float) -> float:
    """Elementwise J0 for numpy arrays (a ufunc; same code path as the training kernels)."""
    return bessel_j0_j1(x)[0]


@numba.vectorize(["float64(float64)"], cache=True)
def j1(x: float) -> float:
    """Elementwise J1 = -dJ0/dx for numpy arrays."""
    return bessel_j0_j1(x)[1]
