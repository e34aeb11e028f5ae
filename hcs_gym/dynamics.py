"""The article's car: a nonlinear single-track ("bicycle") model, batched over N cars.

The article (Experiment section, eq. 27-31) names the car's state - yaw rate ``theta_dot``, lateral
velocity ``v_xi`` and longitudinal velocity ``v_eta`` - and its inputs - the longitudinal force on the
front tyres ``P_f`` in [-8000, 4000] N and the steering angle ``delta`` in [-0.2, 0.2] rad - and cites
Hatwal & Mikulcik (1986) for the model without printing it. We use the nonlinear single-track model
below, in the body frame (xi to the left, eta forward):

    m (dv_eta/dt - v_xi r) = F_x cos(delta) - F_yf sin(delta) - F_drag - F_roll
    m (dv_xi/dt + v_eta r) = F_x sin(delta) + F_yf cos(delta) + F_yr
    I_z dr/dt              = l_f (F_x sin(delta) + F_yf cos(delta)) - l_r F_yr

with slip angles ``a_f = delta - atan2(v_xi + l_f r, v_eta)`` and ``a_r = -atan2(v_xi - l_r r, v_eta)``.

* Tyres: Fiala brush model, ``F_y = C z - C^2 |z| z / (3 F_max) + C^3 z^3 / (27 F_max^2)`` for
  ``|z| < 3 F_max / C`` (``z = tan a``) and ``F_max sign(a)`` beyond. Static axle loads (no load
  transfer). The front tyres carry the commanded longitudinal force, so their lateral capacity is
  what the friction circle leaves: ``F_max,f = sqrt((mu F_zf)^2 - F_x^2)``; ``F_max,r = mu F_zr``.
  Hence ``|a_lat| <= mu g`` for any input.
* Longitudinal force: ``F_x = P_f`` clipped to the friction limit ``mu F_zf``; when driving,
  ``F_x <= P_max / v_eta`` (a power limit; 4000 N at every speed would reach about 90 m/s). Braking
  and rolling resistance are friction forces: they stop the car and then hold it, never reverse it
  (``v_eta >= 0`` always; the car has no reverse gear).
* Aerodynamic drag ``0.5 rho C_d A v_eta^2`` and rolling resistance ``c_rr m g`` act along the body.

Integration (dt = 0.02 s per env step): ``n_substeps`` (2) explicit Euler sub-steps of
``h = dt / n_substeps`` = 10 ms for the velocities, positions from the updated velocities
(semi-implicit Euler); the command and the power limit (evaluated at the step's initial speed) are
held over the step. The linearised lateral/yaw modes have eigenvalues of at most ``135 / v_eta`` 1/s
in magnitude (this parameter set), so Euler with h = 10 ms is stable for ``v_eta > 0.67 m/s``. Below
``kinematic_speed_mps`` (1 m/s) the lateral states follow the kinematic single-track model
(``r = v_eta tan(delta) / L``, ``v_xi = l_r r``, the latter approached no faster than the friction
limit allows, so a steering jump cannot exceed ``mu g`` there either); between it and
``dynamic_speed_mps`` (2 m/s) the two are blended linearly after every sub-step (the dynamic part's
error shrinks by ``w |1 + lambda h| < 1`` per sub-step), so the model is stable from standstill to its
top speed
(``VehicleParams.top_speed_mps()``, 56.7 m/s = 204 km/h with the defaults).

State layout of one car (float64): ``[x_m, y_m, psi_rad, v_xi_mps, v_eta_mps, yaw_rate_radps]``
(world pose, ``psi`` counter-clockwise from +x, then the article's eq. 27-29 state).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

# --- one car's state vector -------------------------------------------------------------------
X, Y, PSI, V_XI, V_ETA, YAW_RATE = range(6)
N_STATE = 6
# the kernels' working row appends cos/sin of psi (kept exact, so a step costs one sin/cos pair)
COS_PSI, SIN_PSI = 6, 7
N_CAR_ROW = 8
VEHICLE_STATE_NAMES = ("x_m", "y_m", "psi_rad", "v_xi_mps", "v_eta_mps", "yaw_rate_radps")

# --- packed parameter vector used by the compiled kernels (see VehicleParams.as_array) ----------
(
    P_INV_MASS,
    P_INV_YAW_INERTIA,
    P_LF,
    P_LR,
    P_C_FRONT,
    P_C_REAR,
    P_FRONT_GRIP,
    P_REAR_GRIP,
    P_DRAG,
    P_ROLL,
    P_MAX_POWER,
    P_N_SUBSTEPS,
    P_V_KINEMATIC,
    P_GRIP_ACCEL,
    P_INV_BLEND_SPAN,
    P_INV_WHEELBASE,
    P_REAR_K2,
    P_REAR_K3,
    P_REAR_Z_SLIDE,
) = range(19)
N_PARAMS = 19


@dataclass(frozen=True)
class VehicleParams:
    """Every parameter of the car, SI units, each with its source.

    Canale, Fagiano, Ferrara & Vecchio, "Vehicle yaw control via second-order sliding-mode
    technique", Control Engineering Practice 15 (2007) - the passenger-car set used here:
    ``mass_kg``, ``yaw_inertia_kgm2``, ``cg_to_front_m``, ``cg_to_rear_m``,
    ``cornering_stiffness_front_npr``, ``cornering_stiffness_rear_npr``, ``friction_coefficient``,
    ``drag_area_m2`` (C_d A = 0.4 x 1.9 m^2), ``rolling_coefficient``.
    Standard values: ``air_density_kgpm3`` (ISA sea level), ``gravity_mps2``.
    Our choices (the article and Canale et al. give none): ``max_power_w`` = 100 kW, a mid-size
    saloon of this mass, giving a top speed of 56.7 m/s; the integration settings ``n_substeps``,
    ``kinematic_speed_mps`` and ``dynamic_speed_mps`` (see the module docstring).
    """

    mass_kg: float = 1715.0
    yaw_inertia_kgm2: float = 2700.0
    cg_to_front_m: float = 1.07
    cg_to_rear_m: float = 1.47
    cornering_stiffness_front_npr: float = 95117.0
    cornering_stiffness_rear_npr: float = 97556.0
    friction_coefficient: float = 1.0
    drag_area_m2: float = 0.4 * 1.9
    rolling_coefficient: float = 0.016
    air_density_kgpm3: float = 1.225
    gravity_mps2: float = 9.81
    max_power_w: float = 100_000.0
    n_substeps: int = 2
    kinematic_speed_mps: float = 1.0
    dynamic_speed_mps: float = 2.0

    def __post_init__(self) -> None:
        positive = {k: v for k, v in asdict(self).items() if k != "n_substeps"}
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"VehicleParams.{name} must be a finite positive number, got {value!r}")
        if not (isinstance(self.n_substeps, int) and self.n_substeps >= 1):
            raise ValueError(f"VehicleParams.n_substeps must be an integer >= 1, got {self.n_substeps!r}")
        if self.dynamic_speed_mps <= self.kinematic_speed_mps:
            raise ValueError(
                "VehicleParams.dynamic_speed_mps must exceed kinematic_speed_mps, got "
                f"{self.dynamic_speed_mps} <= {self.kinematic_speed_mps}"
            )

    @property
    def wheelbase_m(self) -> float:
        """L = l_f + l_r."""
        return self.cg_to_front_m + self.cg_to_rear_m

    @property
    def front_load_n(self) -> float:
        """Static normal load on the front axle, m g l_r / L."""
        return self.mass_kg * self.gravity_mps2 * self.cg_to_rear_m / self.wheelbase_m

    @property
    def rear_load_n(self) -> float:
        """Static normal load on the rear axle, m g l_f / L."""
        return self.mass_kg * self.gravity_mps2 * self.cg_to_front_m / self.wheelbase_m

    @property
    def understeer_gradient_s2pm(self) -> float:
        """K of the linear single-track yaw gain r / delta = v / (L + K v^2), in rad s^2 / m."""
        return (
            self.mass_kg
            / self.wheelbase_m
            * (
                self.cg_to_rear_m / self.cornering_stiffness_front_npr
                - self.cg_to_front_m / self.cornering_stiffness_rear_npr
            )
        )

    @property
    def drag_coefficient_kgpm(self) -> float:
        """k in F_drag = k v^2, i.e. 0.5 rho C_d A."""
        return 0.5 * self.air_density_kgpm3 * self.drag_area_m2

    @property
    def rolling_force_n(self) -> float:
        """F_roll = c_rr m g."""
        return self.rolling_coefficient * self.mass_kg * self.gravity_mps2

    def resistance_n(self, speed_mps: np.ndarray | float) -> np.ndarray | float:
        """Drag plus rolling resistance at a forward speed (N)."""
        return self.drag_coefficient_kgpm * np.square(speed_mps) + self.rolling_force_n

    def top_speed_mps(self) -> float:
        """Speed where the power limit balances drag + rolling: k v^3 + F_roll v = P_max."""
        roots = np.roots([self.drag_coefficient_kgpm, 0.0, self.rolling_force_n, -self.max_power_w])
        return float(max(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0.0))

    def as_array(self) -> np.ndarray:
        """The packed float64 vector the compiled kernels read (indices ``P_*`` of this module)."""
        p = np.empty(N_PARAMS)
        p[P_INV_MASS] = 1.0 / self.mass_kg
        p[P_INV_YAW_INERTIA] = 1.0 / self.yaw_inertia_kgm2
        p[P_LF] = self.cg_to_front_m
        p[P_LR] = self.cg_to_rear_m
        p[P_C_FRONT] = self.cornering_stiffness_front_npr
        p[P_C_REAR] = self.cornering_stiffness_rear_npr
        p[P_FRONT_GRIP] = self.friction_coefficient * self.front_load_n
        p[P_REAR_GRIP] = self.friction_coefficient * self.rear_load_n
        p[P_DRAG] = self.drag_coefficient_kgpm
        p[P_ROLL] = self.rolling_force_n
        p[P_MAX_POWER] = self.max_power_w
        p[P_N_SUBSTEPS] = self.n_substeps
        p[P_V_KINEMATIC] = self.kinematic_speed_mps
        p[P_GRIP_ACCEL] = self.friction_coefficient * self.gravity_mps2
        p[P_INV_BLEND_SPAN] = 1.0 / (self.dynamic_speed_mps - self.kinematic_speed_mps)
        p[P_INV_WHEELBASE] = 1.0 / self.wheelbase_m
        p[P_REAR_K2], p[P_REAR_K3], p[P_REAR_Z_SLIDE] = _fiala_coefficients(
            self.cornering_stiffness_rear_npr, p[P_REAR_GRIP]
        )
        p.flags.writeable = False
        return p

    def to_dict(self) -> dict[str, float | int]:
        """JSON-serialisable form (``VehicleParams(**d)`` rebuilds it)."""
        return asdict(self)


DEFAULT_VEHICLE = VehicleParams()


# --- compiled kernels ---------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _fiala(z: float, stiffness: float, grip: float, k2: float, k3: float, z_slide: float) -> float:
    """Fiala brush lateral force at z = tan(slip angle): z (C - k2 |z| + k3 z^2) below sliding, else
    +-grip; ``k2 = C^2 / (3 grip)``, ``k3 = C^3 / (27 grip^2)``, ``z_slide = 3 grip / C`` (0 if no grip)."""
    if z >= z_slide:
        return grip
    if z <= -z_slide:
        return -grip
    return z * (stiffness - k2 * abs(z) + k3 * z * z)


@nb.njit(cache=True, inline="always")
def _fiala_coefficients(stiffness: float, grip: float) -> tuple:
    """(k2, k3, z_slide) of :func:`_fiala` for a tyre of this stiffness and lateral grip."""
    if grip <= 0.0:
        return 0.0, 0.0, 0.0
    inv_grip = 1.0 / grip
    return (
        stiffness * stiffness * inv_grip * (1.0 / 3.0),
        stiffness * stiffness * stiffness * inv_grip * inv_grip * (1.0 / 27.0),
        3.0 * grip / stiffness,
    )


@nb.njit(cache=True, inline="always")
def advance_car(cars: np.ndarray, i: int, delta: float, force: float, p: np.ndarray, dt: float) -> tuple:
    """Advance car i's row ``cars[i, 0:8]`` (state, then cos/sin of psi) in place by ``dt``.

    (Row i is indexed, never sliced: a slice inside a threaded loop costs an atomic reference count.)

    (delta, P_f) are held over the step; the power limit is evaluated at the step's initial speed
    (zero-order hold, like the command itself). Returns ``(lat_accel_mps2, lon_accel_mps2,
    tractive_work_j)``: the body-frame specific forces (what an accelerometer at the centre of
    gravity reads) averaged over the sub-steps, and the positive work ``max(F_x, 0) v_eta dt``.
    """
    n_sub = int(p[P_N_SUBSTEPS])
    inv_n = 1.0 / n_sub
    h = dt * inv_n
    inv_h = n_sub / dt
    inv_m = p[P_INV_MASS]
    lf = p[P_LF]
    lr = p[P_LR]
    v_kin = p[P_V_KINEMATIC]
    inv_span = p[P_INV_BLEND_SPAN]
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)
    tan_d = sin_d / cos_d
    kin_yaw_per_speed = tan_d * p[P_INV_WHEELBASE]
    grip_accel = p[P_GRIP_ACCEL]

    v_xi = cars[i, V_XI]
    v_eta = cars[i, V_ETA]
    r = cars[i, YAW_RATE]
    front_grip = p[P_FRONT_GRIP]
    fx = min(max(force, -front_grip), front_grip)
    if fx > 0.0 and fx * v_eta > p[P_MAX_POWER]:
        fx = p[P_MAX_POWER] / v_eta
    c_f = p[P_C_FRONT]
    c_r = p[P_C_REAR]
    grip_f = math.sqrt(max(front_grip * front_grip - fx * fx, 0.0))  # friction circle
    grip_r = p[P_REAR_GRIP]
    k2_f, k3_f, zs_f = _fiala_coefficients(c_f, grip_f)
    k2_r, k3_r, zs_r = p[P_REAR_K2], p[P_REAR_K3], p[P_REAR_Z_SLIDE]
    fx_lon = fx * cos_d
    fx_lat = fx * sin_d
    tractive_power = fx if fx > 0.0 else 0.0

    dx_body = 0.0  # displacement in the frame of the heading at the start of the step
    dy_body = 0.0
    dpsi = 0.0
    lat_sum = 0.0
    lon_sum = 0.0
    work = 0.0
    for _ in range(n_sub):
        resist = p[P_DRAG] * v_eta * v_eta + p[P_ROLL]
        w = min(max((v_eta - v_kin) * inv_span, 0.0), 1.0)
        a_lon = (fx_lon - resist) * inv_m  # kinematic regime: no lateral tyre force
        a_lat = 0.0
        v_xi_dyn = 0.0
        r_dyn = 0.0
        if w > 0.0:
            inv_v = 1.0 / v_eta
            q_front = (v_xi + lf * r) * inv_v
            tan_den = 1.0 + q_front * tan_d
            if tan_den > 0.0:
                fy_f = _fiala((tan_d - q_front) / tan_den, c_f, grip_f, k2_f, k3_f, zs_f)
            else:  # |front slip| > pi/2: the tyres slide sideways or backwards
                fy_f = grip_f if tan_d > q_front else -grip_f
            fy_r = _fiala((lr * r - v_xi) * inv_v, c_r, grip_r, k2_r, k3_r, zs_r)
            front_lat = fx_lat + fy_f * cos_d
            a_lat_dyn = (front_lat + fy_r) * inv_m
            v_xi_dyn = v_xi + h * (a_lat_dyn - v_eta * r)
            r_dyn = r + h * (lf * front_lat - lr * fy_r) * p[P_INV_YAW_INERTIA]
            a_lon = w * ((fx_lon - fy_f * sin_d - resist) * inv_m + v_xi * r) + (1.0 - w) * a_lon
            a_lat = w * a_lat_dyn
        if v_eta <= 0.0 and a_lon < 0.0:
            a_lon = 0.0  # held still by brakes / rolling friction
        v_eta_new = max(v_eta + h * a_lon, 0.0)
        yaw_kin = v_eta_new * kin_yaw_per_speed
        # kinematic lateral velocity l_r r, approached as fast as the tyres' friction allows
        a_lat_kin = min(max((lr * yaw_kin - v_xi) * inv_h + v_eta_new * yaw_kin, -grip_accel), grip_accel)
        v_xi_new = w * v_xi_dyn + (1.0 - w) * (v_xi + h * (a_lat_kin - v_eta_new * yaw_kin))
        r_new = w * r_dyn + (1.0 - w) * yaw_kin
        a_lat += (1.0 - w) * a_lat_kin
        lon_sum += (v_eta_new - v_eta) * inv_h - v_xi * r
        lat_sum += a_lat
        work += tractive_power * v_eta * h
        v_xi = v_xi_new
        v_eta = v_eta_new
        r = r_new
        # semi-implicit Euler for the pose, in the frame of the step's initial heading: the small
        # rotation dpsi (|dpsi| <= |r| dt, 0.2 rad even when spinning at 10 rad/s) by its Taylor
        # series, truncation error < 1e-10, instead of a sin/cos per sub-step
        dpsi += h * r
        d2 = dpsi * dpsi
        c = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0))
        s = dpsi * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0)))
        dx_body += h * (v_eta * c - v_xi * s)
        dy_body += h * (v_eta * s + v_xi * c)
    cos0 = cars[i, COS_PSI]
    sin0 = cars[i, SIN_PSI]
    cars[i, X] += cos0 * dx_body - sin0 * dy_body
    cars[i, Y] += sin0 * dx_body + cos0 * dy_body
    psi = cars[i, PSI] + dpsi
    cars[i, PSI] = psi
    cars[i, COS_PSI] = math.cos(psi)
    cars[i, SIN_PSI] = math.sin(psi)
    cars[i, V_XI] = v_xi
    cars[i, V_ETA] = v_eta
    cars[i, YAW_RATE] = r
    return lat_sum * inv_n, lon_sum * inv_n, work


@nb.njit(cache=True)
def _rollout_kernel(
    states: np.ndarray, commands: np.ndarray, p: np.ndarray, dt: float, out: np.ndarray, diag: np.ndarray
) -> None:
    n_steps = commands.shape[0]
    car = np.empty((1, N_CAR_ROW))
    for i in range(states.shape[0]):
        car[0, :N_STATE] = states[i]
        car[0, COS_PSI] = math.cos(states[i, PSI])
        car[0, SIN_PSI] = math.sin(states[i, PSI])
        out[0, i] = states[i]
        for k in range(n_steps):
            lat, lon, work = advance_car(car, 0, commands[k, i, 0], commands[k, i, 1], p, dt)
            out[k + 1, i] = car[0, :N_STATE]
            diag[k, i, 0] = lat
            diag[k, i, 1] = lon
            diag[k, i, 2] = work


class Rollout(NamedTuple):
    """States (T+1, N, 6) x_0..x_T and per-step diagnostics (T, N) of :func:`rollout`."""

    states: np.ndarray
    lat_accel_mps2: np.ndarray
    lon_accel_mps2: np.ndarray
    tractive_work_j: np.ndarray


def rollout(
    initial_states: np.ndarray,
    commands: np.ndarray,
    params: VehicleParams = DEFAULT_VEHICLE,
    dt_s: float = 0.02,
) -> Rollout:
    """Integrate N cars through T steps: ``commands[k, i] = (delta_rad, P_f_N)`` held over step k.

    ``initial_states`` is (N, 6) (or (6,) for one car), ``commands`` (T, N, 2) (or (T, 2)). The inputs
    are used as given (no clipping to the article's limits - the env does that).
    """
    states = np.asarray(initial_states, dtype=np.float64)
    cmds = np.asarray(commands, dtype=np.float64)
    single = states.ndim == 1
    if single:
        states = states[None, :]
        cmds = cmds[:, None, :] if cmds.ndim == 2 else cmds
    if states.ndim != 2 or states.shape[1] != N_STATE:
        raise ValueError(f"initial_states must have shape (N, {N_STATE}), got {np.shape(initial_states)}")
    if cmds.ndim != 3 or cmds.shape[1:] != (states.shape[0], 2):
        raise ValueError(f"commands must have shape (T, {states.shape[0]}, 2), got {np.shape(commands)}")
    if not (np.isfinite(states).all() and np.isfinite(cmds).all()):
        raise ValueError("initial_states and commands must be finite")
    if np.any(states[:, V_ETA] < 0.0):
        raise ValueError("initial v_eta must be >= 0 (the car has no reverse gear)")
    out = np.empty((cmds.shape[0] + 1, states.shape[0], N_STATE))
    diag = np.empty((cmds.shape[0], states.shape[0], 3))
    _rollout_kernel(states, cmds, params.as_array(), float(dt_s), out, diag)
    if single:
        out, diag = out[:, 0], diag[:, 0]
    return Rollout(out, diag[..., 0], diag[..., 1], diag[..., 2])
