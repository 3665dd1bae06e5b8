"""``trt hil``: fly a scenario with the real firmware ELF in simavr as the flight stack.

The graph is ``trt fly``'s (plant, scripted pilot, recorder; ``trt_bringup.fly.fly``) with the
Python estimator/controller/mapper replaced by the firmware:

    plant --/trt/imu,mag,baro--> bridge --HIL_SENSOR--> pty --UART1 1 Mbaud--> firmware (simavr)
    plant <--/trt/actuator_command-- bridge <--HIL_ACTUATOR_CONTROLS--------------'
    pilot --/trt/setpoint--> hil_transmitter --/trt/rc--> bridge --RC_CHANNELS_OVERRIDE--> UART1

* The harness (``firmware/build/sim/trt_hil``, ``firmware/sim/trt_hil.c``) runs the ATmega2560
  at 16 MHz, paced by the plant (the MCU may run at most 2.5 control periods past the time of
  the last HIL_SENSOR, or finish answering it; real time after 0.25 s of wall time without
  one), and exposes UART1 as a pty (a stable symlink in a temporary directory
  points to it) and UART0 telemetry as a second pty, the bridge's ``telemetry_port``: the
  firmware's own view of the flight (ATTITUDE, SERVO_OUTPUT_RAW, RC_CHANNELS, the loop timing,
  HEARTBEAT, SYS_STATUS) goes to ``/trt/fc/*`` and into the bag; :class:`TelemetryTap`, an
  observer of the bridge, keeps the facts of the summary (loop cycle counts, STATUSTEXT,
  state changes).
* Lockstep: the plant advances a period only when the firmware's answer for it arrives, so the
  run does not depend on simavr's speed (only the wall time does).
* Pre-flight (before the plant starts): the bridge connects, downloads the FC's parameters and
  sets ``RC_GAIN_THR`` to :data:`HIL_THRUST_GAIN` (1.25) so that hover (thrust scale 1) is an exact
  1 us pulse (1800 us; with the default 1.2 it is 1833.3 us and 1 us steps give a 0.04 % thrust
  error, metres of altitude drift over a 40 s scenario).
* Start-up: the plant holds the vehicle for :data:`HIL_HOLD_S` (1.5 s) while the firmware
  calibrates (150 samples, 0.5 s), the transmitter keeps the throttle closed and arms the FC by
  MAV_CMD_COMPONENT_ARM_DISARM at 0.6 s, and opens the throttle at 1.2 s
  (:mod:`trt_bridge.hil_node`). The firmware has no arm-by-RC-channel rule; ch7/ch8 are ignored.
* Sensors: the plant's sensor models (noise, bias, quantisation) unless ``ideal_sensors``; the
  firmware always runs its own estimator on HIL_SENSOR (it has no ground-truth input).

Summary: ``trt fly``'s plus ``hil``: harness facts, the firmware's loop cycles (telemetry), its
state changes, HIL round trip (HIL_SENSOR written -> HIL_ACTUATOR_CONTROLS decoded, wall) and
link bytes per period against the 1 Mbaud link's 333 B per 300 Hz period.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import tempfile
import time
from typing import TYPE_CHECKING

from trt_bridge.observer import BridgeObserver

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from rclpy.context import Context
    from sensor_msgs.msg import Imu

    from trt_bridge import codec
    from trt_bridge.bridge_node import BridgeNode
    from trt_bridge.framing import Frame

HIL_BAUD = 1_000_000
HIL_HOLD_S = 1.5          # [s] plant hold: calibration (0.5 s) + arming + throttle-up
HIL_ARM_AT_S = 0.6        # [s] first ARM_DISARM command (calibration done)
HIL_THROTTLE_UP_S = 1.2   # [s] scenario setpoints from here on
HIL_THRUST_GAIN = 1.25    # [-] RC_GAIN_THR: hover thrust scale 1 = 1800 us exactly
HIL_RESEND_S = 2.0        # [s] plant lockstep resend (well above the worst round trip)
LOOP_HZ = 300.0
LINK_BYTES_PER_PERIOD = HIL_BAUD / 10.0 / LOOP_HZ   # 333 B each way (8N1: 10 bits a byte)
STATE_NAMES = {0: 'disarmed', 1: 'armed', 2: 'failsafe'}  # HIL_ACTUATOR_CONTROLS controls[6]


def firmware_dir() -> pathlib.Path:
    """The repository's ``firmware/`` (``TRT_ROOT``, else the source tree, else the cwd)."""
    from trt_bridge.firmware_cli import _firmware_dir

    return _firmware_dir()


