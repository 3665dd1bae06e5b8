"""The firmware ELF in simavr (atmega2560, 16 MHz): boot, telemetry, HIL, failsafe, watchdog.

Runs firmware/build/sim/trt_simavr (libsimavr harness) with UART0 (telemetry, 115200) and UART1
(HIL, 1 Mbaud) on pipes; MAVLink 2 through the bridge's codec (trt_fw.Sim). Skipped (with the
reason) only if simavr is not installed.
"""
import contextlib
import math
import os
import time

import numpy as np
import pytest
import trt_fw

from trt_bridge import codec

FW_CFG = os.path.join(trt_fw.BUILD, 'fw_config.txt')
LOW = [1500, 1500, 1000, 1500, 1500, 1500]
HOVER = [1500, 1500, 1833, 1500, 1500, 1500]


@pytest.fixture(scope='module')
def built():
    reason = None
    try:
        trt_fw.build(['all', 'host', 'sim'])
    except Exception as exc:
        reason = f'firmware build failed: {exc}'
    if reason is None:
        reason = trt_fw.simavr_available()
    if reason:
        pytest.skip(reason)
    with open(FW_CFG) as fh:
        return dict(line.strip().split('=') for line in fh if '=' in line)


@pytest.fixture()
def sim(built):
    s = trt_fw.Sim()
    yield s
    s.close()


def test_boots_heartbeat_and_loop_timing(sim):
    hb = sim.wait_type('HEARTBEAT', chan=0)
    assert hb.type == sim.m.MAV_TYPE_TRICOPTER
    assert hb.custom_mode == 0  # STABILIZE (the pilot's mode), not in failsafe
    assert not hb.base_mode & sim.m.MAV_MODE_FLAG_SAFETY_ARMED
    names = {}
    want = {'LOOP_CYC', 'CTRL_CYC', 'EST_CYC', 'OVERRUN', 'LINK_CYC', 'TX_CYC'}
    while len(names) < len(want):
        m = sim.wait_type('NAMED_VALUE_INT', chan=0)
        names[m.name] = m.value
    assert set(names) == want
    assert 0 < names['LOOP_CYC'] < 53333
    # ATTITUDE: 150 Hz by default (simavr's UART0 runs at about half its baud rate and thins
    # a full stream); MAV_CMD_SET_MESSAGE_INTERVAL sets it (50 Hz here, simulated time)
    sim.send(codec.CommandLong(1, 1, sim.m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 20000), 0)
    ack = sim.wait_type('COMMAND_ACK', chan=0, cond=lambda m: m.command == 511)
    assert ack.result == sim.m.MAV_RESULT_ACCEPTED
    start = len(sim.log[0])
    att = []
    while len(att) < 40:
        sim.pump()
        att = sim.received('ATTITUDE', start=start)
    dt = np.diff([m.time_boot_ms for m in att[5:]])
    assert 1000.0 / dt.mean() == pytest.approx(50.0, rel=0.05)


def hil_replay(sim, core, steps, n_cal):
    """Drive the firmware in HIL lock-step and the host core with the same inputs.

    steps: list of (gyro, acc, rc_us or None, arm). Returns (firmware u, host u, states).
    """
    fc = core.new_fc()
    fw, host, states = [], [], []
    for k, (gyro, acc, rc, arm) in enumerate(steps):
        if rc is not None:
            sim.rc_override(rc)
        if arm:
            sim.command(sim.m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm > 0 else 0.0)
        msg = sim.hil_step(1000 + k * 3333, gyro, acc)
        o = core.fc_step(fc, gyro, acc, rc=rc, arm=arm)
        fw.append(list(msg.controls[:6]))
        host.append(list(o.u))
        states.append((int(msg.controls[6]), o.state))
        assert msg.mode & sim.m.MAV_MODE_FLAG_HIL_ENABLED
    return np.array(fw), np.array(host), states


