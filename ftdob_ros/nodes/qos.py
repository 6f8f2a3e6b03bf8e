"""
QoS profiles of the graph, named once and used by both ends.

Publishers of data topics are reliable with a deep KEEP_LAST history and TRANSIENT_LOCAL:
a reliable subscriber (the recorder, ``ftdob bringup``'s summary) gets every sample, and one
that matches a few samples late (a recorder started with the graph) still gets the first ones.

The graph's own subscribers (observer, controller, plant) are best effort and volatile:
- they match a driver that publishes best effort (SensorDataQoS) as well as a reliable one;
- they cost no acknowledgements: ``ftdob bench --graph --only lockstep`` went from a
  median of 5 runs 920 -> 1088 steps/s when they stopped asking for reliability;
- a sample lost on the way is recovered by the lockstep protocol itself: the plant re-sends
  the state after ``lockstep_timeout_s``, and the observer and controller answer a repeated
  stamp with the output they already computed, so lockstep stays exact. In realtime a lost
  sample is a late one; the freshest next sample replaces it.
"""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

DATA_DEPTH = 1000


def reliable_volatile(depth: int) -> QoSProfile:
    """Reliable, volatile, KEEP_LAST ``depth`` (/clock, /diagnostics)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def best_effort(depth: int) -> QoSProfile:
    """Best effort, volatile, KEEP_LAST ``depth`` (the graph's data subscribers)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


DATA_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

# subscribers of the graph (see above); a short queue is enough for nodes that keep up
DATA_SUB = best_effort(100)

# /clock in lockstep: reliable (rclpy's own TimeSource subscribes best effort, which matches)
CLOCK = reliable_volatile(100)

DIAGNOSTICS = reliable_volatile(50)

# realtime control inputs: only the newest sample matters (a backlog would only add delay)
LATEST = best_effort(1)

# realtime observer input: every sample if it keeps up, never a stale backlog
RECENT = best_effort(5)
