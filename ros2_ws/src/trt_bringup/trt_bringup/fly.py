"""``trt fly``: fly the simulated TRT through the ROS 2 node graph and keep everything.

The graph (README "The graph contract"): plant (trt_sim), estimator, controller and setpoint
mapper (trt_control), the scripted pilot and the recorder (trt_bringup). Parameters come from
``trt_bringup/config/sim.yaml`` (the file the launch files use) plus what the command line and
the scenario set (seed, ideal sensors, timing mode, initial state, effects).

Composed (default): every node in this process on one executor (rclpy's EventsExecutor, as
ros2/examples ``composed.py`` composes nodes), sim time from the plant's ``/clock``, lockstep.
Messages between the composed nodes skip the middleware while no other process listens
(:mod:`trt_common.intra_process`, as rclcpp's intra-process comms); ``dds=True`` sends them all
through DDS.
``processes=True``: each node is its own OS process (the same console scripts ``ros2 run``
starts) talking over DDS on localhost; this process only watches ``/clock`` and stops them.

Outputs in ``out_dir``: ``bag/`` (rosbag2, MCAP), ``trajectory.csv``, ``plots/*.png`` and
``summary.json`` (see :func:`fly`).
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from typing import TYPE_CHECKING, Any

import yaml

from trt_bringup import scenario as scenario_mod
from trt_common.method_wrap import Wraps
from trt_sim.params import EFFECTS

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from typing import IO

    from rclpy.client import Client
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node
    from rclpy.publisher import Publisher
    from rclpy.task import Future

    from trt_bringup.recorder_node import RecorderNode
    from trt_bringup.scenario import Scenario
    from trt_common.intra_process import IntraProcess
    from trt_sim.plant_node import PlantNode

CONFIG_DIR = pathlib.Path(__file__).resolve().parent / 'config'
SIM_PARAMS = CONFIG_DIR / 'sim.yaml'
NODES = ('plant', 'estimator', 'controller', 'setpoint_mapper', 'pilot', 'recorder')
EXECUTABLES = {'plant': 'trt_sim/plant', 'estimator': 'trt_control/estimator',
               'controller': 'trt_control/controller',
               'setpoint_mapper': 'trt_control/setpoint_mapper',
               'pilot': 'trt_bringup/pilot', 'recorder': 'trt_bringup/recorder'}
#: ``trt fly --estimator`` choices (``estimator.filter`` of the estimator node).
ESTIMATORS = ('ekf', 'ekf_steady', 'complementary', 'mahony', 'madgwick')


def load_sim_params(path: pathlib.Path = SIM_PARAMS) -> dict:
    """The shared parameter file as ``{node: {param: value}}`` (dotted names flattened)."""
    from trt_common.node_params import flatten

    data = yaml.safe_load(pathlib.Path(path).read_text(encoding='utf-8')) or {}
    return {node: flatten((data.get(node) or {}).get('ros__parameters') or {})
            for node in NODES}


def parse_effects(text: str | None) -> dict[str, bool] | None:
    """``'rotor_drag,motor_lag'`` / ``'none'`` -> ``{effect: bool}`` for every effect."""
    if text is None:
        return None
    names = [] if text.strip() in ('', 'none') else [n.strip() for n in text.split(',')]
    unknown = sorted(set(names) - set(EFFECTS))
    if unknown:
        raise ValueError(f'--effects: unknown {unknown}; choose from {", ".join(EFFECTS)} '
                         'or none')
    return {e: e in names for e in EFFECTS}


def run_parameters(scn: Scenario, seed: int = 0, ideal_sensors: bool = False,
                   realtime: bool = False, effects: dict[str, bool] | None = None,
                   out_dir: pathlib.Path | None = None, base: dict | None = None,
                   estimator: str | None = None) -> dict:
    """Per-node parameter values for one run: sim.yaml + scenario + command-line choices.

    ``estimator``: one of :data:`ESTIMATORS` (None: the estimator node's default, the EKF).
    """
    params = {n: dict(v) for n, v in (base or load_sim_params()).items()}
    plant = params['plant']
    for node, values in scenario_parameters(scn).items():
        params[node].update(values)
    if estimator is not None:
        if estimator not in ESTIMATORS:
            raise ValueError(f'--estimator: {estimator!r} is not one of {", ".join(ESTIMATORS)}')
        params['estimator']['estimator.filter'] = estimator
    plant.update({
        'seed': int(seed), 'ideal_sensors': bool(ideal_sensors),
        'mode': 'realtime' if realtime else 'lockstep',
    })
    if effects is not None:
        plant.update({f'effects.{k}': v for k, v in effects.items()})
    if ideal_sensors:
        params['controller'].update({'attitude_source': 'ground_truth',
                                     'altitude_source': 'ground_truth'})
        plant['realtime_first'] = ['ground_truth']   # what that controller waits for
        params['setpoint_mapper']['altitude_source'] = 'ground_truth'
    if out_dir is not None:
        params['recorder']['output'] = str(pathlib.Path(out_dir) / 'bag')
    return params


def scenario_parameters(scn: Scenario) -> dict:
    """What a scenario sets in the nodes' parameters: ``{node: {...}}``.

    The initial position [m] and attitude [deg] of the plant, the initial attitude the EKF
    calibrates at rest with (it is told how the vehicle stands, as a pilot would tell it),
    and the controller's velocity hold. ``trt fly`` and the launch files both take them from
    here (the pilot reads the scenario itself).
    """
    attitude = [float(v) for v in scn.initial_attitude_deg]
    return {'plant': {'initial_position': [float(v) for v in scn.initial_position_m],
                      'initial_attitude_deg': attitude},
            'estimator': {'ekf.initial_attitude_deg': attitude},
            'controller': {'velocity_hold.enabled': bool(scn.velocity_hold)}}


def start_hold_parameters(nodes: Sequence[str], listeners: Sequence[str] = ()) -> dict:
    """Per-node parameters that hold period 0 until no node would miss it.

    For graphs whose processes start in any order (``sim.launch.py``, ``trt fly
    --processes``). ``nodes``: the graph's node names other than the plant (with
    ``recorder``, if recorded); ``listeners``: other nodes that must hear the plant (``trt
    fly``'s own ``/clock`` reader). The plant waits until all of them hear its topics
    (``wait_for_nodes``); with a recorder it is also held (``start_paused``) until the
    recorder, hearing every other node's topics, sends RESUME (only the plant sees its own
    subscribers matched, only the recorder its publishers). Returns ``{node: {param: value}}``.
    """
    nodes = list(nodes)
    out = {'plant': {'wait_for_nodes': ' '.join(nodes + list(listeners))}}
    if 'recorder' in nodes:
        out['plant']['start_paused'] = True
        out['recorder'] = {'resume_plant': '/plant/step', 'wait_for_nodes': ' '.join(
            ['plant'] + [n for n in nodes if n != 'recorder'])}
    return out


def _overrides(values: dict) -> list:
    """Parameter values -> ``rclpy.parameter.Parameter`` list."""
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in values.items()]


class PublishCounter:
    """Counts the messages the composed nodes publish, per topic (for the bag check).

    The publishers the nodes have when it is made are counted (the graph makes none later).
    With ``bus`` (the graph's ``IntraProcess``, attached already) the publishers it routes are
    counted by it (``publish_calls``: no second wrapper per publish); the others are wrapped.
    """

    def __init__(self, nodes: list, bus: IntraProcess | None = None) -> None:
        self._own = {}           # topic -> publish calls counted by the wrappers here
        self._bus_counts = []    # (topic, function giving the bus's count of one publisher)
        self._wraps = Wraps()    # (trt_common.method_wrap; the nodes are destroyed after)
        for node in nodes:
            for pub in node.publishers:
                calls = None if bus is None else bus.publish_calls(pub)
                self._own.setdefault(pub.topic_name, 0)
                if calls is None:
                    self._wrap(pub)
                else:
                    self._bus_counts.append((pub.topic_name, calls))

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> publish calls so far."""
        counts = dict(self._own)
        for topic, calls in self._bus_counts:
            counts[topic] += calls()
        return counts

    def _wrap(self, pub: Publisher) -> None:
        topic = pub.topic_name

        def make(original: Callable) -> Callable:
            def publish(msg: Any) -> None:
                self._own[topic] += 1
                return original(msg)
            return publish

        self._wraps.wrap(pub, 'publish', make)


class Progress:
    """A progress bar of sim time over the scenario duration (tqdm on stderr, quiet in JSON)."""

    def __init__(self, total_s: float, enabled: bool) -> None:
        self.bar = None
        self.last = 0.0
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=round(total_s, 2), unit='sim s', file=sys.stderr,
                            bar_format='{l_bar}{bar}| {n:.1f}/{total:.1f} sim s '
                                       '[{elapsed}<{remaining}, {rate_fmt}]')

    def update(self, t_s: float) -> None:
        """Advance the bar to sim time ``t_s`` [s] (at most every 0.1 s of sim time)."""
        if self.bar is not None and t_s - self.last >= 0.1:
            self._show(t_s)

    def close(self, t_s: float | None = None) -> None:
        """Finish the bar (idempotent), at sim time ``t_s`` [s] if given (the run's end)."""
        if self.bar is not None:
            if t_s is not None and t_s > self.last:
                self._show(t_s)
            self.bar.close()
            self.bar = None

    def _show(self, t_s: float) -> None:
        """The bar at ``t_s`` [s], in steps of 0.01 s (so the end shows exactly the total)."""
        self.bar.update(round(t_s, 2) - round(self.last, 2))
        self.last = t_s


