"""The thrust-aware, drag-aided EKF's core, without ROS (trt_control.thrust_drag_ekf).

Analytic checks first (parameters, actuator model, the measurement and error-dynamics
Jacobians against finite differences of the nominal equations), then the filter flown by
``trt_control.sensor_loop`` on trt_sim's plant and noisy sensors: consistency over seeds 0-4,
convergence from a wrong attitude, bias estimation, rejection of bad samples, the reset on a
broken covariance, model mismatch and wind. Bounds are physical ones, looser than the goals
in benchmarks/ (docs/ESTIMATOR.md has the measured figures).
"""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import chi2

from trt_control import thrust_drag_ekf as ekf_mod
from trt_control.controller import MODE_ACTIVE, MODE_FAILSAFE, Setpoint
from trt_control.sensor_loop import attitude_error, run_sensor_loop
from trt_control.thrust_drag_ekf import (
    E_TH,
    E_V,
    NE,
    X_BA,
    X_MU,
    X_Q,
    X_V,
    X_W,
    EkfConfig,
    ThrustDragEkf,
    ekf_config_from,
)
from trt_sim.rotations import quat_from_euler, quat_mul

G = 9.80665
DT_NS = 3_333_333
HOVER_U = np.array([4.80502, 4.80626, 2.35298, -0.005618, 0.005617, 0.0])


def _calibrated(config=None, n=None):
    """A filter calibrated on ``n`` samples of a level vehicle at rest (no noise)."""
    f = ThrustDragEkf(config or EkfConfig())
    for i in range(n or f.config.calibrate_samples):
        f.imu(i * DT_NS, [0.0, 0.0, 0.0, 0.0, 0.0, G])
    assert f.calibrated and f.valid
    return f


# ---------------------------------------------------------------------- parameters
@pytest.mark.parametrize('field, value, words', [
    ('rotor_drag_coeff', -0.01, 'ekf.rotor_drag_coeff'),
    ('mass_kg', math.nan, 'ekf.mass_kg'),
    ('thrust_scale', 3.0, 'outside'),
    ('initial_attitude_deg', (0.0, 1.0), 'ekf.initial_attitude_deg'),
    ('mag_heading', 'yes', 'ekf.mag_heading'),
    ('calibrate_samples', 2.5, 'ekf.calibrate_samples'),
    ('accel_noise_density', '4e-3', 'ekf.accel_noise_density'),
])
def test_bad_parameter_is_an_error_naming_the_field(field, value, words):
    with pytest.raises(ValueError, match=words.replace('.', r'\.')):
        EkfConfig(**{field: value})


def test_config_from_yaml_and_unknown_key():
    assert ekf_config_from() == EkfConfig()      # controller.yaml's defaults are the class's
    from trt_control.config import load_controller_config

    data = load_controller_config()
    data['ekf']['drag_coefficient'] = 0.03
    with pytest.raises(ValueError, match='drag_coefficient'):
        ekf_config_from(data)
    data = load_controller_config()
    data['ekf']['rotor_drag_coeff'] = 5.0
    with pytest.raises(ValueError, match=r'ekf\.rotor_drag_coeff'):
        ekf_config_from(data)


