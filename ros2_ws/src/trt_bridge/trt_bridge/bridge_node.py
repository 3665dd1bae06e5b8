"""The bridge node (``ros2 run trt_bridge bridge``): ROS <-> the TRT flight controller's MAVLink 2.

Port: ``serial.serial_for_url(port, baudrate=baud, timeout=0)``, opened (and reopened with
backoff after a loss) by :class:`trt_bridge.link.Link` inside the poll timer, never in the
constructor.  A steady (wall-clock) timer at ``poll_rate_hz`` reads the port, so a sim clock that
waits for the FC (HIL lockstep) cannot stall the bridge.

Published (all stamped with the node's clock at reception unless said otherwise):

- ``/trt/fc/attitude`` (trt_msgs/Attitude) from ATTITUDE (MAVLink's FRD/NED, converted by
  ``trt_bridge.frames``): thesis Euler angles (eq. 3.2), FLU rates, the quaternion of the same
  rotation; ``calibrated`` false while the FC's HEARTBEAT says CALIBRATING, ``valid`` false
  (and the values NaN) while its last SYS_STATUS says the AHRS is not healthy (not calibrated
  or no valid sensor samples), ``dropped_samples`` the samples it rejected.
- ``/trt/fc/actuator_output`` (trt_msgs/ActuatorCommand) from SERVO_OUTPUT_RAW: thrusts [N] and
  tilts [rad] through the inverse of eq. 2.2 and 2.3 (``trt_bridge.conversions``); ``armed`` from
  the last HEARTBEAT.  ``/trt/fc/actuator_output_raw`` (std_msgs/UInt16MultiArray): the six
  pulse widths [us] as sent (ESC 1..3, servo 1..3).
- ``/trt/fc/rc`` (trt_msgs/RcInput) from RC_CHANNELS.
- ``/trt/fc/timing`` (std_msgs/String, JSON) one message per NAMED_VALUE_INT:
  ``{"time_boot_ms", "name", "value", "us"}`` (loop timing in CPU cycles).
- ``/trt/fc/status`` (std_msgs/String, JSON) per FC HEARTBEAT: base_mode flags, mode, state,
  system_status and, from the last SYS_STATUS, the sensor health, load, reset and failsafe
  causes (``conversions.status_dict``), plus ``link`` (which port it came on), ``connected``,
  the latest timing values, the last STATUSTEXT and COMMAND_ACK and the HIL counters.
  STATUSTEXTs are also logged.
- ``/trt/link_stats`` (trt_msgs/LinkStats) at 1 Hz wall, and once at the first poll on a
  running clock (with ``use_sim_time``: the first ``/clock``) or, in HIL, with the first IMU
  sample, so that a bag has it from its start.
- HIL (``hil: true``): ``/trt/actuator_command`` (trt_msgs/ActuatorCommand) from
  HIL_ACTUATOR_CONTROLS, stamped with the stamp of the ``/trt/imu`` sample it answers.

Ports: ``port`` (the link parameters, RC and HIL go over), and optionally ``telemetry_port``, a
second FC port that is only read (``trt hil``: the firmware's UART0 telemetry beside the UART1
HIL link); frames of both are published.

Observers (``trt_bridge.observer.BridgeObserver``, :meth:`BridgeNode.add_observer`): a program
that runs the bridge (``trt hil``) sees every FC frame, every IMU sample before it becomes a
HIL_SENSOR (and may withhold it: fault injection), every HIL_SENSOR sent and every answer,
without touching the node's callbacks.

Subscribed: ``/trt/rc`` (``forward: rc``) or ``/trt/setpoint`` (``forward: setpoint``), both sent
as RC_CHANNELS_OVERRIDE, the only pilot input the firmware reads (a setpoint through the inverse
of its ``trt_sp_from_rc`` with its own RC_GAIN_* parameters); HIL: ``/trt/imu``, ``/trt/mag``,
``/trt/baro``, one HIL_SENSOR per IMU sample.

RC_CHANNELS_OVERRIDE carries no stamp, so the firmware cannot tell an old frame from a new one:
the bridge applies ``trt_common.freshness`` to what it forwards. A frame or setpoint is sent
only if it is newer than the last one sent, not stamped in the future (more than one and a half
50 Hz periods past the node's clock) and at most ``forward_timeout_s`` old by the node's clock;
the others are counted (``forward_rejected`` in ``/trt/fc/status``) and logged, and the
firmware's own RC timeout then acts as for a silent receiver. The HIL IMU samples are checked
by the firmware itself (HIL_SENSOR carries the sample's time).

Parameters: the node's own (``PARAM_SPECS``, read-only) and the FC's, mirrored as ``fc.<NAME>``:
on every (re)connection the bridge requests the FC's list and declares each parameter when first
seen.  Setting ``fc.<NAME>`` sends PARAM_SET and blocks the set for up to ``param_timeout_s``
while the callback itself polls the link (``Link.set_param``; frames read meanwhile are kept for
the next poll, and an RLock serialises the link between the timer and callbacks of any thread).
The set succeeds only if the FC echoes the new value (as float32); a refusal (the old value
echoed) or no answer is a failed set with the reason.  PARAM_VALUEs that arrive later (another
GCS, a partial multi-parameter set) update the mirror without sending anything.
"""

