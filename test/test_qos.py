"""
The graph's QoS as a driver meets it: the observer hears a best-effort (SensorDataQoS)
/joint_states publisher, and the graph's own publishers stay reliable and transient-local
(a recorder gets every sample, the first ones too).
"""

import pytest
from geometry_msgs.msg import AccelStamped
from rclpy.qos import DurabilityPolicy
from rclpy.qos import qos_profile_sensor_data
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState

from ftdob_ros.core.timebase import header_ns
from ftdob_ros.graph import config
from ftdob_ros.graph.bringup import apply_overrides
from ftdob_ros.nodes import common
from graph_helpers import Graph
from graph_helpers import ProbeNode

pytestmark = pytest.mark.graph


def test_observer_hears_a_best_effort_driver(tmp_path, domain_id):
    params = apply_overrides(config.scenario_node_params('dc_motor', 'ftdob'), lockstep=False,
                             duration=0.0)
    g = Graph(tmp_path, domain_id, params, record=False)
    g.start('observer')
    probe = ProbeNode('qos_test_driver')
    node = probe.node
    stamps = []
    node.create_subscription(AccelStamped, '/disturbance_estimate',
                             lambda m: stamps.append(header_ns(m)), 10)
    pub = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    try:
        probe.spin_until(pub.get_subscription_count, 20.0)
        subs = node.get_subscriptions_info_by_topic('/joint_states')
        assert [s.qos_profile.reliability for s in subs] == [ReliabilityPolicy.BEST_EFFORT]
        sent = []
        for k in range(200):   # 2 s of a 100 Hz driver
            msg = JointState(name=['motor_joint'], position=[1e-3 * k], velocity=[0.1],
                             effort=[0.5])
            stamp = node.get_clock().now().nanoseconds
            common.set_stamp(msg.header, stamp)
            pub.publish(msg)
            sent.append(stamp)
            probe.executor.spin_once(timeout_sec=0.01)
        probe.spin_until(lambda: len(stamps) >= len(sent), 2.0)
        assert len(stamps) > 0.9 * len(sent), \
            f'{len(stamps)} estimates for {len(sent)} states:\n' + '\n'.join(g.log('observer'))
        assert set(stamps) <= set(sent)   # each estimate carries the stamp of its state
        offered = node.get_publishers_info_by_topic('/disturbance_estimate')
        assert [(p.qos_profile.reliability, p.qos_profile.durability) for p in offered] == \
            [(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)]
    finally:
        probe.close()
        codes = g.stop_all()
    assert codes == {'observer': 0}
