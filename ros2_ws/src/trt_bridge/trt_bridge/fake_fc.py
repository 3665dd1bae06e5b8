"""A simulated TRT flight controller speaking the firmware's MAVLink 2, for tests (no ROS).

:class:`FakeFC` mirrors firmware/src/app/link.c at the message level: sysid 1, compid 1; a
``loop_hz`` (300 Hz) loop whose slot schedule sends HEARTBEAT at 1 Hz (type TRICOPTER,
custom_mode = the flight mode, 0 STABILIZE), SYS_STATUS at 1 Hz (errors_count1 = reset cause),
ATTITUDE at 150 Hz (MAVLink's frames, from :attr:`FakeFC.attitude` in the thesis's),
SERVO_OUTPUT_RAW and RC_CHANNELS at 10 Hz, NAMED_VALUE_INT ``LOOP_CYC``/``CTRL_CYC``/
``EST_CYC``/``OVERRUN`` at 2 Hz and one PARAM_VALUE per loop while a list is requested.  It
answers PARAM_REQUEST_LIST/READ and PARAM_SET (NaN, inf and out-of-range values are refused:
STATUSTEXT, and the PARAM_VALUE echo carries the old value), takes RC_CHANNELS_OVERRIDE
(channels 1..4 in 800..2200 us) into the RC_CHANNELS it reports, and answers each HIL_SENSOR
(FRD, converted to FLU) with a HIL_ACTUATOR_CONTROLS echoing ``time_usec`` and
``u = hil_law(acc, gyro)``.

It is transport-free: :meth:`FakeFC.receive` takes bytes, :meth:`FakeFC.tick` returns the bytes
due at a time [s].  :class:`FdRunner` drives one on a file descriptor (a pty master, see
:func:`open_pty`) in a thread, dropping output when the descriptor is full like the firmware
drops frames when its UART buffer is.
"""
from __future__ import annotations

import math
import os
import select
import threading
import time
import tty
from collections.abc import Callable, Sequence

from trt_bridge import codec, framing
from trt_bridge import conversions as cv

MAV_SEVERITY_WARNING = 4
SYS_STATUS_SENSORS = 0x1 | 0x2 | 0x10000 | 0x200000  # gyro, accelerometer, RC, AHRS


def default_params() -> list[tuple[str, float, float, float]]:
    """The firmware's 59 parameters as ``(name, value, lo, hi)`` (firmware/src/core/params.c).

    ``LQR_Krc`` (r = 1..6, c = 1..9) in [-1000, 1000] (placeholder values ``r + c / 10``), then
    the receiver gains and the accelerometer gain with their defaults and ranges.
    """
    out = [(f'LQR_K{r}{c}', r + c / 10.0, -1000.0, 1000.0) for r in range(1, 7)
           for c in range(1, 10)]
    out += [('RC_GAIN_ROLL', 0.3, 0.0, 1.0), ('RC_GAIN_PITCH', 0.3, 0.0, 1.0),
            ('RC_GAIN_YAW', 0.5, 0.0, 6.3), ('RC_GAIN_THR', 1.2, 0.0, 2.0),
            ('ATT_ACC_GAIN', 0.005, 0.0, 0.1)]
    return out


def trivial_law(acc: Sequence[float], gyro: Sequence[float]) -> tuple[float, ...]:
    """The fake FC's HIL law: ``u`` [N, rad] from body-FLU specific force and rates.

    ``F1 = F0 + 0.1 ax``, ``F2 = F0 + 0.1 ay``, ``F3 = F0 + 0.1 (az - g)``,
    ``a_i = 0.01 w_i``, with F0 the hover thrust per motor (the vehicle's m g / 3, eq. 3.5):
    every input axis shows in the output.
    """
    f0, g = _hover()
    return (f0 + 0.1 * acc[0], f0 + 0.1 * acc[1], f0 + 0.1 * (acc[2] - g),
            0.01 * gyro[0], 0.01 * gyro[1], 0.01 * gyro[2])


def _hover() -> tuple[float, float]:
    """``(hover thrust per motor [N], g [m/s^2])`` of the default vehicle (trt_sim's config)."""
    global _HOVER
    if _HOVER is None:
        from trt_sim.params import default_params as vehicle

        v = vehicle()
        _HOVER = (v.mass * v.g / 3.0, v.g)
    return _HOVER


_HOVER = None


