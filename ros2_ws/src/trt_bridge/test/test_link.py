"""Link: heartbeats, statistics, reconnect with backoff (pty), heartbeat loss, parameters."""
import contextlib
import math
import os
import select

import serial

from trt_bridge import codec, framing
from trt_bridge.link import Link, LinkConfig

FC_HB = codec.Heartbeat(codec.MAV_TYPE_TRICOPTER, codec.MAV_AUTOPILOT_GENERIC, 0, 0, 3, 3)


class Clock:
    """Fake clock [s]; ``sleep`` advances it."""

    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


class FakeFC:
    """A transport that behaves like the firmware: answers PARAM_* and can inject bytes.

    Parameters are range-checked like the firmware's: NaN or out of [lo, hi] is refused and the
    old value echoed.  ``answer=False`` makes it mute.
    """

    def __init__(self, params=None, limits=(-100.0, 100.0), answer=True):
        self.params = dict(params or {'ROLL_KP': 1.5, 'PITCH_KP': 1.25, 'YAW_KP': 0.5})
        self.names = list(self.params)
        self.limits = limits
        self.answer = answer
        self.rx = bytearray()  # bytes the link will read
        self.dec = framing.StreamDecoder()
        self.seq = 0
        self.received = []
        self.closed = False
        self.drop_index = set()  # list replies to drop once (to exercise re-requests)

    @property
    def in_waiting(self):
        return len(self.rx)

    def read(self, n):
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def close(self):
        self.closed = True

    def send(self, msg):
        self.rx += framing.encode(msg, self.seq, codec.FC_SYSID, codec.FC_COMPID)
        self.seq += 1

    def _value(self, name):
        return codec.ParamValue(name, self.params[name], codec.MAV_PARAM_TYPE_REAL32,
                                len(self.names), self.names.index(name))

    def write(self, data):
        for fr in self.dec.feed(data):
            m = fr.msg
            self.received.append(m)
            if not self.answer:
                continue
            if isinstance(m, codec.ParamSet) and m.param_id in self.params:
                v = m.param_value
                if not math.isnan(v) and self.limits[0] <= v <= self.limits[1]:
                    self.params[m.param_id] = codec.float32(v)
                self.send(self._value(m.param_id))
            elif isinstance(m, codec.ParamRequestList):
                for i, name in enumerate(self.names):
                    if i in self.drop_index:
                        self.drop_index.discard(i)
                        continue
                    self.send(self._value(name))
            elif isinstance(m, codec.ParamRequestRead):
                name = self.names[m.param_index] if m.param_index >= 0 else m.param_id
                self.send(self._value(name))
        return len(data)


def make_link(fc=None, **cfg):
    clock = Clock()
    fc = fc or FakeFC()
    link = Link(lambda: fc, LinkConfig(**cfg), clock=clock, sleep=clock.sleep)
    return link, fc, clock


# -- heartbeat and statistics -------------------------------------------------------------


def test_constructor_does_no_io_and_first_poll_opens_and_greets():
    opened = []
    fc = FakeFC()
    clock = Clock()
    link = Link(lambda: opened.append(1) or fc, clock=clock)
    assert opened == [] and not link.port_open
    link.poll()
    assert opened == [1] and link.port_open
    assert isinstance(fc.received[0], codec.Heartbeat)
    assert fc.received[0].type == codec.MAV_TYPE_GCS


def test_gcs_heartbeat_at_1_hz_over_loop_url_and_own_echo_ignored():
    clock = Clock()
    port = serial.serial_for_url('loop://', timeout=0)
    link = Link(lambda: port, clock=clock)
    sent_at = []
    for k in range(0, 501):  # 5 s at 100 Hz
        clock.t = 100.0 + 0.01 * k
        before = link.tx_frames
        link.poll()
        if link.tx_frames > before:
            sent_at.append(round(clock.t - 100.0, 6))
    assert sent_at == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    link.poll()  # read back the last echo
    st = link.stats()
    # loop:// echoes our heartbeats: decoded, but they are ours, so the FC is not "connected"
    assert st.frames_ok == 6 and not st.connected and st.last_heartbeat is None
    assert st.tx_bytes == st.rx_bytes == 6 * len(framing.encode(codec.Heartbeat()))