def motion(k):
    t = k / 300.0
    gyro = [0.3 * math.sin(2 * t), 0.2 * math.sin(3 * t + 1), 0.1 * math.cos(t)]
    acc = [0.5 * math.sin(t), -0.4 * math.cos(2 * t), 9.81 + 0.2 * math.sin(5 * t)]
    return gyro, acc


def test_hil_round_trip_matches_host_core(sim, built):
    core = trt_fw.core_for(built)
    cfg = core.cfg()
    n_cal = int(cfg.gyro_cal_samples)
    sim.wait_type('HEARTBEAT', chan=0)
    level = ([0.01, -0.02, 0.005], [0.1, -0.05, 9.81])
    steps = [(*level, LOW if k % 6 == 0 else None, 0) for k in range(n_cal)]
    steps.append((*level, LOW, 1))  # arm
    for k in range(150):
        g, a = motion(k)
        rc = [round(v) for v in (1500 + 100 * math.sin(k / 20), 1500 - 80 * math.cos(k / 25),
                                 1833, 1500 + 50 * math.sin(k / 15), 1500, 1500)]
        rc = rc if k % 6 == 0 else None
        steps.append((g, a, rc, 0))
    fw, host, states = hil_replay(sim, core, steps, n_cal)
    assert states[-1] == (1, 1) and all(s[0] == s[1] for s in states)
    assert np.all(fw[:n_cal + 1, :3] == 0)  # disarmed / throttle closed at arming
    assert np.all(fw[n_cal + 1:, :3].sum(axis=1) > 5.0)  # motors running after arming
    err = np.abs(fw - host)
    print(f'HIL vs host core: max |dF| {err[:, :3].max():.2e} N, '
          f'max |da| {err[:, 3:].max():.2e} rad')
    assert err[:, :3].max() < 5e-3 and err[:, 3:].max() < 5e-4
    if built.get('LQR') == 'fixed':
        # integer law, tilt and output helpers (inline assembly on the AVR, C on the host)
        # and the same IEEE-754 float filter: the AVR and the host agree bit for bit
        assert err.max() == 0.0


def test_rc_loss_failsafe_in_simavr(sim, built):
    core = trt_fw.core_for(built)
    cfg = core.cfg()
    n_cal = int(cfg.gyro_cal_samples)
    timeout = int(cfg.fs_rc_timeout_s * cfg.loop_hz)
    sim.wait_type('HEARTBEAT', chan=0)
    level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    desc = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.95 * 9.81])
    steps = [(*level, LOW, 0) for _ in range(n_cal)] + [(*level, LOW, 1)]
    steps += [(*level, HOVER if k % 6 == 0 else None, 0) for k in range(60)]
    last_rc = len(steps) - 6
    steps += [(*desc, None, 0) for _ in range(timeout + 60)]  # RC silent, falling
    steps += [(*level, None, 0) for _ in range(int(2 * cfg.fs_landed_s * cfg.loop_hz))]  # ground
    fw, host, states = hil_replay(sim, core, steps, n_cal)
    fs = [s[0] for s in states]
    assert all(s[0] == s[1] for s in states)
    first_fs = fs.index(2)
    assert first_fs == last_rc + timeout + 1  # failsafe exactly 0.5 s after the last frame
    assert 0 not in fs[n_cal + 1:first_fs]
    assert fs[-1] == 0  # disarmed on the ground
    fs_rows = fw[first_fs:first_fs + 60]
    assert np.all(fs_rows[:, :3] > 0.5)  # still flying (descending), not cut
    texts = [m.text for m in sim.received('STATUSTEXT')]
    if not any('landed' in t for t in texts):
        texts.append(sim.wait_type('STATUSTEXT', chan=0, cond=lambda m: 'landed' in m.text).text)
    assert any(t.startswith('FAILSAFE: RC lost') for t in texts)
    assert any(t == 'FAILSAFE: landed' for t in texts)
    np.testing.assert_allclose(fw, host, atol=5e-3)


