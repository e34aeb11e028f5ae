"""Activations of the variable cascade network: the hand-written Bessel J0/J1 against scipy,
every derivative against a central difference, and the candidate menus."""

import numpy as np
import pytest
import scipy.special
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.cascade.activations import (
    CANDIDATE_POOLS,
    activate_array,
    activation_code,
    candidate_activations,
    pool_codes,
    resolve_menu,
)
from agents.cascade.bessel import bessel_j0, j0, j1


def test_j0_j1_match_scipy_on_a_dense_grid() -> None:
    x = np.concatenate([np.linspace(-80.0, 80.0, 40001), np.logspace(-12, 1.5, 400), [0.0, 1e-4, 25.0]])
    assert np.max(np.abs(j0(x) - scipy.special.j0(x))) < 2e-15
    assert np.max(np.abs(j1(x) - scipy.special.j1(x))) < 2e-15


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_scalar_j0_matches_scipy_anywhere(x: float) -> None:
    assert bessel_j0(x) == pytest.approx(scipy.special.j0(x), abs=1e-14)


@pytest.mark.parametrize("name", ["sigmoid", "gaussian", "j0", "sin1", "cos1", "sin3", "cos2.5"])
def test_derivatives_match_central_differences(name: str) -> None:
    kind, frequency = activation_code(name)
    s = np.linspace(-6.0, 6.0, 241)
    h = 1e-6
    values, slopes = activate_array(kind, frequency, s)
    numeric = (activate_array(kind, frequency, s + h)[0] - activate_array(kind, frequency, s - h)[0]) / (
        2 * h
    )
    np.testing.assert_allclose(slopes, numeric, atol=1e-8)
    assert np.all(np.isfinite(values))


def test_closed_forms() -> None:
    s = np.array([-2.0, 0.0, 0.7])
    np.testing.assert_allclose(activate_array(*activation_code("sigmoid"), s)[0], 1 / (1 + np.exp(-s)) - 0.5)
    np.testing.assert_allclose(activate_array(*activation_code("gaussian"), s)[0], np.exp(-0.5 * s**2))
    np.testing.assert_allclose(activate_array(*activation_code("cos3"), s)[0], np.cos(3 * s))
    np.testing.assert_allclose(activate_array(*activation_code("j0"), s)[0], scipy.special.j0(s), atol=1e-15)


def test_activation_names_are_parsed_and_bad_ones_rejected() -> None:
    assert activation_code("sin") == activation_code("sin1")
    assert activation_code("cos0.5")[1] == 0.5
    for bad in ["tanh", "sin-1", "sin0", "Sin2", ""]:
        with pytest.raises(ValueError, match="activation"):
            activation_code(bad)
    with pytest.raises(ValueError, match="pool"):
        resolve_menu("mixed")
    with pytest.raises(ValueError, match="empty"):
        resolve_menu([])


def test_menus_and_slot_assignment() -> None:
    assert set(CANDIDATE_POOLS["variable"]) >= {"sigmoid", "gaussian", "j0", "sin1", "cos6"}
    sinusoidal = [n for n in CANDIDATE_POOLS["variable"] if n.startswith(("sin", "cos"))]
    assert len(sinusoidal) / len(CANDIDATE_POOLS["variable"]) == pytest.approx(0.8)
    rng = np.random.default_rng(0)
    picked = candidate_activations(CANDIDATE_POOLS["variable"], 8, rng)
    assert len(picked) == len(set(picked)) == 8  # a subset without replacement
    assert candidate_activations(("sigmoid",), 3, rng) == ["sigmoid"] * 3
    assert candidate_activations(("sin1", "cos2"), 5, rng) == ["sin1", "cos2", "sin1", "cos2", "sin1"]
    kinds, frequencies = pool_codes(["sin2", "gaussian"])
    assert kinds.dtype == np.int64 and frequencies.tolist() == [2.0, 1.0]
