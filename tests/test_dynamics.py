"""Physics of the single-track car (hcs_gym.dynamics): closed forms, scipy, bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hcs_gym.dynamics import (
    DEFAULT_VEHICLE,
    N_STATE,
    PSI,
    V_ETA,
    V_XI,
    YAW_RATE,
    VehicleParams,
    X,
    Y,
    rollout,
)

DT = 0.02
P = DEFAULT_VEHICLE
MU_G = P.friction_coefficient * P.gravity_mps2


def state(speed: float, v_xi: float = 0.0, yaw_rate: float = 0.0) -> np.ndarray:
    s = np.zeros(N_STATE)
    s[V_ETA], s[V_XI], s[YAW_RATE] = speed, v_xi, yaw_rate
    return s


def hold(command: tuple[float, float], steps: int) -> np.ndarray:
    return np.tile(np.asarray(command, dtype=np.float64), (steps, 1))


def test_braking_from_30_mps_matches_integrated_drag_and_rolling() -> None:
    """Straight braking at -8000 N: m dv/dt = -8000 - k v^2 - c_rr m g, integrated by scipy."""
    steps = 400
    run = rollout(state(30.0), hold((0.0, -8000.0), steps), P, DT)
    v = run.states[:, V_ETA]
    stop_k = int(np.argmax(v == 0.0))
    assert stop_k > 0 and np.all(v[stop_k:] == 0.0), "the car stops and stays stopped"

    def decel(_t: float, y: np.ndarray) -> list[float]:
        return [y[1], -(8000.0 + P.resistance_n(y[1])) / P.mass_kg]

    stopped = lambda _t, y: y[1]  # noqa: E731
    stopped.terminal = True
    ref = solve_ivp(
        decel, (0.0, 20.0), [0.0, 30.0], events=stopped, rtol=1e-10, atol=1e-10, dense_output=True
    )
    t_stop, x_stop = ref.t_events[0][0], ref.y_events[0][0][0]
    assert abs(stop_k * DT - t_stop) <= 0.02 * t_stop
    assert abs(run.states[-1, X] - x_stop) <= 0.02 * x_stop
    t = np.arange(stop_k) * DT
    assert np.max(np.abs(v[:stop_k] - ref.sol(t)[1])) <= 0.02 * 30.0


@pytest.mark.parametrize("speed", [10.0, 20.0, 30.0])
def test_steady_state_yaw_rate_matches_linear_single_track_gain(speed: float) -> None:
    """r / delta -> v / (L + K v^2) at small steering (speed held by a force balancing the drag)."""
    delta = 0.002
    car = state(speed)
    for _ in range(600):  # 12 s: several yaw time constants
        force = P.resistance_n(car[V_ETA]) + P.mass_kg * 2.0 * (speed - car[V_ETA])
        car = rollout(car, hold((delta, force), 1), P, DT).states[-1]
    v = car[V_ETA]
    gain = v / (P.wheelbase_m + P.understeer_gradient_s2pm * v**2)
    assert car[YAW_RATE] / delta == pytest.approx(gain, rel=0.05)
    assert abs(v - speed) < 0.05


def test_kinematic_regime_at_walking_speed() -> None:
    """Below 1 m/s the car turns on the kinematic single-track circle r = v tan(delta) / L."""
    delta = 0.15
    run = rollout(state(0.8), hold((delta, P.rolling_force_n + P.drag_coefficient_kgpm * 0.64), 50), P, DT)
    end = run.states[-1]
    assert end[YAW_RATE] == pytest.approx(end[V_ETA] * math.tan(delta) / P.wheelbase_m, rel=1e-9)
    assert end[V_XI] == pytest.approx(P.cg_to_rear_m * end[YAW_RATE], rel=1e-9)


def test_lateral_acceleration_never_exceeds_friction_limit() -> None:
    """Random inputs at the limits, speeds up to top speed: |a_lat| <= mu g (1 + 5 %).

    Checked on the kernel's reported specific force and, independently, on the second differences
    of the world positions projected on the body's lateral axis.
    """
    rng = np.random.default_rng(7)
    n, steps = 1500, 150
    start = np.zeros((n, N_STATE))
    start[:, V_ETA] = rng.uniform(0.0, P.top_speed_mps(), n)
    start[:, PSI] = rng.uniform(-np.pi, np.pi, n)
    commands = np.stack(
        [rng.choice([-0.2, 0.2, 0.0], (steps, n)) * rng.uniform(0.5, 1.0, (steps, n)),
         rng.choice([-8000.0, 4000.0, 0.0], (steps, n))], axis=-1,
    )  # fmt: skip
    run = rollout(start, commands, P, DT)
    assert np.all(np.isfinite(run.states))
    assert np.max(np.abs(run.lat_accel_mps2)) <= 1.05 * MU_G
    xy = run.states[..., [X, Y]]
    accel = (xy[2:] - 2.0 * xy[1:-1] + xy[:-2]) / DT**2
    psi = run.states[1:-1, :, PSI]
    lateral = -np.sin(psi) * accel[..., 0] + np.cos(psi) * accel[..., 1]
    assert np.max(np.abs(lateral)) <= 1.05 * MU_G
    assert np.max(np.abs(lateral)) > 0.8 * MU_G, "the inputs do reach the friction limit"


def test_braking_at_standstill_holds_the_car_still() -> None:
    rng = np.random.default_rng(3)
    n = 50
    start = np.zeros((n, N_STATE))
    start[:, V_ETA] = np.where(np.arange(n) < 25, 0.0, rng.uniform(0.0, 0.5, n))
    start[:, PSI] = rng.uniform(-3.0, 3.0, n)
    # brake; at standstill, half of the parked cars get a drive force below the rolling resistance instead
    force = np.where((np.arange(n) < 25) & (np.arange(n) % 2 == 1), 0.9 * P.rolling_force_n, -8000.0)
    commands = np.stack([rng.uniform(-0.2, 0.2, (300, n)), np.broadcast_to(force, (300, n))], axis=-1)
    run = rollout(start, commands, P, DT)
    assert np.all(run.states[..., V_ETA] >= 0.0), "never reverses"
    assert np.all(run.states[-100:, :, V_ETA] == 0.0)
    held = run.states[-100:]
    assert np.all(held == held[0]), "pose frozen once stopped"


def test_top_speed_is_finite_reached_and_documented() -> None:
    top = P.top_speed_mps()
    assert top == pytest.approx(56.7, abs=0.05)  # the figure in the docstrings and README
    assert P.drag_coefficient_kgpm * top**3 + P.rolling_force_n * top == pytest.approx(P.max_power_w)
    run = rollout(state(0.0), hold((0.0, 4000.0), 20_000), P, DT)  # 400 s flat out
    assert run.states[-1, V_ETA] == pytest.approx(top, rel=0.005)
    assert np.max(run.states[:, V_ETA]) <= top * 1.0001
    power = run.tractive_work_j / DT
    assert np.max(power) <= P.max_power_w * 1.001


def test_no_nan_over_100k_random_action_steps() -> None:
    """1000 cars x 100 steps of uniformly random commands from random states, spins included."""
    rng = np.random.default_rng(11)
    n, steps = 1000, 100
    start = np.zeros((n, N_STATE))
    start[:, V_ETA] = rng.uniform(0.0, P.top_speed_mps(), n)
    start[:, V_XI] = rng.uniform(-5.0, 5.0, n)
    start[:, YAW_RATE] = rng.uniform(-2.0, 2.0, n)
    commands = np.stack(
        [rng.uniform(-0.2, 0.2, (steps, n)), rng.uniform(-8000.0, 4000.0, (steps, n))], axis=-1
    )
    run = rollout(start, commands, P, DT)
    assert np.all(np.isfinite(run.states)) and np.all(np.isfinite(run.lat_accel_mps2))
    assert np.all(run.states[..., V_ETA] >= 0.0)
    speed = np.hypot(run.states[..., V_XI], run.states[..., V_ETA])
    assert np.max(speed) <= np.max(np.hypot(start[:, V_XI], start[:, V_ETA])) + 0.5


def _single_track_rhs(_t: float, y: np.ndarray, delta: float, force: float) -> list[float]:
    """The single-track equations written out independently (dynamic regime, no power limit active)."""
    _, _, psi, v_xi, v_eta, r = y
    lf, lr, m = P.cg_to_front_m, P.cg_to_rear_m, P.mass_kg
    a_f = delta - math.atan2(v_xi + lf * r, v_eta)
    a_r = -math.atan2(v_xi - lr * r, v_eta)

    def fiala(alpha: float, stiffness: float, grip: float) -> float:
        z = math.tan(alpha)
        if abs(z) >= 3.0 * grip / stiffness:
            return math.copysign(grip, z)
        return stiffness * z - stiffness**2 * abs(z) * z / (3 * grip) + stiffness**3 * z**3 / (27 * grip**2)

    fzf = m * P.gravity_mps2 * lr / P.wheelbase_m
    fzr = m * P.gravity_mps2 * lf / P.wheelbase_m
    fyf = fiala(
        a_f, P.cornering_stiffness_front_npr, math.sqrt((P.friction_coefficient * fzf) ** 2 - force**2)
    )
    fyr = fiala(a_r, P.cornering_stiffness_rear_npr, P.friction_coefficient * fzr)
    resist = P.drag_coefficient_kgpm * v_eta**2 + P.rolling_force_n
    dv_eta = (force * math.cos(delta) - fyf * math.sin(delta) - resist) / m + v_xi * r
    dv_xi = (force * math.sin(delta) + fyf * math.cos(delta) + fyr) / m - v_eta * r
    dr = (lf * (force * math.sin(delta) + fyf * math.cos(delta)) - lr * fyr) / P.yaw_inertia_kgm2
    return [
        v_eta * math.cos(psi) - v_xi * math.sin(psi), v_eta * math.sin(psi) + v_xi * math.cos(psi), r,
        dv_xi, dv_eta, dr,
    ]  # fmt: skip


def test_integration_agrees_with_scipy_on_the_same_equations() -> None:
    """A 0.5 Hz slalom at 20 m/s reaching 5 m/s^2 (the Fiala curve 15 % below linear): Euler with
    2 x 10 ms sub-steps vs RK45 at 1e-10 on independently written equations, same held inputs."""
    steps = 250
    k = np.arange(steps)
    commands = np.column_stack(
        [0.06 * np.sin(2 * np.pi * 0.5 * k * DT), 800.0 + 400.0 * np.cos(0.7 * k * DT)]
    )
    run = rollout(state(20.0), commands, P, DT)
    y = state(20.0)
    reference = [y]
    for delta, force in commands:
        y = solve_ivp(_single_track_rhs, (0.0, DT), y, args=(delta, force), rtol=1e-10, atol=1e-10).y[:, -1]
        reference.append(y)
    reference = np.array(reference)
    scale = np.max(np.abs(reference), axis=0)
    for col, tol in ((V_XI, 0.03), (V_ETA, 0.001), (YAW_RATE, 0.03)):
        assert np.max(np.abs(run.states[:, col] - reference[:, col])) <= tol * scale[col], col
    assert np.max(np.hypot(*(run.states[:, [X, Y]] - reference[:, [X, Y]]).T)) < 0.15  # metres after 100 m
    assert np.max(np.abs(run.lat_accel_mps2)) > 4.5


def test_low_speed_lateral_modes_are_within_the_documented_stability_bound() -> None:
    """Linearised lateral/yaw modes scale as 1/v with |lambda| v <= 135, so Euler with 10 ms sub-steps is
    stable above 0.67 m/s (the kinematic blend takes over below 2 m/s)."""
    cf, cr, lf, lr = (P.cornering_stiffness_front_npr, P.cornering_stiffness_rear_npr, P.cg_to_front_m,
                      P.cg_to_rear_m)  # fmt: skip
    for v in (0.7, 1.0, 2.0, 5.0):
        m, iz = P.mass_kg * v, P.yaw_inertia_kgm2 * v
        a = np.array([
            [-(cf + cr) / m, (lr * cr - lf * cf) / m - v],
            [(lr * cr - lf * cf) / iz, -(lf**2 * cf + lr**2 * cr) / iz],
        ])  # fmt: skip
        lam = np.linalg.eigvals(a)
        assert np.max(np.abs(lam)) * v <= 135.0
        h = DT / P.n_substeps
        assert np.max(np.abs(1.0 + lam * h)) < 1.0


def test_bad_parameters_and_inputs_are_rejected() -> None:
    with pytest.raises(ValueError, match="mass_kg"):
        VehicleParams(mass_kg=-1.0)
    with pytest.raises(ValueError, match="dynamic_speed_mps"):
        VehicleParams(kinematic_speed_mps=3.0, dynamic_speed_mps=2.0)
    with pytest.raises(ValueError, match="n_substeps"):
        VehicleParams(n_substeps=0)
    with pytest.raises(ValueError, match="commands"):
        rollout(np.zeros((2, N_STATE)), np.zeros((5, 3, 2)))
    with pytest.raises(ValueError, match="finite"):
        rollout(state(10.0), np.full((3, 2), np.nan))
    with pytest.raises(ValueError, match="reverse"):
        rollout(state(-1.0), np.zeros((3, 2)))
