"""What the trt_control nodes share: parameter declaration and the altitude input (ROS side).

Parameters: each node declares its node-only parameters (``config/nodes.yaml``) and the core
sections of ``config/controller.yaml`` it uses, as ``<section>.<key>``, with the unit and
meaning taken from the YAML comment. ``core_config`` turns the declared values back into the
mapping the core's ``*_from_config`` builders take, the one place parameters reach the core.
"""

from __future__ import annotations

import collections
import math
import pathlib
from typing import TYPE_CHECKING

from sensor_msgs.msg import FluidPressure

from trt_common.constants import HEIGHT_RANGE_M
from trt_common.freshness import REPEAT, USE, InputStream
from trt_common.messages import FieldReader, Reader
from trt_common.node_params import (
    GRAPH_QOS,
    declare_all,
    load_commented_yaml,
    load_defaults,
    unflatten,
)
from trt_msgs.msg import Attitude, VehicleState
from trt_sim.params import default_params
from trt_sim.sensors import altitude_from_pressure

if TYPE_CHECKING:
    from collections.abc import Callable

    from rclpy.qos import QoSProfile

    from trt_control.controller_node import ControllerNode
    from trt_control.estimator_node import EstimatorNode
    from trt_control.setpoint_mapper_node import SetpointMapperNode

CONFIG_DIR = pathlib.Path(__file__).resolve().parent / 'config'

NODE_SPECS = {
    'publish_during_calibration': ('-', 'publish attitude (calibrated=false) while calibrating',
                                   None),
    'imu_timeout_s': ('s', 'longest IMU gap the filter integrates over; after a longer one '
                      'the step restarts at the nominal period', (0.001, 10.0)),
    'attitude_source': ('-', 'estimator (/trt/attitude) or ground_truth (/trt/ground_truth)',
                        None),
    'altitude_source': ('-', "estimate (the estimator's height: the EKF's), baro (/trt/baro), "
                        'ground_truth or none', None),
    'input_timeout_s': ('s', 'lockstep: wall time after which a period whose attitude did not '
                        'come is served without one (the estimator did not answer)',
                        (0.001, 60.0)),
    'setpoint_timeout_s': ('s', 'no fresh setpoint for this long (sim time) -> failsafe',
                           (0.01, 3600.0)),
    'altitude_timeout_s': ('s', 'an altitude older than this (sim time) is not used',
                           (0.01, 60.0)),
    'altitude_max_std_m': ('m', 'an estimated height with a larger 1-sigma is not used',
                           (0.01, 100.0)),
    'armed': ('-', 'start armed', None),
    'lqr.config': ('-', "LQR YAML path ('' = trt_control/config/lqr.yaml)", None),
    'lqr.q_diag': ('-', 'Q diagonal in the augmented order; [0.0] = from lqr.config', None),
    'lqr.r_diag': ('-', 'R diagonal (F1 F2 F3 a1 a2 a3); [0.0] = from lqr.config', None),
    'gains.k': ('-', '6 x 9 gain matrix row-major (firmware order); [0.0] = LQR design', None),
    'publish_rate_hz': ('Hz', 'sim-time rate of the setpoint timer', (0.1, 1000.0)),
}


def declare_node_params(node: ControllerNode | EstimatorNode | SetpointMapperNode, node_name: str,
                        sections: tuple) -> dict:
    """Declare ``node_name``'s parameters (nodes.yaml) and controller.yaml ``sections``.

    A section is a whole top-level block (``'ekf'``) or one key of a block
    (``'controller.loop_hz'``), so a node declares only what it uses. The ``ekf`` section's
    ranges come from ``thrust_drag_ekf.FIELDS`` (the core validates against the same table).
    Returns the dict of values by dotted name.
    """
    node_defaults = load_defaults(CONFIG_DIR / 'nodes.yaml', node_name)
    whole = {s for s in sections if '.' not in s}
    keys = {s for s in sections if '.' in s}
    core_defaults, core_specs = load_commented_yaml(
        CONFIG_DIR / 'controller.yaml', whole | {k.split('.', 1)[0] for k in keys})
    unused = [k for k in core_defaults if k.split('.', 1)[0] not in whole and k not in keys]
    for k in unused:
        del core_defaults[k], core_specs[k]
    missing = keys - set(core_defaults)
    if missing:
        raise KeyError(f'controller.yaml has no {sorted(missing)}')
    specs = {k: NODE_SPECS[k] for k in node_defaults}
    specs.update(core_specs)
    if 'ekf' in sections:
        from trt_control.thrust_drag_ekf import FIELDS

        for key, (_unit, lo, hi, _what) in FIELDS.items():
            name = f'ekf.{key}'
            if lo is not None and not isinstance(core_defaults[name], list):
                unit, text, _ = specs[name]
                specs[name] = (unit, text, (lo, hi))
    return declare_all(node, specs, {**node_defaults, **core_defaults})