def default_out_dir(scenario_name: str, root: str = 'runs') -> pathlib.Path:
    """``runs/<scenario>-<YYYYmmdd-HHMMSS>`` (``-2``, ``-3``, ... if that one is taken)."""
    base = pathlib.Path(root) / f'{scenario_name}-{time.strftime("%Y%m%d-%H%M%S")}'
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f'{base.name}-{n}')
    return path


def python_stack(ctx: Context, params: dict) -> list:
    """The flight stack of ``trt fly``: estimator (unless ideal sensors), controller, mapper.

    A *stack* is what sits between the plant's sensors and its actuator command; ``trt hil``
    swaps this one for the bridge to the firmware. Returns the list of nodes (the controller
    node is marked with ``is_controller`` for the summary).
    """
    from trt_control.controller_node import ControllerNode
    from trt_control.estimator_node import EstimatorNode
    from trt_control.setpoint_mapper_node import SetpointMapperNode

    nodes = []
    if not params['plant']['ideal_sensors']:
        nodes.append(EstimatorNode(context=ctx,
                                   parameter_overrides=_overrides(params['estimator'])))
    controller = ControllerNode(context=ctx, parameter_overrides=_overrides(params['controller']))
    controller.is_controller = True
    nodes.append(controller)
    if params['pilot'].get('output', 'rc') == 'rc':
        nodes.append(SetpointMapperNode(
            context=ctx, parameter_overrides=_overrides(params['setpoint_mapper'])))
    return nodes


