"""Host-side helpers for the TRT firmware: ctypes bindings of the core and a simavr runner.

Used by tests/firmware/ and by ``trt firmware`` (trt_bridge/firmware_cli.py). The standard
library and numpy; :class:`Sim` also the bridge's MAVLink codec (``trt_bridge.codec``, pure
Python: pymavlink's tables).

* :class:`Core` loads ``firmware/build/host/libtrt_core.so`` (or the ``_fixed`` variant) and
  exposes the C structs (``Cfg``, ``Att``, ``Lqr``, ``Sp``, ``FcIn``, ``FcOut``) and functions.
* :class:`Sim` runs ``firmware/build/sim/trt_simavr`` on ``firmware/build/trt_fc.elf`` with
  UART0 (telemetry) and UART1 (HIL) on pipes and speaks MAVLink 2 to it as the bridge does
  (``trt_bridge.codec`` messages, ``trt_bridge.framing`` frames).
"""
import contextlib
import ctypes as C
import os
import select
import shutil
import subprocess
import time

FW_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
BUILD = os.path.join(FW_DIR, 'build')
ELF = os.path.join(BUILD, 'trt_fc.elf')
HARNESS = os.path.join(BUILD, 'sim', 'trt_simavr')
F_CPU = 16_000_000

CFG_FIELDS = [('K', C.c_float * 54), ('u0', C.c_float * 6), ('pe', C.c_float * 4),
              ('pe_max', C.c_float), ('servo_cpr', C.c_float), ('servo_sign', C.c_float * 3),
              ('tilt_limit', C.c_float), ('thrust_max', C.c_float), ('loop_hz', C.c_float),
              ('acc_gain', C.c_float), ('gyro_cal_samples', C.c_float),
              ('rc_gain', C.c_float * 4), ('g', C.c_float), ('fs_thrust_scale', C.c_float),
              ('fs_rc_timeout_s', C.c_float), ('fs_max_s', C.c_float),
              ('fs_landed_s', C.c_float), ('fs_ramp_s', C.c_float),
              ('integral_limit', C.c_float), ('yaw_error_limit', C.c_float),
              ('gyro_range', C.c_float), ('acc_range', C.c_float)]


class Cfg(C.Structure):
    """trt_cfg_t (all float)."""

    _fields_ = CFG_FIELDS


class Att(C.Structure):
    """trt_att_t."""

    _fields_ = [('q', C.c_float * 4), ('bias', C.c_float * 3), ('gsum', C.c_float * 3),
                ('asum', C.c_float * 3), ('ncal', C.c_uint16), ('ncal_target', C.c_uint16),
                ('dt', C.c_float), ('acc_gain', C.c_float), ('g', C.c_float),
                ('gyro_range', C.c_float), ('acc_range', C.c_float), ('dropped', C.c_uint16),
                ('ready', C.c_uint8), ('acc_used', C.c_uint8), ('hdt', C.c_float),
                ('a2_lo', C.c_float), ('a2_hi', C.c_float), ('a2', C.c_float),
                ('wc', C.c_float * 3), ('pxz', C.c_float), ('pwy', C.c_float),
                ('pyz', C.c_float), ('pwx', C.c_float), ('pxy2', C.c_float),
                ('qi', C.c_int32 * 4), ('pq', C.c_int32 * 5)]


class Ekf(C.Structure):
    """trt_ekf_t (the steady-state EKF's state and constants, ekf.c)."""

    _fields_ = [('kq', C.c_int32 * 6), ('v', C.c_int32 * 2), ('bg', C.c_int32 * 3),
                ('wq', C.c_int32 * 3), ('ba', C.c_int32 * 3), ('as_', C.c_int32 * 3),
                ('f', C.c_int32 * 3), ('a', C.c_int32 * 3), ('cmd', C.c_int32 * 6),
                ('ht', C.c_int32 * 2), ('gd', C.c_int32), ('r', C.c_int32 * 2),
                ('alpha', C.c_int32), ('step', C.c_int32), ('tilt', C.c_int32),
                ('fmax', C.c_int32), ('kf', C.c_int32), ('ck', C.c_int32),
                ('ground', C.c_int32), ('gate', C.c_int32 * 2), ('dtq', C.c_int32),
                ('hdtq', C.c_int32), ('q0i', C.c_int32 * 4), ('gb', C.c_float * 3),
                ('inv_ncal', C.c_float), ('gated', C.c_uint16), ('airborne', C.c_uint8),
                ('have_r', C.c_uint8), ('phase', C.c_uint8)]


