"""Link budget and decoder throughput of the MAVLink bridge.

At 1,000,000 baud with 8N1 framing (10 bits per byte) the UART carries 100,000 B/s in each
direction, 333.3 B per 300 Hz control period.  The table lists every message the bridge and the
firmware exchange, its rate [Hz], its frame size [B] (worst case: MAVLink 2 without payload
truncation; typical: with representative values, MAVLink 2 zero-truncated), and its share of
one period.  Then the Python decoder's throughput (frames/s) on the firmware's uplink mix.

Usage: ``python benchmarks/bench_link.py [--json] [--baud 1000000] [--seconds 2]``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'ros2_ws/src/trt_bridge'))

from trt_bridge import codec, framing

LOOP_HZ = 300.0

# (direction, message, rate Hz, why).  'down' = bridge -> FC, 'up' = FC -> bridge.
TRAFFIC = [
    ('down', codec.HilSensor(123456789, (0.12, -0.05, 9.79), (0.01, -0.02, 0.003),
                             (0.21, 0.02, -0.43), 1013.2, 0.0, 12.3, 24.5,
                             codec.HIL_SENSOR_ALL), 300.0, 'HIL sensors, one per period'),
    ('down', codec.RcChannelsOverride(1, 1, (1500, 1500, 1100, 1500, 1000, 2000, 1500, 1500)
                                      + (0,) * 10), 50.0, '/trt/rc forwarded at RC frame rate'),
    ('down', codec.Heartbeat(), 1.0, 'GCS heartbeat'),
    ('up', codec.HilActuatorControls.from_inputs(123456789, [3.1, 3.2, 2.9, 0.01, -0.02,
                                                             0.03], 129, 1), 300.0,
     'HIL answer, one per period'),
    ('up', codec.Attitude(123456, 0.01, -0.02, 1.5, 0.001, 0.002, -0.003), 150.0,
     'thesis logging rate'),
    ('up', codec.ServoOutputRaw(123456789, 0, (1450, 1460, 1400, 1500, 1510, 1490)
                                + (0,) * 10), 50.0, 'outputs, 20 ms servo frame'),
    ('up', codec.RcChannels(123456, 8, (1500, 1500, 1100, 1500, 1000, 2000, 1500, 1500)
                            + (65535,) * 10, 200), 50.0, 'receiver, 50 Hz PPM frame'),
    ('up', codec.NamedValueInt(123456, 'LOOP_CYC', 41234), 10.0, 'loop timing'),
    ('up', codec.NamedValueInt(123456, 'CTRL_CYC', 5123), 10.0, 'LQR step timing'),
    ('up', codec.NamedValueInt(123456, 'EST_CYC', 12345), 10.0, 'filter timing'),
    ('up', codec.Heartbeat(codec.MAV_TYPE_TRICOPTER, codec.MAV_AUTOPILOT_GENERIC, 129, 0, 4),
     1.0, 'FC heartbeat'),
]


def worst_case_len(msg) -> int:
    """Frame length [B] of ``msg`` as MAVLink 2 without payload truncation."""
    return framing.HEADER_LEN_V2 + msg.PAYLOAD_SIZE + framing.CRC_LEN


def budget(baud: float) -> dict:
    """Bytes per 300 Hz period per direction against the UART capacity."""
    cap_per_s = baud / 10.0
    cap = cap_per_s / LOOP_HZ
    rows = []
    totals = {'down': [0.0, 0.0], 'up': [0.0, 0.0]}
    for direction, msg, hz, why in TRAFFIC:
        typ = len(framing.encode(msg, 1, codec.FC_SYSID, codec.FC_COMPID))
        worst = worst_case_len(msg)
        per = hz / LOOP_HZ
        rows.append({'dir': direction, 'message': type(msg).__name__, 'rate_hz': hz,
                     'bytes_typical': typ, 'bytes_worst': worst,
                     'per_period_worst': round(worst * per, 2), 'note': why})
        totals[direction][0] += typ * per
        totals[direction][1] += worst * per
    out = {'baud': baud, 'capacity_bytes_per_s': cap_per_s,
           'capacity_bytes_per_period': round(cap, 2), 'loop_hz': LOOP_HZ, 'rows': rows}
    for d, (typ, worst) in totals.items():
        out[d] = {'bytes_per_period_typical': round(typ, 2),
                  'bytes_per_period_worst': round(worst, 2),
                  'capacity_pct_worst': round(100.0 * worst / cap, 1),
                  'bytes_per_s_worst': round(worst * LOOP_HZ, 1)}
    hil = [r for r in rows if r['message'] in ('HilSensor', 'HilActuatorControls')]
    out['hil_wire_round_trip_ms'] = round(1e3 * sum(r['bytes_worst'] for r in hil)
                                          / cap_per_s, 3)
    return out


def uplink_stream(seconds: float) -> tuple[bytes, int]:
    """``seconds`` of the firmware's uplink traffic as one byte string, and its frame count."""
    chunks, seq = [], 0
    up = [(msg, hz) for d, msg, hz, _ in TRAFFIC if d == 'up']
    for k in range(int(LOOP_HZ * seconds)):
        for msg, hz in up:
            every = max(1, round(LOOP_HZ / hz))
            if k % every == 0:
                chunks.append(framing.encode(msg, seq, codec.FC_SYSID, codec.FC_COMPID))
                seq += 1
    return b''.join(chunks), len(chunks)