from __future__ import annotations

import collections
import json
import math
import pathlib
import sys
import threading
from typing import TYPE_CHECKING

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, Imu, MagneticField
from std_msgs.msg import String, UInt16MultiArray

from trt_bridge import codec
from trt_bridge import conversions as cv
from trt_bridge.link import Link, LinkConfig
from trt_common.freshness import REPEAT, USE, InputStream, why
from trt_common.node_params import GRAPH_QOS, declare_all, load_defaults, run_node
from trt_msgs.msg import ActuatorCommand, Attitude, LinkStats, RcInput, Setpoint
from trt_sim.params import load_params

if TYPE_CHECKING:
    from collections.abc import Callable
    from typing import Any

    import serial
    from builtin_interfaces.msg import Time

    from trt_bridge.observer import BridgeObserver

CONFIG_DIR = pathlib.Path(__file__).resolve().parent / 'config'
FORWARD_MODES = ('rc', 'setpoint', 'none')
PARAM_RETRIES = 3
HIL_STAMPS_KEPT = 1024   # HIL_SENSOR time_usec -> IMU stamp entries kept for the answers
FORWARD_PERIOD_NS = 20_000_000   # the RC frame and setpoint rate (50 Hz) of the freshness rule
FC_PREFIX = 'fc.'

PARAM_SPECS = {
    'port': ('-', 'pyserial URL of the FC port (/dev/ttyUSB0, a pty path, loop://)', None),
    'baud': ('baud', 'serial rate: 115200 telemetry (UART0), 1000000 HIL (UART1)',
             (50, 4000000)),
    'poll_rate_hz': ('Hz', 'wall-clock rate of the port poll timer', (1.0, 10000.0)),
    'forward': ('-', 'rc: /trt/rc, setpoint: /trt/setpoint -> RC_CHANNELS_OVERRIDE; none', None),
    'heartbeat_period_s': ('s', 'our GCS HEARTBEAT period', (0.01, 60.0)),
    'heartbeat_timeout_s': ('s', 'FC heartbeat age after which connected is false',
                            (0.01, 600.0)),
    'hil': ('-', 'HIL: /trt/imu,mag,baro -> HIL_SENSOR, answers -> /trt/actuator_command', None),
    'param_timeout_s': ('s', 'longest wait for the FC to echo a PARAM_SET', (0.01, 60.0)),
    'forward_timeout_s': ('s', 'an RC frame or setpoint older than this (node clock) is not '
                          'forwarded', (0.001, 60.0)),
    'servo_sign': ('-', 'servo mounting signs s1..s3 of eq. 2.3 (firmware trt_config.h)', None),
    'vehicle_config': ('-', "trt_sim vehicle YAML for eq. 2.2/2.3; '' = the default", None),
    'telemetry_port': ('-', "pyserial URL of a second FC port, read only; '' = none", None),
    'telemetry_baud': ('baud', 'serial rate of telemetry_port', (50, 4000000)),
}