class Lqr(C.Structure):
    """trt_lqr_t."""

    _fields_ = [('integ', C.c_float * 3), ('e_psi', C.c_float), ('e', C.c_float * 9),
                ('u_raw', C.c_float * 6), ('dt', C.c_float), ('sat', C.c_uint8),
                ('kq', (C.c_int16 * 9) * 6), ('kshift', C.c_int8 * 6),
                ('kscale', C.c_float * 6), ('zq', C.c_int32 * 3), ('epsq', C.c_int32),
                ('u0q', C.c_int32 * 6), ('zlim_q', C.c_int32), ('elim_q', C.c_int32),
                ('fmax_q', C.c_int32), ('tilt_q', C.c_int32), ('dtq', C.c_int16),
                ('dtsh', C.c_int8), ('eq', C.c_int16 * 9)]


class Sp(C.Structure):
    """trt_sp_t."""

    _fields_ = [(n, C.c_float) for n in ('roll', 'pitch', 'yaw_rate', 'thrust', 'forward',
                                         'sideways')]


class FcIn(C.Structure):
    """trt_fc_in_t."""

    _fields_ = [('gyro', C.c_float * 3), ('acc', C.c_float * 3), ('imu_new', C.c_uint8),
                ('rc_new', C.c_uint8), ('rc_us', C.c_uint16 * 6), ('arm_cmd', C.c_int8),
                ('sensor_lost', C.c_uint8)]


class FcOut(C.Structure):
    """trt_fc_out_t."""

    _fields_ = [('u', C.c_float * 6), ('esc', C.c_uint16 * 3), ('servo', C.c_uint16 * 3),
                ('euler', C.c_float * 3), ('pqr', C.c_float * 3), ('state', C.c_uint8),
                ('sat', C.c_uint8), ('uq', C.c_int32 * 6)]


class Fresh(C.Structure):
    """trt_fresh_t (the freshness rule of sensor samples)."""

    _fields_ = [('used_us', C.c_uint64), ('allow_us', C.c_uint32), ('period_us', C.c_uint32),
                ('age', C.c_uint16), ('have', C.c_uint8)]


def read_fw_config(path=None):
    """``build/fw_config.txt`` (the options the ELF was built with) as a dict."""
    path = path or os.path.join(BUILD, 'fw_config.txt')
    with open(path) as fh:
        return dict(line.strip().split('=', 1) for line in fh if '=' in line)


def core_for(built):
    """The host core built like the ELF of ``built`` (:func:`read_fw_config`)."""
    fixed = built.get('LQR') == 'fixed'
    return Core(fixed=fixed, ekf=fixed and built.get('EST', 'comp') == 'ekf')