def fly(scenario: str, out_dir: pathlib.Path | None = None, seed: int = 0,
        ideal_sensors: bool = False, realtime: bool = False, processes: bool = False,
        effects: str | None = None, progress: bool = False, kill: tuple[str, float] | None = None,
        duration: float | None = None, stack: Callable = python_stack,
        params_hook: Callable | None = None, dds: bool = False, faults: list = (),
        estimator: str | None = None, checks: dict | None = None,
        notify: Callable | None = None) -> dict[str, Any]:
    """Fly ``scenario`` (a built-in name, YAML path or Scenario) and write the run's outputs.

    ``kill``: optional ``(node_name, t_sim_s)`` (``processes`` only): SIGKILL that node's process
    at that sim time (fault injection). ``duration``: override the scenario's duration [s].
    ``stack``: the composed flight stack factory (see :func:`python_stack`); ``params_hook``:
    optional ``f(params) -> None`` to adjust the per-node parameters (``trt hil`` uses both).
    ``dds``: composed, but every message through the middleware (no intra-process delivery,
    :mod:`trt_common.intra_process`); for comparison and for debugging the DDS path.
    ``faults``: :class:`trt_bringup.faults.Fault` records (or their ``TOPIC:KIND@T0-T1``
    text) injected into the composed graph (:mod:`trt_bringup.faults`).
    ``estimator``: the estimator node's filter (:data:`ESTIMATORS`; None: its default, ekf).
    Returns the summary dict (also written to ``out_dir/summary.json``).

    ``checks``: ``{name: value}`` overriding thresholds of :mod:`trt_bringup.checks` (the
    summary's warnings); ``notify``: ``f(text)`` for what is said before the flight (setpoints
    the RC link clips; default: a ``trt fly: warning:`` line on stderr).

    Everything is checked before anything starts or is written (``ValueError``, one line):
    the scenario, the numbers (:func:`check_options`), the checks' thresholds and the output
    directory (:func:`prepare_out_dir`). A run that cannot be carried out raises
    :class:`RunFailed`: a node process that does not start, or a write that fails (a full
    disk).
    """
    scn = scenario if isinstance(scenario, scenario_mod.Scenario) else scenario_mod.load(
        scenario)
    scn = check_options(scn, seed=seed, duration=duration, kill=kill, processes=processes,
                        dds=dds)
    from trt_bringup.faults import Fault, parse_fault

    faults = tuple(f if isinstance(f, Fault) else parse_fault(f) for f in faults)
    if faults and processes:
        raise ValueError('--fault is for the composed graph (with --processes, --kill a node)')
    from trt_bringup import checks as checks_mod

    limits = checks_mod.thresholds(checks)
    clips = _setpoint_clips(scn)
    out = pathlib.Path(out_dir) if out_dir is not None else default_out_dir(scn.name)
    params = run_parameters(scn, seed, ideal_sensors, realtime, effects, out,
                            estimator=estimator)       # (checks the estimator's name too)
    for clip in clips:                  # said now, and again in the summary
        (notify or _notify)(f"setpoint clipped: {clip['message']}")
    out = prepare_out_dir(out)
    if params_hook is not None:
        params_hook(params)
    t0 = time.monotonic()
    try:
        if processes:
            run = _fly_processes(scn, params, Progress(scn.duration_s, progress), kill)
        else:
            run = _fly_composed(scn, params, Progress(scn.duration_s, progress), stack,
                                intra_process=not dds, faults=faults)
    except KeyboardInterrupt:
        print(f'trt fly: interrupted; the bag so far is in {out / "bag"} '
              f'(`trt plot {out / "bag"}` makes the plots and the CSV)', file=sys.stderr)
        raise
    except OSError as exc:
        raise RunFailed(_write_failure(exc, out, during='the flight')) from None
    wall = time.monotonic() - t0
    try:
        return _finish(scn, out, run, wall, dict(seed=seed, ideal_sensors=ideal_sensors,
                                                 realtime=realtime, processes=processes,
                                                 dds=dds,
                                                 estimator=None if ideal_sensors else
                                                 params['estimator'].get('estimator.filter',
                                                                         'ekf'),
                                                 effects=params['plant']),
                       limits, clips)
    except OSError as exc:
        rec_error = (run.get('recorder_error') or {}).get('error')
        raise RunFailed(_write_failure(exc, out, during="the run's outputs") + (
            f'; before that the recorder stopped: {rec_error}' if rec_error else '')) from None


def _notify(text: str) -> None:
    print(f'trt fly: warning: {text}', file=sys.stderr)


def _setpoint_clips(scn: Scenario, pilot: dict | None = None) -> list:
    """:func:`trt_bringup.checks.setpoint_clips` for the pilot of ``sim.yaml`` (``pilot``).

    Only a pilot flying by RC (``output: rc``) is clipped by the link; a setpoint pilot
    publishes the scenario's values as they are (the controller's own limits apply).
    """
    from trt_bringup.checks import setpoint_clips
    from trt_control.setpoint import mapper_config_from

    pilot = load_sim_params()['pilot'] if pilot is None else pilot
    if pilot.get('output', 'rc') != 'rc':
        return []
    return setpoint_clips(scn, mapper_config_from(), float(pilot.get('rate_hz', 50.0)))