def core_config(values: dict) -> dict:
    """The controller.yaml-shaped mapping of the declared core sections (for ``*_from_config``).

    Every section of controller.yaml is present (the core's loader wants all of them); the
    sections this node declared carry the node's parameter values.
    """
    from trt_control.config import load_controller_config

    cfg = load_controller_config()
    for section, entries in unflatten(values).items():
        if section in cfg and isinstance(entries, dict):
            cfg[section].update(entries)
    return cfg


_TRUTH_Z = Reader(VehicleState, 'position.z')


#: ``altitude_source`` values: the estimate's height, the barometer, ground truth, none.
ALTITUDE_SOURCES = ('estimate', 'baro', 'ground_truth', 'none')
_BARO_PERIOD_NS = 20_000_000            # the MS5611 model's 50 Hz
_IMU_PERIOD_NS = 3_333_333              # the estimate's and the truth's 300 Hz
_ALTITUDE_AHEAD_NS = 30_000_000         # one and a half barometer periods
_HISTORY = 16                           # samples kept: more than 30 ms of the 300 Hz estimate


class _Heights:
    """One height stream: the freshness rule and the last samples used (newest last)."""

    def __init__(self, name: str, period_ns: int, timeout_ns: float, now_ns: Callable[[], int],
                 on_reject: Callable[[str, str, int], None] | None) -> None:
        self.stream = InputStream(name, period_ns, max(int(timeout_ns), 1),
                                  ahead_ns=_ALTITUDE_AHEAD_NS)
        self.history = collections.deque(maxlen=_HISTORY)     # (t_ns, height, rate or None)
        self._timeout_ns = timeout_ns
        self._now_ns = now_ns
        self._on_reject = on_reject

    def offer(self, t_ns: int, value: float, rate: float | None = None,
              valid: bool = True) -> None:
        valid = (valid and math.isfinite(value)
                 and HEIGHT_RANGE_M[0] <= value <= HEIGHT_RANGE_M[1])
        verdict = self.stream.check(t_ns, self._now_ns(), valid)
        if verdict is USE:
            self.history.append((t_ns, value, rate))
        elif verdict is not REPEAT and self._on_reject is not None:
            self._on_reject(self.stream.name, verdict, t_ns)

    def at(self, t_ns: int, before: bool) -> tuple | None:
        """The newest sample stamped at (or, ``before``, strictly before) ``t_ns``, if fresh."""
        for sample in reversed(self.history):
            if sample[0] < t_ns or (sample[0] == t_ns and not before):
                return sample if t_ns - sample[0] <= self._timeout_ns else None
        return None