def build(fw_dir: pathlib.Path | None = None,
          targets: Sequence[str] = ('all', 'hil')) -> tuple[pathlib.Path, pathlib.Path]:
    """``make -C firmware all hil``; returns (elf, harness) paths. RuntimeError with make's log."""
    fw_dir = pathlib.Path(fw_dir or firmware_dir())
    res = subprocess.run(['make', '-C', str(fw_dir), *targets], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f'firmware build failed:\n{res.stdout[-2000:]}{res.stderr[-2000:]}')
    return fw_dir / 'build' / 'trt_fc.elf', fw_dir / 'build' / 'sim' / 'trt_hil'


def arm_command(arm: bool = True, target_system: int = 1,
                target_component: int = 1) -> codec.Message:
    """COMMAND_LONG(MAV_CMD_COMPONENT_ARM_DISARM) to arm (or disarm) the FC."""
    from trt_bridge import codec

    return codec.CommandLong(target_system, target_component,
                             codec.mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                             param1=1.0 if arm else 0.0)


class Harness:
    """The ``trt_hil`` process: start, wait for its ptys, unplug/replug UART1, stop cleanly.

    ``link``: the stable symlink to the UART1 pty (what the bridge opens); ``pty`` the pty itself.
    """

    def __init__(self, elf: str | os.PathLike, exe: str | os.PathLike, telemetry: bool = True,
                 unplug_ms: float = 300.0, timeout_s: float = 10.0) -> None:
        self.tmp = tempfile.TemporaryDirectory(prefix='trt-hil-')
        d = pathlib.Path(self.tmp.name)
        self.link = d / 'hil-uart1'
        self.tel_link = d / 'hil-uart0' if telemetry else None
        self.info = d / 'ptys'
        self.log_path = d / 'harness.log'
        cmd = [str(exe), '--link', str(self.link), '--info', str(self.info),
               '--unplug-ms', str(float(unplug_ms))]
        if telemetry:
            cmd += ['--tel-link', str(self.tel_link)]
        self._log = open(self.log_path, 'w+')  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen([*cmd, str(elf)], stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)
        self.unplugs = 0
        self.returncode = None
        deadline = time.monotonic() + timeout_s
        while not self.info.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f'trt_hil exited with {self.proc.returncode}: {self.log()}')
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f'trt_hil did not create its pty in {timeout_s} s')
            time.sleep(0.01)
        self.ptys = self.read_info()
        self.pty = self.ptys.get('hil')

    def read_info(self) -> dict[str, str]:
        """The harness's info file as a dict (``hil``, ``telemetry``, ``pid``)."""
        text = self.info.read_text() if self.info.exists() else ''
        return dict(line.split('=', 1) for line in text.splitlines() if '=' in line)

    def unplug(self) -> None:
        """Pull the UART1 cable: the pty closes; a new one appears after ``unplug_ms``."""
        if self.proc.poll() is None:
            self.unplugs += 1
            self.proc.send_signal(signal.SIGUSR1)

    def log(self) -> str:
        """The harness's output so far."""
        self._log.flush()
        return self.log_path.read_text()

    def stop(self, timeout_s: float = 5.0) -> str:
        """SIGTERM, wait, SIGKILL if needed; returns the harness's exit line (idempotent)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.returncode = self.proc.returncode
        text = ''
        if not self._log.closed:
            text = self.log()
            self._log.close()
            self._last_log = text
            self.tmp.cleanup()
        return getattr(self, '_last_log', text)

    def __enter__(self) -> Harness:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def over_budget(series: Sequence[tuple], budget: int) -> list[list[int]]:
    """LOOP_CYC reports above ``budget`` as ``[time_boot_ms, cycles]``.

    Each report is the maximum of a 0.5 s window: a summary says when the firmware overran.
    """
    return [[t, v] for t, name, v in series if name == 'LOOP_CYC' and v > budget]


def overruns_at(series: Sequence[tuple]) -> list[list[int]]:
    """``[time_boot_ms, total]`` at each OVERRUN report that counts more late loops than before.

    OVERRUN counts loops that ended after their period (the work plus a late start), so it can
    grow while no LOOP_CYC report is over the budget.
    """
    out, last = [], 0
    for t, name, v in series:
        if name == 'OVERRUN' and v > last:
            out.append([t, v])
            last = v
    return out


class TelemetryTap(BridgeObserver):
    """The firmware's UART0 telemetry as the bridge reads it: cycle counts, STATUSTEXT, state."""

    def __init__(self) -> None:
        self.cycles = {}            # name -> max value seen
        self.cycles_last = {}
        self.series = []            # (time_boot_ms, name, value): every report, in order
        self.statustexts = []
        self.states = []            # (time_boot_ms, state name) on change, from HEARTBEAT
        self.frames = 0
        self._t_ms = 0

    def on_frame(self, link: str, frame: Frame) -> None:
        """Keep what the summary reports from a telemetry frame."""
        from trt_bridge import codec
        from trt_bridge import conversions as cv

        if link != 'telemetry':
            return
        self.frames += 1
        m = frame.msg
        if isinstance(m, codec.NamedValueInt):
            self._t_ms = m.time_boot_ms
            self.cycles_last[m.name] = int(m.value)
            self.cycles[m.name] = max(self.cycles.get(m.name, 0), int(m.value))
            self.series.append((self._t_ms, m.name, int(m.value)))
        elif isinstance(m, codec.Heartbeat):
            st = cv.fc_state(m)
            if not self.states or self.states[-1][1] != st:
                self.states.append((self._t_ms, st))
        else:
            st = cv.statustext(m)
            if st is not None:
                self.statustexts.append(st[1])