class RunFailed(RuntimeError):
    """A run that could not be carried out (``trt fly`` exits 1 with this one line)."""


def _write_failure(exc: OSError, out: pathlib.Path, during: str) -> str:
    """One line for an ``OSError`` (a full disk, say) while writing a run into ``out``."""
    import errno

    what = exc.filename or f"the run's files in {out}"
    code = f' ({errno.errorcode[exc.errno]})' if exc.errno in errno.errorcode else ''
    return (f'writing {what} failed during {during}: {exc.strerror or exc}{code}; what was '
            f'written is in {out} (`trt plot {out / "bag"}` reads the bag)')


#: ``--seed`` range (the plant's ``seed`` parameter, trt_sim.plant_node.PARAM_SPECS).
SEED_RANGE = (0, 2**31 - 1)


def check_options(scn: Scenario, seed: int = 0, duration: float | None = None,
                  kill: tuple[str, float] | None = None, processes: bool = False,
                  dds: bool = False) -> Scenario:
    """Check a run's numbers and options before anything starts; returns the scenario to fly.

    ``duration`` [s] replaces the scenario's: finite, > 0 and at most
    :data:`~trt_bringup.scenario.MAX_DURATION_S`. ``seed``: an integer in :data:`SEED_RANGE`.
    ``kill`` (``(node, t_sim_s)``, ``processes`` only) must fall inside the run. Bad input is a
    one-line ``ValueError`` naming the option.
    """
    import dataclasses
    import math

    if duration is not None:
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
            raise ValueError(f'--duration must be a finite number of seconds > 0, got '
                             f'{duration}')
        if duration > scenario_mod.MAX_DURATION_S:
            raise ValueError(f'--duration must be at most {scenario_mod.MAX_DURATION_S:g} s '
                             f'(one day of sim time), got {duration:g}')
        scn = dataclasses.replace(scn, duration_s=float(duration))
    lo, hi = SEED_RANGE
    if isinstance(seed, bool) or not isinstance(seed, int) or not lo <= seed <= hi:
        raise ValueError(f'--seed must be an integer from {lo} to {hi}, got {seed}')
    if kill is not None and not processes:
        raise ValueError('--kill needs --processes (a composed graph has one process)')
    if kill is not None and not 0.0 < kill[1] < scn.duration_s:
        raise ValueError(f'--kill: {kill[0]}@{kill[1]:g} is not within the run (0 to '
                         f'{scn.duration_s:g} s of sim time)')
    if dds and processes:
        raise ValueError('--dds is for the composed graph (--processes always uses DDS)')
    return scn


def prepare_out_dir(out: pathlib.Path) -> pathlib.Path:
    """Create the run's output directory ``out`` and check it takes a file; returns the path.

    ``ValueError`` (one line naming ``--out``) when it exists and is not an empty directory,
    cannot be created (under ``/proc``, a file in the way, no permission) or cannot be written
    (a read-only file system). Nothing is left behind by a refusal: directories made here are
    removed again.
    """
    out = pathlib.Path(out)
    try:
        if out.exists() or out.is_symlink():
            if not out.is_dir():
                raise ValueError(f'--out {out}: exists and is not a directory')
            if any(out.iterdir()):
                raise ValueError(f'output directory {out} exists and is not empty')
    except OSError as exc:
        raise ValueError(f'--out {out}: {exc.strerror or exc}') from None
    made = []
    try:
        missing, p = [], out.absolute()
        while not p.exists() and p != p.parent:
            missing.append(p)
            p = p.parent
        if not p.is_dir():
            raise ValueError(f'--out {out}: {p} is not a directory')
        for d in reversed(missing):
            d.mkdir()
            made.append(d)
        probe = out / '.trt-fly-write-check'
        probe.write_bytes(b'trt fly\n')
        probe.unlink()
    except (OSError, ValueError) as exc:
        for d in reversed(made):
            with contextlib.suppress(OSError):
                d.rmdir()
        if isinstance(exc, ValueError):
            raise
        where = f' {exc.filename}' if exc.filename else ''
        raise ValueError(f'--out {out}: cannot create or write{where}: '
                         f'{exc.strerror or exc}') from None
    return out


