"""Cross-language tests (issues 4 and 6): the firmware core (C) against trt_control (Python).

One realistic recorded stream drives both implementations: trt_sim's ``Simulator`` (1 kHz RK4
plant) with ``SensorSuite`` noise, bias and quantisation, flown closed loop at 300 Hz by the
Python estimator + controller while the setpoints move sinusoidally (the vehicle rolls,
pitches and yaws slowly). Recorded per loop: gyro, accelerometer, the Python estimate, the
setpoint and the Python command.

(a) ``trt_att_update`` / ``trt_att_euler`` (C; float32, or integer q in the fixed build) against
    ``AttitudeEstimator(filter='complementary')`` with the firmware's constants (dt 1/300 s,
    gain 0.005, 100 calibration samples, the firmware's sensor ranges and g = 9.80665).
(b) ``trt_lqr_update`` (C float build; the core law entry point that takes a setpoint, so no
    stick mapping is involved) against ``Controller(design_from_config(),
    controller_config_from())`` on the recorded attitude, rates and setpoints, to 1e-4 relative
   ; the fixed-point build against the same reference to its own, absolute bound.

Known difference, by design (not exercised here, thrust scale > 0 throughout): the firmware also
freezes the integrators when the thrust scale is 0 (armed on the ground at zero throttle);
trt_control integrates unless an actuator clips.
"""

import numpy as np
import pytest
import trt_fw

pytest.importorskip('trt_control')
pytest.importorskip('trt_sim')

from sine_inputs import sine_setpoint

from trt_control.controller import Controller, controller_config_from
from trt_control.estimator import AttitudeEstimator
from trt_control.lqr import design_from_config
from trt_sim.params import default_params
from trt_sim.sensors import SensorSuite
from trt_sim.simulator import Simulator

F32 = np.float32
N_FLY = 1200  # 4 s of flight after the 100-sample calibration


def make_estimator(cfg):
    """The Python filter with the firmware's constants (from build/trt_gains.h / trt_config.h)."""
    return AttitudeEstimator(filter='complementary', acc_gain=float(cfg.acc_gain),
                             calibrate_samples=int(cfg.gyro_cal_samples),
                             dt=1.0 / float(cfg.loop_hz), gyro_range=float(cfg.gyro_range),
                             acc_range=float(cfg.acc_range), g=float(cfg.g))


def setpoint(t):
    """Slow sinusoidal setpoints, inside Setpoint.RANGES (no sanitising clip)."""
    return sine_setpoint(t, roll=0.15, pitch=0.10, thrust=0.05, forward=0.03, sideways=0.02)


@pytest.fixture(scope='module')
def flight(cores):
    """Record one closed-loop flight (Python estimator + controller on the trt_sim plant)."""
    cfg = cores[0].cfg()
    params = default_params()
    sim = Simulator(params, dt=1e-3, seed=4)
    sensors = SensorSuite(params, seed=5)
    gains = design_from_config()
    ctl = Controller(gains, controller_config_from())
    est = make_estimator(cfg)
    dt = 1.0 / float(cfg.loop_hz)
    n_cal = int(cfg.gyro_cal_samples)
    rec = {k: [] for k in ('gyro', 'acc', 'est', 'euler', 'rates', 'sp', 'u', 'sat', 'z')}
    u = np.array(gains.u0, float)
    for k in range(n_cal + N_FLY):
        t = k * dt
        sim.advance_to(u, t)
        s = sensors.sample(sim, dt)
        gyro = np.asarray(s['gyro'], F32).astype(float)  # the firmware sees float32 samples
        acc = np.asarray(s['accel'], F32).astype(float)
        out = est.update(gyro, acc)
        rec['gyro'].append(gyro)
        rec['acc'].append(acc)
        rec['est'].append(None if out is None else (np.array(out.euler), np.array(out.rates)))
        if k < n_cal or out is None:
            rec['euler'].append(None)
            rec['rates'].append(None)
            rec['sp'].append(None)
            rec['u'].append(None)
            rec['sat'].append(None)
            rec['z'].append(None)
            continue  # calibrating: hold the trim
        sp = setpoint(t - n_cal * dt)
        u, st = ctl.update(t, out.euler, out.rates, sp)
        rec['euler'].append(np.array(out.euler))
        rec['rates'].append(np.array(out.rates))
        rec['sp'].append(sp)
        rec['u'].append(np.array(u))
        rec['sat'].append(st.anti_windup_active)
        rec['z'].append(np.array(st.integral))
    # it was a real flight: the vehicle followed the roll setpoint and stayed up
    eul = np.array([e for e in rec['euler'] if e is not None])
    assert np.ptp(eul[:, 0]) > 0.2 and np.all(np.abs(eul[:, :2]) < 0.4)
    assert abs(sim.position[2]) < 2.0
    return rec, gains