class FakeFC:
    """Message-level model of the TRT firmware's link (see the module docstring).

    State a test may set: ``attitude`` (thesis phi, theta, psi [rad], FLU p, q, r [rad/s]),
    ``u`` (the
    outputs SERVO_OUTPUT_RAW reports, N and rad), ``rc_us`` (8 pulses [us]), ``armed``,
    ``timing`` (NAMED_VALUE_INT name -> value).  Observable: ``params``, ``received`` (message
    class name -> count), ``last`` (class name -> last message), ``hil``, ``hil_sensors``.
    """

    def __init__(self, params: Sequence[tuple[str, float, float, float]] | None = None,
                 loop_hz: int = 300, hil_law: Callable = trivial_law,
                 scaling: cv.OutputScaling | None = None, sysid: int = codec.FC_SYSID,
                 compid: int = codec.FC_COMPID, reset_cause: int = 1) -> None:
        table = list(params) if params is not None else default_params()
        self.names = [t[0] for t in table]
        self.params = {n: codec.float32(v) for n, v, _, _ in table}
        self.ranges = {n: (lo, hi) for n, _, lo, hi in table}
        self.loop_hz = int(loop_hz)
        self.hil_law = hil_law
        if scaling is None:
            from trt_sim.params import default_params as vehicle
            scaling = cv.scaling_from_params(vehicle())
        self.scaling = scaling
        self.sysid, self.compid = sysid, compid
        self.reset_cause = reset_cause
        self.attitude = (0.0,) * 6
        self.u = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.rc_us = [1500, 1500, 1000, 1500, 1500, 1500, 1000, 1000]
        self.armed = False
        self.hil = False
        self.timing = {'LOOP_CYC': 30000, 'CTRL_CYC': 4000, 'EST_CYC': 9000, 'OVERRUN': 0}
        self.received: dict[str, int] = {}
        self.last: dict[str, object] = {}
        self.hil_sensors: list[codec.HilSensor] = []
        self.param_sets: list[tuple[str, float, bool]] = []
        self.lock = threading.Lock()
        self._decoder = framing.StreamDecoder()
        self._out: list[bytes] = []
        self._seq = 0
        self._t0: float | None = None
        self._loop = 0
        self._param_next = -1

    # -- output ------------------------------------------------------------------------------

    def _send(self, msg: codec.Message) -> None:
        self._out.append(framing.encode(msg, self._seq, self.sysid, self.compid))
        self._seq = (self._seq + 1) & 0xFF

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT frame."""
        self._send(codec.Statustext(severity, text))

    def _param_value(self, idx: int) -> None:
        name = self.names[idx]
        self._send(codec.ParamValue(name, self.params[name], codec.MAV_PARAM_TYPE_REAL32,
                                    len(self.names), idx))

    def _state(self) -> int:
        return 1 if self.armed else 0

    def _heartbeat(self) -> None:
        mode = 0x01 | 0x10  # CUSTOM_MODE_ENABLED | STABILIZE_ENABLED
        if self.armed:
            mode |= cv.MODE_FLAG_SAFETY_ARMED
        if self.hil:
            mode |= cv.MODE_FLAG_HIL_ENABLED
        status = 4 if self.armed else 3  # ACTIVE / STANDBY
        self._send(codec.Heartbeat(codec.MAV_TYPE_TRICOPTER, codec.MAV_AUTOPILOT_GENERIC, mode,
                                   0, status, 3))

    def _sys_status(self) -> None:
        """SYS_STATUS: gyro, accelerometer, RC, AHRS present and healthy; the reset cause."""
        bits = SYS_STATUS_SENSORS
        self._send(codec.SysStatus(bits, bits, bits, voltage_battery=0xFFFF, current_battery=-1,
                                   battery_remaining=-1, errors_count1=self.reset_cause))

    def _telemetry(self, loop: int) -> None:
        """One firmware loop's share of telemetry (link.c ``link_telemetry``)."""
        slot = loop % self.loop_hz
        ms = loop * 1000 // self.loop_hz
        if slot == 0:
            self._heartbeat()
        if slot == 25:
            self._sys_status()
        if loop % 2 == 0:
            self._send(cv.attitude_from_thesis(ms, self.attitude[:3], self.attitude[3:]))
        if slot % 30 == 5:
            self._send(cv.u_to_servo_output(self.u, self.scaling, ms * 1000))
        if slot % 30 == 15:
            self._send(codec.RcChannels(ms, 8, tuple(self.rc_us) + (0,) * 10, 255))
        if slot % 150 == 7:
            for name in ('LOOP_CYC', 'CTRL_CYC', 'EST_CYC', 'OVERRUN'):
                self._send(codec.NamedValueInt(ms, name, int(self.timing.get(name, 0))))
        if self._param_next >= 0:
            self._param_value(self._param_next)
            self._param_next += 1
            if self._param_next >= len(self.names):
                self._param_next = -1

    def tick(self, now: float, max_loops: int = 30) -> bytes:
        """Run the loops due at ``now`` [s] (at most ``max_loops``); return the bytes to send."""
        with self.lock:
            if self._t0 is None:
                self._t0 = now
            due = int((now - self._t0) * self.loop_hz) + 1
            if due - self._loop > max_loops:  # fell behind: skip, as a stalled board would
                self._loop = due - max_loops
            while self._loop < due:
                self._telemetry(self._loop)
                self._loop += 1
            out, self._out = b''.join(self._out), []
            return out

    # -- input -------------------------------------------------------------------------------

    def receive(self, data: bytes) -> bytes:
        """Take bytes from the bridge; return the immediate answers (PARAM_VALUE, HIL, ...)."""
        with self.lock:
            for fr in self._decoder.feed(data):
                if (fr.sysid, fr.compid) == (self.sysid, self.compid):
                    continue  # our own frames (an echoing transport)
                self._handle(fr.msg)
            out, self._out = b''.join(self._out), []
            return out

    def _handle(self, msg: codec.Message) -> None:
        kind = type(msg).__name__
        self.received[kind] = self.received.get(kind, 0) + 1
        self.last[kind] = msg
        if isinstance(msg, codec.ParamRequestList):
            self._param_next = 0 if self.names else -1
        elif isinstance(msg, codec.ParamRequestRead):
            idx = msg.param_index if msg.param_index >= 0 else (
                self.names.index(msg.param_id) if msg.param_id in self.names else -1)
            if 0 <= idx < len(self.names):
                self._param_value(idx)
        elif isinstance(msg, codec.ParamSet):
            self._param_set(msg.param_id, msg.param_value)
        elif isinstance(msg, codec.RcChannelsOverride):
            v = list(msg.chan_raw[:8])
            if all(cv.RC_VALID_US[0] <= x <= cv.RC_VALID_US[1] for x in v[:4]):
                self.rc_us = [x if cv.RC_VALID_US[0] <= x <= cv.RC_VALID_US[1] else 1500
                              for x in v]  # ch5..8 out of range: centred
        elif isinstance(msg, codec.HilSensor):
            if not self.hil and self.armed:
                return  # HIL can only be entered while disarmed
            self.hil = True
            self.hil_sensors.append(msg)
            acc = (msg.acc[0], -msg.acc[1], -msg.acc[2])  # FRD -> FLU
            gyro = (msg.gyro[0], -msg.gyro[1], -msg.gyro[2])
            u = self.hil_law(acc, gyro)
            mode = cv.MODE_FLAG_HIL_ENABLED | 0x01
            if self.armed:
                mode |= cv.MODE_FLAG_SAFETY_ARMED
            ctl = tuple(u) + (float(self._state()), 0.0) + (0.0,) * 8
            self._send(codec.HilActuatorControls(msg.time_usec, ctl, mode, 0))

    def _param_set(self, name: str, value: float) -> None:
        if name not in self.params:
            return  # the firmware ignores unknown names
        lo, hi = self.ranges[name]
        ok = math.isfinite(value) and lo <= value <= hi
        if ok:
            self.params[name] = codec.float32(value)
        else:
            self.statustext(MAV_SEVERITY_WARNING, 'PARAM_SET refused (NaN/range)')
        self.param_sets.append((name, value, ok))
        self._param_value(self.names.index(name))


