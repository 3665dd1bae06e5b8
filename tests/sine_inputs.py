"""Slow sinusoidal setpoints for the firmware's closed-loop comparisons with Python."""
import math

from trt_control.controller import Setpoint


def sine_setpoint(t, roll, pitch, thrust, forward, sideways):
    """Setpoint at ``t`` [s]: sines of the given amplitudes.

    roll, pitch [rad] at 0.4 and 0.3 Hz; thrust scale 1 + ``thrust`` at 0.5 Hz; forward,
    sideways feed-forward tilt [rad] at 0.25 and 0.35 Hz; yaw rate 0.3 rad/s at 0.2 Hz.
    """
    return Setpoint(roll=roll * math.sin(2 * math.pi * 0.4 * t),
                    pitch=pitch * math.sin(2 * math.pi * 0.3 * t + 0.5),
                    yaw_rate=0.3 * math.sin(2 * math.pi * 0.2 * t),
                    thrust_scale=1.0 + thrust * math.sin(2 * math.pi * 0.5 * t),
                    forward=forward * math.sin(2 * math.pi * 0.25 * t),
                    sideways=sideways * math.cos(2 * math.pi * 0.35 * t))
