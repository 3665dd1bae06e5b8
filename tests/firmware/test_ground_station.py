"""The firmware as ground stations see it: real third-party clients against the ELF in simavr.

The board is ``firmware/build/sim/trt_hil`` with its UART0 telemetry on a pty (115200 baud, where
a ground station connects, docs/GROUND_STATION.md) and UART1 on a second pty, where a
:class:`HilFeeder` plays the sensors when a test needs them (HIL_SENSOR in lock-step, and RC
frames). The clients are the PyPI packages scripts/setup installs: pymavlink's ``mavutil``,
MAVProxy (``mavproxy.py --non-interactive --cmd ...``) and MAVSDK (its C++ core through the
``mavsdk`` Python package). Every wait is for a condition with a generous timeout (no fixed
sleeps): the machine may be busy and simavr slower than real time.
"""
import math
import os
import select
import subprocess
import sys
import threading
import time

import pytest
import trt_fw

os.environ.setdefault('MAVLINK20', '1')  # mavutil: MAVLink 2 from the first frame (the board
from pymavlink import mavutil  # takes no MAVLink 1)

pytestmark = [pytest.mark.simavr, pytest.mark.timeout(900)]

HIL_EXE = os.path.join(trt_fw.BUILD, 'sim', 'trt_hil')
WAIT_S = 60.0          # [s] wall: the longest any expected answer may take on a busy machine
LOW = [1500, 1500, 1000, 1500, 1500, 1500, 1500, 1500]      # sticks centred, throttle closed
HOVER = [1500, 1500, 1833, 1500, 1500, 1500, 1500, 1500]    # throttle at hover (5 % is 1050)
G = 9.80665
DEG = math.pi / 180.0
FORCE_DISARM = 21196.0
MODE_STABILIZE, MODE_LAND = 0, 9


@pytest.fixture(scope='module')
def built():
    trt_fw.build(['all', 'hil'])
    return trt_fw.ELF, HIL_EXE


class HilFeeder(threading.Thread):
    """HIL_SENSOR in lock-step on UART1 (at most 300 a wall second), RC every 6th sample.

    ``acc`` / ``gyro``: body FLU specific force [m/s^2] and rates [rad/s] (sent FRD);
    ``rc``: eight pulse widths [us] or None (no RC frames). ``answers``: samples answered.
    """

    def __init__(self, port, acc=(0.0, 0.0, G), gyro=(0.0, 0.0, 0.0), rc=None):
        super().__init__(daemon=True, name='hil-feeder')
        self.conn = mavutil.mavlink_connection(port, baud=1_000_000, source_system=255,
                                               source_component=190, dialect='common')
        self.acc, self.gyro, self.rc = tuple(acc), tuple(gyro), rc
        self.answers = 0
        self.state = None            # HIL_ACTUATOR_CONTROLS controls[6] of the last answer
        self._halt = threading.Event()

    def run(self):
        """Send, wait for the answer (resend after 0.2 s without), pace to real time."""
        k, t0 = 0, time.monotonic()
        while not self._halt.is_set():
            t_us = 1000 + 3333 * k
            a, g = self.acc, self.gyro
            if self.rc is not None and k % 6 == 0:
                self.conn.mav.rc_channels_override_send(1, 1, *self.rc)
            self.conn.mav.hil_sensor_send(t_us, a[0], -a[1], -a[2], g[0], -g[1], -g[2],
                                          0, 0, 0, 1013.0, 0, 0, 20.0, 0x3F, 0)
            end = time.monotonic() + 0.2
            while time.monotonic() < end and not self._halt.is_set():
                m = self.conn.recv_match(type='HIL_ACTUATOR_CONTROLS', blocking=True,
                                         timeout=0.05)
                if m is not None and m.time_usec == t_us:
                    self.state = int(m.controls[6])
                    self.answers += 1
                    k += 1
                    break
            delay = t0 + k / 300.0 - time.monotonic()
            if delay > 0:
                self._halt.wait(delay)

    def wait_answers(self, n, timeout=WAIT_S):
        """Block until ``n`` samples have been answered."""
        end = time.monotonic() + timeout
        while self.answers < n:
            assert time.monotonic() < end, f'only {self.answers} of {n} HIL samples answered'
            time.sleep(0.02)

    def stop(self):
        self._halt.set()
        self.join(timeout=5.0)
        self.conn.close()


