"""NDEKF (eq. 2-5) against the global extended Kalman filter computed independently, and the
divergence checks."""

import numpy as np
import pytest
from scipy.linalg import block_diag

from agents.cascade import CascadeRegressor, KalmanDivergenceError, NDEKFTrainer, NotFittedError
from agents.cascade.activations import activate_array, activation_code, pool_codes
from agents.cascade.ndekf import check_covariances, ndekf_candidate_epoch, ndekf_output_epoch, ndekf_step

ETA = 1e-4


def random_spd(rng: np.random.Generator, m: int) -> np.ndarray:
    a = rng.standard_normal((m, m))
    return a @ a.T / m + 0.5 * np.eye(m)


def numeric_jacobian(function, w: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """d function / d w by central differences, (n_outputs, n_weights)."""
    columns = []
    for i in range(w.size):
        step = np.zeros_like(w)
        step[i] = h
        columns.append((function(w + step) - function(w - step)) / (2 * h))
    return np.stack(columns, axis=1)


def ekf_step(w, P, jacobian, error, eta):
    """Textbook extended Kalman filter update with R = I and process noise eta I."""
    H = jacobian
    gain = P @ H.T @ np.linalg.inv(np.eye(H.shape[0]) + H @ P @ H.T)
    return w + gain @ error, P - gain @ H @ P + eta * np.eye(w.size)


def test_single_group_equals_a_plain_ekf_step() -> None:
    rng = np.random.default_rng(1)
    m = 4
    z = rng.standard_normal(m)
    w = rng.standard_normal(m) * 0.5
    P = random_spd(rng, m)
    target = 0.3
    kind, frequency = activation_code("sigmoid")

    def unit(weights: np.ndarray) -> np.ndarray:
        return activate_array(kind, frequency, np.array([weights @ z]))[0]

    value, slope = activate_array(kind, frequency, np.array([w @ z]))
    expected_w, expected_P = ekf_step(w, P, numeric_jacobian(unit, w), np.array([target - value[0]]), ETA)

    weights, covariances = w[None].copy(), P[None].copy()
    ok = ndekf_step(
        weights,
        covariances,
        z[None].copy(),
        np.array([m]),
        slope[None, :].copy(),
        np.array([target - value[0]]),
        ETA,
        np.zeros((1, m)),
        np.zeros((4, 1, 1)),
    )
    assert ok
    np.testing.assert_allclose(weights[0], expected_w, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(covariances[0], expected_P, rtol=1e-8, atol=1e-10)


def test_linear_output_epoch_is_the_ekf_of_a_linear_unit() -> None:
    rng = np.random.default_rng(2)
    features = np.c_[np.ones(3), rng.standard_normal((3, 2))]
    targets = rng.standard_normal((3, 1))
    w = rng.standard_normal((1, 3))
    P = random_spd(rng, 3)
    expected_w, expected_P = w[0].copy(), P.copy()
    order = np.array([2, 0, 1])
    for k in order:
        z = features[k]
        expected_w, expected_P = ekf_step(expected_w, expected_P, z[None], targets[k] - z @ expected_w, ETA)
    weights, covariances = w.copy(), P[None].copy()
    assert ndekf_output_epoch(features, targets, order, weights, covariances, ETA) == 0
    np.testing.assert_allclose(weights[0], expected_w, rtol=1e-10)
    np.testing.assert_allclose(covariances[0], expected_P, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("activation", ["sin2", "j0", "gaussian"])
def test_candidate_step_equals_global_ekf_with_block_diagonal_covariance(activation: str) -> None:
    """Groups: the candidate unit and each of two outputs. From a block-diagonal P, one NDEKF step
    moves the weights exactly as the global EKF does, and each P_i equals the global P's block."""
    rng = np.random.default_rng(3)
    m0, n_out = 3, 2
    z = np.r_[1.0, rng.standard_normal(m0 - 1)]
    target = rng.standard_normal(n_out)
    kinds, frequencies = pool_codes([activation])
    w0 = rng.standard_normal(m0) * 0.7
    w_out = rng.standard_normal((n_out, m0 + 1))
    blocks = [random_spd(rng, m0)] + [random_spd(rng, m0 + 1) for _ in range(n_out)]

    def network(flat: np.ndarray) -> np.ndarray:
        hidden = activate_array(int(kinds[0]), float(frequencies[0]), np.array([flat[:m0] @ z]))[0][0]
        outputs = flat[m0:].reshape(n_out, m0 + 1)
        return outputs @ np.r_[z, hidden]

    flat = np.r_[w0, w_out.ravel()]
    expected_w, expected_P = ekf_step(
        flat, block_diag(*blocks), numeric_jacobian(network, flat), target - network(flat), ETA
    )

    weights = np.zeros((1, 1 + n_out, m0 + 1))
    weights[0, 0, :m0] = w0
    weights[0, 1:] = w_out
    covariances = np.zeros((1, 1 + n_out, m0 + 1, m0 + 1))
    covariances[0, 0, :m0, :m0] = blocks[0]
    covariances[0, 0, m0, m0] = 1.0  # padding, unused
    for j in range(n_out):
        covariances[0, 1 + j] = blocks[1 + j]
    status = ndekf_candidate_epoch(
        z[None], target[None], np.array([0]), kinds, frequencies, weights, covariances, ETA
    )
    assert status.tolist() == [0]
    got_w = np.r_[weights[0, 0, :m0], weights[0, 1:].ravel()]
    np.testing.assert_allclose(got_w, expected_w, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(covariances[0, 0, :m0, :m0], expected_P[:m0, :m0], rtol=1e-6, atol=1e-9)
    for j in range(n_out):
        start = m0 + j * (m0 + 1)
        block = expected_P[start : start + m0 + 1, start : start + m0 + 1]
        np.testing.assert_allclose(covariances[0, 1 + j], block, rtol=1e-6, atol=1e-9)
    # the recursion keeps every P exactly symmetric
    assert np.array_equal(covariances, np.swapaxes(covariances, -1, -2))


def test_covariance_checks_name_the_problem() -> None:
    good = np.eye(3)[None]
    check_covariances(good, "here")
    with pytest.raises(KalmanDivergenceError, match="non-finite in unit 4"):
        check_covariances(np.full((1, 2, 2), np.nan), "unit 4")
    skew = np.eye(3)[None].copy()
    skew[0, 0, 1] = 0.5
    with pytest.raises(KalmanDivergenceError, match="non-symmetric"):
        check_covariances(skew, "unit 1")
    with pytest.raises(KalmanDivergenceError, match="positive definiteness"):
        check_covariances(-np.eye(2)[None], "unit 1")


def test_diverging_filter_raises_instead_of_returning_nan_predictions() -> None:
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, (200, 2))
    y = np.sin(3 * x[:, 0]) * x[:, 1]
    exploding = NDEKFTrainer(initial_covariance_output=1e305, initial_covariance_hidden=1e305)
    with pytest.raises(KalmanDivergenceError, match="NDEKF"):
        CascadeRegressor(max_hidden_units=2, trainer=exploding, random_state=0).fit(x, y)
    fresh = CascadeRegressor(max_hidden_units=2, trainer=exploding, random_state=0)
    with pytest.raises(KalmanDivergenceError):
        fresh.fit(x, y)
    with pytest.raises(NotFittedError):
        fresh.predict(x)
    fitted = CascadeRegressor(max_hidden_units=1, random_state=0).fit(x, y)
    before = fitted.predict(x)
    fitted.trainer = exploding
    with pytest.raises(KalmanDivergenceError):
        fitted.fit(x, y)
    assert np.array_equal(fitted.predict(x), before)  # a failed refit keeps the fitted model