def check_values(values: dict) -> None:
    """Validate the node's parameter values; raise ``ValueError`` naming the bad one."""
    if values['forward'] not in FORWARD_MODES:
        raise ValueError(f"forward: expected one of {list(FORWARD_MODES)}, "
                         f"got {values['forward']!r}")
    if not str(values['port']):
        raise ValueError('port: empty')


class BridgeNode(Node):
    """ROS shell around :class:`trt_bridge.link.Link`: poll, translate, publish, forward.

    ``open_port`` (tests) replaces the pyserial factory; the constructor does no I/O.
    """

    def __init__(self, name: str = 'bridge', open_port: Callable | None = None,
                 **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        defaults = load_defaults(CONFIG_DIR / 'bridge.yaml', 'bridge')
        self.values = declare_all(self, PARAM_SPECS, defaults, read_only=True)
        v = self.values
        check_values(v)
        self.scaling = cv.scaling_from_params(load_params(v['vehicle_config'] or None),
                                              v['servo_sign'])
        self.param_timeout = float(v['param_timeout_s'])
        link_config = LinkConfig(
            heartbeat_period_s=float(v['heartbeat_period_s']),
            heartbeat_timeout_s=float(v['heartbeat_timeout_s']),
            param_timeout_s=self.param_timeout / PARAM_RETRIES, param_retries=PARAM_RETRIES)
        self.link = Link(open_port or self._open_serial, link_config)
        self.telemetry = None
        if v['telemetry_port']:
            self.telemetry = Link(lambda: self._open_serial('telemetry_port', 'telemetry_baud'),
                                  link_config)
        self._observers = []
        self._stats_sent = False
        self.fc_sys_status = None
        self.last_command_ack = None
        self._lock = threading.RLock()
        self._mirror_thread = None      # thread id while the node updates fc.* itself
        self._listed_session = None     # link.reconnects value the param list was asked for
        self.fc_heartbeat = None
        self.timing = {}
        self.last_statustext = None
        self.rc_frames = 0
        self.hil = bool(v['hil'])
        self.hil_sent = 0
        self.hil_answers = 0
        self.hil_unmatched = 0
        self.hil_resends = 0
        self._hil_stamps = collections.OrderedDict()
        self._hil_last = None           # (time_usec, ActuatorCommand) of the last answer
        self._mag = self._baro = None
        self._mag_new = self._baro_new = False
        self.forwarded = 0
        timeout_ns = float(v['forward_timeout_s']) * 1e9
        self.forward_stream = InputStream(f"/trt/{v['forward']}", FORWARD_PERIOD_NS, timeout_ns)

        self._pub_att = self.create_publisher(Attitude, '/trt/fc/attitude', GRAPH_QOS)
        self._pub_out = self.create_publisher(ActuatorCommand, '/trt/fc/actuator_output',
                                              GRAPH_QOS)
        self._pub_raw = self.create_publisher(UInt16MultiArray, '/trt/fc/actuator_output_raw',
                                              GRAPH_QOS)
        self._pub_rc = self.create_publisher(RcInput, '/trt/fc/rc', GRAPH_QOS)
        self._pub_timing = self.create_publisher(String, '/trt/fc/timing', GRAPH_QOS)
        self._pub_status = self.create_publisher(String, '/trt/fc/status', GRAPH_QOS)
        self._pub_stats = self.create_publisher(LinkStats, '/trt/link_stats', GRAPH_QOS)
        if v['forward'] == 'rc':
            self.create_subscription(RcInput, '/trt/rc', self._on_rc, GRAPH_QOS)
        elif v['forward'] == 'setpoint':
            self.create_subscription(Setpoint, '/trt/setpoint', self._on_setpoint, GRAPH_QOS)
        if self.hil:
            self._pub_cmd = self.create_publisher(ActuatorCommand, '/trt/actuator_command',
                                                  GRAPH_QOS)
            self.create_subscription(Imu, '/trt/imu', self._on_imu, GRAPH_QOS)
            self.create_subscription(MagneticField, '/trt/mag', self._on_mag, GRAPH_QOS)
            self.create_subscription(FluidPressure, '/trt/baro', self._on_baro, GRAPH_QOS)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(v['poll_rate_hz']), self._poll, clock=wall)
        self.create_timer(1.0, self._publish_stats, clock=wall)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _open_serial(self, port: str = 'port', baud: str = 'baud') -> serial.SerialBase:
        """The pyserial port of the ``port`` / ``baud`` parameters (non-blocking reads)."""
        import serial

        return serial.serial_for_url(self.values[port], baudrate=int(self.values[baud]),
                                     timeout=0)

    def add_observer(self, observer: BridgeObserver) -> None:
        """Call ``observer``'s :class:`BridgeObserver` methods from now on."""
        self._observers.append(observer)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    # ------------------------------------------------------------------ link polling
    def _poll(self) -> None:
        """Timer: one round of link work, then translate every frame received."""
        with self._lock:
            frames = self.link.poll()
            if self.link.connected() and self._listed_session != self.link.reconnects:
                self._listed_session = self.link.reconnects
                self.link.begin_param_list()
            own = (self.link.config.sysid, self.link.config.compid)
            links = [('fc', frames)]
            if self.telemetry is not None:
                links.append(('telemetry', self.telemetry.poll()))
            for name, got in links:
                for fr in got:
                    if (fr.sysid, fr.compid) == own:
                        continue
                    for obs in self._observers:
                        obs.on_frame(name, fr)
                    self._dispatch(fr.msg, name)
        if not self._stats_sent and self._now_ns() > 0:
            self._publish_stats()  # the first one at the start of the clock

    def _dispatch(self, msg: codec.Message | codec.Unknown, link: str = 'fc') -> None:
        """Publish (or mirror) one decoded FC message that came on ``link``."""
        if isinstance(msg, codec.Attitude):
            calibrated = (self.fc_heartbeat is None
                          or self.fc_heartbeat.system_status != cv.MAV_STATE_CALIBRATING)
            health = cv.sys_status_dict(self.fc_sys_status)
            valid = not health or 'ahrs' in health['sensors_healthy']
            dropped = sum(health.get('rejected_samples', {}).values())
            self._pub_att.publish(cv.attitude_msg(msg, self._now_ns(), calibrated, valid,
                                                  dropped))
        elif isinstance(msg, codec.ServoOutputRaw):
            self._pub_out.publish(cv.actuator_output_msg(msg, self.scaling, self._now_ns(),
                                                         self._fc_armed()))
            self._pub_raw.publish(cv.servo_raw_msg(msg))
        elif isinstance(msg, codec.RcChannels):
            self.rc_frames += 1
            self._pub_rc.publish(cv.rc_input_msg(msg, self._now_ns(), self.rc_frames))
        elif isinstance(msg, codec.NamedValueInt):
            self.timing[msg.name] = int(msg.value)
            self._pub_timing.publish(String(data=json.dumps(cv.timing_dict(msg))))
        elif isinstance(msg, codec.Heartbeat):
            self.fc_heartbeat = msg
            self._publish_status(msg, link)
        elif isinstance(msg, codec.ParamValue):
            self._mirror(msg)
        elif isinstance(msg, codec.HilActuatorControls):
            if self.hil:
                self._on_hil_answer(msg)
        elif isinstance(msg, codec.SysStatus):
            self.fc_sys_status = msg
        elif isinstance(msg, codec.CommandAck):
            self.last_command_ack = {'command': msg.command, 'result': msg.result}
        else:
            text = cv.statustext(msg)
            if text is not None:
                self._on_statustext(*text)

    def _fc_armed(self) -> bool:
        hb = self.fc_heartbeat
        return hb is not None and bool(hb.base_mode & cv.MODE_FLAG_SAFETY_ARMED)

    def _publish_status(self, hb: codec.Message, link: str) -> None:
        status = cv.status_dict(hb, self.fc_sys_status)
        status.update(link=link, connected=self.link.connected(), timing=dict(self.timing),
                      statustext=self.last_statustext, command_ack=self.last_command_ack,
                      fc_params=len(self.link.params),
                      hil_sent=self.hil_sent, hil_answers=self.hil_answers,
                      hil_unmatched=self.hil_unmatched, hil_resends=self.hil_resends,
                      forward_rejected=self.forward_stream.counts.rejected)
        self._pub_status.publish(String(data=json.dumps(status)))

    def _on_statustext(self, severity: str, text: str) -> None:
        self.last_statustext = {'severity': severity, 'text': text}
        log = self.get_logger()
        if severity in ('EMERGENCY', 'ALERT', 'CRITICAL', 'ERROR'):
            log.error(f'FC: {text}')
        elif severity == 'WARNING':
            log.warning(f'FC: {text}')
        else:
            log.info(f'FC: {text}')

    def _publish_stats(self, first: bool = False) -> None:
        """Timer (1 Hz wall): ``/trt/link_stats``; ``first``: the running graph's first one.

        One the timer sends before the clock runs (a pre-flight longer than the timer's
        second) is not the first of the run: the first HIL sample (or the first poll on a
        running clock) still sends that one.
        """
        now = self._now_ns()
        self._stats_sent = self._stats_sent or first or now > 0
        with self._lock:
            st = self.link.stats()
        self._pub_stats.publish(cv.link_stats_msg(st, now))

    # ------------------------------------------------------------------ parameter mirror
    def _mirror(self, pv: codec.Message) -> None:
        """Declare or update ``fc.<NAME>`` from a PARAM_VALUE (never sends a PARAM_SET)."""
        name = FC_PREFIX + pv.param_id
        value = float(pv.param_value)
        self._mirror_thread = threading.get_ident()
        try:
            if not self.has_parameter(name):
                desc = ParameterDescriptor(
                    name=name, dynamic_typing=True,
                    description=(f'flight-controller parameter {pv.param_id} (MAVLink REAL32, '
                                 f'index {pv.param_index} of {pv.param_count}); setting it '
                                 'sends PARAM_SET and succeeds only when the FC echoes it'))
                self.declare_parameter(name, value, desc, ignore_override=True)
            else:
                cur = self.get_parameter(name).value
                if not (isinstance(cur, float) and _same_f32(cur, value)):
                    self.set_parameters([Parameter(name, Parameter.Type.DOUBLE, value)])
        except Exception as exc:  # a name ROS cannot hold: report, keep running
            self.get_logger().warning(f'cannot mirror FC parameter {pv.param_id!r}: {exc}',
                                      throttle_duration_sec=5.0)
        finally:
            self._mirror_thread = None

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Send each ``fc.*`` change to the FC and accept it only once echoed."""
        if self._mirror_thread == threading.get_ident():
            return SetParametersResult(successful=True)
        for p in params:
            if not p.name.startswith(FC_PREFIX):
                return SetParametersResult(successful=False,
                                           reason=f'{p.name}: read-only while running')
        for p in params:
            reason = self._set_fc_param(p)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _set_fc_param(self, p: Parameter) -> str | None:
        """PARAM_SET one ``fc.*`` parameter and wait for the echo; None or the failure reason."""
        pv = p.get_parameter_value()
        if pv.type == ParameterType.PARAMETER_DOUBLE:
            value = pv.double_value
        elif pv.type == ParameterType.PARAMETER_INTEGER:
            value = float(pv.integer_value)
        else:
            return f'{p.name}: FC parameters are numbers (REAL32), got {p.type_.name}'
        if math.isfinite(value) and abs(value) > cv.FLT_MAX:
            return f'{p.name}: {value!r} does not fit a float32'
        fc_name = p.name[len(FC_PREFIX):]
        with self._lock:
            if not self.link.port_open:
                return f'{p.name}: FC port not open'
            ok, echoed = self.link.set_param(fc_name, value, timeout=self.param_timeout)
        if ok:
            return None
        if echoed is None:
            return f'{p.name}: no answer from the FC within {self.param_timeout} s'
        return f'{p.name}: the FC refused {value!r} and kept {echoed!r}'

    # ------------------------------------------------------------------ forwarding
    def _fresh(self, stamp: Time, valid: bool = True) -> bool:
        """The freshness rule for a forwarded input stamped ``stamp`` (module docstring)."""
        t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        now_ns = self.get_clock().now().nanoseconds
        s = self.forward_stream
        verdict = s.check(t_ns, now_ns, valid and now_ns - t_ns <= s.timeout_ns)
        if verdict is USE:
            return True
        if verdict is not REPEAT:
            reason = why(verdict, f'older than forward_timeout_s ({s.timeout_ns * 1e-9:g} s) '
                                  'or not valid')
            self.get_logger().warning(
                f'{s.name} at t = {t_ns * 1e-9:.6f} s not forwarded ({reason}; clock '
                f'{now_ns * 1e-9:.6f} s); {s.counts.rejected} not forwarded so far',
                throttle_duration_sec=1.0)
        return False

    def _on_rc(self, msg: RcInput) -> None:
        out = cv.rc_override_from_input(msg, self.link.config.target_system,
                                        self.link.config.target_component)
        if self._fresh(msg.header.stamp, out is not None):
            self.send(out)

    def _on_setpoint(self, msg: Setpoint) -> None:
        if not self._fresh(msg.header.stamp):
            return
        with self._lock:
            gains = {n: self.link.params[n] for n in cv.FC_GAIN_NAMES if n in self.link.params}
        out = cv.rc_override_from_setpoint(msg, gains, self.scaling.tilt_limit,
                                           self.link.config.target_system,
                                           self.link.config.target_component)
        if out is None:
            self.get_logger().warning(
                'setpoint not forwarded: FC receiver gains RC_GAIN_* not known yet (or a '
                'non-finite setpoint)', throttle_duration_sec=2.0)
            return
        self.send(out)

    def send(self, msg: codec.Message | codec.Unknown) -> bool:
        """Send one message to the FC on ``port``; True if it was written."""
        with self._lock:
            ok = self.link.send(msg)
        if ok:
            self.forwarded += 1
        return ok

    # ------------------------------------------------------------------ HIL
    def _on_mag(self, msg: MagneticField) -> None:
        self._mag, self._mag_new = msg, True

    def _on_baro(self, msg: FluidPressure) -> None:
        self._baro, self._baro_new = msg, True

    def _on_imu(self, msg: Imu) -> None:
        """One HIL_SENSOR per IMU sample; a repeated sample gets the cached answer again."""
        if not self._stats_sent:
            self._publish_stats(first=True)  # with the first sample (HIL: at sim time 0)
        for obs in self._observers:
            if not obs.hil_sample(msg):
                return  # withheld (an observer's fault injection)
        usec = cv.stamp_usec(msg.header.stamp)
        if usec in self._hil_stamps:
            if self._hil_last is not None and self._hil_last[0] == usec:
                self._pub_cmd.publish(self._hil_last[1])  # lockstep resend: same answer
                return
            self.hil_resends += 1  # not answered yet: the frame may have been lost
        self._hil_stamps[usec] = msg.header.stamp
        self._hil_stamps.move_to_end(usec)
        while len(self._hil_stamps) > HIL_STAMPS_KEPT:
            self._hil_stamps.popitem(last=False)
        hs = cv.hil_sensor(msg, self._mag, self._baro, self._mag_new, self._baro_new)
        self._mag_new = self._baro_new = False
        if self.send(hs):
            self.hil_sent += 1
            for obs in self._observers:
                obs.on_hil_sent(usec)

    def _on_hil_answer(self, hac: codec.Message) -> None:
        for obs in self._observers:
            obs.on_hil_answer(hac)
        stamp = self._hil_stamps.get(hac.time_usec)
        if stamp is None:
            self.hil_unmatched += 1
            return
        self.hil_answers += 1
        cmd = cv.actuator_command_from_hil(hac, stamp)
        self._hil_last = (hac.time_usec, cmd)
        self._pub_cmd.publish(cmd)

    def destroy_node(self) -> None:
        """Close the ports, then destroy the node."""
        with self._lock:
            self.link.close()
            if self.telemetry is not None:
                self.telemetry.close()
        return super().destroy_node()


def _same_f32(a: float, b: float) -> bool:
    """True if ``a`` and ``b`` are the same float32 value (how PARAM values travel)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if abs(a) > cv.FLT_MAX or abs(b) > cv.FLT_MAX:
        return a == b
    return codec.float32(a) == codec.float32(b)


def main(args: list[str] | None = None) -> int:
    """Run the bridge node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(BridgeNode, 'bridge', args)


if __name__ == '__main__':
    sys.exit(main())