class Core:
    """ctypes view of the host-built core library.

    ``fixed``: the integer build (libtrt_core_fixed.so); with ``ekf`` also the steady-state
    EKF as the estimator (libtrt_core_ekf.so, the AVR default build).
    """

    def __init__(self, fixed=False, ekf=False):
        if ekf and not fixed:
            raise ValueError('the EKF build is a fixed-point build (fixed=True)')
        name = ('libtrt_core_ekf.so' if ekf else 'libtrt_core_fixed.so' if fixed
                else 'libtrt_core.so')
        path = os.path.join(BUILD, 'host', name)
        if not os.path.exists(path):
            raise FileNotFoundError(f'{path} missing: run make -C firmware host')
        lib = C.CDLL(path)
        self.lib = lib
        P = C.POINTER
        sig = {
            'trt_cfg_default': (None, [P(Cfg)]),
            'trt_pe_counts': (C.c_uint16, [P(Cfg), C.c_float]),
            'trt_servo_counts': (C.c_uint16, [P(Cfg), C.c_int, C.c_float]),
            'trt_att_init': (None, [P(Att), P(Cfg)]),
            'trt_att_update': (C.c_int, [P(Att), P(C.c_float), P(C.c_float)]),
            'trt_att_euler': (None, [P(Att), P(C.c_float)]),
            'trt_lqr_init': (None, [P(Lqr), P(Cfg)]),
            'trt_lqr_reset': (None, [P(Lqr)]),
            'trt_lqr_update': (None, [P(Lqr), P(Cfg), P(C.c_float), P(Sp), P(C.c_float)]),
            'trt_sp_from_rc': (None, [P(Cfg), P(C.c_float), P(Sp)]),
            'trt_fc_sizeof': (C.c_uint32, []),
            'trt_fc_init': (None, [C.c_void_p, P(Cfg)]),
            'trt_fc_step': (None, [C.c_void_p, P(FcIn), P(FcOut)]),
            'trt_fc_tick': (None, [C.c_void_p, P(FcIn), P(FcOut)]),
            'trt_atan2_fast': (C.c_float, [C.c_float, C.c_float]),
            'trt_asin_fast': (C.c_float, [C.c_float]),
            'trt_atan2_q29': (C.c_int32, [C.c_int32, C.c_int32]),
            'trt_asin_q29': (C.c_int32, [C.c_int32]),
            'trt_att_tilt_q': (None, [P(Att), P(C.c_int16)]),
            'trt_att_yaw_q': (C.c_float, [P(Att)]),
            'trt_outq_init': (None, [C.c_void_p, P(Cfg)]),
            'trt_pe_counts_q': (C.c_uint16, [C.c_void_p, C.c_int32]),
            'trt_servo_counts_q': (C.c_uint16, [C.c_void_p, C.c_int, C.c_int32]),
            'trt_param_count': (C.c_uint16, []),
            'trt_param_name': (C.c_int, [C.c_uint16, C.c_char_p]),
            'trt_param_find': (C.c_int, [C.c_char_p]),
            'trt_param_get': (C.c_float, [C.c_void_p, C.c_uint16]),
            'trt_param_set': (C.c_int, [C.c_void_p, C.c_uint16, C.c_float]),
            'trt_fc_cfg_changed': (None, [C.c_void_p]),
            'trt_att_mavlink': (None, [P(Att), P(C.c_float)]),
            'trt_fc_attitude_mavlink': (None, [C.c_void_p, P(C.c_float)]),
            'trt_fc_arm_blockers': (C.c_uint8, [C.c_void_p, C.c_uint8]),
            'trt_fresh_init': (None, [P(Fresh), C.c_float]),
            'trt_fresh_check': (C.c_uint8, [P(Fresh), C.c_uint64]),
            'trt_fresh_loop': (None, [P(Fresh), C.c_uint8, C.c_uint8, C.c_uint64]),
        }
        if fixed:
            sig.update({
                'trt_ekf_init': (None, [P(Ekf), P(Cfg)]),
                'trt_ekf_update': (C.c_int, [P(Ekf), P(Att), P(C.c_float), P(C.c_float)]),
                'trt_ekf_command': (None, [P(Ekf), P(C.c_int32)]),
            })
        for fn, (res, args) in sig.items():
            f = getattr(lib, fn)
            f.restype = res
            f.argtypes = args

    def cfg(self):
        """Return the default configuration (from build/trt_gains.h)."""
        c = Cfg()
        self.lib.trt_cfg_default(C.byref(c))
        return c

    def new_fc(self, cfg=None):
        """Allocate and initialise a trt_fc_t; returns the buffer (keep a reference)."""
        buf = C.create_string_buffer(self.lib.trt_fc_sizeof())
        self.lib.trt_fc_init(buf, C.byref(cfg) if cfg is not None else None)
        return buf

    def outq(self, cfg=None):
        """Return an initialised trt_outq_t buffer (eq. 2.2 table, eq. 2.3 constants)."""
        buf = C.create_string_buffer(2 * 257 + 16)
        self.lib.trt_outq_init(buf, C.byref(cfg if cfg is not None else self.cfg()))
        return buf

    def fc_tick(self, fc, rc=None, arm=0, sensor_lost=1):
        """State machine only (trt_fc_tick); returns the FcOut with the state.

        This is what main.c runs in a loop without a valid sensor sample (``sensor_lost``: none
        for the timeout).
        """
        i = FcIn()
        if rc is not None:
            i.rc_us[:] = [int(round(v)) for v in rc]
            i.rc_new = 1
        i.arm_cmd = arm
        i.sensor_lost = sensor_lost
        o = FcOut()
        self.lib.trt_fc_tick(fc, C.byref(i), C.byref(o))
        return o

    def fc_step(self, fc, gyro=None, acc=None, rc=None, arm=0):
        """One loop of the pipeline; gyro/acc body FLU (None: no IMU sample), rc pulse widths.

        rc: [roll, pitch, throttle, yaw, aux1, aux2] in us (1000..2000), or None (no frame).
        """
        i = FcIn()
        if gyro is not None:
            i.gyro[:] = [float(v) for v in gyro]
            i.acc[:] = [float(v) for v in acc]
            i.imu_new = 1
        if rc is not None:
            i.rc_us[:] = [int(round(v)) for v in rc]
            i.rc_new = 1
        i.arm_cmd = arm
        o = FcOut()
        self.lib.trt_fc_step(fc, C.byref(i), C.byref(o))
        return o