def _fly_composed(scn: Scenario, params: dict, progress: Progress, stack: Callable,
                  intra_process: bool = True, faults: tuple = ()) -> dict:
    """All nodes in this process on one executor; returns run facts.

    ``faults``: :class:`trt_bringup.faults.Fault` records injected on the composed nodes'
    publishers (innermost the bus, then the counter, then the faults).
    """
    import rclpy

    from trt_bringup.faults import FaultInjector
    from trt_bringup.pilot_node import PilotNode
    from trt_bringup.recorder_node import RecorderNode
    from trt_common.node_params import make_executor, warm_logging
    from trt_common.sim_time import share_time_source
    from trt_sim.plant_node import PlantNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    nodes = []
    executor = bus = None
    injector = FaultInjector(faults)
    try:
        plant_params = dict(params['plant'], start_paused=True)
        plant = PlantNode(context=ctx, parameter_overrides=_overrides(plant_params))
        nodes.append(plant)
        flight = stack(ctx, params)
        nodes.extend(flight)
        controller = next((n for n in flight if getattr(n, 'is_controller', False)), None)
        nodes.append(PilotNode(scenario=scn, context=ctx,
                               parameter_overrides=_overrides(params['pilot'])))
        # The recorder last: the DDS matches its readers after the graph's own, so each
        # message's callback for the node acting on it queues (and runs) before the
        # recorder's; nothing is published before wait_for_graph below.
        recorder = RecorderNode(context=ctx, parameter_overrides=_overrides(params['recorder']))
        recorder.subscribe_published(nodes)   # (topics beyond its list: before they publish)
        nodes.append(recorder)
        executor = make_executor(ctx)
        for node in nodes:
            executor.add_node(node)
        share_time_source(nodes)
        from trt_common.intra_process import IntraProcess

        if intra_process and IntraProcess.supports(executor):
            bus = IntraProcess(executor)
            bus.attach(nodes)
        counter = PublishCounter(nodes, bus)
        if faults:
            injector.attach(nodes)
        wait_for_graph(executor, nodes)
        recorder.register_topics()             # not at the first period's messages
        warm_logging()
        end_ns = int(round(scn.duration_s * 1e9))
        done = _end_future(plant, end_ns, progress,
                           stop=lambda: getattr(recorder, 'error', None) is not None)
        t_loop = time.monotonic()
        cpu_loop = time.process_time()
        plant.resume()
        stalled = None
        try:
            last_k, last_progress = -1, time.monotonic()
            while not done.done():
                _spin_until(executor, done, 1.0)
                if plant.core.k != last_k or plant.paused:     # (paused: ~/step PAUSE)
                    last_k, last_progress = plant.core.k, time.monotonic()
                elif time.monotonic() - last_progress > STALL_S:
                    stalled = plant.core.time_ns * 1e-9    # (no command for a minute)
                    break
        finally:
            loop_wall = time.monotonic() - t_loop
            loop_cpu = time.process_time() - cpu_loop
            progress.close(plant.core.time_ns * 1e-9)
            plant.pause()                      # real time: the last period's rest goes out
            # the counts the recorder was drained to (a node's own thread, the HIL bridge's
            # serial reader, may publish on after this, as the recorder closes)
            try:
                published = _drain(executor, recorder, counter)
            finally:                           # (a failed write: close what was written)
                bag_counts = recorder.close()
        foreign = _foreign_publishers(nodes)
        return {'sim_time_s': plant.core.time_ns * 1e-9, 'loop_wall_s': loop_wall,
                'stalled_at_s': stalled, 'foreign_publishers': foreign,
                'mode': params['plant']['mode'],
                'loop_realtime_factor': plant.core.time_ns * 1e-9 / loop_wall,
                'loop_cpu_s': loop_cpu,
                'published': published,
                'recorded': bag_counts, 'periods': plant.core.k,
                'repeats_not_recorded': dict(recorder.repeats),
                'commands_rejected': plant.core.stats.rejected,
                'commands_ignored': {k: getattr(plant.core.commands.counts, k)
                                     for k in ('future', 'old', 'repeat')},
                'command_loss_episodes': plant.core.stats.command_loss_episodes,
                'command_lost_s': plant.core.stats.command_lost_periods
                / plant.core.config.control_rate_hz,
                'controller_mode': getattr(getattr(controller, 'last_status', None),
                                           'mode_name', 'none'),
                'executor': type(executor).__name__,
                'intra_process': None if bus is None else {
                    'delivered': bus.delivered, 'published_dds': bus.published_dds},
                'faults': injector.counts,
                'recorder_error': (      # (the run ended at the period it was seen)
                    {'error': recorder.error, 't_sim_s': plant.core.time_ns * 1e-9}
                    if getattr(recorder, 'error', None) else None)}
    finally:
        injector.close()
        # Nothing of this run may outlive it: its executor, kept alive by the bus's reference
        # cycle, slowed a later --realtime flight in the same process to 4 to 5 ms per
        # 3.33 ms period (bench_fly.py runs one after the other); closing the bus or shutting
        # the executor down each fixed it.
        if bus is not None:
            bus.close()
        if executor is not None:
            with contextlib.suppress(Exception):
                executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            with contextlib.suppress(Exception):
                node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _end_future(plant: PlantNode, end_ns: int, progress: Progress,
                stop: Callable | None = None) -> Future:
    """A future the plant completes when it publishes the period starting at ``end_ns``.

    ``stop``: optional ``f() -> bool``, asked after each period: true ends the run there too
    (the recorder could not write: nothing more would be kept).

    The executor then stops right after that callback (the lockstep loop ends at the same
    period as a loop of ``spin_once`` checking the plant's time would), and the plant holds:
    the command answering that period (delivered while the run drains) advances nothing, so a
    run has the same periods whatever the executor has queued. The progress bar is
    advanced from the same hook (at most every 0.1 s of sim time).
    """
    from rclpy.task import Future

    done = Future()
    bar = progress.bar is not None

    def published(_k: int, t_ns: int) -> None:
        if bar:
            progress.update(t_ns * 1e-9)
        if (t_ns >= end_ns or (stop is not None and stop())) and not done.done():
            plant.paused = True        # no further period, whatever the executor runs next
            done.set_result(t_ns)

    plant.schedule.on_published.append(published)
    if plant.core.time_ns >= end_ns:
        done.set_result(plant.core.time_ns)
    return done