class HilMonitor(BridgeObserver):
    """Watches the bridge: round trips, firmware states per answer, faults (no rclpy)."""

    def __init__(self, bridge: BridgeNode) -> None:
        self.bridge = bridge
        self.sent = {}              # time_usec -> perf_counter at first write
        self.rtt = []               # [s]
        self.states = []            # (t_s, state) on change, from HIL_ACTUATOR_CONTROLS
        self.answers = 0
        self.block_until = 0.0
        self.blocked = 0
        self.bytes_at_first = None  # (rx, tx, answers) at the first armed answer
        bridge.add_observer(self)

    def hil_sample(self, msg: Imu) -> bool:
        """Withhold the samples of a "no HIL frames" fault (the bridge "stops")."""
        if time.monotonic() < self.block_until:
            self.blocked += 1
            return False
        return True

    def on_hil_sent(self, time_usec: int) -> None:
        """Start a round trip at the first write of a sample."""
        self.sent.setdefault(time_usec, time.perf_counter())

    def on_hil_answer(self, hac: codec.Message) -> None:
        """End its round trip; note the firmware's state (``controls[6]``) on change."""
        t0 = self.sent.pop(hac.time_usec, None)
        if t0 is not None:
            self.rtt.append(time.perf_counter() - t0)
        self.answers += 1
        st = int(round(hac.controls[6])) if len(hac.controls) > 6 else -1
        if not self.states or self.states[-1][1] != st:
            self.states.append((hac.time_usec * 1e-6, st))
        if self.bytes_at_first is None and st == 1:
            link = self.bridge.link
            self.bytes_at_first = (link.rx_bytes, link.tx_bytes, self.answers)

    def stop_hil_for(self, wall_s: float) -> None:
        """Drop every IMU sample for ``wall_s`` [s] of wall time (no HIL frames reach the FC)."""
        self.block_until = time.monotonic() + float(wall_s)

    def facts(self) -> dict:
        """Round-trip percentiles [ms], bytes per period, state changes (JSON-able)."""
        import numpy as np

        link = self.bridge.link
        out = {'answers': self.answers, 'blocked_imu_samples': self.blocked,
               'fc_states': [[round(t, 4), STATE_NAMES.get(s, str(s))] for t, s in self.states],
               'hil_sent': self.bridge.hil_sent, 'hil_unmatched': self.bridge.hil_unmatched,
               'hil_resends': self.bridge.hil_resends}
        if self.rtt:
            r = np.asarray(self.rtt) * 1e3
            out['round_trip_ms'] = {'p50': float(np.percentile(r, 50)),
                                    'p99': float(np.percentile(r, 99)),
                                    'max': float(r.max()), 'n': int(r.size)}
        if self.bytes_at_first is not None:
            rx0, tx0, n0 = self.bytes_at_first
            n = self.answers - n0
            if n > 0:
                out['bytes_per_period'] = {
                    'fc_to_host': (link.rx_bytes - rx0) / n,
                    'host_to_fc': (link.tx_bytes - tx0) / n,
                    'capacity_each_way': LINK_BYTES_PER_PERIOD, 'periods': n}
        st = link.stats()
        out['link'] = {k: getattr(st, k) for k in (
            'frames_ok', 'crc_errors', 'sequence_gaps', 'unknown_messages', 'garbage_bytes',
            'truncated', 'rx_bytes', 'tx_bytes', 'tx_frames', 'reconnects', 'port_errors',
            'open_failures')}
        return out


