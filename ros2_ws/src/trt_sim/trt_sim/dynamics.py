"""Newton-Euler dynamics of the TRT (thesis ch. 3.2, eq. 3.5 to 3.10) and the effects of sec. 3.3.

Reference implementation in readable numpy. The fast fixed-step integrator in ``integrator.py``
implements the same equations in numba scalar code; a test checks that both agree.

State ``x`` (13,) = ``[pos(3) world m, vel(3) world m/s, quat wxyz(4) body->world,
omega(3) body rad/s]``. Input ``u`` (6,) = ``[F1, F2, F3, a1, a2, a3]`` in N and rad: the
*effective* actuator values (after the actuator model of ``actuators.py`` when its effects are on).

Equations (defaults, all sec. 3.3 effects off):

- thrust vectors ``f_i = Ry(a_i) [0 0 F_i]`` (i = 1, 2), ``f_3 = Rx(a_3) [0 0 F_3]`` (eq. 3.5);
- ``v' = C_b^n (sum f_i) / m + [0 0 -g]`` (eq. 3.5 rotated into the world frame, eq. 3.10);
- ``J w' = sum L_i x f_i + K_t (f1 - f2 + f3) - w x J w`` (eq. 3.6 to 3.9);
- ``q' = 0.5 q (x) [0 w]`` (replaces the Euler-rate row ``T^-1 w`` of eq. 3.10; no singularity).

Optional (``params.effects``): drag (eq. 3.11) on the air-relative body velocity, constant wind
(world frame; acts through the drag force), rotor gyroscopic torques ``M1`` (eq. 3.12) and
``M2`` (eq. 3.13, needs the tilt rate ``alpha_dot``), and rotor drag (not in the thesis; see
``rotor_drag``): ``f_d,i = -c F_i (I - e_i e_i^T) v_i`` at rotor ``i`` (``e_i`` its thrust axis,
``v_i`` the air velocity of its hub in body axes), with the torque ``L_i x f_d,i``. Rotor drag
makes the accelerometer see the tilt: in unaccelerated flight the specific force is ``g`` up.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .params import default_params
from .rotations import dcm_from_quat, quat_mul, t_inverse

if TYPE_CHECKING:
    import control

    from trt_sim.params import VehicleParams

STATE_SIZE = 13
INPUT_SIZE = 6


def _p(params: VehicleParams) -> VehicleParams:
    """Resolve ``params`` (VehicleParams, None, or an nlsys dict with key 'vehicle')."""
    if params is None:
        return default_params()
    if isinstance(params, dict):
        return params.get('vehicle') or default_params()
    return params


def thrust_vectors(u: np.ndarray) -> np.ndarray:
    """Thrust vectors ``f_i`` (3, 3) in the body frame, rows i = 1..3, N (eq. 3.5).

    ``f_1,2 = Ry(a) [0 0 F] = [F sin a, 0, F cos a]``; ``f_3 = Rx(a) [0 0 F] = [0, -F sin a,
    F cos a]``.
    """
    f1, f2, f3, a1, a2, a3 = (float(v) for v in u)
    return np.array([
        [f1 * math.sin(a1), 0.0, f1 * math.cos(a1)],
        [f2 * math.sin(a2), 0.0, f2 * math.cos(a2)],
        [0.0, -f3 * math.sin(a3), f3 * math.cos(a3)],
    ])


def rotor_speeds(u: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Rotor speeds (3,) in rad/s from thrust, ``w_max sqrt(F / F_max)`` (fig. 2.2 quadratic)."""
    a = params.actuators
    return np.array([a.rotor_speed_max * math.sqrt(max(float(u[i]), 0.0) / a.thrust_max)
                     for i in range(3)])


