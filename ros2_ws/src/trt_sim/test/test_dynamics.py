"""Rigid-body dynamics (eq. 3.5 to 3.10), the numba RK4 core and analytic truths."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trt_sim.dynamics import attitude_rhs, f, thrust_vectors
from trt_sim.integrator import deriv_fast, rk4_step_reference
from trt_sim.linearize import U2_THESIS
from trt_sim.rotations import (
    dcm_from_euler,
    dcm_from_quat,
    euler_from_quat,
    quat_from_euler,
    t_inverse,
    t_matrix,
)
from trt_sim.simulator import Simulator, initial_state

finite = st.floats(-3.0, 3.0)
vec3 = st.tuples(finite, finite, finite)
angle = st.floats(-math.pi, math.pi)
pitch = st.floats(-1.5, 1.5)
inputs = st.tuples(st.floats(0, 7), st.floats(0, 7), st.floats(0, 7), st.floats(-1, 1),
                   st.floats(-1, 1), st.floats(-1, 1))


@settings(max_examples=50, deadline=None)
@given(angle, pitch, angle)
def test_euler_quat_round_trip(phi, theta, psi):
    q = quat_from_euler(phi, theta, psi)
    assert np.allclose(dcm_from_quat(q), dcm_from_euler(phi, theta, psi), atol=1e-12)
    back = euler_from_quat(q)
    assert np.allclose(dcm_from_euler(*back), dcm_from_euler(phi, theta, psi), atol=1e-9)
    assert np.allclose(t_inverse(phi, theta, psi) @ t_matrix(phi, theta, psi), np.eye(3),
                       atol=1e-9)


def test_convention_is_rx_ry_rz():
    # C_b^n = Rx Ry Rz: a pure yaw then checks C[0,1] = -sin(psi) (eq. 3.2)
    c = dcm_from_euler(0.3, 0.2, 0.1)
    assert math.isclose(c[0, 2], math.sin(0.2))
    assert math.isclose(c[1, 2], -math.cos(0.2) * math.sin(0.3))
    assert math.isclose(c[0, 1], -math.cos(0.2) * math.sin(0.1))


@settings(max_examples=80, deadline=None)
@given(vec3, vec3, st.tuples(angle, pitch, angle), vec3, inputs,
       st.booleans(), st.booleans(), st.booleans(), st.booleans(), vec3)
def test_numba_core_matches_numpy_reference(params, pos, vel, eul, omega, u, drag, gyro, wind,
                                            rotor_drag, adot):
    p = params.with_effects(drag=drag, rotor_gyro=gyro, wind=wind, rotor_drag=rotor_drag)
    x = initial_state(pos, eul, vel, omega)
    ref = f(0.0, x, u, p, wind_world=p.aero.wind_velocity, alpha_dot=adot)
    fast = deriv_fast(x, u, p, wind_world=p.aero.wind_velocity, alpha_dot=adot)
    assert np.allclose(fast, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('effects', [{}, {'rotor_drag': True, 'drag': True}])
def test_simulator_step_matches_reference_rk4(params, effects):
    params = params.with_effects(**effects)
    x0 = initial_state((0, 0, 1), (0.1, -0.2, 0.3), (1, 0, 0), (0.5, -1.0, 2.0))
    u = np.array([5.0, 4.0, 2.0, 0.1, -0.2, 0.05])
    sim = Simulator(params)
    sim.reset(x0)
    x = x0.copy()
    for _ in range(20):
        sim.step(u)
        x = rk4_step_reference(x, u, sim.dt, params)
    assert np.allclose(sim.state, x, rtol=1e-12, atol=1e-12)


def test_equations_by_hand(params):
    """Spot-check eq. 3.5 to 3.9 term by term at one point."""
    u = np.array([4.0, 5.0, 2.0, 0.2, -0.1, 0.3])
    fv = thrust_vectors(u)
    assert np.allclose(fv[0], [4 * math.sin(0.2), 0, 4 * math.cos(0.2)])
    assert np.allclose(fv[2], [0, -2 * math.sin(0.3), 2 * math.cos(0.3)])
    w = np.array([0.4, -0.3, 0.2])
    x = initial_state((0, 0, 0), (0.1, 0.2, 0.3), (0, 0, 0), w)
    dx = f(0.0, x, u, params)
    tau = sum(np.cross(params.arms[i], fv[i]) for i in range(3))
    tau = tau + params.k_t * (fv[0] - fv[1] + fv[2])
    wdot = np.linalg.solve(params.inertia, tau - np.cross(w, params.inertia @ w))
    assert np.allclose(dx[10:13], wdot)
    c = dcm_from_euler(0.1, 0.2, 0.3)
    acc = c @ (c.T @ [0, 0, -params.g] + fv.sum(axis=0) / params.mass)
    assert np.allclose(dx[3:6], acc)
    # Euler-angle model (eq. 3.10) gives the same body angular acceleration
    x6 = np.concatenate([[0.1, 0.2, 0.3], w])
    assert np.allclose(attitude_rhs(x6, u, params)[3:6], wdot)


@settings(max_examples=25, deadline=None)
@given(st.tuples(angle, pitch, angle), st.tuples(st.floats(-4, 4), st.floats(-4, 4),
                                                 st.floats(-4, 4)))
def test_torque_free_tumbling_conserves_momentum_and_energy(params, eul, omega):
    sim = Simulator(params)
    sim.reset(initial_state((0, 0, 0), eul, (0, 0, 0), omega))

    def invariants():
        w = sim.omega
        h_world = dcm_from_quat(sim.quaternion) @ (params.inertia @ w)
        return h_world, 0.5 * w @ params.inertia @ w

    h0, e0 = invariants()
    sim.step(np.zeros(6), 3000)  # 3 s, gravity only (no torque about the COG)
    h1, e1 = invariants()
    assert np.allclose(h1, h0, atol=1e-9 * (1 + np.linalg.norm(h0)))
    assert abs(e1 - e0) <= 1e-9 * (1 + e0)


def test_gravity_drop(params):
    sim = Simulator(params)
    sim.step(np.zeros(6), 2000)
    t = sim.time
    assert math.isclose(t, 2.0)
    assert abs(sim.position[2] + 0.5 * params.g * t * t) < 1e-9
    assert abs(sim.velocity[2] + params.g * t) < 1e-9
    assert np.allclose(sim.position[:2], 0.0, atol=1e-15)


def test_quaternion_norm_over_100_s(params):
    sim = Simulator(params)
    sim.reset(initial_state((0, 0, 0), (0.3, 0.2, 0.1), (0, 0, 0), (3.0, -2.0, 5.0)))
    worst = 0.0
    for _ in range(100):
        sim.step(np.array([1.0, 2.0, 0.5, 0.3, -0.3, 0.2]), 1000)
        worst = max(worst, abs(np.linalg.norm(sim.quaternion) - 1.0))
    assert math.isclose(sim.time, 100.0)
    assert worst < 1e-9


def test_rk4_fourth_order(params):
    """Halving dt shrinks the global error about 16 times (RK4)."""
    x0 = initial_state((0, 0, 0), (0.2, -0.1, 0.4), (1.0, 0.5, 0.0), (2.0, -3.0, 4.0))
    u = np.array([5.5, 4.0, 3.0, 0.3, -0.2, 0.25])

    def run(dt):
        sim = Simulator(params, dt=dt)
        sim.reset(x0)
        sim.step(u, int(round(1.0 / dt)))
        return sim.state

    ref = run(1.0 / 6400)
    errs = [np.max(np.abs(run(dt) - ref)) for dt in (1.0 / 50, 1.0 / 100, 1.0 / 200)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    for r in ratios:
        assert 12.0 < r < 20.0, (errs, ratios)


def test_hover_at_trim_is_an_equilibrium(params):
    from trt_sim.trim import trim
    u0 = trim(params, 'trt').u0
    sim = Simulator(params)
    sim.step(u0, 1000)
    assert np.max(np.abs(sim.state[:6])) < 1e-9


def test_bad_inputs_rejected(params):
    sim = Simulator(params)
    with pytest.raises(ValueError):
        sim.step([1, 2, 3])
    with pytest.raises(ValueError):
        sim.step([np.nan, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError):
        Simulator(params, dt=0.0)


def test_advance_to_300hz(params):
    sim = Simulator(params)
    counts = [sim.advance_to(np.array(U2_THESIS), k / 300.0) for k in range(1, 301)]
    assert set(counts) <= {3, 4}
    assert math.isclose(sim.time, 1.0)


def test_advance_to_unchecked_is_the_same_and_checked_refuses(params):
    """``check=False`` (a command checked by the caller) steps exactly as the checked call."""
    a, b = Simulator(params), Simulator(params)
    u = np.array(U2_THESIS, dtype=float)
    for k in range(1, 31):
        assert a.advance_to(u, k / 300.0) == b.advance_to(u, k / 300.0, check=False)
    np.testing.assert_array_equal(a.state, b.state)
    with pytest.raises(ValueError):
        a.advance_to([np.nan, 0, 0, 0, 0, 0], 1.0)
    with pytest.raises(ValueError):
        a.advance_to([1.0, 2.0], 1.0)


def test_simulator_loads_the_kernel_when_made_and_changes_no_state():
    """Making a Simulator loads the numba kernel and leaves its state untouched.

    So the first step of a --realtime flight does not stall (fresh interpreter).
    """
    import subprocess
    import sys

    code = ('import numpy as np\n'
            'from trt_sim.integrator import run_steps\n'
            'from trt_sim.simulator import Simulator, initial_state\n'
            'assert not run_steps.signatures\n'
            'sim = Simulator()\n'
            'assert run_steps.signatures, "no compiled signature after Simulator()"\n'
            'assert sim.time == 0.0 and np.array_equal(sim.state, initial_state())\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
