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


def reliable_volatile(depth: int) -> QoSProfile:
    """Reliable, volatile, KEEP_LAST ``depth`` (the subscribers and /clock, /diagnostics)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


DATA_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

# subscribers of the graph: reliable and volatile, so they also match a real driver that
# publishes VOLATILE; a short queue is enough for nodes that keep up
DATA_SUB = reliable_volatile(100)

# /clock in lockstep: reliable (rclpy's own TimeSource subscribes best effort, which matches)
CLOCK = reliable_volatile(100)

DIAGNOSTICS = reliable_volatile(50)

# realtime control inputs: only the newest sample matters (a backlog would only add delay)
LATEST = reliable_volatile(1)

# realtime observer input: every sample if it keeps up, never a stale backlog
RECENT = reliable_volatile(5)
