"""
``ftdob bringup``'s own node: what the graph says about itself, and its tracking.

It follows /diagnostics (each node's status changes, the plant's completion, how much the
recorder has recorded) and, without a recorder, joint_states and reference for the
summary's Table 1, all in its graph's namespace: /diagnostics is global, and the statuses
of another graph (another motor's namespace) are not this one's.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ftdob_ros import topics
from ftdob_ros.core.params import DEFAULT_JOINT
from ftdob_ros.core.references import at_stamps
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.core.timebase import seconds
from ftdob_ros.messages import read_joints
from ftdob_ros.messages import read_reference
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.diagnostics import level_name
from ftdob_ros.nodes.diagnostics import level_value


class Monitor:
    """The bringup's node in ``context``: status lines through ``say``, data for the summary."""

    def __init__(self, context, *, collect: bool, say=print, namespace: str = '',
                 joints=(DEFAULT_JOINT,)):
        self.node = Node('ftdob_bringup', context=context, namespace=namespace or None)
        self.joints = list(joints)
        self.namespace = self.node.get_namespace().rstrip('/')
        self.say = say
        self.levels = {}
        self.complete = None           # the plant's phase once it reports completion
        self.plant_status = {}
        self.recorder_waiting = None   # topics the recorder has no publisher for yet
        self.recorded = {}             # topic -> messages the recorder has written
        self.states = {}
        self.refs = {}
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag,
                                      qos.DIAGNOSTICS)
        if collect:
            self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_state,
                                          qos.SUMMARY)
            self.node.create_subscription(JointTrajectory, topics.REFERENCE, self._on_ref,
                                          qos.SUMMARY)

    @property
    def plant_samples(self) -> int | None:
        """Return the samples the plant has run, as its last status says."""
        return self._plant_count('samples')

    @property
    def plant_published(self) -> int | None:
        """Return the /joint_states messages the plant has sent (re-sends too)."""
        return self._plant_count(f'published {self.node.resolve_topic_name(topics.JOINT_STATES)}')

    def _plant_count(self, key):
        try:
            return int(self.plant_status[key])
        except (KeyError, ValueError):
            return None

    def _on_diag(self, msg):
        for st in msg.status:
            namespace, name = topics.split_name(st.name)
            if namespace != self.namespace:
                continue
            values = {kv.key: kv.value for kv in st.values}
            if name == 'recorder':
                if 'waiting_for' in values:
                    w = values['waiting_for']
                    self.recorder_waiting = set() if w == '-' else set(w.split(', '))
                self.recorded = {k[len('count '):]: int(v) for k, v in values.items()
                                 if k.startswith('count ')}
            if name == 'plant':
                self.plant_status = values
                phase = values.get('phase', '')
                if phase.startswith('complete'):
                    self.complete = phase
            level = level_value(st.level)
            if self.levels.get(st.name) != (level, st.message):
                self.say(f'status {st.name}: {level_name(level).upper()} {st.message}')
                self.levels[st.name] = (level, st.message)

    def _on_state(self, msg):
        values, _kind, _why = read_joints(msg, self.joints, ('position',))
        if values is not None:
            self.states[header_ns(msg)] = values[0]  # a re-sent state keeps its last value

    def _on_ref(self, msg):
        r, _kind, _why = read_reference(msg, self.joints)
        if r is not None:
            self.refs[header_ns(msg)] = r

    def tracking(self):
        """
        Return (t [s] from the first sample, {joint: e [rad]}), or None without data.

        The reference at each state's stamp as the bag reader computes it
        (``references.at_stamps``).
        """
        if not self.states or not self.refs:
            return None
        stamps = np.array(sorted(self.states), dtype=np.int64)
        ref_stamps = sorted(self.refs)
        errors = {}
        for j, joint in enumerate(self.joints):
            points = [tuple(v[j] for v in self.refs[s]) for s in ref_stamps]
            x1d, _exact = at_stamps(stamps, ref_stamps, points)
            errors[joint] = np.array([self.states[int(s)][j] for s in stamps]) - x1d
        return seconds(stamps - stamps[0]), errors
