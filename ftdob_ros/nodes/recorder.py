"""
``recorder``: records topics of the graph into a rosbag2 bag (mcap or sqlite3).

It writes the bag itself, with the rosbags library, for ``ros2 bag info/play``, Foxglove
and PlotJuggler.

Each topic is subscribed once a publisher appears, with QoS compatible with all of its
publishers (reliable if they all are, transient-local if they all are) and a deep KEEP_LAST
queue (``qos.recorder_qos``). Messages are written as the raw CDR
bytes that arrived (header stamps intact) with the receive time of the node's clock (sim
time in lockstep). The publishers' offered QoS and the message definitions go into the
bag's metadata; the run's configuration (``run_config`` from ftdob bringup, and every node
parameter seen on /parameter_events, with observer_type changes) into its custom metadata.

SIGINT and SIGTERM drain what has arrived and close the bag (metadata.yaml written); a
killed recorder leaves data flushed every ``flush_period_s`` that ``ftdob analyze`` recovers.
"""

from __future__ import annotations

import datetime
import importlib
import json
import time

from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import parameter_value_to_python

from ftdob_ros import topics
from ftdob_ros.bag.writer import BagWriter
from ftdob_ros.core import builders
from ftdob_ros.core import params as P
from ftdob_ros.core.timebase import ns_to_stamp
from ftdob_ros.errors import BagError
from ftdob_ros.nodes import clocks
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.diagnostics import ERROR
from ftdob_ros.nodes.graph_node import GraphNode


def message_class(msgtype: str):
    """Return the Python class of 'pkg/msg/Type'."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def to_rosbags_qos(profile):
    """Return an rclpy QoSProfile as rosbags' Qos (what metadata.yaml stores)."""
    from rosbags.interfaces import Qos
    from rosbags.interfaces import QosDurability
    from rosbags.interfaces import QosHistory
    from rosbags.interfaces import QosLiveliness
    from rosbags.interfaces import QosReliability
    from rosbags.interfaces import QosTime

    def t(d):
        ns = d.nanoseconds
        return QosTime(*ns_to_stamp(ns))

    return Qos(QosHistory(int(profile.history)), profile.depth,
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               t(profile.deadline), t(profile.lifespan), QosLiveliness(int(profile.liveliness)),
               t(profile.liveliness_lease_duration), profile.avoid_ros_namespace_conventions)