def farr(vals):
    """Return a ctypes float array from a sequence."""
    vals = [float(v) for v in vals]
    return (C.c_float * len(vals))(*vals)


# ---- simavr -----------------------------------------------------------------------------------
def simavr_available():
    """Return None if the simavr harness and ELF can run, else the reason."""
    if not shutil.which('simavr') and not os.path.exists('/usr/lib/x86_64-linux-gnu/libsimavr.so'):
        return 'simavr is not installed'
    for p in (HARNESS, ELF):
        if not os.path.exists(p):
            return f'{p} missing (make -C firmware all sim)'
    return None


def rc_us_to_norm(us):
    """Map pulse widths [roll, pitch, thr, yaw, aux1, aux2] (us) to the core's rc[6] as main.c."""
    def st(v):
        return max(-1.0, min(1.0, (v - 1500.0) / 500.0))
    t = max(0.0, min(1.0, (us[2] - 1000.0) / 1000.0))
    return [st(us[0]), st(us[1]), t, st(us[3]), st(us[4]), st(us[5])]


class Sim:
    """The firmware in simavr, UART0 (telemetry) and UART1 (HIL) on pipes.

    ``m``: pymavlink's dialect module (the MAV_* enums); ``log``: every message received, per
    UART, in order (``trt_bridge.codec`` messages).
    """

    def __init__(self, elf=ELF, max_s=None):
        from trt_bridge import codec, framing
        self.m = codec.mavlink
        self.codec, self._framing = codec, framing
        self._seq = 0
        self.rx = {0: framing.StreamDecoder(), 1: framing.StreamDecoder()}
        in0r, in0w = os.pipe()
        out0r, out0w = os.pipe()
        in1r, in1w = os.pipe()
        out1r, out1w = os.pipe()
        cmd = [HARNESS, '--uart', f'0:{in0r}:{out0w}', '--uart', f'1:{in1r}:{out1w}']
        if max_s:
            cmd += ['--max-s', str(max_s)]
        cmd.append(elf)
        # the UARTs are on the pipes: stdout carries nothing of the firmware's (simavr's own
        # messages go to stderr), so it is not inherited by a caller whose stdout is its output
        self.proc = subprocess.Popen(cmd, pass_fds=(in0r, out0w, in1r, out1w),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        for fd in (in0r, out0w, in1r, out1w):
            os.close(fd)
        self.wfd = {0: in0w, 1: in1w}
        self.rfd = {0: out0r, 1: out1r}
        self.log = {0: [], 1: []}

    def close(self):
        """Stop the simulator."""
        for fd in list(self.wfd.values()) + list(self.rfd.values()):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def send(self, msg, chan=0):
        """Encode and write one ``trt_bridge.codec`` message to UART `chan` (as the GCS)."""
        os.write(self.wfd[chan], self._framing.encode(msg, self._seq))
        self._seq = (self._seq + 1) & 0xFF

    def pump(self, timeout=0.05):
        """Read what the firmware sent; returns new messages as (chan, msg)."""
        out = []
        r, _, _ = select.select(list(self.rfd.values()), [], [], timeout)
        for chan, fd in self.rfd.items():
            if fd in r:
                data = os.read(fd, 65536)
                if not data:
                    continue
                for frame in self.rx[chan].feed(data):
                    self.log[chan].append(frame.msg)
                    out.append((chan, frame.msg))
        return out

    def wait_for(self, pred, timeout=20.0):
        """Pump until pred(chan, msg) is true; returns the message or raises TimeoutError."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for chan, msg in self.pump(0.05):
                if pred(chan, msg):
                    return msg
            if self.proc.poll() is not None:
                raise RuntimeError('simulator exited: ' + self.proc.stderr.read().decode())
        raise TimeoutError(f'no matching message within {timeout:.1f} s')

    def wait_type(self, mtype, chan=None, timeout=20.0, cond=None):
        """Wait for a message named `mtype` (``'HEARTBEAT'``; on `chan`, matching `cond`)."""
        cls = self.codec.message_class(mtype)
        return self.wait_for(lambda c, m: isinstance(m, cls) and (chan is None or c == chan)
                             and (cond is None or cond(m)), timeout)

    def received(self, mtype, chan=0, start=0, stop=None):
        """The messages named `mtype` in ``log[chan][start:stop]``."""
        cls = self.codec.message_class(mtype)
        return [m for m in self.log[chan][start:stop] if isinstance(m, cls)]

    # ---- HIL helpers ----
    def hil_sensor(self, t_us, gyro_flu, acc_flu, chan=1):
        """Send a HIL_SENSOR; gyro/acc in body FLU, converted to MAVLink FRD (x, -y, -z)."""
        from trt_bridge.frames import flu_to_frd
        self.send(self.codec.HilSensor(int(t_us), flu_to_frd(acc_flu), flu_to_frd(gyro_flu),
                                       abs_pressure=1013.0, temperature=20.0,
                                       fields_updated=0x1FFF), chan)

    def hil_step(self, t_us, gyro_flu, acc_flu, chan=1, timeout=20.0):
        """Send one HIL_SENSOR and wait for the HIL_ACTUATOR_CONTROLS that answers it."""
        self.hil_sensor(t_us, gyro_flu, acc_flu, chan)
        return self.wait_type('HIL_ACTUATOR_CONTROLS', chan,
                              timeout, cond=lambda m: m.time_usec == int(t_us))

    def rc_override(self, us, chan=1):
        """Send RC_CHANNELS_OVERRIDE with up to 8 pulse widths (us); the others 0 (release)."""
        self.send(self.codec.RcChannelsOverride(1, 1, tuple(int(v) for v in us[:8])), chan)

    def command(self, cmd, p1=0.0, chan=1):
        """Send COMMAND_LONG ``cmd`` with ``param1 = p1`` to the FC (1/1)."""
        self.send(self.codec.CommandLong(1, 1, cmd, param1=p1), chan)


def build(targets=('all', 'host', 'sim'), options=()):
    """Run make -C firmware for `targets` (quiet); raises CalledProcessError with the log.

    `options`: make variables such as ``('TEST_HOOKS=1', 'B=build/hooks')``.
    """
    proc = subprocess.run(['make', '-s', '-C', FW_DIR, *options, *targets],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, proc.args, proc.stdout, proc.stderr)
    return proc.stdout


HOOKS_BUILD = os.path.join(BUILD, 'hooks')


def build_hooked():
    """The test image: ``TEST_HOOKS=1`` (the MAV_CMD_USER_1 stall hook) in build/hooks.

    The default build has no test hook; tests that need one load this ELF.
    """
    build(['all'], ('TEST_HOOKS=1', 'B=' + os.path.relpath(HOOKS_BUILD, FW_DIR)))
    return os.path.join(HOOKS_BUILD, 'trt_fc.elf')


def calibration_samples(elf=ELF):
    """The at-rest samples the ELF calibrates over, from the headers of its build directory.

    EST=ekf (``fw_config.txt``): ``TRT_EKF_CAL_SAMPLES`` of ``trt_ekf.h``; otherwise
    ``TRT_GYRO_CAL_SAMPLES`` of ``trt_gains.h``.
    """
    d = os.path.dirname(os.path.abspath(elf))
    cfg_path = os.path.join(d, 'fw_config.txt')
    built = read_fw_config(cfg_path) if os.path.exists(cfg_path) else {}
    name, header = (('TRT_EKF_CAL_SAMPLES', 'trt_ekf.h') if built.get('EST') == 'ekf'
                    else ('TRT_GYRO_CAL_SAMPLES', 'trt_gains.h'))
    with open(os.path.join(d, header)) as fh:
        for line in fh:
            parts = line.split()
            if len(parts) >= 3 and parts[0] == '#define' and parts[1] == name:
                return int(parts[2])
    raise RuntimeError(f'{name} not found in {os.path.join(d, header)}')


def measure_cycles(elf=ELF, steps=300, timeout=60.0):
    """Run `elf` in simavr in HIL lock-step, armed at hover with a moving IMU input.

    Returns the largest LOOP_CYC / CTRL_CYC / EST_CYC / LINK_CYC (link_poll, MAVLink receive) /
    TX_CYC (HIL reply + telemetry packing) the firmware reported (NAMED_VALUE_INT, maxima per
    0.5 s window, Timer1 cycles) over the armed part, with the budget 53,333 cycles, and
    ``overruns``: how many loops (OVERRUN, a running count) ended after their period then.
    """
    import math
    reason = simavr_available()
    if reason:
        raise RuntimeError(reason)
    low = [1500, 1500, 1000, 1500, 1500, 1500]
    hover = [1500, 1500, 1833, 1500, 1500, 1500]
    vals = {'LOOP_CYC': 0, 'CTRL_CYC': 0, 'EST_CYC': 0, 'LINK_CYC': 0, 'TX_CYC': 0}
    with Sim(elf) as sim:
        sim.wait_type('HEARTBEAT', chan=0, timeout=timeout)
        level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
        n_cal = calibration_samples(elf)
        for k in range(n_cal):
            if k % 6 == 0:
                sim.rc_override(low)
            sim.hil_step(k, *level, timeout=timeout)
        sim.rc_override(low)
        sim.command(sim.m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        sim.hil_step(n_cal, *level, timeout=timeout)
        armed_from = len(sim.log[0])
        for k in range(steps):
            t = k / 300.0
            if k % 6 == 0:
                sim.rc_override(hover)
            g = [0.3 * math.sin(2 * t), 0.2 * math.sin(3 * t), 0.1 * math.cos(t)]
            a = [0.5 * math.sin(t), -0.4 * math.cos(2 * t), 9.81]
            msg = sim.hil_step(n_cal + 1 + k, g, a, timeout=timeout)
        if int(msg.controls[6]) != 1:
            raise RuntimeError('firmware did not arm in HIL')
        got = set()
        while len(got) < len(vals):  # at least one report after the armed steps
            m = sim.wait_type('NAMED_VALUE_INT', chan=0, timeout=timeout)
            if m.name in vals:
                got.add(m.name)
        over = [m.value for m in sim.received('NAMED_VALUE_INT') if m.name == 'OVERRUN']
        over_before = [m.value for m in sim.received('NAMED_VALUE_INT', stop=armed_from)
                       if m.name == 'OVERRUN']
        for m in sim.received('NAMED_VALUE_INT', start=armed_from):
            if m.name in vals:
                vals[m.name] = max(vals[m.name], m.value)
    return {'loop_cycles': vals['LOOP_CYC'], 'control_cycles': vals['CTRL_CYC'],
            'estimator_cycles': vals['EST_CYC'], 'budget_cycles': F_CPU // 300,
            'link_rx_cycles': vals['LINK_CYC'], 'telemetry_tx_cycles': vals['TX_CYC'],
            'overruns': (over[-1] if over else 0) - (over_before[-1] if over_before else 0)}