def test_the_model_is_not_read_from_the_plants_vehicle_config():
    """Building the EKF from its config never loads trt_sim's vehicle parameters."""
    code = ('import sys\n'
            'from trt_control.thrust_drag_ekf import ThrustDragEkf, ekf_config_from\n'
            'ThrustDragEkf(ekf_config_from())\n'
            'print("trt_sim.params" in sys.modules)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == 'False'


# ---------------------------------------------------------------------- models
def test_actuator_model_lag_slew_and_limits():
    """First-order thrust lag (exact), servo rate limit and saturation, analytically."""
    c = EkfConfig(motor_time_constant_s=0.05, servo_rate_deg_s=600.0, tilt_limit_deg=40.0,
                  thrust_max_n=6.0)
    k = c.pack()
    st = np.zeros(ekf_mod.N_ST)
    ekf_mod.command_kernel(st, np.array([2.0, 2.0, 2.0, 0.0, 0.0, 0.0]), k)
    ekf_mod.command_kernel(st, np.array([4.0, 9.0, 0.0, 1.0, -1.0, 0.1]), k)
    dt = 1 / 300
    for n in range(1, 31):
        ekf_mod.actuator_kernel(st, dt, k)
        act = st[ekf_mod.S_ACT:ekf_mod.S_ACT + 6]
        decay = math.exp(-n * dt / 0.05)
        assert act[0] == pytest.approx(4.0 + (2.0 - 4.0) * decay, rel=1e-12)
        assert act[1] == pytest.approx(6.0 + (2.0 - 6.0) * decay, rel=1e-12)   # 9 N clipped
        assert act[2] == pytest.approx(2.0 * decay, rel=1e-12)
        ramp = math.radians(600.0) * n * dt
        assert act[3] == pytest.approx(min(ramp, math.radians(40.0)), abs=1e-12)
        assert act[4] == pytest.approx(-min(ramp, math.radians(40.0)), abs=1e-12)
        assert act[5] == pytest.approx(min(ramp, 0.1), abs=1e-12)


def _state(rng, airborne=True):
    """A filter at a random nominal state, wind on, with a random command in force."""
    f = _calibrated(EkfConfig(wind_states=True, motor_time_constant_s=0.0,
                              drag_scale_min_drag_m_s2=0.0))
    x = f.x
    x[X_Q:X_Q + 4] = quat_from_euler(*rng.normal(0, 0.3, 3))
    x[X_V:X_V + 3] = rng.normal(0, 2.0, 3)
    x[X_BA:X_BA + 3] = rng.normal(0, 0.1, 3)
    x[X_MU] = rng.uniform(0.7, 1.4)
    x[X_W:X_W + 2] = rng.normal(0, 1.0, 2)
    u = np.concatenate([rng.uniform(1, 5, 3) * (1 if airborne else 0.05),
                        rng.uniform(-0.5, 0.5, 3)])
    f.command(0, u)
    return f


def _perturbed(f, i, eps):
    """A copy of ``f``'s state with error state ``i`` moved by ``eps`` (injected)."""
    g = ThrustDragEkf(f.config)
    g.st[:] = f.st
    dx = np.zeros(NE)
    dx[i] = eps
    g.W[ekf_mod.W_DX] = dx
    ekf_mod.inject_k(g.st, g.W)
    return g


@pytest.mark.parametrize('airborne', [True, False])
def test_specific_force_jacobian_matches_finite_differences(airborne):
    """H of the body x, y specific force = d h / d dx of the documented model (h itself)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        f = _state(rng, airborne)
        pred, H, air = f.specific_force_model()
        assert air is airborne
        # the prediction against the model written out here
        c = f.config
        if airborne:
            from trt_sim.rotations import dcm_from_quat

            act = f.act
            e = np.array([[math.sin(act[3]), 0, math.cos(act[3])],
                          [math.sin(act[4]), 0, math.cos(act[4])],
                          [0, -math.sin(act[5]), math.cos(act[5])]])
            kf = c.thrust_scale / c.mass_kg
            t = kf * (act[:3, None] * e).sum(0)
            D = -c.rotor_drag_coeff * kf * sum(act[i] * (np.eye(3) - np.outer(e[i], e[i]))
                                               for i in range(3))
            vb = dcm_from_quat(f.q).T @ (f.velocity - np.r_[f.wind, 0.0])
            assert pred == pytest.approx((t + f.drag_scale * D @ vb + f.accel_bias)[:2],
                                         rel=1e-10, abs=1e-12)
        for i in range(NE):
            eps = 1e-6
            hp = _perturbed(f, i, eps).specific_force_model()[0]
            hm = _perturbed(f, i, -eps).specific_force_model()[0]
            num = (hp - hm) / (2 * eps)
            assert H[:, i] == pytest.approx(num, rel=1e-5, abs=1e-7), i


def test_error_dynamics_match_the_mechanisation():
    """F of the covariance propagation = d(mechanised state)/d(error state), numerically."""
    rng = np.random.default_rng(4)
    f = _state(rng)
    k = f.k.copy()
    for name in ('K_QG', 'K_QA', 'K_QBG', 'K_QBA', 'K_QMU', 'K_QW'):
        k[getattr(ekf_mod, name)] = 0.0
    gyro, acc = rng.normal(0, 0.5, 3), rng.normal(0, 3.0, 3) + np.array([0, 0, G])
    dt = 0.01

    def propagate(g):
        g.W[ekf_mod.W_P:ekf_mod.W_P + NE] = 0.0
        ekf_mod.predict_kernel(g.st, g.W, gyro, acc, dt, k)
        return g

    base = propagate(_perturbed(f, 0, 0.0))
    for i in range(NE):
        eps = 1e-6
        g = propagate(_perturbed(f, i, eps))
        # the error between g and base, in the error-state coordinates
        qe = quat_mul(np.array([base.q[0], *-base.q[1:]]), g.q)
        d = np.concatenate([2 * qe[1:] * np.sign(qe[0]), g.x[4:X_MU] - base.x[4:X_MU],
                            [g.x[X_MU] - base.x[X_MU]], g.x[X_W:] - base.x[X_W:]]) / eps
        # F e_i: propagate a covariance e_i e_i^T and read its column scaled
        h = _perturbed(f, 0, 0.0)
        P = np.zeros((NE, NE))
        P[i, i] = 1.0
        h.W[ekf_mod.W_P:ekf_mod.W_P + NE] = P
        ekf_mod.predict_kernel(h.st, h.W, gyro, acc, dt, k)
        Pn = h.P
        col = Pn[:, i] / math.sqrt(Pn[i, i])
        # the first-order F (I + A dt) against the exact mechanisation: O(dt^2) apart
        assert col == pytest.approx(d, abs=3e-3 * max(1.0, np.abs(d).max())), i


# ---------------------------------------------------------------------- in the loop
def _tilt_err_deg(tr, t0=0.6):
    m = tr.t > t0
    return np.degrees(np.abs(attitude_error(tr.q, tr.est_q)[m, :2]))


def _sines(*segments, field='pitch'):
    """``setpoint_fn`` of one-period sines ``(t0, t1, amplitude [deg])`` on ``field``."""
    def f(t):
        v = sum(math.radians(a) * math.sin(2 * math.pi * (t - t0) / (t1 - t0))
                for t0, t1, a in segments if t0 <= t < t1)
        return Setpoint(**{field: v})
    return f


@pytest.fixture(scope='module')
def consistency_runs():
    """Seeds 0-4: 25 s with a pitch sine from 5 to 15 s.

    The true initial tilt is drawn with the estimator's own 1-sigma (what its initial
    covariance claims).
    """
    cfg = EkfConfig()
    runs = []
    for seed in range(5):
        rng = np.random.default_rng(100 + seed)
        e0 = np.radians(rng.normal(0.0, cfg.initial_attitude_std_deg, 3)) * [1, 1, 0]
        f = ThrustDragEkf(cfg)
        tr = run_sensor_loop(25.0, f, seed=seed, euler0=tuple(e0),
                             setpoint_fn=_sines((5.0, 15.0, 3.0)))
        runs.append((tr, f))
    return runs


def test_consistency_nees_within_chi_square_bounds(consistency_runs):
    """Roll/pitch and horizontal velocity NEES over seeds 0-4 within the chi-square bounds.

    Per time step, the average over M = 5 runs of the 2-dof NEES has M * NEES ~ chi2(2 M)
    for a consistent filter; the 95 % two-sided interval is [0.65, 4.1]. Samples in time are
    correlated, so the test asks for the mean over time inside the interval and for at least
    80 % of the time steps (every 0.1 s) inside it (95 % expected).
    """
    M = len(consistency_runs)
    lo, hi = chi2.ppf(0.025, 2 * M) / M, chi2.ppf(0.975, 2 * M) / M
    tilt, vel = [], []
    for tr, _ in consistency_runs:
        m = (tr.t > 0.6) & (np.arange(len(tr.t)) % 30 == 0)
        ea = attitude_error(tr.q, tr.est_q)[m]
        ev = (tr.velocity - tr.est_velocity)[m]
        sd = tr.est_std[m]
        tilt.append(((ea[:, :2] / sd[:, E_TH:E_TH + 2]) ** 2).sum(1))
        vel.append(((ev[:, :2] / sd[:, E_V:E_V + 2]) ** 2).sum(1))
    for name, nees in (('tilt', np.mean(tilt, axis=0)), ('velocity', np.mean(vel, axis=0))):
        inside = np.mean((nees > lo) & (nees < hi))
        assert lo < nees.mean() < hi, (name, nees.mean())
        assert inside >= 0.8, (name, inside)


def test_default_accuracy_hover_and_sine(consistency_runs):
    """The estimation error itself: tilt within 0.5 deg, velocity within 0.2 m/s, no resets.

    (0.2 deg of the true initial tilt is unobservable at rest and stays; benchmarks/ has the
    figures, about 0.1 to 0.2 deg.)
    """
    for tr, f in consistency_runs:
        assert tr.valid[tr.t >= 0.5].all() and f.resets == 0
        assert _tilt_err_deg(tr).max() < 0.5
        assert np.abs(tr.velocity - tr.est_velocity)[tr.t > 0.6, :2].max() < 0.2


def test_convergence_from_a_wrong_attitude_in_flight():
    """A 5 deg attitude error in hover is pulled in below 0.5 deg within 15 s.

    The error is put in at 3 s with the biases known and an attitude 1-sigma of 2.5 deg, so
    the estimate stays valid and the controller flies on it; the drag model pulls it in
    (the drag time constant 1 / (c g) is 3.4 s).
    """
    state = {'done': False}

    def fault(t, f):
        if t >= 3.0 and not state['done']:
            state['done'] = True
            dq = quat_from_euler(math.radians(4.0), math.radians(-3.0), 0.0)
            f.x[X_Q:X_Q + 4] = quat_mul(f.q.copy(), dq)
            f.P[:, :] = f.reset_covariance()

    f = ThrustDragEkf(EkfConfig(reset_attitude_std_deg=2.5))
    tr = run_sensor_loop(20.0, f, seed=1, fault=fault)
    err = np.degrees(np.linalg.norm(attitude_error(tr.q, tr.est_q)[:, :2], axis=1))
    i3 = np.searchsorted(tr.t, 3.01)
    assert err[i3] > 4.0
    assert err[tr.t > 18.0].max() < 0.5


def test_gyro_and_vertical_accelerometer_bias_are_estimated():
    """A gyro and vertical accelerometer bias step after take-off is estimated.

    Gyro 0.3 deg/s per axis, accelerometer z 0.3 m/s^2: the filter takes it into its bias
    estimate (gyro x, y by the drag model, z by the magnetometer; accelerometer z by the
    barometer). Until then the gyro step integrates into tilt for about the drag time
    constant 1 / (c g) = 3.4 s, so the tilt error peaks below 0.3 deg/s x 3.4 s = 1 deg, and
    is back within 0.3 deg at the end.
    """
    step_g, step_a = math.radians(0.3), 0.3

    def sensor_fault(t, due, r):
        if t >= 2.0:
            r[0:3] += step_g
            r[5] += step_a

    f = ThrustDragEkf(EkfConfig())
    tr = run_sensor_loop(40.0, f, seed=2, sensor_fault=sensor_fault)
    b0 = f._rest[ekf_mod.X_BG:ekf_mod.X_BG + 3]
    assert f.gyro_bias - b0 == pytest.approx([step_g] * 3, abs=0.25 * step_g)
    assert f.accel_bias[2] - f._rest[X_BA + 2] == pytest.approx(step_a, abs=0.1 * step_a)
    c_g = f.config.rotor_drag_coeff * G
    assert _tilt_err_deg(tr, 2.0).max() < math.degrees(step_g) / c_g
    assert _tilt_err_deg(tr, 35.0).max() < 0.3


# ---------------------------------------------------------------------- bad input
def test_bad_samples_are_rejected_counted_and_change_nothing():
    """NaN, Inf and out-of-range IMU samples, stale stamps, bad commands, baro and mag."""
    f = _calibrated()
    t0 = f.t_ns
    f.command(t0 + DT_NS, HOVER_U)
    ref = ThrustDragEkf(f.config)
    for a, b in ((ref.st, f.st), (ref.W, f.W)):
        a[...] = b
    ref.calibrated, ref.t_ns, ref._rest = True, f.t_ns, f._rest
    good = np.array([0.001, -0.002, 0.0005, 0.01, -0.02, G])
    bad = [[math.nan, 0, 0, 0, 0, G], [0, 0, 0, math.inf, 0, G], [40.0, 0, 0, 0, 0, G],
           [0, 0, 0, 0, 0, 80.0], [0, 0, 0, 0, 0, -math.inf]]
    t = t0 + 2 * DT_NS
    st0, W0 = f.st.copy(), f.W.copy()
    for s in bad:
        assert f.imu(t, s) is False
    assert f.imu(f.t_ns, good) is False                   # not newer than the last
    assert f.command(t0, HOVER_U) is False                # older than the last command
    assert f.command(t0 + 3 * DT_NS, [math.nan] * 6) is False
    assert f.command(t0 + 3 * DT_NS, [-1.0, 4, 4, 0, 0, 0]) is False
    assert f.baro(t, math.nan) is False and f.baro(t, 1e9) is False
    assert f.mag(t, [math.inf, 0, 0]) is False and f.mag(t, [1.0, 0.0, 0.0]) is False
    keep = slice(0, ekf_mod.S_CNT)               # state, actuator model, command
    assert np.array_equal(f.st[keep], st0[keep]) and np.array_equal(f.W, W0)
    assert f.rejected == {'imu': 6, 'command': 3, 'baro': 2, 'mag': 2}
    # the clock did not move: the next good sample spans the gap, as for a filter that
    # never saw the bad ones
    t2 = t0 + 4 * DT_NS
    assert f.imu(t2, good) and ref.imu(t2, good)
    assert np.array_equal(f.st[:ekf_mod.S_CNT], ref.st[:ekf_mod.S_CNT])
    assert np.array_equal(f.P, ref.P)


@pytest.mark.parametrize('how', ['nan', 'negative', 'indefinite'])
def test_broken_covariance_resets_to_rest_and_reads_invalid(how):
    """A covariance that is not finite or not positive definite resets the filter.

    Back to the rest state, counted, status 'reset', estimate invalid, no NaN anywhere.
    """
    f = _calibrated()
    n = f.config.calibrate_samples
    f.command(n * DT_NS, HOVER_U)
    for i in range(n, n + 10):
        f.imu(i * DT_NS, [0.0, 0.0, 0.0, 0.0, 0.0, G])
    if how == 'nan':
        f.P[3, 5] = f.P[5, 3] = math.nan
    elif how == 'negative':
        f.P[4, 4] = -1e-3
    else:           # positive diagonal, not positive definite: found by the Cholesky check
        f.P[3, 4] = f.P[4, 3] = 10.0 * math.sqrt(f.P[3, 3] * f.P[4, 4])
    t = n + 10
    while f.resets == 0 and t < n + 10 + 2 * ekf_mod.CHOLESKY_EVERY:
        f.imu(t * DT_NS, [0.0, 0.0, 0.0, 0.0, 0.0, G])
        t += 1
    assert f.resets == 1 and f.status == 'reset'
    assert not f.valid
    assert np.all(np.isfinite(f.x)) and np.all(np.isfinite(f.P))
    assert np.array_equal(f.x, f._rest)
    assert np.all(np.linalg.eigvalsh(f.P[:f.n, :f.n]) > 0)


def test_reset_in_flight_is_a_failsafe_then_recovers():
    """A reset in flight is a failsafe, then the filter re-converges and flight resumes.

    A broken covariance at 4 s: the controller sees the estimate invalid (failsafe, never a
    NaN command) until the drag model has pulled the widened attitude back in.
    """
    state = {'done': False}

    def fault(t, f):
        if t >= 4.0 and not state['done']:
            state['done'] = True
            f.P[0, 0] = math.nan

    f = ThrustDragEkf(EkfConfig())
    tr = run_sensor_loop(25.0, f, seed=0, fault=fault)
    assert f.resets == 1
    assert np.all(np.isfinite(tr.u))
    after = tr.t > 4.0
    assert (tr.mode[after] == MODE_FAILSAFE).any()
    assert not tr.valid[after][:10].any()
    assert tr.valid[-1] and tr.mode[-1] == MODE_ACTIVE
    assert _tilt_err_deg(tr, 20.0).max() < 1.0


# ---------------------------------------------------------------------- mismatch, wind
@pytest.mark.parametrize('drag, thrust', [(1.3, 1.1), (0.7, 0.9), (1.3, 0.9), (0.7, 1.1)])
def test_model_mismatch_bounded(drag, thrust):
    """Drag 30 % and thrust 10 % off the plant's: bounded tilt error, the drag scale learnt.

    The 5.7 deg pitch sines of sec. 5.8: tilt error below 1 deg, no reset, and the drag scale
    learns the ratio (the plant's c over the estimator's c times its thrust scale) within
    10 %.

    Without the scale the tilt error is (1 - ratio) a / g during an acceleration ``a``
    (about 1.5 deg here for 1.43 x); the goal (benchmarks/) is 0.6 deg.
    """
    cfg = EkfConfig(rotor_drag_coeff=0.03 * drag, thrust_scale=thrust)
    f = ThrustDragEkf(cfg)
    tr = run_sensor_loop(12.0, f, seed=0, setpoint_fn=_sines((2.0, 6.0, 5.729578),
                                                             (8.0, 12.0, 5.729578)))
    assert f.resets == 0 and tr.valid[tr.t >= 0.5].all()
    assert _tilt_err_deg(tr).max() < 1.0
    assert f.drag_scale == pytest.approx(1.0 / (drag * thrust), rel=0.1)


@pytest.mark.parametrize('wind_states, bound_deg', [(False, 3.9), (True, 2.2)])
def test_wind_constant_and_gusts_bounded(wind_states, bound_deg):
    """Wind, constant and gusts: no divergence, the tilt error bounded by the unplaced drag.

    trt_sim's wind: 1 m/s constant and 0.3 m/s gusts per axis (2 s). Without wind states the
    filter takes the air velocity for the ground velocity: the error is at most the drag
    tilt of the horizontal wind, c (|w| + 3 sqrt(2) sigma_gust) = 0.03 x 2.27 rad = 3.9 deg;
    with them only the gusts are left, c 3 sqrt(2) sigma_gust = 2.2 deg (measured: 3.35 and
    0.9).
    """
    from trt_sim.params import default_params

    p = default_params().with_effects(rotor_drag=True, wind=True)
    f = ThrustDragEkf(EkfConfig(wind_states=wind_states))
    tr = run_sensor_loop(30.0, f, params=p, seed=0, setpoint_fn=_sines((5.0, 15.0, 1.4)))
    assert f.resets == 0 and np.all(np.isfinite(tr.est_q))
    assert _tilt_err_deg(tr).max() < bound_deg
    if wind_states:
        assert np.hypot(*f.wind) == pytest.approx(1.0, abs=0.5)


def test_every_covariance_entry_stays_finite_with_plant_effects():
    """Every plant effect but wind on: bounded, no reset.

    Motor lag, servo slew and saturation, thrust saturation, quadratic drag and rotor gyro
    (the estimator's actuator model has its own lag and slew).
    """
    from trt_sim.params import default_params

    p = default_params().with_effects(rotor_drag=True, motor_lag=True, servo_slew=True,
                                      servo_saturation=True, thrust_saturation=True,
                                      drag=True, rotor_gyro=True)
    f = ThrustDragEkf(EkfConfig())
    tr = run_sensor_loop(20.0, f, params=p, seed=3, setpoint_fn=_sines((3.0, 13.0, 1.4)))
    assert f.resets == 0 and np.all(np.isfinite(f.P))
    assert _tilt_err_deg(tr).max() < 0.6