def test_hil_frame_timeout_failsafe_and_resend_cached(sim, built):
    """HIL resend answered from the cache; missing HIL frames -> FAILSAFE.

    (a) a resent HIL_SENSOR (time_usec already answered) gets the cached
    HIL_ACTUATOR_CONTROLS and does not step the controller twice (the host core, stepped once
    per sample, still matches afterwards); (b) no HIL_SENSOR for 0.5 s of loops while armed,
    RC still arriving -> FAILSAFE, reported in HEARTBEAT (custom_mode 9, LAND), SYS_STATUS
    (gyro and accelerometer unhealthy, errors_count2 = failsafe cause 2, sensors lost),
    STATUSTEXT and the next HIL answer.
    """
    core = trt_fw.core_for(built)
    fc, steps, fw = armed_twin(sim, core, core.cfg(), moving=60)
    level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    t_last = 1000 + (len(steps) - 1) * 3333
    # (a) the same sample three times: the same answer, no extra controller steps
    again = [sim.hil_step(t_last, *motion(59)) for _ in range(3)]
    for m in again:
        assert list(m.controls) == pytest.approx(list(fw[-1]) + list(m.controls[6:]), abs=0)
        assert list(m.controls[:6]) == list(again[0].controls[:6])
    np.testing.assert_array_equal(np.array(again[0].controls[:6], dtype=np.float32),
                                  np.array(fw[-1], dtype=np.float32))
    for k in range(60, 90):
        g, a = motion(k)
        rc = HOVER if k % 6 == 0 else None
        if rc is not None:
            sim.rc_override(rc)
        t = 1000 + len(steps) * 3333
        steps.append((g, a, rc, 0))
        msg = sim.hil_step(t, g, a)
        o = core.fc_step(fc, g, a, rc=rc)
        np.testing.assert_allclose(list(msg.controls[:6]), list(o.u), atol=5e-3)
        assert int(msg.controls[6]) == 1
    # (b) HIL frames stop, RC keeps coming (every 20 ms wall): sensor timeout -> FAILSAFE
    hb = None
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        sim.rc_override(HOVER)
        for chan, m in sim.pump(0.02):
            if chan == 0 and isinstance(m, codec.Heartbeat) and m.custom_mode == MODE_LAND:
                hb = m
        if hb is not None:
            break
    assert hb is not None, 'no FAILSAFE heartbeat after the HIL frames stopped'
    assert hb.base_mode & sim.m.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == sim.m.MAV_STATE_CRITICAL
    st = sim.wait_type('SYS_STATUS', chan=0)
    assert st.errors_count2 & FS_SENSORS_LOST
    assert not st.onboard_control_sensors_health & IMU_BITS
    assert st.onboard_control_sensors_present & IMU_BITS == IMU_BITS
    wait_text(sim, 'FAILSAFE: sensor data lost')
    msg = sim.hil_step(1000 + (len(steps) + 1) * 3333, *level)
    assert int(msg.controls[6]) == 2  # the next answer reports the failsafe


MODE_LAND = 9            # HEARTBEAT custom_mode in FAILSAFE (ArduCopter's number for LAND)
FS_SENSORS_LOST = 2      # SYS_STATUS errors_count2 bit (TRT_FS_SENSOR_LOST)
IMU_BITS = 0x3           # MAV_SYS_STATUS_SENSOR_3D_GYRO | _3D_ACCEL
NAN3 = [math.nan] * 3


def wait_text(sim, prefix):
    """The STATUSTEXT starting with ``prefix`` (already received, or the next one)."""
    for m in sim.received('STATUSTEXT'):
        if m.text.startswith(prefix):
            return m
    return sim.wait_type('STATUSTEXT', chan=0, cond=lambda m: m.text.startswith(prefix))