class RecorderNode(GraphNode):
    """
    Bag recorder node; see the module docstring.

    SIGINT and SIGTERM are handled by the node's main (``own_signals``), not by rclpy, so
    that the messages already received are drained into the bag before it is closed.
    """

    kind = 'recorder'
    own_signals = True
    startup_errors = (OSError, BagError)

    def _setup(self):
        self.writer = None
        self.received = 0
        # the namespace as the topics resolve in it ('' for the root)
        self.namespace = self.get_namespace().rstrip('/')

    def _configure(self):
        out = self.params['output'] or \
            f'bag_{datetime.datetime.now().strftime("%Y%m%d_%H%M%S")}'
        custom = {topics.META_NAMESPACE: self.namespace}
        self.run_config = json.loads(self.params['run_config']) if self.params['run_config'] \
            else {}
        if self.run_config:
            custom[topics.META_RUN_CONFIG] = json.dumps(self.run_config, sort_keys=True)
            obs = self.run_config.get('parameters', {}).get('observer', {})
            if 'observer_type' in obs:
                custom[topics.META_OBSERVER_TYPE] = obs['observer_type']
            ref = self.run_config.get('parameters', {}).get('reference')
            if ref:
                period = builders.reference_period(ref)
                if period:
                    custom[topics.META_PERIOD] = repr(period)
        self.writer = BagWriter(out, storage=self.params['storage'],
                                flush_period_s=self.params['flush_period_s'], custom=custom,
                                namespace=self.namespace)
        self.pending = list(dict.fromkeys(self.params['topics']))
        # node -> {param: value}: from run_config, then as seen on /parameter_events
        self.node_params = {n: dict(p) for n, p in
                            self.run_config.get('parameters', {}).items()}
        self.observer_changes = []    # [t_ns, observer_type]
        initial = self.node_params.get('observer', {}).get('observer_type')
        if initial:
            self.observer_changes.append([self.ros_now(), initial])
        # bookkeeping goes on while inactive: bringup waits for the recorder to be
        # subscribed before it activates the graph, and every node's parameters count
        self.subscription(ParameterEvent, topics.PARAMETER_EVENTS, self._on_param_event,
                          qos.PARAMETER_EVENTS, always=True)
        self.timer(0.05, self._discover, clock=clocks.steady_clock(), always=True)
        self.timer(self.params['flush_period_s'],
                   lambda: self._store('flush the bag', self.writer.flush),
                   clock=clocks.steady_clock(), always=True)
        self._discover()
        self.get_logger().info(f'recording {", ".join(self.pending)} to {self.writer.path} '
                               f'({self.params["storage"]})')

    def _discover(self):
        for topic in list(self.pending):
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = topics.MSG_TYPES.get(topic) or infos[0].topic_type
            # the one name the topic goes by here: namespace and remaps applied, as the
            # publishers' lookup above and the subscription below resolve it
            name = self.resolve_topic_name(topic)
            try:
                cls = message_class(msgtype)
                self.writer.add_topic(name, msgtype, [to_rosbags_qos(i.qos_profile)
                                                      for i in infos])
            except (ValueError, ImportError, AttributeError) as err:
                self.throttle.warn(f'type {topic}', f'cannot record {name} ({msgtype}): {err}')
                continue
            except BagError as err:
                self._storage_failed(f'add {name}', err)
                continue
            self.subscription(
                cls, topic, lambda raw, t=name: self._on_message(t, raw),
                qos.recorder_qos([i.qos_profile for i in infos]), raw=True)
            self.pending.remove(topic)
            self.get_logger().info(f'recording {name} ({msgtype}) from {len(infos)} '
                                   f'publisher(s)')
            self.diag.publish()  # bringup waits for the recorder to be subscribed

    def _activate(self):
        self.diag.set_phase(f'recording to {self.writer.path}')

    def _deactivate(self):
        self._store('flush the bag', self.writer.flush)   # (a paused recording is durable)

    def _release(self):
        # cleanup and shutdown transitions: the bag is closed if it can be, and what the
        # node made is released whatever the storage says
        try:
            self._close()
        except BagError as err:
            self._storage_failed('close the bag', err)
        finally:
            super()._release()

    def _on_message(self, topic, raw):
        if self._store(f'write {topic}', self.writer.write, topic,
                       self.ros_now(), raw):
            self.received += 1
            self.diag.count_in(topic)

    def _store(self, what, action, *args) -> bool:
        """Run a writer action; tell whether it worked (a failure is an error status)."""
        try:
            action(*args)
        except BagError as err:
            self._storage_failed(what, err)
            return False
        return True

    def _storage_failed(self, what, err):
        # the storage failed (a full disk, a removed directory): an error status and a
        # throttled warning, while the node stays up for what can still be done
        self.diag.fault('storage', ERROR, f'cannot {what}: {err}')
        self.throttle.warn('storage', f'cannot {what}: {err}')

    def _on_param_event(self, event: ParameterEvent):
        namespace, node = topics.split_name(event.node)
        if namespace != self.namespace:
            return  # another graph's node (another motor's, under its own namespace)
        values = self.node_params.setdefault(node, {})
        for p in list(event.new_parameters) + list(event.changed_parameters):
            value = parameter_value_to_python(p.value)
            if node == 'observer' and p.name == 'observer_type' and \
                    values.get('observer_type') != value:
                t = self.ros_now()
                self.observer_changes.append([t, value])
                if topics.META_OBSERVER_TYPE not in self.writer.custom:
                    self._store('write the metadata', self.writer.set_custom,
                                topics.META_OBSERVER_TYPE, value)
            values[p.name] = value
        if node == 'reference' and topics.META_PERIOD not in self.writer.custom:
            try:
                period = builders.reference_period({k: v for k, v in values.items()
                                                    if k in P.spec_map('reference')})
            except ValueError:
                period = None
            if period:
                self._store('write the metadata', self.writer.set_custom, topics.META_PERIOD,
                            repr(period))

    def status(self):
        out = {'bag': str(self.writer.path), 'messages': self.received,
               'waiting_for': ', '.join(self.pending) or '-'}
        out.update({f'count {t}': n for t, n in self.writer.counts.items()})
        return out

    def drain(self, executor):
        """
        Take what has arrived before closing.

        Until nothing comes for 0.15 s, for 2 s at most (a graph that keeps publishing must
        not keep the recorder from closing).
        """
        last, t_end = -1, time.monotonic() + 2.0
        while self.received != last and time.monotonic() < t_end:
            last = self.received
            for _ in range(3):
                executor.spin_once(timeout_sec=0.05)

    def shutdown(self):
        """Store the parameters seen and close the bag (writes metadata.yaml)."""
        super().shutdown()
        self._close()

    def _close(self):
        """Close the bag with the metadata gathered (BagError if the storage cannot)."""
        if self.writer is None or self.writer.closed:
            return
        # (a sidecar that cannot be written keeps the value for metadata.yaml all the same)
        if self.node_params:
            self._store('write the metadata', self.writer.set_custom, topics.META_PARAMETERS,
                        json.dumps(self.node_params, sort_keys=True, default=str))
        if len(self.observer_changes) > 1:
            self._store('write the metadata', self.writer.set_custom,
                        topics.META_OBSERVER_CHANGES, json.dumps(self.observer_changes))
        self.writer.close()
        counts = ', '.join(f'{t}: {n}' for t, n in self.writer.counts.items())
        print(f'[INFO] [recorder]: closed {self.writer.path} ({counts})', flush=True)


main = RecorderNode.main

if __name__ == '__main__':
    main()