def _foreign_publishers(nodes: list) -> dict:
    """Topics of the graph with more publishers than the composed nodes have: ``{topic: n}``.

    Another graph on the same ``ROS_DOMAIN_ID`` (two ``trt fly`` runs in one shell, say)
    publishes on the same topics, and the two graphs then hear each other's messages.
    """
    own = {}
    for node in nodes:
        for pub in node.publishers:
            if pub.topic_name != '/parameter_events' and pub.topic_name != '/rosout':
                own[pub.topic_name] = own.get(pub.topic_name, 0) + 1
    counted = {t: nodes[0].count_publishers(t) for t in sorted(own)}    # (one graph query each)
    return {t: n - own[t] for t, n in counted.items() if n > own[t]}


def _spin_until(executor: Executor, future: Future, timeout_s: float) -> None:
    """Spin until ``future`` is done (one C++ loop, not one Python call per callback)."""
    if hasattr(executor, 'spin_until_future_complete'):
        executor.spin_until_future_complete(future, timeout_sec=timeout_s)
    else:  # pragma: no cover - executors without it
        executor.spin_once(timeout_sec=timeout_s)


def wait_for_graph(executor: Executor, nodes: list, timeout_s: float = 10.0) -> None:
    """Spin until every publisher is matched to all the graph's subscriptions of its topic.

    Only then may the plant start: a first IMU sample published before the estimator's reader
    is matched is not delivered to it (the plant would resend it after ``lockstep_resend_s``),
    and a message the recorder's reader misses would be lost from the bag.
    """
    wanted = {}
    for node in nodes:
        for sub in node.subscriptions:
            wanted[sub.topic_name] = wanted.get(sub.topic_name, 0) + 1
    pubs = [pub for node in nodes for pub in node.publishers if pub.topic_name in wanted]
    deadline = time.monotonic() + timeout_s
    while True:
        short = sorted({p.topic_name for p in pubs
                        if p.get_subscription_count() < wanted[p.topic_name]})
        if not short:
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f'publishers of {short} did not match all their local '
                               f'subscriptions within {timeout_s:g} s')
        executor.spin_once(timeout_sec=0.01)


def _drain(executor: Executor, recorder: RecorderNode, counter: PublishCounter,
           timeout_s: float = 5.0) -> dict[str, int]:
    """Spin until the recorder has written everything published (or the timeout).

    Returns the published counts it last compared (a node's own thread may publish on after
    that, so the caller takes these, not a later read of ``counter``).
    """
    deadline = time.monotonic() + timeout_s
    while True:
        published = counter.counts
        rec = recorder.heard
        if all(rec.get(t, 0) >= n for t, n in published.items() if t in recorder.subscribed):
            return published
        if time.monotonic() >= deadline:
            return published
        executor.spin_once(timeout_sec=0.01)


#: Wall seconds without sim-time progress after which a run is called stalled (the plant
#: waits for a command that will not come), normally and (``--processes``) after a ``--kill``.
STALL_S = 60.0
STALL_AFTER_KILL_S = 10.0


