"""Synthetic bags with known content for the bagio, metrics, plotting and plot CLI tests."""
import math

import numpy as np
from rosbags.typesys import Stores, get_typestore

from trt_bringup import msgdefs, recorder

TS = get_typestore(Stores.ROS2_JAZZY)
for _t in ('VehicleState', 'Attitude', 'ActuatorCommand', 'Setpoint'):
    msgdefs.ensure_type(TS, f'trt_msgs/msg/{_t}')
T = TS.types


def _hdr(t):
    ns = int(round(t * 1e9))
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id='world')


def _v3(x, y, z):
    return T['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))


def truth(t):
    """Known state at t [s]: x = t, y = 0.5 t^2, z = 1; roll 0.1 sin t; yaw crosses pi."""
    return {
        'pos': (t, 0.5 * t * t, 1.0),
        'euler': (0.1 * math.sin(t), -0.05, math.pi - 0.5 + 0.25 * t),
        'rates': (0.1 * math.cos(t), 0.0, 0.25),
        'thrust': (6.4 if t < 1.0 else 4.8, 4.8, 2.35),
        'tilt': (0.1 * t, -0.1 * t, 0.0),
    }


def vehicle_state(t):
    s = truth(t)
    return T['trt_msgs/msg/VehicleState'](
        header=_hdr(t),
        position=T['geometry_msgs/msg/Point'](x=s['pos'][0], y=s['pos'][1], z=s['pos'][2]),
        velocity=_v3(1, t, 0),
        orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
        euler=_v3(*s['euler']), angular_velocity=_v3(*s['rates']), acceleration=_v3(0, 1, 0),
        thrust=np.array(s['thrust']), tilt=np.array(s['tilt']))


def write_bag(path, duration=4.0, rate=300.0, ground_truth=True, wall_offset=0.0,
              attitude_error=(0.0, 0.0, 0.0), velocity_error=None, invalid_every=0):
    """A bag with ground truth (optional), attitude, actuator commands and setpoints.

    The attitude is the truth plus ``attitude_error`` [rad]; with ``velocity_error`` [m/s] it
    also has a velocity estimate (the truth's plus that, variance 0.01); every
    ``invalid_every``-th one is invalid (1 rad off, to show it is left out).
    """
    w = recorder.BagWriter(path, typestore=TS, chunk_bytes=8192)
    n = int(round(duration * rate)) + 1
    for k in range(n):
        t = k / rate
        ts = int(round((t + wall_offset) * 1e9))
        s = truth(t)
        if ground_truth:
            w.add_topic('/trt/ground_truth', 'trt_msgs/msg/VehicleState')
            w.write('/trt/ground_truth', ts, TS.serialize_cdr(
                vehicle_state(t), 'trt_msgs/msg/VehicleState'))
        invalid = invalid_every and k % invalid_every == 0
        e = np.add(s['euler'], attitude_error) + (1.0 if invalid else 0.0)
        v_cov = np.zeros(9)
        v = (0.0, 0.0, 0.0)
        if velocity_error is not None:
            v, v_cov[0] = np.add((1.0, t, 0.0), velocity_error), 0.01
        att = T['trt_msgs/msg/Attitude'](
            header=_hdr(t + wall_offset),
            orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
            euler=_v3(*e), angular_velocity=_v3(*s['rates']), calibrated=True,
            valid=not invalid, dropped_samples=0, velocity=_v3(*v),
            orientation_covariance=np.zeros(9), velocity_covariance=v_cov,
            position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
            position_covariance=np.zeros(9), estimator=4, resets=2)
        w.add_topic('/trt/attitude', 'trt_msgs/msg/Attitude')
        w.write('/trt/attitude', ts, TS.serialize_cdr(att, 'trt_msgs/msg/Attitude'))
        cmd = T['trt_msgs/msg/ActuatorCommand'](header=_hdr(t + wall_offset),
                                                thrust=np.array(s['thrust']),
                                                tilt=np.array(s['tilt']), armed=True)
        w.add_topic('/trt/actuator_command', 'trt_msgs/msg/ActuatorCommand')
        w.write('/trt/actuator_command', ts,
                TS.serialize_cdr(cmd, 'trt_msgs/msg/ActuatorCommand'))
        if k % 6 == 0:
            sp = T['trt_msgs/msg/Setpoint'](
                header=_hdr(t + wall_offset), roll=0.0, pitch=0.0, yaw_rate=0.0,
                thrust_scale=1.0, forward=0.0, sideways=0.0, altitude_hold=t >= 2.0,
                altitude=1.2, rc_lost=False)
            w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
            w.write('/trt/setpoint', ts, TS.serialize_cdr(sp, 'trt_msgs/msg/Setpoint'))
    w.close()
    return n