class AltitudeInput:
    """Latest height [m] (world z up) from the estimate, the barometer or ground truth (raw subs).

    ``estimate``: the estimator's height and climb rate (``/trt/attitude`` ``position.z`` and
    ``velocity.z``) from a valid estimate whose height 1-sigma is at most ``max_std_m`` (the
    EKF's barometer-aided height; one without a barometer for long is too uncertain and not
    used: ``altitude_stale``). An estimator that publishes no height (``position_covariance``
    z entry 0: the attitude filters, the firmware's) is replaced by the barometer, said once in
    the log. A node that reads ``/trt/attitude`` itself passes ``feed=True`` and calls
    :meth:`from_estimate` with the samples it uses; otherwise the input subscribes, and
    :meth:`value_at` takes the newest estimate stamped *before* the consumer's time (in the
    composed lockstep graph the estimate of the same period may or may not have come yet, the
    one of the period before always has, so the answer does not depend on the order).
    ``baro``: the MS5611 model's pressure through the ISA; ``ground_truth``: the plant's
    position z.

    Every sample follows ``trt_common.freshness`` against the node's clock ``now_ns``: finite
    and within ``trt_common.constants.HEIGHT_RANGE_M``, newer than the last used, stamped at
    most one and a half barometer periods after the clock (a future stamp is rejected and
    counted, never adopted); ``on_reject(stream, verdict, t_ns)`` hears of each rejection.
    :meth:`value_at` gives the newest height stamped at or before the asked time and at most
    ``timeout_s`` older.
    """

    def __init__(self, node: ControllerNode | SetpointMapperNode, source: str,
                 now_ns: Callable[[], int], qos: QoSProfile = GRAPH_QOS,
                 timeout_s: float = 0.2, feed: bool = False, max_std_m: float = 0.3,
                 on_reject: Callable[[str, str, int], None] | None = None) -> None:
        if source not in ALTITUDE_SOURCES:
            raise ValueError(f'altitude_source: expected {", ".join(ALTITUDE_SOURCES)}, got '
                             f'{source!r}')
        if not (math.isfinite(max_std_m) and max_std_m > 0):
            raise ValueError(f'altitude_max_std_m must be > 0, got {max_std_m!r}')
        self.source = source
        self.no_height = 0              # valid estimates that carried no height
        self._max_var = float(max_std_m) ** 2
        self._node = node
        self._before = source == 'estimate' and not feed
        self._without_height = False    # the last valid estimate had no height
        timeout_ns = float(timeout_s) * 1e9
        period = _BARO_PERIOD_NS if source == 'baro' else _IMU_PERIOD_NS
        self._main = _Heights(f'altitude ({source})', period, timeout_ns, now_ns, on_reject)
        self._fallback = None
        if source in ('baro', 'estimate'):
            self._baro = FieldReader(FluidPressure, 'fluid_pressure')
            self._baro_params = default_params().sensors.baro
            if source == 'estimate':
                self._fallback = _Heights('altitude (baro, no height in the estimate)',
                                          _BARO_PERIOD_NS, timeout_ns, now_ns, on_reject)
            node.create_subscription(FluidPressure, '/trt/baro', self._on_baro, qos, raw=True)
        elif source == 'ground_truth':
            node.create_subscription(VehicleState, '/trt/ground_truth', self._on_truth, qos,
                                     raw=True)
        if source == 'estimate' and not feed:
            self._att = FieldReader(Attitude, 'valid', 'velocity', 'position',
                                    'position_covariance')
            node.create_subscription(Attitude, '/trt/attitude', self._on_attitude, qos,
                                     raw=True)

    @property
    def stream(self) -> InputStream:
        """The freshness rule of the source's own samples (its counts)."""
        return self._main.stream

    @property
    def rejected(self) -> int:
        """Samples not used: not finite or out of range, not newer, or from the future."""
        return self._main.stream.counts.rejected + (
            self._fallback.stream.counts.rejected if self._fallback is not None else 0)

    @property
    def using_fallback(self) -> bool:
        """True while the estimate carries no height and the barometer stands in."""
        return self._fallback is not None and self._without_height

    def height_at(self, t_ns: int) -> tuple:
        """``(altitude [m], climb rate [m/s])`` at consumer time ``t_ns`` [ns].

        ``(None, None)`` without a fresh altitude; the rate is None where the source gives
        none (the barometer, ground truth).
        """
        heights = self._fallback if self.using_fallback else self._main
        sample = heights.at(t_ns, self._before)
        return (None, None) if sample is None else sample[1:]

    def value_at(self, t_ns: int) -> float:
        """The altitude [m] if fresh at consumer time ``t_ns`` [ns], else None."""
        return self.height_at(t_ns)[0]

    def climb_rate_at(self, t_ns: int) -> float:
        """The climb rate [m/s] of the same sample if the source gives one and it is fresh."""
        return self.height_at(t_ns)[1]

    def from_estimate(self, t_ns: int, valid: bool, z: float, z_var: float,
                      vz: float) -> None:
        """An estimate stamped ``t_ns``: height ``z`` [m], its variance ``z_var`` [m^2].

        ``z_var`` 0: the estimator has no height (the barometer stands in). ``vz``: its world
        z velocity [m/s].
        """
        if not valid:
            return                      # no estimate at this stamp: nothing to take
        if not z_var > 0.0:
            self.no_height += 1
            if not self._without_height:
                self._node.get_logger().info(
                    'altitude_source estimate: /trt/attitude carries no height (an estimator '
                    'without one); the altitude comes from /trt/baro')
            self._without_height = True
            return
        self._without_height = False
        self._main.offer(t_ns, z, vz if math.isfinite(vz) else None, z_var <= self._max_var)

    def _on_baro(self, msg: bytes) -> None:
        t_ns = self._baro.read(msg)
        z = altitude_from_pressure(float(self._baro.sample[0]), self._baro_params)
        (self._fallback or self._main).offer(t_ns, z)

    def _on_truth(self, msg: bytes) -> None:
        values = _TRUTH_Z.slots(msg)
        self._main.offer(_TRUTH_Z.stamp_ns(values), float(values[_TRUTH_Z['position.z'].start]))

    def _on_attitude(self, msg: bytes) -> None:
        t_ns = self._att.read(msg)
        s = self._att.sample                 # valid, velocity (3), position (3), covariance (9)
        self.from_estimate(t_ns, s[0] != 0.0, float(s[6]), float(s[15]), float(s[3]))
