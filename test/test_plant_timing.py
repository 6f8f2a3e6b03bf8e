"""The realtime plant's late-command accounting, on a scripted clock (no timer runs)."""

import rclpy
from rclpy.context import Context
from sensor_msgs.msg import JointState

from ftdob_ros.nodes import common
from ftdob_ros.nodes.plant import PlantNode


def test_late_commands_are_counted_and_split_by_the_tick_before(domain_id, monkeypatch):
    now = [0]
    monkeypatch.setattr(common, 'now_steady_ns', lambda: now[0])
    ctx = Context()
    rclpy.init(context=ctx, args=['--ros-args', '-p', 'lockstep:=false',
                                  '-p', 'start_subscribers:=0', '-p', 'rate_hz:=500.0'])
    plant = PlantNode(context=ctx)
    try:
        period = plant.dt_ns
        assert period == 2_000_000

        def tick_at(ns):
            now[0] = ns
            plant._tick()

        def answer():
            msg = JointState(name=[plant.joint], effort=[0.1])
            common.set_stamp(msg.header, plant.stamp_ns)
            plant._on_command(msg)

        tick_at(0)                        # start: sample 0 goes out
        tick_at(period)                   # sample 0 unanswered after a full period: late
        answer()
        tick_at(2 * period)               # answered in time
        answer()
        tick_at(3 * period + 3 * period // 4)    # this tick woke late; answered in time
        tick_at(4 * period)               # a quarter period later, unanswered: late, and
        #                                   right after a tick that woke late
        answer()
        tick_at(5 * period)               # in time
        tick_at(5 * period + 3 * period // 4)    # unanswered after 3/4 of a period: late,
        #                                   but the tick before was on time
        s = plant.stats()
        assert (s['ticks'], plant.late, plant.late_after_late_tick) == (6, 3, 1)
        assert (s['late_fraction'], s['late_after_late_tick_fraction']) == (0.5, 1 / 6)
    finally:
        plant.destroy_node()
        rclpy.try_shutdown(context=ctx)
