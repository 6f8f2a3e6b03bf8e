"""
QoS profiles of the graph, named once and used by both ends.

Data topics are reliable (lockstep must not lose a sample) with a deep KEEP_LAST history so
a recorder that lags behind for a moment can still be served, and TRANSIENT_LOCAL so a
subscriber that matches a few samples late (a recorder started with the graph) still gets
the first ones. Subscribers that ask for VOLATILE (ros2 topic echo, a driver's tools) match
these publishers too.
"""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

DATA_DEPTH = 1000

DATA_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

# subscribers of the graph: reliable and volatile, so they also match a real driver that
# publishes VOLATILE; a short queue is enough for nodes that keep up
DATA_SUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

# /clock in lockstep: reliable (rclpy's own TimeSource subscribes best effort, which matches)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)

DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

# realtime control inputs: only the newest sample matters (a backlog would only add delay)
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

# realtime observer input: every sample if it keeps up, never a stale backlog
RECENT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
