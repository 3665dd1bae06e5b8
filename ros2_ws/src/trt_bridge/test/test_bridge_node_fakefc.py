"""The fake flight controller used by the bridge node tests: firmware schedule and protocol."""
import math

from trt_bridge import codec, framing
from trt_bridge.fake_fc import FakeFC, trivial_law


def frames(data):
    return [f.msg for f in framing.StreamDecoder().feed(data)]


def send(fc, msg):
    return frames(fc.receive(framing.encode(msg, 0, 255, 190)))


def test_one_second_of_telemetry_follows_the_firmware_schedule():
    fc = FakeFC()
    out = b''
    for k in range(300):  # 300 loops of 1/300 s
        out += fc.tick(k / 300.0)
    kinds = [type(m).__name__ for m in frames(out)]
    assert kinds.count('Heartbeat') == 1 and kinds.count('Attitude') == 150
    assert kinds.count('ServoOutputRaw') == 10 and kinds.count('RcChannels') == 10
    assert kinds.count('NamedValueInt') == 8


def test_param_protocol_refuses_nan_and_out_of_range_and_keeps_the_old_value():
    fc = FakeFC()
    assert send(fc, codec.ParamSet(1, 1, 'RC_GAIN_ROLL', 0.5)) == [
        codec.ParamValue('RC_GAIN_ROLL', 0.5, 9, 59, 54)]
    for bad in (1.5, math.nan, math.inf, -0.1):
        got = send(fc, codec.ParamSet(1, 1, 'RC_GAIN_ROLL', bad))
        assert isinstance(got[0], codec.Statustext) and got[0].text.startswith('PARAM_SET refused')
        assert got[1].param_value == 0.5 and fc.params['RC_GAIN_ROLL'] == 0.5
    assert send(fc, codec.ParamSet(1, 1, 'NO_SUCH', 1.0)) == []
    assert [m.param_index for m in send(fc, codec.ParamRequestRead(1, 1, 'ATT_ACC_GAIN'))] == [58]


def test_param_list_streams_one_value_per_loop():
    fc = FakeFC()
    fc.receive(framing.encode(codec.ParamRequestList(), 0, 255, 190))
    out = b''.join(fc.tick(k / 300.0) for k in range(100))
    pv = [m for m in frames(out) if isinstance(m, codec.ParamValue)]
    assert [m.param_index for m in pv] == list(range(59))
    assert pv[0].param_id == 'LQR_K11' and pv[-1].param_id == 'ATT_ACC_GAIN'


def test_hil_sensor_answered_with_time_echo_and_flu_law():
    fc = FakeFC()
    got = send(fc, codec.HilSensor(123456, (0.5, -0.25, -9.8), (0.1, -0.2, -0.3)))
    assert fc.hil and len(got) == 1
    hac = got[0]
    assert hac.time_usec == 123456 and hac.mode & 32
    want = trivial_law((0.5, 0.25, 9.8), (0.1, 0.2, 0.3))
    assert all(abs(a - b) < 1e-6 for a, b in zip(hac.inputs, want))
    from trt_sim.params import default_params

    v = default_params()
    assert abs(hac.inputs[0] - (v.mass * v.g / 3.0 + 0.05)) < 1e-6       # m g / 3 per motor


def test_rc_override_becomes_the_reported_rc_channels():
    fc = FakeFC()
    fc.receive(framing.encode(codec.RcChannelsOverride(1, 1, (1100, 1200, 1300, 1400, 0, 65535,
                                                            1800, 1900) + (0,) * 10),
                            0, 255, 190))
    assert fc.rc_us == [1100, 1200, 1300, 1400, 1500, 1500, 1800, 1900]
    fc.receive(framing.encode(codec.RcChannelsOverride(1, 1, (0,) * 18), 1, 255, 190))
    assert fc.rc_us[0] == 1100  # invalid frame (ch1..4 out of range) ignored
