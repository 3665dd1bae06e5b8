"""The firmware's estimator (ekf.c, EST=ekf) against its Python twin (trt_control.steady_ekf).

One recorded closed-loop flight: the graph's loop without ROS (``trt_control.sensor_loop``:
the plant with rotor drag, its sensor models, 0.5 s at rest) flown at 300 Hz by the Python
steady-state EKF and trt_control's controller while the setpoints move (roll, pitch, yaw rate,
thrust, rotor tilt). Recorded in order: the IMU samples and the commands sent (quantised to the
law's Q16, what the firmware's actuator model reads). The host-built C filter and a fresh
Python filter run on that stream sample by sample.
"""
import ctypes as C
import math
import os

import numpy as np
import pytest
import trt_fw

pytest.importorskip('trt_control')
pytest.importorskip('trt_sim')

from sine_inputs import sine_setpoint

from trt_control import cli
from trt_control import steady_ekf as se
from trt_control.controller import Setpoint
from trt_control.thrust_drag_ekf import ekf_config_from

F32 = np.float32
#: C (integer, ekf.c) against the float64 twin, over 2,400 samples of flight (measured: 7.0e-6
#: rad, 2.7e-5 m/s, 6.7e-7 rad/s). The velocity and the gyro bias are integrators of products
#: that floor (-3..0 LSB of Q26 and Q32 per update, 100 Hz), which the filter's own feedback
#: bounds; the attitude error is the complementary filter's order (1e-5 there).
EULER_TOL = 1.5e-5    # rad
VEL_TOL = 1e-4        # m/s
BIAS_TOL = 2e-6       # rad/s


def setpoint(t):
    """Slow sinusoidal setpoints with rotor tilt (forward, sideways feed-forward)."""
    return sine_setpoint(t, roll=0.10, pitch=0.08, thrust=0.04, forward=0.04, sideways=0.03)


def q16(u):
    """The command as the firmware's law leaves it (Q16 N / rad), back in float."""
    return np.round(np.asarray(u, float) * 65536.0) / 65536.0


@pytest.fixture(scope='module')
def gain():
    return se.design(ekf_config_from(), se.hover_command())


class Recorder(se.SteadyStateEkf):
    """The twin as ``run_sensor_loop`` flies it, keeping every input in order.

    The commands are quantised to the law's Q16 first (what the firmware's actuator model reads).
    """

    def __init__(self, gain):
        super().__init__(gain)
        self.events = []

    def imu(self, t_ns, sample):
        self.events.append(('imu', int(t_ns), np.asarray(sample, float).copy()))
        return super().imu(t_ns, sample)

    def command(self, t_ns, u):
        u = q16(u)
        self.events.append(('cmd', int(t_ns), u))
        return super().command(t_ns, u)


@pytest.fixture(scope='module')
def flight(gain):
    """Fly the Python twin closed loop; its inputs in order (the error against the truth checked).

    The graph's loop without ROS, rotor drag on, 0.5 s at rest first.
    """
    from trt_control.sensor_loop import attitude_error, run_sensor_loop

    rec = Recorder(gain)

    def sp(t):
        return setpoint(t - 1.0) if t > 1.0 else Setpoint()

    tr = run_sensor_loop(8.0, estimator=rec, seed=3, setpoint_fn=sp)
    ok = tr.valid
    err = attitude_error(tr.q[ok], tr.est_q[ok])
    # it flew on this estimator: the roll setpoint followed, the estimate near the truth
    assert np.ptp(tr.euler[ok, 0]) > 0.1 and np.all(np.abs(tr.position[:, 2] - 1.0) < 1.0)
    assert np.max(np.abs(err[:, :2])) < math.radians(0.5), np.degrees(np.abs(err).max(axis=0))
    return rec.events


@pytest.fixture(scope='module')
def core(cores):
    """The AVR default build on the host: fixed point, EST=ekf (libtrt_core_ekf.so)."""
    return trt_fw.Core(fixed=True, ekf=True)


def c_filter(core):
    cfg = core.cfg()
    att, ekf = trt_fw.Att(), trt_fw.Ekf()
    core.lib.trt_att_init(att, cfg)
    core.lib.trt_ekf_init(ekf, cfg)
    return att, ekf