def open_pty() -> tuple[int, int, str]:
    """A raw-mode pty: ``(master_fd, slave_fd, slave_path)``; the master is non-blocking.

    Raw mode before anyone opens the slave, so no byte is echoed or translated (a pty starts
    in canonical mode with echo).  Keep ``slave_fd`` open while the bridge may reopen the path.
    """
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class FdRunner:
    """Drive a :class:`FakeFC` on a non-blocking file descriptor from a daemon thread."""

    def __init__(self, fc: FakeFC, fd: int, tx_buffer: int = 4096) -> None:
        self.fc, self.fd = fc, fd
        self.tx_buffer = tx_buffer
        self.dropped_bytes = 0
        self._tx = b''
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='fake-fc', daemon=True)

    def start(self) -> FdRunner:
        """Start the thread; returns self."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread (the descriptor stays open; the caller owns it)."""
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _queue(self, data: bytes) -> None:
        if len(self._tx) + len(data) > self.tx_buffer:
            self.dropped_bytes += len(data)  # UART buffer full: drop, as the firmware
        else:
            self._tx += data

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([self.fd], [], [], 0.001)
                if r:
                    data = os.read(self.fd, 4096)
                    if data:
                        self._queue(self.fc.receive(data))
                self._queue(self.fc.tick(time.monotonic()))
                if self._tx:
                    n = os.write(self.fd, self._tx)
                    self._tx = self._tx[n:]
            except BlockingIOError:
                continue
            except OSError:  # EIO while nobody holds the slave open, or the fd closed
                if self._stop.wait(0.005):
                    return