def hil_params_hook(params: dict, ideal_sensors: bool = False) -> None:
    """The per-node parameter changes a HIL run needs (also applied to its ``trt fly`` twin)."""
    params['plant']['hold_s'] = max(float(params['plant'].get('hold_s', 0.0)), HIL_HOLD_S)
    params['plant']['lockstep_resend_s'] = HIL_RESEND_S
    params['pilot']['output'] = 'setpoint'


def make_stack(harness: Harness, state: dict, faults: Sequence | None = None,
               connect_timeout_s: float = 30.0, tap: TelemetryTap | None = None) -> Callable:
    """The ``stack(ctx, params)`` for ``fly``: bridge (HIL) + transmitter, after pre-flight.

    ``state`` (dict) receives ``bridge``, ``monitor``, ``transmitter``. ``faults``: optional dict
    with ``unplug_at_s`` (pull the UART1 pty at that sim time), ``hil_gap`` ``(t_s, wall_s)``
    (no HIL frames for wall_s), ``rc_drop`` ``(t0, t1)`` (no RC frames in that sim window).
    ``tap``: a :class:`TelemetryTap`; the bridge then also reads the harness's UART0 pty
    (``telemetry_port``) and the tap watches it.
    """
    faults = dict(faults or {})

    def stack(ctx: Context, params: dict) -> list:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from trt_bridge import conversions as cv
        from trt_bridge.bridge_node import BridgeNode
        from trt_bridge.hil_node import HilTransmitterNode

        overrides = [
            Parameter('port', value=str(harness.link)), Parameter('baud', value=HIL_BAUD),
            Parameter('hil', value=True), Parameter('forward', value='rc'),
            Parameter('use_sim_time', value=True)]
        if tap is not None:
            overrides.append(Parameter('telemetry_port', value=str(harness.tel_link)))
        bridge = BridgeNode(context=ctx, parameter_overrides=overrides)
        if tap is not None:
            bridge.add_observer(tap)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(bridge)
        deadline = time.monotonic() + connect_timeout_s
        try:
            while not (bridge.link.connected() and bridge.link.param_list_complete):
                if time.monotonic() > deadline:
                    raise RuntimeError(
                        f'HIL pre-flight: no FC heartbeat and parameter list on {harness.pty} '
                        f'in {connect_timeout_s} s (harness: {harness.log()[-500:]})')
                if harness.proc.poll() is not None:
                    raise RuntimeError(f'trt_hil exited: {harness.log()[-500:]}')
                ex.spin_once(timeout_sec=0.01)
            res = bridge.set_parameters([Parameter('fc.RC_GAIN_THR', value=HIL_THRUST_GAIN)])
            if not res[0].successful:
                raise RuntimeError(f'HIL pre-flight: RC_GAIN_THR not set: {res[0].reason}')
        finally:
            ex.remove_node(bridge)
            ex.shutdown()
        gains = {n: bridge.link.params[n] for n in cv.FC_GAIN_NAMES}
        monitor = HilMonitor(bridge)
        events = []
        if faults.get('unplug_at_s') is not None:
            events.append((float(faults['unplug_at_s']), harness.unplug))
        if faults.get('hil_gap') is not None:
            t_gap, wall = faults['hil_gap']
            events.append((float(t_gap), lambda: monitor.stop_hil_for(wall)))
        tx = HilTransmitterNode(
            gains, bridge.scaling.tilt_limit,
            arm=lambda: bridge.send(arm_command(True)),
            arm_at_s=HIL_ARM_AT_S, throttle_up_s=HIL_THROTTLE_UP_S, events=events,
            rc_drop=faults.get('rc_drop'), context=ctx)
        state.update(bridge=bridge, monitor=monitor, transmitter=tx, gains=gains)
        return [bridge, tx]

    return stack