def test_c_filter_matches_the_python_twin(core, flight, gain):
    """Sample by sample the C filter is its twin: 1.5e-5 rad, 1e-4 m/s, 2e-6 rad/s.

    The same calibration end, phase, ground/air decision and gated count; Euler angles within
    1.5e-5 rad, velocity 1e-4 m/s, gyro bias 2e-6 rad/s.

    The C code is integer (q Q30, velocity Q26, bias Q32, specific force Q22, every product
    (a b) >> 32 within -3..0 LSB), the twin float64 with the same schedule and model.
    """
    att, ekf = c_filter(core)
    assert att.ncal_target == gain.config.calibrate_samples
    ref = se.SteadyStateEkf(gain)
    e = (C.c_float * 3)()
    worst = np.zeros(3)
    n = 0
    for kind, t_ns, v in flight:
        if kind == 'cmd':
            core.lib.trt_ekf_command(ekf, (C.c_int32 * 6)(*[int(round(x * 65536.0)) for x in v]))
            ref.command(t_ns, v)
            continue
        s = v.astype(F32).astype(float)          # the firmware's samples are float32
        assert core.lib.trt_ekf_update(ekf, att, trt_fw.farr(s[:3]), trt_fw.farr(s[3:])) == 0
        ok = ref.step(t_ns, s)
        assert bool(att.ready) == ref.calibrated, t_ns
        if not ok:
            continue
        n += 1
        assert ekf.phase == ref.phase and bool(ekf.airborne) == ref.airborne, t_ns
        core.lib.trt_att_euler(att, e)
        d = np.array(e[:], float) - ref.euler()
        d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi
        dv = np.array(ekf.v[:], float) / 2.0 ** 26 - ref.velocity[:2]
        db = np.array(ekf.bg[:], float) / 2.0 ** 32 - ref.gyro_bias
        worst = np.maximum(worst, [np.max(np.abs(d)), np.max(np.abs(dv)), np.max(np.abs(db))])
    assert n > 2000
    print(f'worst C - Python: euler {worst[0]:.2e} rad, velocity {worst[1]:.2e} m/s, '
          f'bias {worst[2]:.2e} rad/s')
    assert worst[0] < EULER_TOL and worst[1] < VEL_TOL and worst[2] < BIAS_TOL, worst
    assert ekf.gated == ref.gated


def test_c_filter_rejects_bad_samples_and_changes_nothing(core, flight):
    """NaN, Inf and out-of-range samples: -1, counted in att.dropped, nothing else moves."""
    att, ekf = c_filter(core)
    imu = [v for kind, _t, v in flight if kind == 'imu']
    cmds = [v for kind, _t, v in flight if kind == 'cmd']
    core.lib.trt_ekf_command(ekf, (C.c_int32 * 6)(*[int(round(x * 65536)) for x in cmds[300]]))
    for s in imu[:400]:
        core.lib.trt_ekf_update(ekf, att, trt_fw.farr(s[:3]), trt_fw.farr(s[3:]))
    assert att.ready and ekf.airborne
    before_att, before_ekf = bytes(att), bytes(ekf)
    g, a = imu[400][:3], imu[400][3:]
    bad = [([math.nan, 0.0, 0.0], a), (g, [0.0, math.inf, 9.8]), ([40.0, 0.0, 0.0], a),
           (g, [0.0, 0.0, 90.0]), (g, [-math.inf, 0.0, 9.8])]
    for n, (gb, ab) in enumerate(bad, start=1):
        assert core.lib.trt_ekf_update(ekf, att, trt_fw.farr(gb), trt_fw.farr(ab)) == -1
        assert att.dropped == n
    assert bytes(ekf) == before_ekf
    after = trt_fw.Att.from_buffer_copy(bytes(att))
    after.dropped = 0
    assert bytes(after) == before_att
    # and the next good sample is taken
    assert core.lib.trt_ekf_update(ekf, att, trt_fw.farr(g), trt_fw.farr(a)) == 0


def test_generated_header_is_what_trt_ekf_emits(tmp_path, core):
    """build/trt_ekf.h (make) is the current output of ``trt ekf --emit-c`` (not stale)."""
    built = os.path.join(trt_fw.BUILD, 'trt_ekf.h')
    out = tmp_path / 'trt_ekf.h'
    cli.run_ekf(emit_c=str(out))
    with open(built) as fh:
        assert fh.read() == out.read_text()


def test_ekf_build_flies_the_pipeline(core, gain):
    """libtrt_core_ekf.so (the AVR default, EST=ekf) calibrates, arms and hovers level.

    Fed the model's hover specific force, the motors run and the estimate stays level.
    """
    fc = core.new_fc()
    cfg = core.cfg()
    assert int(cfg.gyro_cal_samples) == gain.config.calibrate_samples
    low = [1500, 1500, 1000, 1500, 1500, 1500]
    hover = [1500, 1500, 1833, 1500, 1500, 1500]
    _st, _k, fh = se.hover_nominal(gain.config, gain.u_hover)
    rest = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.80665])
    for k in range(gain.config.calibrate_samples):
        core.fc_step(fc, *rest, rc=low if k % 6 == 0 else None)
    o = core.fc_step(fc, *rest, rc=low, arm=1)
    assert o.state == 1
    for k in range(600):
        o = core.fc_step(fc, [0.0, 0.0, 0.0], list(fh), rc=hover if k % 6 == 0 else None)
    assert o.state == 1 and min(o.u[:3]) > 1.0
    assert max(abs(o.euler[0]), abs(o.euler[1])) < math.radians(0.2)