def armed_twin(sim, core, cfg, moving=30):
    """Calibrate and arm the firmware and a host core on the same samples, then move them.

    ``moving`` steps of motion after the arming; returns (host fc, the steps, the firmware's
    outputs).
    """
    n_cal = int(cfg.gyro_cal_samples)
    sim.wait_type('HEARTBEAT', chan=0)
    level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    steps = [(*level, LOW if k % 6 == 0 else None, 0) for k in range(n_cal)]
    steps.append((*level, LOW, 1))
    for k in range(moving):
        steps.append((*motion(k), HOVER if k % 6 == 0 else None, 0))
    fw, _host, states = hil_replay(sim, core, steps, n_cal)
    assert states[-1] == (1, 1)
    fc = core.new_fc()  # the host twin, replayed to the same point
    for gyro, acc, rc, arm in steps:
        core.fc_step(fc, gyro, acc, rc=rc, arm=arm)
    return fc, steps, fw


def test_invalid_hil_samples_are_rejected_and_a_nan_stream_fails_safe(sim, built):
    """Invalid HIL samples are rejected and counted; a NaN stream fails safe.

    NaN, out-of-range, future- and past-stamped HIL_SENSORs are rejected and counted; they
    move neither the filter nor the sensor clock (afterwards the firmware still matches, bit
    for bit, a host core that never saw them); a stream of only NaN samples puts the board in
    FAILSAFE within the 0.5 s timeout (LAND, SYS_STATUS, STATUSTEXT), and it comes back ARMED
    only after 1 s of valid samples and RC.
    """
    core = trt_fw.core_for(built)
    cfg = core.cfg()
    timeout = int(cfg.fs_rc_timeout_s * cfg.loop_hz)
    fc, steps, _ = armed_twin(sim, core, cfg)
    k = len(steps)

    def t_us(i):
        return 1000 + i * 3333

    def valid(n):
        nonlocal k
        for _ in range(n):
            g, a = motion(k)
            rc = HOVER if k % 6 == 0 else None
            if rc is not None:
                sim.rc_override(rc)
            msg = sim.hil_step(t_us(k), g, a)
            o = core.fc_step(fc, g, a, rc=rc)
            k += 1
        return msg, o

    msg, o = valid(5)
    held = list(msg.controls[:6])
    # (a) a few rejected samples, each answered with the outputs in effect; the host twin
    # gets only the state machine tick the firmware runs for a sample it does not use
    bad = [(NAN3, [0.0, 0.0, 9.81]), ([0.0, 0.0, 0.0], [0.0, math.inf, 9.81]),
           ([40.0, 0.0, 0.0], [0.0, 0.0, 9.81]), ([0.0, 0.0, 0.0], [0.0, 0.0, 100.0])]
    for g, a in bad:
        ans = sim.hil_step(t_us(k), g, a)
        assert list(ans.controls[:6]) == held and int(ans.controls[6]) == 1
        core.fc_tick(fc, sensor_lost=0)
        k += 1
    future = sim.hil_step(t_us(k) + 10_000_000, *motion(k))  # 10 s ahead: rejected
    assert list(future.controls[:6]) == held
    core.fc_tick(fc, sensor_lost=0)
    past = sim.hil_step(t_us(k - 8), *motion(k))  # older than the last used one: rejected
    assert list(past.controls[:6]) == held
    core.fc_tick(fc, sensor_lost=0)
    for _ in range(30):  # the filter and the clock did not move: bit for bit again
        msg, o = valid(1)
        assert int(msg.controls[6]) == 1
        if built.get('LQR') == 'fixed':
            assert list(msg.controls[:6]) == list(o.u)
        else:
            np.testing.assert_allclose(list(msg.controls[:6]), list(o.u), atol=5e-3)
    # (b) only NaN samples, RC still coming: FAILSAFE within the timeout (loops >= samples)
    states = []
    for i in range(timeout + 5):
        if i % 6 == 0:
            sim.rc_override(HOVER)
        ans = sim.hil_step(t_us(k), NAN3, NAN3)
        states.append(int(ans.controls[6]))
        k += 1
    assert 2 in states, states
    first = states.index(2)
    assert set(states[:first]) == {1} and set(states[first:]) == {2}
    assert first <= timeout
    wait_text(sim, 'FAILSAFE: sensor data invalid')
    hb = sim.wait_type('HEARTBEAT', chan=0, cond=lambda m: m.custom_mode == MODE_LAND)
    assert hb.base_mode & sim.m.MAV_MODE_FLAG_SAFETY_ARMED
    st = sim.wait_type('SYS_STATUS', chan=0)
    assert st.errors_count2 & FS_SENSORS_LOST and not st.onboard_control_sensors_health & 3
    assert st.errors_count3 == 4 + len(states) and st.errors_count4 == 2  # by value, by time
    # the outputs without sensors: u0 with the failsafe thrust, level tilts (open loop)
    np.testing.assert_allclose(list(ans.controls[3:6]), list(cfg.u0[3:]), atol=1e-3)
    # (c) valid samples and RC again: ARMED after 2 x timeout of them, not before
    states = []
    for _ in range(2 * timeout + 30):
        g, a = motion(k)
        if k % 6 == 0:
            sim.rc_override(HOVER)
        states.append(int(sim.hil_step(t_us(k), g, a).controls[6]))
        k += 1
    assert states[0] == 2 and states[-1] == 1, states
    assert states.index(1) >= 2 * timeout - 1
    wait_text(sim, 'FAILSAFE cleared')