def hil(scenario: str, out_dir: pathlib.Path | None = None, seed: int = 0,
        ideal_sensors: bool = False, duration: float | None = None, progress: bool = False,
        effects: str | None = None, faults: Sequence | None = None, build_firmware: bool = True,
        elf: str | os.PathLike | None = None, telemetry: bool = True) -> dict:
    """Fly ``scenario`` with the firmware in simavr; returns ``trt fly``'s summary + ``hil``.

    ``build_firmware``: run ``make -C firmware all hil`` first; ``elf``: the ELF to load (default
    firmware/build/trt_fc.elf). ``faults``: see :func:`make_stack`. The harness is stopped at
    the end, on errors and on Ctrl-C.
    """
    from trt_bringup import fly as fly_mod

    fw = pathlib.Path(firmware_dir())
    if build_firmware:
        default_elf, exe = build(fw)
    else:
        default_elf, exe = fw / 'build' / 'trt_fc.elf', fw / 'build' / 'sim' / 'trt_hil'
    elf = pathlib.Path(elf or default_elf)
    for p in (elf, exe):
        if not p.exists():
            raise ValueError(f'{p}: not found (make -C {fw} all hil)')
    state = {}
    t_start = time.monotonic()
    harness = Harness(elf, exe, telemetry=telemetry)
    tap = TelemetryTap() if telemetry and harness.ptys.get('telemetry') else None
    try:
        summary = fly_mod.fly(
            scenario, out_dir=out_dir, seed=seed, ideal_sensors=ideal_sensors,
            effects=effects, progress=progress, duration=duration,
            stack=make_stack(harness, state, faults, tap=tap),
            params_hook=lambda p: hil_params_hook(p, ideal_sensors))
        facts = state['monitor'].facts() if 'monitor' in state else {}
        tx = state.get('transmitter')
    finally:
        exit_line = harness.stop()
    facts.update({
        'elf': str(elf), 'harness': str(exe), 'pty': harness.pty,
        'harness_exit': [ln for ln in exit_line.splitlines() if ln.startswith('trt_hil:')],
        'harness_unplugs': harness.unplugs,
        'fc_gains': state.get('gains'),
        'armed_at_s': getattr(tx, 'armed_at_s', None),
        'arm_commands': getattr(tx, 'arm_commands', None),
        'rc_frames': getattr(tx, 'frames', None), 'rc_dropped': getattr(tx, 'dropped', None),
        'hold_s': HIL_HOLD_S, 'throttle_up_s': HIL_THROTTLE_UP_S,
        'thrust_gain': HIL_THRUST_GAIN, 'total_wall_s': time.monotonic() - t_start,
        'faults': {k: v for k, v in (faults or {}).items()}})
    if tap is not None:
        facts['firmware_cycles'] = {'max': tap.cycles, 'last': tap.cycles_last,
                                    'budget': int(16e6 / LOOP_HZ),
                                    'over_budget': over_budget(tap.series, int(16e6 / LOOP_HZ)),
                                    'overruns_at': overruns_at(tap.series)}
        facts['telemetry'] = {'frames': tap.frames, 'statustexts': tap.statustexts[-50:],
                              'states': [[t, s] for t, s in tap.states]}
    summary['hil'] = facts
    out = pathlib.Path(summary['out_dir'])
    import json

    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=str))
    return json.loads(json.dumps(summary, default=str))