def test_rates_over_a_one_second_window():
    link, fc, clock = make_link(heartbeat_period_s=1000.0)
    link.poll()
    sizes = []
    for k in range(300):  # 300 frames at 150 Hz over 2 s
        clock.t = 100.0 + k / 150.0
        frame = framing.encode(codec.Attitude(k, 0.5), k, 1, 1)
        sizes.append(len(frame))
        fc.rx += frame
        link.poll()
    st = link.stats(clock.t)
    assert st.frames_per_s == 150.0  # frames 150..299 are in (t - 1 s, t]
    assert st.rx_bytes_per_s == sum(sizes[150:])
    assert st.tx_bytes_per_s == 0.0  # only the greeting heartbeat, more than 1 s ago
    assert link.stats(clock.t + 1.0).frames_per_s == 0.0


def test_fc_heartbeat_loss_drops_connected_after_timeout():
    link, fc, clock = make_link(heartbeat_timeout_s=0.5)
    link.poll()
    assert not link.connected()
    fc.send(FC_HB)
    link.poll()
    assert link.connected() and link.stats().last_heartbeat == clock.t
    assert link.fc_heartbeat == FC_HB
    t_hb = clock.t
    for dt in (0.1, 0.3, 0.49):
        assert link.stats(t_hb + dt).connected
    assert not link.stats(t_hb + 0.5).connected
    clock.t = t_hb + 0.7
    fc.send(FC_HB)
    link.poll()
    assert link.connected()


def test_link_counts_decoder_faults():
    link, fc, _clock = make_link()
    link.poll()
    bad = bytearray(framing.encode(codec.Attitude(), 1, 1, 1))
    bad[-1] ^= 1
    fc.rx += b'\x00\x01\x02' + bytes(bad) + framing.frame(0x123456, b'x', 2, 1, 1)
    fc.rx += framing.encode(FC_HB, 5, 1, 1)
    frames = link.poll()
    assert [type(f.msg) for f in frames] == [codec.Unknown, codec.Heartbeat]
    st = link.stats()
    assert (st.crc_errors, st.unknown_messages, st.sequence_gaps) == (1, 1, 2)
    assert st.garbage_bytes == 3 + len(bad)


# -- reconnect ---------------------------------------------------------------------------


class PtyFactory:
    """Opens the slave side of a pty with pyserial; ``gone`` makes opening fail."""

    def __init__(self):
        self.gone = False
        self.masters = []
        self.slaves = []
        self.calls = 0
        self.new_pty()

    def new_pty(self):
        m, s = os.openpty()
        self.masters.append(m)
        self.slaves.append(s)

    def __call__(self):
        self.calls += 1
        if self.gone:
            raise serial.SerialException('port gone')
        return serial.serial_for_url(os.ttyname(self.slaves[-1]), timeout=0, write_timeout=0)

    def close_all(self):
        for fd in self.masters + self.slaves:
            with contextlib.suppress(OSError):
                os.close(fd)


def read_until_frames(link, clock, n, steps=1000):
    """Poll (advancing the fake clock 1 ms a step) until ``n`` frames arrived.

    The kernel hands pty bytes over asynchronously, so each step also waits up to 5 ms of real
    time for the port to become readable (a wait, not a timing assertion).
    """
    got = []
    for _ in range(steps):
        got += link.poll()
        if len(got) >= n:
            break
        clock.sleep(0.001)
        if link.port_open:
            select.select([link._port.fileno()], [], [], 0.005)
    return got


