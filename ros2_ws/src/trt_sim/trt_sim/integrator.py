"""Fast fixed-step RK4 core (numba) for the TRT model of ``dynamics.py`` and the actuator model.

Per physics step of ``dt`` (default 1e-3 s):

1. Actuator model (exact discretisation, one step of ``dt``; each part behind an effect switch):
   thrust saturation ``[0, F_max]`` and tilt saturation ``+-tilt_limit`` on the command, servo slew
   ``|a'| <= servo_rate`` (exact rate limiter), first-order motor lag
   ``F_{k+1} = F_c + (F_k - F_c) exp(-dt / tau)``. With every switch off the actuator state equals
   the command (the thesis model). With lag (slew) on, the rigid body sees the mean of the thrust
   (tilt) state before and after the step (held over the RK4 step; second order for smooth
   actuator motion), otherwise the saturated command itself; and the tilt rate
   ``(a_{k+1} - a_k) / dt`` for M2 (eq. 3.13).
2. Gusts (if ``effects.wind``): first-order Gauss-Markov per world axis, exact discretisation,
   driven by standard normals drawn from a seeded ``numpy.random.Generator`` by the caller.
3. Classical RK4 of eq. 3.5 to 3.10 (13-state quaternion form), quaternion renormalised.
4. Ground plane (if ``effects.ground``): if ``z < height`` the body is put back on the plane and
   its linear and angular velocity are zeroed (inelastic sticking contact: it rests, never falls
   through).

The numba functions take scalar math on preallocated arrays; ``pack_params`` flattens
``VehicleParams`` into the float array ``P`` and the int array ``flags`` they read.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from trt_common.jit import njit

from .dynamics import f as f_reference
from .params import EFFECTS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from trt_sim.params import VehicleParams

# Indices into the packed parameter array P.
I_M, I_G, I_KT = 0, 1, 2
I_J, I_JI, I_L = 3, 12, 21
I_KD, I_JM, I_JMS, I_SPIN = 30, 33, 36, 39
I_WMAX, I_FMAX, I_TILT, I_SRATE, I_TAU, I_GROUND = 42, 43, 44, 45, 46, 47
I_WIND, I_GSTD, I_GTAU = 48, 51, 52
I_RDRAG = 53
N_P = 54
# Indices into flags.
FL_LAG, FL_SLEW, FL_SSAT, FL_TSAT, FL_DRAG, FL_RGYRO, FL_GROUND, FL_WIND, FL_RDRAG = range(9)



def pack_params(params: VehicleParams) -> tuple:
    """Flatten ``VehicleParams`` into ``(P float64 (54,), flags int64 (9,))`` for numba."""
    p = params
    P = np.zeros(N_P)
    P[I_M], P[I_G], P[I_KT] = p.mass, p.g, p.k_t
    P[I_J:I_J + 9] = p.inertia.ravel()
    P[I_JI:I_JI + 9] = np.linalg.inv(p.inertia).ravel()
    P[I_L:I_L + 9] = p.arms.ravel()
    P[I_KD:I_KD + 3] = 0.5 * p.aero.rho * p.aero.drag_area * p.aero.drag_coeff
    P[I_JM:I_JM + 3] = p.rotor.jm
    P[I_JMS:I_JMS + 3] = p.rotor.jms
    P[I_SPIN:I_SPIN + 3] = p.rotor.spin
    a = p.actuators
    P[I_WMAX], P[I_FMAX], P[I_TILT] = a.rotor_speed_max, a.thrust_max, a.tilt_limit
    P[I_SRATE], P[I_TAU] = a.servo_rate, a.motor_time_constant
    P[I_GROUND] = p.ground.height
    P[I_WIND:I_WIND + 3] = p.aero.wind_velocity
    P[I_GSTD], P[I_GTAU] = p.aero.gust_std, p.aero.gust_time_constant
    P[I_RDRAG] = p.aero.rotor_drag_coeff
    flags = np.array([int(getattr(p.effects, n)) for n in EFFECTS], dtype=np.int64)
    return P, flags


@njit(cache=True)
def _deriv(x: np.ndarray, act: np.ndarray, adot: np.ndarray, wx: float, wy: float, wz: float,
           P: np.ndarray, flags: np.ndarray, dx: np.ndarray) -> None:
    """Write the 13-state derivative of eq. 3.5 to 3.10 (+ enabled effects) into ``dx``."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    p, q, r = x[10], x[11], x[12]
    # DCM C_b^n from the quaternion.
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qw * qz)
    r02 = 2.0 * (qx * qz + qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    # Thrust vectors (eq. 3.5).
    s1, c1 = math.sin(act[3]), math.cos(act[3])
    s2, c2 = math.sin(act[4]), math.cos(act[4])
    s3, c3 = math.sin(act[5]), math.cos(act[5])
    f1x, f1z = act[0] * s1, act[0] * c1
    f2x, f2z = act[1] * s2, act[1] * c2
    f3y, f3z = -act[2] * s3, act[2] * c3
    fbx = f1x + f2x
    fby = f3y
    fbz = f1z + f2z + f3z
    # Thrust torque sum L_i x f_i (eq. 3.7), f_1,2 = (fx, 0, fz), f_3 = (0, fy, fz).
    l1x, l1y, l1z = P[I_L], P[I_L + 1], P[I_L + 2]
    l2x, l2y, l2z = P[I_L + 3], P[I_L + 4], P[I_L + 5]
    l3x, l3y, l3z = P[I_L + 6], P[I_L + 7], P[I_L + 8]
    tx = l1y * f1z + l2y * f2z + (l3y * f3z - l3z * f3y)
    ty = (l1z * f1x - l1x * f1z) + (l2z * f2x - l2x * f2z) - l3x * f3z
    tz = -l1y * f1x - l2y * f2x + l3x * f3y
    # Reaction torque K_t (f1 - f2 + f3) (eq. 3.8).
    kt = P[I_KT]
    tx += kt * (f1x - f2x)
    ty += kt * f3y
    tz += kt * (f1z - f2z + f3z)
    if flags[FL_DRAG] or flags[FL_WIND] or flags[FL_RDRAG]:
        ax, ay, az = x[3], x[4], x[5]
        if flags[FL_WIND]:
            ax -= wx
            ay -= wy
            az -= wz
        # Air velocity in body axes: C_n^b = C_b^n^T.
        vbx = r00 * ax + r10 * ay + r20 * az
        vby = r01 * ax + r11 * ay + r21 * az
        vbz = r02 * ax + r12 * ay + r22 * az
        if flags[FL_DRAG] or flags[FL_WIND]:
            fbx -= P[I_KD] * vbx * abs(vbx)
            fby -= P[I_KD + 1] * vby * abs(vby)
            fbz -= P[I_KD + 2] * vbz * abs(vbz)
        if flags[FL_RDRAG]:
            # Rotor drag -c F_i (I - e_i e_i^T) v_i at hub L_i, v_i = v_b + omega x L_i.
            cd = P[I_RDRAG]
            for i in range(3):
                lx, ly, lz = P[I_L + 3 * i], P[I_L + 3 * i + 1], P[I_L + 3 * i + 2]
                if i == 0:
                    ex, ey, ez = s1, 0.0, c1
                elif i == 1:
                    ex, ey, ez = s2, 0.0, c2
                else:
                    ex, ey, ez = 0.0, -s3, c3
                hx = vbx + (q * lz - r * ly)
                hy = vby + (r * lx - p * lz)
                hz = vbz + (p * ly - q * lx)
                ve = hx * ex + hy * ey + hz * ez
                k = -cd * max(act[i], 0.0)
                dfx = k * (hx - ve * ex)
                dfy = k * (hy - ve * ey)
                dfz = k * (hz - ve * ez)
                fbx += dfx
                fby += dfy
                fbz += dfz
                tx += ly * dfz - lz * dfy
                ty += lz * dfx - lx * dfz
                tz += lx * dfy - ly * dfx
    if flags[FL_RGYRO]:
        wmax, fmax = P[I_WMAX], P[I_FMAX]
        for i in range(3):
            fi = act[i]
            w = wmax * math.sqrt(fi / fmax) if fi > 0.0 else 0.0
            w *= P[I_SPIN + i]
            if i < 2:
                sa, ca = math.sin(act[3 + i]), math.cos(act[3 + i])
                ex, ey, ez = sa, 0.0, ca
            else:
                ex, ey, ez = 0.0, -s3, c3
            hx, hy, hz = P[I_JM] * ex * w, P[I_JM + 1] * ey * w, P[I_JM + 2] * ez * w
            # M1 = h x omega (eq. 3.12).
            tx += hy * r - hz * q
            ty += hz * p - hx * r
            tz += hx * q - hy * p
            # M2 = h_s x tilt rate (eq. 3.13): about body y for motors 1, 2, body x for motor 3.
            gx, gy, gz = P[I_JMS] * ex * w, P[I_JMS + 1] * ey * w, P[I_JMS + 2] * ez * w
            if i < 2:
                tx += -gz * adot[i]
                tz += gx * adot[i]
            else:
                ty += gz * adot[2]
                tz += -gy * adot[2]
    m = P[I_M]
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = (r00 * fbx + r01 * fby + r02 * fbz) / m
    dx[4] = (r10 * fbx + r11 * fby + r12 * fbz) / m
    dx[5] = (r20 * fbx + r21 * fby + r22 * fbz) / m - P[I_G]
    dx[6] = 0.5 * (-qx * p - qy * q - qz * r)
    dx[7] = 0.5 * (qw * p + qy * r - qz * q)
    dx[8] = 0.5 * (qw * q - qx * r + qz * p)
    dx[9] = 0.5 * (qw * r + qx * q - qy * p)
    # Gyroscopic term w x J w (eq. 3.9), full J.
    J = P[I_J:I_J + 9]
    jwx = J[0] * p + J[1] * q + J[2] * r
    jwy = J[3] * p + J[4] * q + J[5] * r
    jwz = J[6] * p + J[7] * q + J[8] * r
    mx = tx - (q * jwz - r * jwy)
    my = ty - (r * jwx - p * jwz)
    mz = tz - (p * jwy - q * jwx)
    Ji = P[I_JI:I_JI + 9]
    dx[10] = Ji[0] * mx + Ji[1] * my + Ji[2] * mz
    dx[11] = Ji[3] * mx + Ji[4] * my + Ji[5] * mz
    dx[12] = Ji[6] * mx + Ji[7] * my + Ji[8] * mz


@njit(cache=True)
def _actuator_update(act: np.ndarray, u: np.ndarray, dt: float, P: np.ndarray, flags: np.ndarray,
                     out: np.ndarray) -> None:
    """Advance actuator state ``act`` (6,) one step ``dt`` toward command ``u``, into ``out``."""
    fmax, tilt = P[I_FMAX], P[I_TILT]
    decay = math.exp(-dt / P[I_TAU])
    for i in range(3):
        fc = u[i]
        if flags[FL_TSAT]:
            fc = min(max(fc, 0.0), fmax)
        if flags[FL_LAG]:
            out[i] = fc + (act[i] - fc) * decay
        else:
            out[i] = fc
    dmax = P[I_SRATE] * dt
    for i in range(3, 6):
        ac = u[i]
        if flags[FL_SSAT]:
            ac = min(max(ac, -tilt), tilt)
        if flags[FL_SLEW]:
            d = ac - act[i]
            d = min(max(d, -dmax), dmax)
            out[i] = act[i] + d
        else:
            out[i] = ac


@njit(cache=True)
def run_steps(x: np.ndarray, act: np.ndarray, u: np.ndarray, n: int, dt: float, P: np.ndarray,
              flags: np.ndarray, gust: np.ndarray, gust_noise: np.ndarray, v_prev: np.ndarray,
              accel: np.ndarray) -> None:
    """Advance state ``x`` (13,) and actuator ``act`` (6,) in place by ``n`` RK4 steps of ``dt``.

    ``u`` (6,) command held over the steps; ``gust`` (3,) gust state (m/s, world, in place);
    ``gust_noise`` (n, 3) standard normals (or (0, 3) when wind is off); ``v_prev`` (3,) receives
    the world velocity before the last step and ``accel`` (3,) the mean world acceleration over
    it, ``(v - v_prev) / dt`` [m/s^2] (what the IMU senses); both untouched when ``n`` is 0.
    """
    k1 = np.empty(13)
    k2 = np.empty(13)
    k3 = np.empty(13)
    k4 = np.empty(13)
    xt = np.empty(13)
    act_new = np.empty(6)
    act_mid = np.empty(6)
    adot = np.empty(3)
    phi_g = math.exp(-dt / P[I_GTAU])
    sig_g = P[I_GSTD] * math.sqrt(1.0 - phi_g * phi_g)
    h2 = 0.5 * dt
    for k in range(n):
        _actuator_update(act, u, dt, P, flags, act_new)
        for i in range(6):
            # Mean over the step only for a dynamic actuator (lag / slew); else the command.
            if (i < 3 and flags[FL_LAG]) or (i >= 3 and flags[FL_SLEW]):
                act_mid[i] = 0.5 * (act[i] + act_new[i])
            else:
                act_mid[i] = act_new[i]
        for i in range(3):
            adot[i] = (act_new[3 + i] - act[3 + i]) / dt
        for i in range(6):
            act[i] = act_new[i]
        wx = wy = wz = 0.0
        if flags[FL_WIND]:
            if gust_noise.shape[0] > k:
                for i in range(3):
                    gust[i] = phi_g * gust[i] + sig_g * gust_noise[k, i]
            wx = P[I_WIND] + gust[0]
            wy = P[I_WIND + 1] + gust[1]
            wz = P[I_WIND + 2] + gust[2]
        v_prev[0], v_prev[1], v_prev[2] = x[3], x[4], x[5]
        _deriv(x, act_mid, adot, wx, wy, wz, P, flags, k1)
        for i in range(13):
            xt[i] = x[i] + h2 * k1[i]
        _deriv(xt, act_mid, adot, wx, wy, wz, P, flags, k2)
        for i in range(13):
            xt[i] = x[i] + h2 * k2[i]
        _deriv(xt, act_mid, adot, wx, wy, wz, P, flags, k3)
        for i in range(13):
            xt[i] = x[i] + dt * k3[i]
        _deriv(xt, act_mid, adot, wx, wy, wz, P, flags, k4)
        for i in range(13):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        nq = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
        for i in range(6, 10):
            x[i] /= nq
        if flags[FL_GROUND] and x[2] < P[I_GROUND]:
            x[2] = P[I_GROUND]
            for i in (3, 4, 5, 10, 11, 12):
                x[i] = 0.0
    if n > 0:
        for i in range(3):
            accel[i] = (x[3 + i] - v_prev[i]) / dt


def deriv_fast(x: np.ndarray, u: np.ndarray, params: VehicleParams,
               wind_world: Sequence[float] = (0.0, 0.0, 0.0),
               alpha_dot: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Derivative (13,) from the numba core, for comparison with ``dynamics.f``."""
    P, flags = pack_params(params)
    dx = np.empty(13)
    w = np.asarray(wind_world, dtype=float)
    _deriv(np.asarray(x, dtype=float), np.asarray(u, dtype=float),
           np.asarray(alpha_dot, dtype=float), w[0], w[1], w[2], P, flags, dx)
    return dx


def rk4_step_reference(x: np.ndarray, u: np.ndarray, dt: float,
                       params: VehicleParams) -> np.ndarray:
    """One RK4 step of ``dynamics.f`` in pure numpy (reference, slow), quaternion renormalised."""
    x = np.asarray(x, dtype=float)
    k1 = f_reference(0.0, x, u, params)
    k2 = f_reference(0.0, x + 0.5 * dt * k1, u, params)
    k3 = f_reference(0.0, x + 0.5 * dt * k2, u, params)
    k4 = f_reference(0.0, x + dt * k3, u, params)
    xn = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    xn[6:10] /= np.linalg.norm(xn[6:10])
    return xn