def pid_alive(pid: int) -> bool:
    """True if process ``pid`` exists (tests: the harness is gone after a run)."""
    try:
        os.kill(int(pid), 0)
    except (OSError, ValueError):
        return False
    return True


#: The estimator the firmware runs (EST=ekf: the EKF with its steady-state gain at hover,
#: ``trt_control.steady_ekf``, whose float64 twin the C code is compared with in
#: tests/firmware/test_steady_ekf.py). The ``trt fly`` twin of a HIL run flies the same one, so
#: the two are compared like with like; ``trt fly`` itself defaults to the full EKF.
FIRMWARE_ESTIMATOR = 'ekf_steady'


def python_twin_hook(params: dict) -> None:
    """``params_hook`` of the ``trt fly`` run a HIL run is compared with: the same plant options.

    The same hold (1.5 s) and resend period, the firmware's estimator
    (:data:`FIRMWARE_ESTIMATOR`); the pilot keeps ``output: rc`` (the Python stack has the
    setpoint mapper).
    """
    params['plant']['hold_s'] = max(float(params['plant'].get('hold_s', 0.0)), HIL_HOLD_S)
    params['plant']['lockstep_resend_s'] = HIL_RESEND_S
    params['estimator']['estimator.filter'] = FIRMWARE_ESTIMATOR


COMPARED = (('peak_roll_deg', 'abs'), ('peak_pitch_deg', 'abs'),
            ('displacement_m', 'horizontal'), ('displacement_m', 'x'), ('displacement_m', 'y'),
            ('final_yaw_change_deg', None))


def compare_with_fly(hil_summary: dict, scenario: str, seed: int = 0, ideal_sensors: bool = False,
                     duration: float | None = None, effects: str | None = None) -> list[tuple]:
    """Fly ``scenario`` under ``trt fly`` as the twin of a HIL run and compare the two.

    The twin gets the options the HIL run was given and :func:`python_twin_hook`; its outputs go
    to ``<hil out_dir>/trt_fly``. The rows (``metric``, ``hil``, ``fly``, ``relative``) are
    added to the HIL summary as ``compare`` and to its ``summary.json``; returns them.
    """
    import json

    from trt_bringup import fly as fly_mod

    out = pathlib.Path(hil_summary['out_dir'])
    twin = fly_mod.fly(scenario, out_dir=out / 'trt_fly', seed=seed,
                       ideal_sensors=ideal_sensors, duration=duration, effects=effects,
                       params_hook=python_twin_hook)
    rows = [{'metric': k, 'hil': a, 'fly': b, 'relative': r}
            for k, a, b, r in compare(hil_summary, twin)]
    hil_summary['compare'] = rows
    (out / 'summary.json').write_text(json.dumps(hil_summary, indent=2, default=str))
    return rows


def compare(hil_summary: dict, fly_summary: dict, keys: Sequence[str] = COMPARED) -> list[tuple]:
    """Rows ``(name, hil, fly, relative difference)`` of the metrics a HIL run is judged by."""
    rows = []
    for key, sub in keys:
        a, b = hil_summary['metrics'].get(key), fly_summary['metrics'].get(key)
        if sub is not None:
            a, b = (a or {}).get(sub), (b or {}).get(sub)
        if a is None or b is None:
            continue
        rel = (a - b) / abs(b) if b else float('inf') if a else 0.0
        rows.append((key + (f'.{sub}' if sub else ''), float(a), float(b), float(rel)))
    return rows
