"""Every declared parameter of every node: described, reads back what is in force, round-trips.

For each node of the graph that has parameters (built as ``trt fly`` builds it; the HIL
transmitter, which ``trt hil`` builds from Python, has none) and each parameter it declares:
the descriptor names it and says what it is; ``get_parameter`` reads the value the node uses
(``node.values``, the dict its core was built from; the controller's tuning parameters the gain
set in force); setting the value it reads is accepted, or refused with a reason for a read-only
one, and leaves the value as it was.
"""

import numpy as np
import pytest
from graphtest import ros_context
from rclpy.parameter import Parameter

from trt_bringup import fly, scenario

pytestmark = pytest.mark.ros


def _nodes(ctx, tmp_path):
    from trt_bridge.bridge_node import BridgeNode
    from trt_bringup.pilot_node import PilotNode
    from trt_bringup.recorder_node import RecorderNode
    from trt_bringup.state_publisher_node import StatePublisherNode
    from trt_control.controller_node import ControllerNode
    from trt_control.estimator_node import EstimatorNode
    from trt_control.setpoint_mapper_node import SetpointMapperNode
    from trt_sim.plant_node import PlantNode

    scn = scenario.load('hover')
    params = fly.run_parameters(scn, out_dir=tmp_path)
    over = fly._overrides
    yield PlantNode(context=ctx, parameter_overrides=over(params['plant']))
    yield EstimatorNode(context=ctx, parameter_overrides=over(params['estimator']))
    yield ControllerNode(context=ctx, parameter_overrides=over(params['controller']))
    yield SetpointMapperNode(context=ctx, parameter_overrides=over(params['setpoint_mapper']))
    yield PilotNode(scenario=scn, context=ctx, parameter_overrides=over(params['pilot']))
    yield RecorderNode(context=ctx, parameter_overrides=over(params['recorder']))
    yield StatePublisherNode(context=ctx)
    yield BridgeNode(context=ctx, open_port=lambda *a, **k: None)


def _same(a, b):
    if isinstance(a, (list, tuple, np.ndarray)) or isinstance(b, (list, tuple, np.ndarray)):
        return list(a) == list(b)
    return a == b


def test_every_parameter_reads_back_what_is_in_force_and_round_trips(tmp_path):
    from trt_control.controller_node import read_back

    seen = {}
    with ros_context() as ctx:
        for node in _nodes(ctx, tmp_path):
            name = node.get_name()
            declared = [n for n in node._parameters if n != 'use_sim_time']
            assert declared, name
            in_force = dict(getattr(node, 'values', {}))
            if name == 'controller':
                in_force.update(read_back(node.core.gains))
            for pname in declared:
                desc = node.describe_parameter(pname)
                assert desc.name == pname and desc.description, (name, pname)
                value = node.get_parameter(pname).value
                if pname in in_force:
                    assert _same(value, in_force[pname]), (name, pname, value,
                                                           in_force[pname])
                result = node.set_parameters([Parameter(pname, value=value)])[0]
                assert result.successful or result.reason, (name, pname)
                assert _same(node.get_parameter(pname).value, value), (name, pname)
            seen[name] = len(declared)
            node.destroy_node()
    assert set(seen) == {'plant', 'estimator', 'controller', 'setpoint_mapper', 'pilot',
                         'recorder', 'state_publisher', 'bridge'}


def test_the_controller_tuning_parameters_follow_the_gains_in_force():
    """At start the lqr.yaml design; after a q_diag change the new K; after gains.k, no design."""
    from graphtest import make_executor, spin_until

    from trt_control.controller_node import ControllerNode

    with ros_context() as ctx:
        ctrl = ControllerNode(context=ctx)
        ex = make_executor(ctx, ctrl)
        g = ctrl.core.gains
        assert list(ctrl.get_parameter('lqr.r_diag').value) == np.diag(g.R).tolist()
        assert list(ctrl.get_parameter('gains.k').value) == np.ravel(g.K).tolist()
        q = [10.0, 10.0, 20.0, 0.5, 0.5, 0.5, 0.05, 0.05, 0.05]
        assert ctrl.set_parameters([Parameter('lqr.q_diag', value=q)])[0].successful
        assert spin_until(ex, lambda: list(ctrl.get_parameter('gains.k').value)
                          != np.ravel(g.K).tolist(), timeout_s=30)
        new_k = ctrl.get_parameter('gains.k').value
        assert list(ctrl.get_parameter('lqr.q_diag').value) == q
        assert list(ctrl.get_parameter('lqr.r_diag').value) == np.diag(g.R).tolist()
        ctrl.core.run_period(0.0, None)                     # the queued set takes over
        assert np.ravel(ctrl.core.gains.K).tolist() == list(new_k)
        manual = (np.asarray(new_k) * 1.01).tolist()
        assert ctrl.set_parameters([Parameter('gains.k', value=manual)])[0].successful
        assert spin_until(ex, lambda: list(ctrl.get_parameter('lqr.q_diag').value) == [0.0],
                          timeout_s=30)
        assert list(ctrl.get_parameter('gains.k').value) == manual
        ex.shutdown()
        ctrl.destroy_node()


def test_a_gain_design_finishing_after_destroy_leaves_the_node_alone():
    """A retune whose worker runs after destroy_node does nothing (no use of a dead handle)."""
    from trt_control.controller_node import ControllerNode

    with ros_context() as ctx:
        ctrl = ControllerNode(context=ctx)
        gains = ctrl.core.gains
        q = [10.0, 10.0, 20.0, 0.5, 0.5, 0.5, 0.05, 0.05, 0.05]
        ctrl.destroy_node()
        ctrl._retune({**ctrl.values, 'lqr.q_diag': q}, {'lqr.q_diag'})   # the late worker
        ctrl.core.run_period(0.0, None)
        assert ctrl.core.gains is gains and ctrl.tuning_errors == 0


def test_the_estimator_declares_only_the_controller_rate_it_uses():
    """Of controller.yaml's controller block the estimator uses only loop_hz (its period)."""
    from trt_control.estimator_node import EstimatorNode

    with ros_context() as ctx:
        est = EstimatorNode(context=ctx)
        declared = set(est._parameters)
        assert {n for n in declared if n.startswith('controller.')} == {'controller.loop_hz'}
        assert any(n.startswith('ekf.') for n in declared)
        assert any(n.startswith('estimator.') for n in declared)
        est.destroy_node()