def test_stalled_loop_trips_watchdog_and_reboots_disarmed(built):
    """The test image's stall hook trips the watchdog; the default image has no hook.

    The test image (TEST_HOOKS=1, its own build directory): MAV_CMD_USER_1 stalls the loop, the
    watchdog reboots the MCU, which comes back disarmed and says why. The default image has
    no such hook: the same command is UNSUPPORTED there.
    """
    with trt_fw.Sim() as sim:
        sim.wait_type('HEARTBEAT', chan=0)
        sim.command(sim.m.MAV_CMD_USER_1, 1.0, chan=0)
        ack = sim.wait_type('COMMAND_ACK', chan=0, cond=lambda m: m.command == 31010)
        assert ack.result == sim.m.MAV_RESULT_UNSUPPORTED
    elf = trt_fw.build_hooked()
    core = trt_fw.core_for(built)
    n_cal = int(core.cfg().gyro_cal_samples)
    with trt_fw.Sim(elf) as sim:
        sim.wait_type('HEARTBEAT', chan=0)
        level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
        steps = [(*level, LOW, 0) for _ in range(n_cal)] + [(*level, LOW, 1)]
        _, _, states = hil_replay(sim, core, steps, n_cal)
        assert states[-1][0] == 1
        sim.wait_type('HEARTBEAT', chan=0,
                      cond=lambda m: m.base_mode & sim.m.MAV_MODE_FLAG_SAFETY_ARMED)
        sim.command(sim.m.MAV_CMD_USER_1, 1.0)
        boot = sim.wait_type('STATUSTEXT', chan=0, cond=lambda m: m.text.startswith('TRT boot'))
        assert 'WATCHDOG' in boot.text
        hb = sim.wait_type('HEARTBEAT', chan=0)
        assert not hb.base_mode & sim.m.MAV_MODE_FLAG_SAFETY_ARMED
        st = sim.wait_type('SYS_STATUS', chan=0)
        assert st.errors_count1 & 8  # reset cause: watchdog