def decode_rate(data: bytes, n_frames: int, chunk: int, repeat: int = 3) -> float:
    """Best-of-``repeat`` decoded frames per second feeding ``chunk``-byte pieces."""
    best = 0.0
    for _ in range(repeat):
        dec = framing.StreamDecoder()
        t0 = time.perf_counter()
        got = 0
        for i in range(0, len(data), chunk):
            got += len(dec.feed(data[i:i + chunk]))
        dt = time.perf_counter() - t0
        assert got == n_frames, (got, n_frames)
        best = max(best, got / dt)
    return best


def encode_rate(n: int = 20000) -> float:
    """HIL_SENSOR encodes per second."""
    msg = TRAFFIC[0][1]
    t0 = time.perf_counter()
    for i in range(n):
        framing.encode(msg, i)
    return n / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark; print a table (or one JSON object with ``--json``); return it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--baud', type=float, default=1_000_000.0, help='UART baud (8N1)')
    ap.add_argument('--seconds', type=float, default=2.0, help='seconds of uplink to decode')
    args = ap.parse_args(argv)
    res = budget(args.baud)
    data, n = uplink_stream(args.seconds)
    uplink_fps = n / args.seconds
    res['decoder'] = {
        'uplink_frames_per_s_needed': uplink_fps,
        'frames_per_s_chunk_4096': round(decode_rate(data, n, 4096)),
        'frames_per_s_chunk_333': round(decode_rate(data, n, 333)),
        'frames_per_s_chunk_1': round(decode_rate(data, n, 1, repeat=1)),
        'hil_sensor_encodes_per_s': round(encode_rate()),
    }
    res['decoder']['cpu_share_pct_chunk_333'] = round(
        100.0 * uplink_fps / res['decoder']['frames_per_s_chunk_333'], 1)
    if args.json:
        print(json.dumps(res))
        return res
    print(f"UART {args.baud:,.0f} baud 8N1: {res['capacity_bytes_per_s']:,.0f} B/s per direction"
          f" = {res['capacity_bytes_per_period']} B per {LOOP_HZ:.0f} Hz period")
    print(f"{'dir':4} {'message':20} {'Hz':>6} {'B typ':>6} {'B max':>6} {'B/period':>9}  note")
    for r in res['rows']:
        print(f"{r['dir']:4} {r['message']:20} {r['rate_hz']:6.0f} {r['bytes_typical']:6d} "
              f"{r['bytes_worst']:6d} {r['per_period_worst']:9.2f}  {r['note']}")
    for d in ('down', 'up'):
        t = res[d]
        print(f"{d:4} total: {t['bytes_per_period_worst']:.1f} B/period worst "
              f"({t['bytes_per_period_typical']:.1f} typical) of "
              f"{res['capacity_bytes_per_period']} = {t['capacity_pct_worst']}%")
    print(f"HIL round trip on the wire (sensor down + answer up, worst case): "
          f"{res['hil_wire_round_trip_ms']} ms of the {1e3 / LOOP_HZ:.2f} ms period")
    d = res['decoder']
    print(f"decoder: {d['frames_per_s_chunk_4096']:,} frames/s (4096 B reads), "
          f"{d['frames_per_s_chunk_333']:,} (333 B reads), {d['frames_per_s_chunk_1']:,} "
          f"(1 B reads); uplink needs {d['uplink_frames_per_s_needed']:.0f} frames/s "
          f"= {d['cpu_share_pct_chunk_333']}% of one core")
    print(f"encoder: {d['hil_sensor_encodes_per_s']:,} HIL_SENSOR/s")
    return res


if __name__ == '__main__':
    main()