# ---- (a) attitude filter ----------------------------------------------------------------------
def run_c_filter(core, cfg, rec):
    att = trt_fw.Att()
    core.lib.trt_att_init(att, cfg)
    e = (trt_fw.C.c_float * 3)()
    out = []
    for g, a in zip(rec['gyro'], rec['acc']):
        assert core.lib.trt_att_update(att, trt_fw.farr(g), trt_fw.farr(a)) == 0
        if att.ready:
            core.lib.trt_att_euler(att, e)
            out.append((np.array(e[:], float), np.array(att.wc[:], float)))
        else:
            out.append(None)
    return out


#: C float32 filter vs the float64 Python filter, Euler angles (rad) and rates (rad/s)
FILTER_EULER_TOL = 1e-5
FILTER_RATE_TOL = 1e-6


@pytest.mark.parametrize('fixed', [False, True], ids=['float', 'fixed'])
def test_c_filter_matches_python_estimator(cores, flight, fixed):
    """Sample by sample: same calibration end, Euler angles within 1e-5 rad, rates within 1e-6.

    Float build: float32 q. Fixed build: the integer update (q in Q30, att.c), read out here
    through float q; its per-step error is <= 5e-8 per component
    (test_accuracy.py::test_integer_filter_step), not more than a float32 step.
    Budget: the per-step rounding of q (<= 6e-8) random-walks and is pulled back by the
    accelerometer correction (time constant 0.67 s), the polynomial atan2 / asin add 1.7e-6.
    """
    core = cores[1] if fixed else cores[0]
    rec, _ = flight
    cfg = core.cfg()
    got = run_c_filter(core, cfg, rec)
    assert [g is None for g in got] == [e is None for e in rec['est']]  # same calibration end
    de = np.array([np.abs(g[0] - e[0]) for g, e in zip(got, rec['est']) if g is not None])
    dr = np.array([np.abs(g[1] - e[1]) for g, e in zip(got, rec['est']) if g is not None])
    kind = 'fixed' if fixed else 'float'
    print(f'C filter vs trt_control ({kind} lib): max |d euler| = {de.max():.2e} rad, '
          f'max |d rate| = {dr.max():.2e} rad/s')
    assert len(de) == N_FLY + 1
    assert de.max() < FILTER_EULER_TOL, de.max(axis=0)
    assert dr.max() < FILTER_RATE_TOL, dr.max(axis=0)


def test_integer_tilt_matches_python_estimator(cores, flight):
    """Fixed build: the law's Q13 phi, theta (trt_att_tilt_q) vs the Python estimate.

    Bound: the Q13 rounding (2^-14 rad) + the integer atan2 / asin (test_accuracy.py,
    2.1e-5) + the float32 filter's own difference (FILTER_EULER_TOL).
    """
    core = cores[1]
    rec, _ = flight
    cfg = core.cfg()
    att = trt_fw.Att()
    core.lib.trt_att_init(att, cfg)
    xq = (trt_fw.C.c_int16 * 2)()
    worst = 0.0
    for g, a, e in zip(rec['gyro'], rec['acc'], rec['est']):
        assert core.lib.trt_att_update(att, trt_fw.farr(g), trt_fw.farr(a)) == 0
        if att.ready:
            core.lib.trt_att_tilt_q(att, xq)
            worst = max(worst, float(np.max(np.abs(np.array(xq[:]) / 8192.0 - e[0][:2]))))
    bound = 2.0 ** -14 + 2.1e-5 + FILTER_EULER_TOL
    print(f'integer tilt (Q13) vs trt_control: max {worst:.2e} rad ({worst * 8192:.2f} LSB), '
          f'bound {bound:.2e}')
    assert worst < bound