def test_param_protocol_range_checked(sim):
    sim.wait_type('HEARTBEAT', chan=0)
    sim.send(codec.ParamRequestRead(1, 1, 'RC_GAIN_ROLL', -1), 0)
    v = sim.wait_type('PARAM_VALUE', chan=0)
    assert v.param_id == 'RC_GAIN_ROLL' and v.param_value == pytest.approx(0.3)
    assert v.param_count == 59
    sim.send(codec.ParamSet(1, 1, 'RC_GAIN_ROLL', float('nan'), 9), 0)
    v = sim.wait_type('PARAM_VALUE', chan=0)
    assert v.param_value == pytest.approx(0.3)  # refused, old value reported
    sim.send(codec.ParamSet(1, 1, 'RC_GAIN_ROLL', 7.0, 9), 0)
    v = sim.wait_type('PARAM_VALUE', chan=0)
    assert v.param_value == pytest.approx(0.3)
    sim.send(codec.ParamSet(1, 1, 'RC_GAIN_ROLL', 0.25, 9), 0)
    v = sim.wait_type('PARAM_VALUE', chan=0)
    assert v.param_value == pytest.approx(0.25)
    # The list, then the gaps re-read by index, as a ground station does (the protocol allows
    # a lost PARAM_VALUE: once, on a host loaded by other work, the list never completed).
    sim.send(codec.ParamRequestList(1, 1), 0)
    seen = {}
    with contextlib.suppress(TimeoutError):
        while len(seen) < 59:
            v = sim.wait_type('PARAM_VALUE', chan=0, timeout=5.0)
            seen[v.param_index] = v.param_id
    listed = len(seen)
    for i in sorted(set(range(59)) - set(seen)):
        sim.send(codec.ParamRequestRead(1, 1, '', i), 0)
        seen[i] = sim.wait_type('PARAM_VALUE', chan=0, cond=lambda v, i=i: v.param_index == i
                                ).param_id
    assert listed >= 30, f'the list delivered only {listed} of 59'
    assert set(seen) == set(range(59)) and len(set(seen.values())) == 59


def test_asm_law_matches_host_c(built):
    """The AVR assembly of the control step (firmware/src/core/avr/*.S) against the host C.

    firmware/bench/lawcheck.c runs trt_lqr_update_q, trt_spq_from_rc_us and trt_outputs_q on
    3000 pseudo-random inputs (full int16 errors and their saturation edges, states beyond the
    limits, negative thrust scales, random integer gains with row shifts 8..30, random pulse
    widths and outputs) and prints a hash of every result every 250 steps. The ELF and the
    host build must print the same lines.
    """
    if built.get('LQR') != 'fixed':
        pytest.skip('float build')
    trt_fw.build(['lawcheck'])
    import subprocess
    host = subprocess.run([os.path.join(trt_fw.BUILD, 'host', 'lawcheck')], capture_output=True,
                          text=True, check=True, timeout=60).stdout.split('\n')
    avr = subprocess.run([trt_fw.HARNESS, '--max-s', '10',
                          os.path.join(trt_fw.BUILD, 'lawcheck.elf')], capture_output=True,
                         text=True, timeout=120).stdout.split('\n')
    avr = [line for line in avr if line and not line.startswith('Loaded')]
    host = [line for line in host if line]
    assert host[-1] == 'end' and len(host) == 13
    assert avr == host


def test_firmware_cycles_command_reports_a_loop_inside_the_budget(built):
    """``trt firmware cycles --json``: the keys it promises, and a loop that fits.

    The armed HIL loop (simulated cycles, exact) fits the 300 Hz budget of 53,333 cycles, and no
    loop ends late.
    """
    import json
    import subprocess

    res = subprocess.run(['trt', 'firmware', 'cycles', '--json'], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    r = json.loads(res.stdout)  # one JSON object and nothing else (simavr's lines: stderr)
    assert r['budget_cycles'] == 53333
    for key in ('loop_cycles', 'control_cycles', 'estimator_cycles'):
        assert 0 < r[key] < r['budget_cycles'], r
    assert r['control_cycles'] + r['estimator_cycles'] < r['loop_cycles'] < 53333, r
    assert r['overruns'] == 0, r