def _fly_processes(scn: Scenario, params: dict, progress: bool,
                   kill: tuple[str, float] | None) -> dict:
    """Each node its own process (the ``ros2 run`` executables); returns run facts.

    The node processes end with this one, however it ends (:mod:`trt_common.child`: a
    SIGTERM from the kernel if it is killed; a process group of their own, so this process
    stops them in order on Ctrl-C). A node that exits during the run is recorded (``died``:
    node, sim time, exit status, last log line) and the run goes on without it, as after a
    ``kill``; without the plant (no sim time) or the recorder (no bag) it ends at once.
    """
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from trt_common import child
    from trt_msgs.srv import Step

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    procs = {}
    logs = {}
    tmp = tempfile.TemporaryDirectory(prefix='trt-fly-')
    params = {n: dict(v) for n, v in params.items()}
    if params['plant']['ideal_sensors']:
        order = ['recorder', 'plant', 'controller', 'setpoint_mapper', 'pilot']
    else:
        order = ['recorder', 'plant', 'estimator', 'controller', 'setpoint_mapper', 'pilot']
    # As the launch file does: period 0 once no node (this one too, for /clock) would miss it.
    for name, extra in start_hold_parameters([n for n in order if n != 'plant'],
                                             listeners=['trt_fly']).items():
        params[name].update(extra)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    node = rclpy.create_node('trt_fly', context=ctx)
    latest = {'t': 0.0}
    node.create_subscription(Clock, '/clock', lambda m: latest.__setitem__(
        't', m.clock.sec + m.clock.nanosec * 1e-9),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    step = node.create_client(Step, '/plant/step')
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    killed = None
    died = {}
    stop_failures = []
    scenario_file = pathlib.Path(tmp.name) / 'scenario.yaml'
    scenario_file.write_text(yaml.safe_dump(scn.to_dict()))
    params['pilot']['scenario'] = str(scenario_file)
    params['plant']['end_s'] = scn.duration_s      # the plant stops at the end by itself
    try:
        for name in order:
            pfile = pathlib.Path(tmp.name) / f'{name}.yaml'
            pfile.write_text(yaml.safe_dump({name: {'ros__parameters': params[name]}}))
            logs[name] = open(pathlib.Path(tmp.name) / f'{name}.log', 'w+')  # noqa: SIM115
            procs[name] = subprocess.Popen(
                child.command([_executable(name), '--ros-args', '--params-file', str(pfile)]),
                env=env, stdout=logs[name], stderr=subprocess.STDOUT, process_group=0)
        _wait_graph(ex, node, step, procs, logs, names=set(order))
        end = scn.duration_s
        last_progress = time.monotonic()
        last_t = -1.0
        stalled = None
        while latest['t'] < end - 1e-9:
            ex.spin_once(timeout_sec=0.1)
            progress.update(latest['t'])
            if kill is not None and killed is None and latest['t'] >= kill[1]:
                procs[kill[0]].send_signal(signal.SIGKILL)
                killed = {'node': kill[0], 't_sim_s': latest['t']}
            for name, proc in procs.items():
                if (name not in died and proc.poll() is not None
                        and (killed is None or name != killed['node'])):
                    died[name] = {'node': name, 't_sim_s': latest['t'],
                                  'returncode': proc.returncode,
                                  'last_log_line': _last_line(logs[name])}
            if died.keys() & {'plant', 'recorder'}:
                break                      # no sim time, or no bag: nothing more to fly
            if latest['t'] > last_t:
                last_t, last_progress = latest['t'], time.monotonic()
            elif time.monotonic() - last_progress > (STALL_AFTER_KILL_S if killed or died
                                                     else STALL_S):
                stalled = latest['t']              # (a killed plant or controller, say)
                break
        progress.close(latest['t'])
        if procs['plant'].poll() is None:
            fut = step.call_async(Step.Request(action=Step.Request.ACTION_PAUSE))
            _spin_future(ex, fut, 10.0)
    finally:
        progress.close()
        for name in reversed(order):                  # the recorder last, so it hears the rest
            proc = procs.get(name)
            if proc is not None and proc.poll() is None:
                stop_failures += _stop(name, proc, logs[name])
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for f in logs.values():
            f.close()
        tmp.cleanup()
    return {'sim_time_s': latest['t'], 'published': None, 'recorded': None,
            'periods': None, 'killed': killed, 'died': list(died.values()),
            'stop_failures': stop_failures, 'stalled_at_s': stalled,
            'mode': params['plant']['mode'],
            'returncodes': {n: p.returncode for n, p in procs.items()}}


#: Wall seconds a node process has to exit after SIGINT before it is killed.
STOP_TIMEOUT_S = 15.0


def _stop(name: str, proc: subprocess.Popen, log: IO) -> list[str]:
    """SIGINT a running node process and wait; what went wrong, as warning sentences."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return [f'{name} did not stop within {STOP_TIMEOUT_S:g} s of SIGINT and was killed']
    if proc.returncode != 0:
        line = _last_line(log)
        return [f'{name} exited with {_exit_text(proc.returncode)} when stopped'
                + (f': {line}' if line else '')]
    return []


def _exit_text(returncode: int) -> str:
    """``exit status 1`` / ``SIGKILL`` for a ``Popen.returncode``."""
    if returncode is not None and returncode < 0:
        try:
            return signal.Signals(-returncode).name
        except ValueError:
            return f'signal {-returncode}'
    return f'exit status {returncode}'


def _last_line(f: IO, n: int = 200) -> str:
    """The last non-empty line of a node's log file (at most ``n`` characters)."""
    lines = [ln.strip() for ln in _tail(f).splitlines() if ln.strip()]
    return lines[-1][:n] if lines else ''


def _executable(name: str) -> str:
    """Path of a node's console script (``install/<pkg>/lib/<pkg>/<exe>`` on PATH)."""
    import shutil

    exe = shutil.which(EXECUTABLES[name].split('/')[1])
    if exe is None:
        raise ValueError(f'{EXECUTABLES[name]} is not on PATH: source scripts/env.sh')
    return exe


def _tail(f: IO, n: int = 3000) -> str:
    f.flush()
    f.seek(0)
    return f.read()[-n:]


def _spin_future(ex: Executor, fut: Future, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not fut.done():
        if time.monotonic() > deadline:
            raise RuntimeError('the plant did not answer its ~/step service')
        ex.spin_once(timeout_sec=0.05)


def _wait_graph(ex: Executor, node: Node, step: Client, procs: dict, logs: dict,
                names: Sequence[str], timeout_s: float = 60.0) -> None:
    """Wait until every node process is up and discovered and the plant's service is ready.

    The plant starts by itself once no node would miss period 0 (:func:`start_hold_parameters`).
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for name, proc in procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f'{name} exited with {proc.returncode}:\n{_tail(logs[name])}')
        seen = set(node.get_node_names())
        if names <= seen and step.service_is_ready():
            return
        ex.spin_once(timeout_sec=0.1)
    raise RuntimeError(f'nodes not discovered: {sorted(names - set(node.get_node_names()))}')


def _finish(scn: Scenario, out: pathlib.Path, run: dict, wall: float, options: dict,
            limits: dict[str, float] | None = None, clips: list = ()) -> dict[str, Any]:
    """Write CSV, plots and summary.json from the bag; return the summary.

    Its warnings: the run's (:func:`run_warnings`), the setpoints the RC link clipped and the
    flight's failed checks (:func:`trt_bringup.checks.flight_warnings` with ``limits``).
    """
    from trt_bringup import checks as checks_mod
    from trt_bringup.plot_cli import make_outputs

    limits = checks_mod.thresholds() if limits is None else limits
    outputs = make_outputs(out / 'bag', out, scenario=scn, title=f'trt fly {scn.name}')
    sim = run['sim_time_s']
    warnings = (run_warnings(scn, run, outputs)
                + [f"setpoint clipped: {c['message']}" for c in clips]
                + checks_mod.flight_warnings(outputs['metrics'], scn, limits))
    summary = {
        'scenario': scn.name,
        'out_dir': str(out),
        'duration_s': scn.duration_s,
        'sim_time_s': sim,
        'wall_time_s': wall,
        'realtime_factor': sim / wall if wall > 0 else None,
        'options': {k: v for k, v in options.items() if k != 'effects'},
        'effects': sorted(k.split('.', 1)[1] for k, v in options['effects'].items()
                          if k.startswith('effects.') and v),
        'run': run,
        'bag_topics': outputs['topics'],
        'files': outputs['files'],
        'metrics': outputs['metrics'],
        'setpoint_clips': [{k: v for k, v in c.items() if k != 'message'} for c in clips],
        'checks': limits,
        'complete': not warnings,
        'warnings': warnings,
    }
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=_json_default))
    return json.loads(json.dumps(summary, default=_json_default))


#: Sim time [s] a bag may end before the run's last period and still count as complete (the
#: recorder's last 0.25 s flush window at 10 x real time, and a period's messages).
BAG_END_TOLERANCE_S = 0.05


def run_warnings(scn: Scenario, run: dict, outputs: dict[str, Any]) -> list:
    """What went wrong in a run, one sentence each (empty: the run and its bag are complete).

    A node process killed by ``--kill`` or that died during the run (``--processes``), or
    that did not stop cleanly at the end; a stall before the scenario's end (``--processes``:
    a killed plant or controller; composed: no command for :data:`STALL_S`), other processes
    publishing on the graph's topics (another graph on the same domain), messages published
    but not in the bag (composed: the counts are known), a bag that ends before the run did
    (a killed recorder). The flight's own checks are :func:`trt_bringup.checks.flight_warnings`.
    """
    out = []
    killed = run.get('killed')
    died = run.get('died') or []
    if killed:
        out.append(f"{killed['node']} was killed at t = {killed['t_sim_s']:.3f} s (--kill)")
    for d in died:
        out.append(f"{d['node']} died at t = {d['t_sim_s']:.3f} s "
                   f"({_exit_text(d['returncode'])})"
                   + (f": {d['last_log_line']}" if d.get('last_log_line') else ''))
    out.extend(run.get('stop_failures') or [])
    rec_error = run.get('recorder_error')
    if rec_error:
        out.append(f"the recorder stopped writing at t = {rec_error['t_sim_s']:.3f} s: "
                   f"{rec_error['error']}; the run ended there")
    if run.get('stalled_at_s') is not None:
        lost = killed or (died[0] if died else None)
        why = (f" after {lost['node']} {'was killed' if lost is killed else 'died'} at "
               f"t = {lost['t_sim_s']:.3f} s" if lost else '')
        how = ('no plant, no sim time' if lost and lost['node'] == 'plant'
               else 'no command came' if run.get('mode') == 'realtime'
               else 'lockstep waits for every command')
        out.append(f"the graph stopped at t = {run['stalled_at_s']:.3f} s of "
                   f'{scn.duration_s:g} s{why} ({how})')
    elif died and run['sim_time_s'] < scn.duration_s - 1e-9:
        out.append(f"the run ended at t = {run['sim_time_s']:.3f} s of {scn.duration_s:g} s "
                   f"(without the {' and '.join(d['node'] for d in died)})")
    foreign = run.get('foreign_publishers')
    if foreign:
        out.append("other processes published on the graph's topics ("
                   + ', '.join(f'{t}: {n}' for t, n in foreign.items()) + '): another graph '
                   f"on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}? Its messages "
                   "mixed with this one's; give each run its own domain")
    published, recorded = run.get('published'), run.get('recorded')
    repeats = run.get('repeats_not_recorded') or {}
    if published and recorded is not None and not rec_error:   # (it said why already)
        for topic, n in sorted(published.items()):
            if topic in recorded and recorded[topic] + repeats.get(topic, 0) < n:
                out.append(f'{topic}: {n} messages published, {recorded[topic]} in the bag')
    if run.get('command_loss_episodes'):
        out.append(f"no valid actuator command for longer than the plant's command_timeout_s "
                   f"{run['command_loss_episodes']} time(s): the motors stopped for "
                   f"{run.get('command_lost_s', 0.0):.2f} s in all")
    ignored = run.get('commands_ignored') or {}
    if run.get('commands_rejected') or ignored.get('future'):
        out.append(f"the plant rejected {run.get('commands_rejected', 0)} actuator commands "
                   f"(values) and {ignored.get('future', 0)} stamped in the future")
    late = outputs.get('late_topics')
    if late:
        out.append('the bag misses the start of ' + ', '.join(
            f'{t} (from {x:.2f} s)' for t, x in late.items()))
    end = outputs.get('end_s')
    recorder_lost = ('was killed' if killed and killed['node'] == 'recorder'
                     else 'died' if any(d['node'] == 'recorder' for d in died) else None)
    if not rec_error and (end is None or end < run['sim_time_s'] - BAG_END_TOLERANCE_S):
        out.append(f"the bag ends at t = {end if end is not None else 0:.3f} s, the run at "
                   f"{run['sim_time_s']:.3f} s" + (
                       f' (the recorder {recorder_lost})' if recorder_lost else ''))
    return out


def _json_default(obj: Any) -> Any:
    if hasattr(obj, 'tolist'):
        return obj.tolist()
    return str(obj)