# ---- (b) control law ---------------------------------------------------------------------------
def run_c_law(core, cfg, rec):
    lqr = trt_fw.Lqr()
    core.lib.trt_lqr_init(lqr, cfg)
    u = (trt_fw.C.c_float * 6)()
    out, sats = [], []
    for eul, w, sp in zip(rec['euler'], rec['rates'], rec['sp']):
        if eul is None:
            continue
        csp = trt_fw.Sp(roll=sp.roll, pitch=sp.pitch, yaw_rate=sp.yaw_rate,
                        thrust=sp.thrust_scale, forward=sp.forward, sideways=sp.sideways)
        core.lib.trt_lqr_update(lqr, cfg, trt_fw.farr([*eul, *w]), csp, u)
        out.append(np.array(u[:], float))
        sats.append(bool(lqr.sat))
    return np.array(out), sats


def python_reference(rec):
    return (np.array([u for u in rec['u'] if u is not None]),
            [s for s in rec['sat'] if s is not None])


def test_firmware_constants_match_python_design(cores, flight):
    """The gains header is the Python design: K, u0, limits (float32 of the same numbers)."""
    cfg = cores[0].cfg()
    _, gains = flight
    cc = controller_config_from()
    np.testing.assert_allclose(np.array(cfg.K[:]).reshape(6, 9), gains.K, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(cfg.u0[:], gains.u0, rtol=1e-6, atol=1e-7)
    assert cfg.tilt_limit == pytest.approx(cc.tilt_limit, rel=1e-7)
    assert cfg.thrust_max == pytest.approx(cc.thrust_max, rel=1e-7)
    assert cfg.integral_limit == pytest.approx(cc.integral_limit)
    assert cfg.yaw_error_limit == pytest.approx(cc.yaw_error_limit)
    assert cfg.loop_hz == pytest.approx(cc.loop_hz) and cc.thrust_min == 0.0


def test_c_controller_matches_python_controller(cores, flight):
    """C float law vs trt_control.Controller on the recorded inputs: 1e-4 relative.

    atol 1e-6 (N or rad) only for outputs that cross zero (a3 around its trim of 0).
    """
    core = cores[0]
    rec, _ = flight
    want, wsat = python_reference(rec)
    got, gsat = run_c_law(core, core.cfg(), rec)
    assert gsat == wsat
    rel = np.abs(got - want) / np.maximum(np.abs(want), 1e-2)
    print(f'C float law vs trt_control: max rel {rel.max():.2e}, '
          f'max |dF| {np.abs(got - want)[:, :3].max():.2e} N, '
          f'max |da| {np.abs(got - want)[:, 3:].max():.2e} rad')
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-6)


#: fixed build (Q13/Q11 inputs, 16x16->32 K e, Q16 outputs) vs trt_control over this 4 s
#: replay. Measured 2.3e-3 N and 6.1e-4 rad. The tilt error is dominated by the Q11 rate
#: quantisation (LSB 4.9e-4 rad/s) integrated twice in the yaw path (e_psi, then int psi with
#: K = 4.16 on a1, a2): an open-loop replay random-walks like t^1.5 (8.5e-5 rad s in z_psi after
#: 4 s). In closed loop the attitude loop absorbs it as a yaw trim; it is not a divergence.
FIXED_F_TOL = 4e-3   # N, 0.08 % of the 4.8 N hover thrust
FIXED_A_TOL = 1e-3  # rad, about 9 servo counts (9167 counts/rad)


def test_c_controller_fixed_build(cores, flight):
    """The integer law (AVR default) vs trt_control: absolute bounds, same saturation flags."""
    core = cores[1]
    rec, _ = flight
    want, wsat = python_reference(rec)
    got, gsat = run_c_law(core, core.cfg(), rec)
    err = np.abs(got - want)
    print(f'C fixed law vs trt_control: max |dF| {err[:, :3].max():.2e} N, '
          f'max |da| {err[:, 3:].max():.2e} rad')
    assert err[:, :3].max() < FIXED_F_TOL and err[:, 3:].max() < FIXED_A_TOL
    assert sum(a != b for a, b in zip(gsat, wsat)) <= 2  # only at a clip boundary