def test_pty_closed_and_reopened_reconnects_with_backoff():
    fac = PtyFactory()
    clock = Clock()
    link = Link(fac, LinkConfig(heartbeat_period_s=1000.0), clock=clock, sleep=clock.sleep)
    try:
        link.poll()
        assert link.port_open
        os.write(fac.masters[0], framing.encode(FC_HB, 0, 1, 1))
        assert [f.msg for f in read_until_frames(link, clock, 1)] == [FC_HB]
        # the port disappears: master closed, further opens fail
        os.close(fac.masters.pop(0))
        os.close(fac.slaves.pop(0))
        fac.gone = True
        t_lost = clock.t
        link.poll()
        assert not link.port_open and link.stats().port_errors == 1
        for _ in range(1200):  # 12 s on the fake clock
            clock.sleep(0.01)
            link.poll()
        attempts = [round(t - t_lost, 6) for t in link.open_attempts[1:]]
        gaps = [round(b - a, 6) for a, b in zip([0.0, *attempts], attempts)]
        assert gaps[:5] == [0.1, 0.2, 0.4, 0.8, 1.6]
        assert all(abs(g - 2.0) < 0.011 for g in gaps[5:]) and len(gaps) >= 7
        assert link.reconnects == 0 and link.open_failures == len(attempts)
        # the port comes back
        fac.new_pty()
        fac.gone = False
        for _ in range(300):
            clock.sleep(0.01)
            link.poll()
            if link.port_open:
                break
        assert link.port_open and link.reconnects == 1 and link.stats().reconnects == 1
        os.write(fac.masters[-1], framing.encode(FC_HB, 1, 1, 1))
        assert [f.msg for f in read_until_frames(link, clock, 1)] == [FC_HB]
        assert link.connected()
        assert link.stats().sequence_gaps == 0
    finally:
        link.close()
        fac.close_all()


def test_write_failure_also_triggers_reconnect():
    class Dying(FakeFC):
        def write(self, data):
            raise OSError(5, 'Input/output error')

    clock = Clock()
    ports = [Dying(), FakeFC()]
    link = Link(lambda: ports.pop(0), clock=clock)
    link.poll()  # opens Dying, the greeting heartbeat fails
    assert not link.port_open and link.port_errors == 1
    clock.t += 0.1
    link.poll()
    assert link.port_open and link.reconnects == 1


# -- parameters --------------------------------------------------------------------------


def test_set_param_succeeds_when_the_new_value_is_echoed():
    link, fc, _ = make_link()
    assert link.set_param('ROLL_KP', 2.5, timeout=1.0) == (True, 2.5)
    assert fc.params['ROLL_KP'] == 2.5 and link.params['ROLL_KP'] == 2.5
    ok, echoed = link.set_param('PITCH_KP', 0.1, timeout=1.0)  # not float32-exact
    assert ok and echoed == codec.float32(0.1)


def test_set_param_refused_reports_the_kept_value():
    link, fc, _ = make_link()
    assert link.set_param('ROLL_KP', 1e6, timeout=1.0) == (False, 1.5)
    ok, echoed = link.set_param('ROLL_KP', math.nan, timeout=1.0)
    assert not ok and echoed == 1.5 and fc.params['ROLL_KP'] == 1.5
    sets = [m for m in fc.received if isinstance(m, codec.ParamSet)]
    assert len(sets) == 2  # a refusal is an answer: no retry


def test_set_param_without_answer_retries_then_fails():
    link, fc, clock = make_link(FakeFC(answer=False), param_timeout_s=0.5, param_retries=3)
    t0 = clock.t
    assert link.set_param('ROLL_KP', 2.0, timeout=5.0) == (False, None)
    sets = [m for m in fc.received if isinstance(m, codec.ParamSet)]
    assert len(sets) == 3 and all(m.param_id == 'ROLL_KP' for m in sets)
    assert clock.t - t0 < 2.0  # gave up after 3 x 0.5 s, not at the 5 s timeout


def test_frames_received_during_blocking_set_param_are_not_lost():
    link, fc, _ = make_link()
    link.poll()
    fc.send(codec.Attitude(42))
    assert link.set_param('YAW_KP', 0.75)[0]
    frames = link.poll()
    assert codec.Attitude(42) in [f.msg for f in frames]


def test_request_params_collects_all_and_rerequests_missing_by_index():
    fc = FakeFC({f'P{i}': float(i) for i in range(6)})
    fc.drop_index = {2, 4}
    link, fc, _ = make_link(fc)
    params = link.request_params(timeout=3.0)
    assert params == {f'P{i}': float(i) for i in range(6)}
    assert link.param_list_complete
    reads = [m.param_index for m in fc.received if isinstance(m, codec.ParamRequestRead)]
    assert reads == [2, 4]