def rotor_momenta(u: np.ndarray, params: VehicleParams,
                  inertia_diag: np.ndarray | None = None) -> np.ndarray:
    """Rotor angular momenta ``h_i = Jm R_i [0 0 s_i w_i]`` (3, 3), body frame, N m s (eq. 3.12).

    ``inertia_diag`` (3,) replaces Jm (eq. 3.13 uses Jms); ``s_i`` is ``params.rotor.spin``.
    """
    axes = thrust_vectors(np.concatenate([np.ones(3), np.asarray(u, float)[3:6]]))  # unit
    w = rotor_speeds(u, params) * params.rotor.spin
    jd = params.rotor.jm if inertia_diag is None else np.asarray(inertia_diag, float)
    return jd[None, :] * axes * w[:, None]


def drag_force_body(v_air_body: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Drag force (3,) in the body frame, N, eq. 3.11 with the sign opposing the air velocity.

    ``F = -0.5 rho diag(A C) [v_x |v_x|, v_y |v_y|, v_z |v_z|]``; ``v_air_body`` is the velocity
    relative to the air in body axes, m/s.
    """
    k = 0.5 * params.aero.rho * params.aero.drag_area * params.aero.drag_coeff
    v = np.asarray(v_air_body, dtype=float)
    return -k * v * np.abs(v)


def rotor_drag(v_air_body: np.ndarray, omega: np.ndarray, u: np.ndarray,
               params: VehicleParams) -> tuple:
    """Rotor drag forces (3, 3) at the rotors and their torque (3,) about the COG, body frame.

    Induced drag / blade flapping of rotor ``i`` (Martin & Salaun 2010; Faessler et al. 2018):
    ``f_d,i = -c max(F_i, 0) (I - e_i e_i^T) v_i`` N, with ``c = aero.rotor_drag_coeff`` s/m,
    ``e_i`` the unit thrust axis of eq. 3.5 (tilted by the servo), and ``v_i = v_air_body +
    omega x L_i`` the air velocity of the rotor hub in body axes, m/s (``v_air_body`` the
    COG's, ``omega`` rad/s). The force acts at the hub, so the torque is ``sum L_i x f_d,i``
    N m. A negative thrust command (no thrust saturation) gives no rotor drag.
    """
    p = _p(params)
    u = np.asarray(u, dtype=float)
    axes = thrust_vectors(np.concatenate([np.ones(3), u[3:6]]))  # unit e_i, rows
    v_hub = np.asarray(v_air_body, float)[None, :] + np.cross(np.asarray(omega, float), p.arms)
    v_perp = v_hub - (v_hub * axes).sum(axis=1)[:, None] * axes
    fd = -p.aero.rotor_drag_coeff * np.maximum(u[0:3], 0.0)[:, None] * v_perp
    return fd, np.cross(p.arms, fd).sum(axis=0)


def body_wrench(x: np.ndarray, u: np.ndarray, params: VehicleParams | None = None,
                wind_world: np.ndarray | None = None,
                alpha_dot: np.ndarray | None = None) -> tuple:
    """Total force (world frame, N, without gravity) and torque (body frame, N m) on the TRT.

    Implements eq. 3.5 (thrust), 3.7 (``sum L_i x f_i``), 3.8 (``K_t (f1 - f2 + f3)``) and, when
    enabled in ``params.effects``, drag (eq. 3.11), M1 (eq. 3.12), M2 (eq. 3.13) and rotor drag
    (``rotor_drag``, force and torque). The gyroscopic term ``w x J w`` (eq. 3.9) is not
    included here (see ``f``). ``wind_world`` (3,) m/s overrides the constant wind (used only
    when ``effects.wind``); ``alpha_dot`` (3,) rad/s is the tilt rate for M2 (default 0).
    """
    p = _p(params)
    fv = thrust_vectors(u)
    c_bn = dcm_from_quat(x[6:10])
    f_body = fv.sum(axis=0)
    tau = np.cross(p.arms, fv).sum(axis=0) + p.k_t * (fv[0] - fv[1] + fv[2])
    e = p.effects
    if e.drag or e.wind or e.rotor_drag:
        wind = np.zeros(3)
        if e.wind:
            wind = p.aero.wind_velocity if wind_world is None else np.asarray(wind_world, float)
        v_air_body = c_bn.T @ (np.asarray(x[3:6], float) - wind)
        if e.drag or e.wind:
            f_body = f_body + drag_force_body(v_air_body, p)
        if e.rotor_drag:
            fd, tau_d = rotor_drag(v_air_body, x[10:13], u, p)
            f_body = f_body + fd.sum(axis=0)
            tau = tau + tau_d
    if e.rotor_gyro:
        h = rotor_momenta(u, p)
        omega = np.asarray(x[10:13], float)
        tau = tau + np.cross(h, omega).sum(axis=0)  # M1 = sum h_i x w (eq. 3.12)
        ad = np.zeros(3) if alpha_dot is None else np.asarray(alpha_dot, float)
        tilt_axes = np.array([[0.0, ad[0], 0.0], [0.0, ad[1], 0.0], [ad[2], 0.0, 0.0]])
        hs = rotor_momenta(u, p, p.rotor.jms)
        tau = tau + np.cross(hs, tilt_axes).sum(axis=0)  # M2 = sum h_i x [tilt rate] (3.13)
    return c_bn @ f_body, tau


def f(t: float, x: np.ndarray, u: np.ndarray, params: VehicleParams | None = None,
      wind_world: np.ndarray | None = None, alpha_dot: np.ndarray | None = None) -> np.ndarray:
    """State derivative ``x'`` (13,) of the rigid body, python-control ``nlsys`` signature.

    ``t`` s (unused, time invariant), ``x`` (13,) state, ``u`` (6,) effective actuator values,
    ``params`` VehicleParams (or None for the defaults, or an nlsys dict ``{'vehicle': p}``).
    Eq. 3.5 to 3.10 with the attitude propagated as a quaternion.
    """
    p = _p(params)
    x = np.asarray(x, dtype=float)
    force_w, tau = body_wrench(x, u, p, wind_world, alpha_dot)
    omega = x[10:13]
    acc = force_w / p.mass + np.array([0.0, 0.0, -p.g])
    omega_dot = p.inertia_inv @ (tau - np.cross(omega, p.inertia @ omega))
    q_dot = 0.5 * quat_mul(x[6:10], np.array([0.0, omega[0], omega[1], omega[2]]))
    return np.concatenate([x[3:6], acc, q_dot, omega_dot])


def attitude_rhs(x6: np.ndarray, u: np.ndarray, params: VehicleParams | None = None) -> np.ndarray:
    """The attitude rows of ``h(x, u)`` (eq. 3.10) for ``x = [phi, theta, psi, p, q, r]``, (6,).

    ``[phi', theta', psi'] = T^-1 [p q r]`` (eq. 3.4) and ``[p' q' r'] = J^-1 M_tot`` (eq. 3.6);
    the torques do not depend on attitude (no gravity torque about the COG). This is the model
    that eq. 5.1 to 5.4 linearise (Appendix A). Drag and wind are not part of it.
    """
    p = _p(params)
    x6 = np.asarray(x6, dtype=float)
    fv = thrust_vectors(u)
    tau = np.cross(p.arms, fv).sum(axis=0) + p.k_t * (fv[0] - fv[1] + fv[2])
    w = x6[3:6]
    w_dot = p.inertia_inv @ (tau - np.cross(w, p.inertia @ w))
    return np.concatenate([t_inverse(*x6[0:3]) @ w, w_dot])


def linear_and_angular_accel(x: np.ndarray, u: np.ndarray,
                             params: VehicleParams | None = None) -> tuple:
    """World linear acceleration (3,) m/s^2 and body angular acceleration (3,) rad/s^2 at x, u."""
    dx = f(0.0, x, u, params)
    return dx[3:6], dx[10:13]


def as_nlsys(params: VehicleParams | None = None, name: str = 'trt') -> control.NonlinearIOSystem:
    """Return a python-control ``NonlinearIOSystem`` of ``f`` (13 states, 6 inputs, state out).

    Imports ``control`` lazily (only this helper needs it).
    """
    import control
    p = _p(params)
    return control.nlsys(lambda t, x, u, prm: f(t, x, u, p), None, inputs=INPUT_SIZE,
                         states=STATE_SIZE, outputs=STATE_SIZE, name=name)