class Board:
    """The firmware in ``trt_hil``: ``gcs_port`` (UART0 pty), ``hil_port`` (UART1 pty)."""

    def __init__(self, built):
        from trt_bringup.hil import Harness

        elf, exe = built
        self.harness = Harness(elf, exe, telemetry=True)
        self.gcs_port = str(self.harness.tel_link)
        self.hil_port = str(self.harness.link)
        self.feeder = None

    def feed(self, **kw):
        """Start a :class:`HilFeeder` on UART1 (stopped with the board)."""
        self.feeder = HilFeeder(self.hil_port, **kw)
        self.feeder.start()
        return self.feeder

    def close(self):
        if self.feeder is not None:
            self.feeder.stop()
        self.harness.stop()


@pytest.fixture()
def board(built):
    b = Board(built)
    yield b
    b.close()


def gcs(board):
    """A pymavlink ``mavutil`` connection on the board's UART0, after the first HEARTBEAT."""
    conn = mavutil.mavlink_connection(board.gcs_port, baud=115200, source_system=255,
                                      source_component=190, dialect='common')
    assert conn.wait_heartbeat(timeout=WAIT_S) is not None, 'no HEARTBEAT from the board'
    return conn


def wait_msg(conn, mtype, cond=None, timeout=WAIT_S):
    """The next ``mtype`` message (for which ``cond`` holds); fails after ``timeout``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = conn.recv_match(type=mtype, blocking=True, timeout=0.5)
        if m is not None and (cond is None or cond(m)):
            return m
    raise AssertionError(f'no {mtype} within {timeout} s')


def command(conn, cmd, *params, target=(1, 1)):
    """COMMAND_LONG (params padded to 7); returns its COMMAND_ACK."""
    p = (list(params) + [0.0] * 7)[:7]
    conn.mav.command_long_send(target[0], target[1], cmd, 0, *p)
    return wait_msg(conn, 'COMMAND_ACK', lambda m: m.command == cmd)


def text(conn, prefix):
    return wait_msg(conn, 'STATUSTEXT', lambda m: m.text.startswith(prefix)).text


# ---- pymavlink ---------------------------------------------------------------------------------
def test_mavutil_sees_a_tricopter_with_its_version_health_and_mode(board):
    c = gcs(board)
    hb = wait_msg(c, 'HEARTBEAT')
    m = mavutil.mavlink
    assert (hb.type, hb.autopilot) == (m.MAV_TYPE_TRICOPTER, m.MAV_AUTOPILOT_GENERIC)
    assert hb.custom_mode == MODE_STABILIZE and hb.base_mode & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    assert mavutil.mode_string_v10(hb) == 'STABILIZE'
    st = wait_msg(c, 'SYS_STATUS')
    present = st.onboard_control_sensors_present
    assert present & m.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    assert present & m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS and present & m.MAV_SYS_STATUS_AHRS
    assert not present & (m.MAV_SYS_STATUS_SENSOR_3D_GYRO | m.MAV_SYS_STATUS_SENSOR_3D_MAG
                          | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE)  # no sensor data yet
    assert not st.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
    assert 0 < st.load < 1000  # the loop's busy share of its period [per mille]
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (65535, -1, -1)
    assert st.errors_count1 & 1  # reset cause: power on
    # AUTOPILOT_VERSION on request: capabilities, the version and the commit of this build
    ack = command(c, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    v = wait_msg(c, 'AUTOPILOT_VERSION')
    caps = m.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | m.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    assert v.capabilities & caps == caps
    with open(os.path.join(trt_fw.BUILD, 'fw_config.txt')) as fh:
        cfg = dict(line.strip().split('=') for line in fh)
    major, minor, patch = (int(x) for x in cfg['FW_VERSION'].split('.'))
    assert v.flight_sw_version == (major << 24) | (minor << 16) | (patch << 8)  # type DEV
    commit = subprocess.run(['git', '-C', trt_fw.FW_DIR, 'rev-parse', 'HEAD'],
                            capture_output=True, text=True).stdout.strip()
    if commit:
        assert bytes(v.flight_custom_version)[::-1].hex() == commit[:16]
    ack = command(c, m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    assert wait_msg(c, 'AUTOPILOT_VERSION').flight_sw_version == v.flight_sw_version
    # PROTOCOL_VERSION (#300, no longer in pymavlink's dialect: an UNKNOWN_300 payload)
    ack = command(c, m.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    frame = bytes(wait_msg(c, 'UNKNOWN_300').data)  # the whole frame: header, payload, CRC
    assert frame[0] == 0xFD and frame[7:10] == (300).to_bytes(3, 'little')
    payload = frame[10:10 + frame[1]] + bytes(22)  # (MAVLink 2 trims the zero tail)
    assert payload[0:6] == bytes([200, 0, 200, 0, 200, 0])  # version, min, max: MAVLink 2


def test_mavutil_streams_missions_and_what_is_not_there(board):
    c = gcs(board)
    m = mavutil.mavlink
    ack = command(c, m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, 20000)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    ack = command(c, m.MAV_CMD_GET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    assert wait_msg(c, 'MESSAGE_INTERVAL').interval_us == 20000
    att = [wait_msg(c, 'ATTITUDE').time_boot_ms for _ in range(12)]
    period = (att[-1] - att[1]) / (len(att) - 2)
    assert period == pytest.approx(20.0, abs=1.0)  # simulated ms: 50 Hz
    ack = command(c, m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    ack = command(c, m.MAV_CMD_GET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE)
    assert wait_msg(c, 'MESSAGE_INTERVAL').interval_us == -1  # off
    for msg_id in (m.MAVLINK_MSG_ID_GPS_RAW_INT, m.MAVLINK_MSG_ID_HEARTBEAT):
        ack = command(c, m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 100000)
        assert ack.result == m.MAV_RESULT_DENIED  # not a stream of this board / fixed 1 Hz
    ack = command(c, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert ack.result == m.MAV_RESULT_DENIED
    ack = command(c, m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10)
    assert ack.result == m.MAV_RESULT_UNSUPPORTED
    for mission_type in (m.MAV_MISSION_TYPE_MISSION, m.MAV_MISSION_TYPE_FENCE,
                         m.MAV_MISSION_TYPE_RALLY):
        c.mav.mission_request_list_send(1, 1, mission_type)
        n = wait_msg(c, 'MISSION_COUNT', lambda x, t=mission_type: x.mission_type == t)
        assert n.count == 0 and (n.target_system, n.target_component) == (255, 190)
    c.mav.mission_count_send(1, 1, 3, m.MAV_MISSION_TYPE_MISSION)
    assert wait_msg(c, 'MISSION_ACK').type == m.MAV_MISSION_NO_SPACE


def test_mavutil_parameters_refusals_and_target_filtering(board):
    c = gcs(board)
    m = mavutil.mavlink
    c.mav.param_request_list_send(1, 1)
    seen = {}
    end = time.monotonic() + WAIT_S
    while len(seen) < 59 and time.monotonic() < end:
        v = c.recv_match(type='PARAM_VALUE', blocking=True, timeout=3.0)
        if v is not None:
            seen[v.param_index] = (v.param_id, v.param_value, v.param_count)
            continue
        for i in sorted(set(range(59)) - set(seen)):  # the gaps by index, as a GCS does
            c.mav.param_request_read_send(1, 1, b'', i)
    assert set(seen) == set(range(59)), sorted(set(range(59)) - set(seen))
    assert {count for _, _, count in seen.values()} == {59}
    names = {name for name, _, _ in seen.values()}
    assert {'RC_GAIN_ROLL', 'RC_GAIN_THR', 'ATT_ACC_GAIN', 'LQR_K11', 'LQR_K69'} <= names
    # a set is echoed with the value now in effect
    c.mav.param_set_send(1, 1, b'RC_GAIN_ROLL', 0.25, m.MAV_PARAM_TYPE_REAL32)
    v = wait_msg(c, 'PARAM_VALUE', lambda x: x.param_id == 'RC_GAIN_ROLL')
    assert v.param_value == pytest.approx(0.25)
    # refused: PARAM_ERROR, the old value echoed, a STATUSTEXT
    c.mav.param_set_send(1, 1, b'RC_GAIN_ROLL', 7.0, m.MAV_PARAM_TYPE_REAL32)
    e = wait_msg(c, 'PARAM_ERROR')
    assert e.error == m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE and e.param_id == 'RC_GAIN_ROLL'
    v = wait_msg(c, 'PARAM_VALUE', lambda x: x.param_id == 'RC_GAIN_ROLL')
    assert v.param_value == pytest.approx(0.25)
    assert 'refused' in text(c, 'PARAM_SET refused')
    c.mav.param_set_send(1, 1, b'NO_SUCH_PARAM', 1.0, m.MAV_PARAM_TYPE_REAL32)
    assert wait_msg(c, 'PARAM_ERROR').error == m.MAV_PARAM_ERROR_DOES_NOT_EXIST
    c.mav.param_request_read_send(1, 1, b'NO_SUCH_PARAM', -1)
    assert wait_msg(c, 'PARAM_ERROR').param_id == 'NO_SUCH_PARAM'
    # addressed to another system or component: not acted on, not answered
    c.mav.param_set_send(42, 7, b'RC_GAIN_ROLL', 0.5, m.MAV_PARAM_TYPE_REAL32)
    c.mav.param_set_send(1, 7, b'RC_GAIN_ROLL', 0.5, m.MAV_PARAM_TYPE_REAL32)
    c.mav.command_long_send(42, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    c.mav.param_request_read_send(0, 0, b'RC_GAIN_ROLL', -1)  # broadcast: answered
    v = wait_msg(c, 'PARAM_VALUE', lambda x: x.param_id == 'RC_GAIN_ROLL')
    assert v.param_value == pytest.approx(0.25)
    ack = command(c, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_HEARTBEAT)
    assert ack.result == m.MAV_RESULT_ACCEPTED  # the only ACK: the one addressed to the board


def test_mavutil_arming_and_disarm_rules(board):
    c = gcs(board)
    m = mavutil.mavlink
    ack = command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == m.MAV_RESULT_TEMPORARILY_REJECTED  # no RC, no sensors
    reason = text(c, 'ARM refused')
    assert 'no RC' in reason and 'calibrating' in reason
    assert command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, math.nan).result == m.MAV_RESULT_DENIED
    assert not wait_msg(c, 'HEARTBEAT').base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    feeder = board.feed(rc=LOW)
    feeder.wait_answers(150)  # RC fresh; the calibration (150 samples) by PREARM_CHECK below
    wait_msg(c, 'SYS_STATUS', lambda s: s.onboard_control_sensors_health
             & m.MAV_SYS_STATUS_PREARM_CHECK)
    ack = command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    wait_msg(c, 'HEARTBEAT', lambda h: h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    # throttle up: a disarm is a disarm in flight, refused unless forced
    feeder.rc = HOVER
    wait_msg(c, 'RC_CHANNELS', lambda r: r.chan3_raw == HOVER[2])
    ack = command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert ack.result == m.MAV_RESULT_DENIED
    assert 'in flight' in text(c, 'DISARM refused')
    assert wait_msg(c, 'HEARTBEAT').base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    ack = command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM)
    assert ack.result == m.MAV_RESULT_ACCEPTED
    wait_msg(c, 'HEARTBEAT', lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    # throttle up: no arming; closed: arm, and a disarm on the ground needs no force
    assert command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == \
        m.MAV_RESULT_TEMPORARILY_REJECTED
    assert 'throttle up' in text(c, 'ARM refused')
    feeder.rc = LOW
    wait_msg(c, 'RC_CHANNELS', lambda r: r.chan3_raw == LOW[2])
    assert command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == m.MAV_RESULT_ACCEPTED
    assert command(c, m.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == m.MAV_RESULT_ACCEPTED
    wait_msg(c, 'HEARTBEAT', lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)


def attitude_after_tilt(board, gyro, angle):
    """ATTITUDE messages of a board calibrated level, then turned at the body rates ``gyro``.

    ``gyro`` (FLU, rad/s) until ``angle`` (rad) of ``ATTITUDE`` roll (x) or pitch (y) is passed.

    The firmware's estimator (the EKF) takes the start as level (its calibration puts a slope
    into the accelerometer bias), and on the ground it turns with the gyro alone, so the tilt
    is made with the gyro.
    """
    c = gcs(board)
    feeder = board.feed()
    feeder.wait_answers(200)
    wait_msg(c, 'SYS_STATUS', lambda s: s.onboard_control_sensors_health
             & mavutil.mavlink.MAV_SYS_STATUS_AHRS)
    field = 'roll' if gyro[0] else 'pitch'
    feeder.gyro = tuple(gyro)
    wait_msg(c, 'ATTITUDE', lambda a: getattr(a, field) > angle)
    feeder.gyro = (0.0, 0.0, 0.0)
    n0 = feeder.answers
    wait_msg(c, 'ATTITUDE', lambda a: feeder.answers > n0 + 10)
    return c, [wait_msg(c, 'ATTITUDE') for _ in range(5)]


def test_mavutil_attitude_of_a_nose_up_vehicle_is_a_positive_pitch(board):
    # nose up: a negative rate about the body's left axis (FLU y)
    _, att = attitude_after_tilt(board, (0.0, -0.3, 0.0), 5 * DEG)
    for a in att:
        assert 5 * DEG < a.pitch < 8 * DEG
        assert a.roll == pytest.approx(0.0, abs=0.05 * DEG)
        assert a.yaw == pytest.approx(90 * DEG, abs=0.05 * DEG)  # psi = 0 is east in ENU
        assert a.pitch == pytest.approx(att[0].pitch, abs=1e-5)   # still


def test_mavutil_attitude_of_a_right_wing_down_vehicle_is_a_positive_roll(board):
    # right wing down: a positive rate about the body's forward axis (FLU x)
    c, att = attitude_after_tilt(board, (0.3, 0.0, 0.0), 5 * DEG)
    for a in att:
        assert 5 * DEG < a.roll < 8 * DEG
        assert a.pitch == pytest.approx(0.0, abs=0.05 * DEG)
    # a clockwise turn seen from above (FLU r < 0): positive yawspeed, the heading grows
    # (the firmware's own clock, time_boot_ms, runs ahead of the HIL samples' in lock-step:
    # the heading's growth is checked, not its rate per time_boot_ms)
    board.feeder.gyro = (0.0, 0.0, -0.3)
    a0 = wait_msg(c, 'ATTITUDE', lambda a: a.yawspeed > 0.25)
    assert a0.yawspeed == pytest.approx(0.3, abs=0.01)
    n0 = board.feeder.answers
    a1 = wait_msg(c, 'ATTITUDE', lambda a: board.feeder.answers > n0 + 60)
    turned = (a1.yaw - a0.yaw + math.pi) % (2 * math.pi) - math.pi
    assert 0.3 * 50 / 300 < turned < 0.5


# ---- MAVProxy ----------------------------------------------------------------------------------
def mavproxy(board, cmds, want, tmp_path, timeout=120.0):
    """Run ``mavproxy.py --non-interactive --cmd CMDS`` on UART0; returns what it printed.

    It runs until every substring of ``want`` has been printed (or ``timeout``), then it is
    stopped: in this mode it does not exit by itself.
    """
    exe = os.path.join(os.path.dirname(sys.executable), 'mavproxy.py')
    proc = subprocess.Popen(
        [sys.executable, exe, f'--master={board.gcs_port}', '--baudrate=115200',
         '--non-interactive', '--no-state', f'--cmd={cmds}'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        cwd=tmp_path, text=True, bufsize=1)
    out, missing = [], list(want)
    end = time.monotonic() + timeout
    try:
        while missing and time.monotonic() < end:
            r, _, _ = select.select([proc.stdout], [], [], 0.5)
            if not r:
                continue
            line = proc.stdout.readline()
            if not line:
                break
            out.append(line)
            missing = [w for w in missing if not any(w in o for o in out)]
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    text = ''.join(out)
    assert not missing, f'MAVProxy never printed {missing}:\n{text}'
    return text


def test_mavproxy_fetches_parameters_and_reports_a_refused_arm(board, tmp_path):
    out = mavproxy(board, 'param fetch; arm throttle',
                   ['Received 59 parameters',
                    'Got COMMAND_ACK: COMPONENT_ARM_DISARM: TEMPORARILY_REJECTED',
                    'ARM refused: no RC', 'Mode STABILIZE'], tmp_path)
    assert 'COMPONENT_ARM_DISARM: ACCEPTED' not in out


def test_mavproxy_arms_once_rc_and_calibration_are_there(board, tmp_path):
    c = gcs(board)
    feeder = board.feed(rc=LOW)
    feeder.wait_answers(150)
    wait_msg(c, 'SYS_STATUS', lambda s: s.onboard_control_sensors_health
             & mavutil.mavlink.MAV_SYS_STATUS_PREARM_CHECK)
    c.close()
    mavproxy(board, 'arm throttle', ['Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED', 'ARMED'],
             tmp_path)


# ---- MAVSDK ------------------------------------------------------------------------------------
def wait_for(pred, what, timeout=WAIT_S):
    end = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < end, f'{what} not within {timeout} s'
        time.sleep(0.05)


def test_mavsdk_connects_reads_version_health_params_and_cannot_arm_unready(board):
    import mavsdk
    from mavsdk.plugins.action import Action, ActionError, ActionResult
    from mavsdk.plugins.info import Info
    from mavsdk.plugins.param import Param, ParamError, ParamResult
    from mavsdk.plugins.telemetry import Telemetry

    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
        mavsdk.ComponentType.GROUND_STATION))
    try:
        assert sdk.add_any_connection(f'serial://{board.gcs_port}:115200') == \
            mavsdk.ConnectionResult.SUCCESS
        system = sdk.first_autopilot(WAIT_S)
        assert system is not None and system.is_connected()
        version = Info(system).get_version()
        assert (version.flight_sw_major, version.flight_sw_minor) == (0, 3)
        commit = subprocess.run(['git', '-C', trt_fw.FW_DIR, 'rev-parse', 'HEAD'],
                                capture_output=True, text=True).stdout.strip()
        if commit:
            assert commit.startswith(version.flight_sw_git_hash[:8])
        telemetry = Telemetry(system)
        wait_for(lambda: telemetry.health() is not None, 'telemetry.health')
        health = telemetry.health()
        assert not health.is_armable and not health.is_gyrometer_calibration_ok
        param = Param(system)
        assert param.get_param_float('RC_GAIN_PITCH') == pytest.approx(0.3)
        param.set_param_float('RC_GAIN_PITCH', 0.28)
        assert param.get_param_float('RC_GAIN_PITCH') == pytest.approx(0.28)
        with pytest.raises(ParamError) as err:
            param.set_param_float('RC_GAIN_PITCH', 5.0)
        assert err.value.result == ParamResult.VALUE_OUT_OF_RANGE
        with pytest.raises(ParamError) as err:
            param.get_param_float('NO_SUCH_PARAM')
        assert err.value.result == ParamResult.DOES_NOT_EXIST
        assert param.get_param_float('RC_GAIN_PITCH') == pytest.approx(0.28)
        with pytest.raises(ActionError) as err:
            Action(system).arm()  # not armable: TEMPORARILY_REJECTED
        assert err.value.result == ActionResult.COMMAND_DENIED
        # the sensors and RC: gyro and accelerometer healthy, armable
        board.feed(rc=LOW).wait_answers(150)
        wait_for(lambda: telemetry.health().is_armable, 'is_armable')
        health = telemetry.health()
        assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
        assert not health.is_magnetometer_calibration_ok  # no magnetometer is read
    finally:
        sdk.destroy()
