"""The fast paths of the estimator and controller equal the array formulation bit for bit.

The cores compute in numba kernels (``filter_kernel``, ``active_kernel``) and on Python floats
for speed (``trt fly`` runs them 300 times per sim second); the firmware is compared against
these cores, so the results must be exactly those of the array equations in the module
docstrings. These tests run both over random inputs.
"""

import copy
import math

import numpy as np
import pytest

from trt_control import lqr
from trt_control.altitude import altitude_from_config
from trt_control.controller import (
    MODE_ACTIVE,
    Controller,
    Setpoint,
    controller_config_from,
)
from trt_control.estimator import AttitudeEstimator, euler_from_quat


@pytest.mark.parametrize('filt', ['complementary', 'mahony'])
def test_estimator_float_step_equals_array_step(filt):
    """20000 random samples (including out-of-window accelerations): identical q, rates, bias."""
    rng = np.random.default_rng(5)
    est = AttitudeEstimator(filter=filt, calibrate_samples=5)
    for _ in range(5):
        est.update(rng.normal(0, 0.01, 3), [0.0, 0.0, 9.81])
    for _ in range(20000):
        g = rng.normal(0, 1.0, 3)
        a = rng.normal(0, 1, 3) + np.array([0, 0, 9.81 * rng.uniform(0.3, 1.7)])
        ref = copy.deepcopy(est)
        ref._filter_step_arrays(g, a, 1 / 300)
        est._filter_step(g.tolist(), a.tolist(), 1 / 300)
        for name in ('q', 'rates', 'bias_integral'):
            assert getattr(est, name).tobytes() == getattr(ref, name).tobytes(), name


def test_euler_from_quat_equals_array_formulation():
    """The Euler extraction normalises with numpy's norm, as the array form did."""
    rng = np.random.default_rng(6)
    for q in rng.normal(0, 1, (5000, 4)):
        w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
        ref = [math.atan2(-2 * (y * z - w * x), 1 - 2 * (x * x + y * y)),
               math.asin(max(-1.0, min(1.0, 2 * (x * z + w * y)))),
               math.atan2(-2 * (x * y - w * z), 1 - 2 * (y * y + z * z))]
        assert euler_from_quat(q).tolist() == ref


def _reference_active(ctl, t, att, rates, sp, altitude):
    """One ACTIVE period in the array formulation (module docstring, steps 3 and 4)."""
    cfg, g = ctl.config, ctl.gains
    dt = cfg.dt
    sp = sp.sanitized(ctl._setpoint)
    phi, theta, _psi = att
    p, q, r = rates
    e_r = r - sp.yaw_rate
    e_psi = min(max(ctl.e_psi + e_r * dt, -cfg.yaw_error_limit), cfg.yaw_error_limit)
    ang = np.array([phi - sp.roll, theta - sp.pitch, e_psi])
    mask = np.zeros(3)
    mask[list(g.integrate)] = 1.0
    z_cand = np.clip(ctl.z + mask * ang * dt, -cfg.integral_limit, cfg.integral_limit)
    e = np.concatenate([z_cand, ang, [p, q, e_r]])
    v = g.u0 - g.K @ e
    scale = sp.thrust_scale
    if sp.altitude_hold and altitude is not None and ctl.altitude is not None:
        scale = copy.deepcopy(ctl.altitude).update(dt, sp.altitude, float(altitude), phi, theta)
    raw = np.array([v[0] * scale, v[1] * scale, v[2] * scale,
                    v[3] + sp.forward, v[4] + sp.forward, v[5] - sp.sideways])
    u = raw.copy()
    u[:3] = np.clip(raw[:3], cfg.thrust_min, cfg.thrust_max)
    u[3:] = np.clip(raw[3:], -cfg.tilt_limit, cfg.tilt_limit)
    sat = tuple(bool(x) for x in (u != raw))
    return u, sat, e, (ctl.z if any(sat) else z_cand)


def test_controller_float_update_equals_array_formulation():
    """30000 random active periods (with saturation and altitude hold): identical outputs."""
    rng = np.random.default_rng(7)
    ctl = Controller(lqr.design_from_config(None), controller_config_from(),
                     altitude_from_config())
    t = 0.0
    saturated = 0
    for _ in range(30000):
        t += 1 / 300
        sp = Setpoint(roll=rng.normal(0, 0.3), pitch=rng.normal(0, 0.3),
                      yaw_rate=rng.normal(0, 1), thrust_scale=rng.uniform(0.5, 1.5),
                      forward=rng.normal(0, 0.5), sideways=rng.normal(0, 0.5),
                      altitude_hold=bool(rng.random() < 0.3), altitude=rng.uniform(0, 3))
        att, rates, alt = rng.normal(0, 0.4, 3), rng.normal(0, 2, 3), rng.uniform(0, 3)
        u_ref, sat_ref, e_ref, z_ref = _reference_active(ctl, t, att, rates, sp, alt)
        u, status = ctl.update(t, att, rates, sp, alt)
        assert status.mode == MODE_ACTIVE
        assert u.tobytes() == u_ref.tobytes()
        assert status.saturated == sat_ref
        assert status.state_error.tobytes() == e_ref.tobytes()
        assert ctl.z.tobytes() == np.asarray(z_ref).tobytes()
        saturated += any(sat_ref)
    assert 0 < saturated < 30000          # both branches of the anti-windup were exercised
