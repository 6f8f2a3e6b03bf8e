"""
QoS profiles of the graph, named once and used by both ends.

The data publishers (/joint_states, /joint_commands, /reference, the estimates,
/true_disturbance) are reliable, KEEP_LAST 1000 and TRANSIENT_LOCAL: a reliable subscriber
(the recorder, ``ftdob bringup``'s summary) gets every sample as long as it stays within
1000 samples of the writer, and one that matches a few samples late (a recorder started
with the graph) still gets the first ones; one that matches a restarted node more than 1000
samples late gets the last 1000. /clock and /diagnostics are reliable and volatile.

The graph's own data subscribers (observer, controller, plant; the reference's /clock in
lockstep) are best effort and volatile,
but for the observer's command input in lockstep (below):
- they match a driver that publishes best effort (SensorDataQoS) as well as a reliable one;
- they cost no acknowledgements (``ftdob bench --graph --only layouts`` measures the
  graph's rate);
- in lockstep a lost sample is sent again, and the run stays exact (test_lockstep_loss):
  the plant re-sends the state and /clock after ``lockstep_timeout_s``, and the observer
  and controller answer a repeated stamp with the output they already computed (so the
  estimates are re-sent too); the reference re-sends a lost /reference once the clock has
  stood still for 0.1 s. The observer's command input (``input_source`` command or
  command_array) is reliable. Each loss stalls the run for up to ``lockstep_timeout_s``.
- in realtime a lost sample is a late one: after a lost estimate the controller answers the
  next state at once with the freshest estimate it has, as when the observer is late.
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

# /clock in lockstep: reliable (the reference and rclpy's own TimeSource of a node on sim
# time, the recorder's, subscribe best effort, which matches)
CLOCK = reliable_volatile(100)

DIAGNOSTICS = reliable_volatile(50)

# realtime control inputs: only the newest sample matters (a backlog would only add delay)
LATEST = best_effort(1)

# realtime observer input: every sample if it keeps up, never a stale backlog
RECENT = best_effort(5)

# lockstep observer input u (input_source command, command_array): the plant re-sends a
# state, nobody re-sends a command, so it must come reliably; volatile (no past commands)
INPUT_LOCKSTEP = reliable_volatile(DATA_DEPTH)

# bringup's summary (without a bag): every sample of the states and the reference
SUMMARY = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)

# the recorder's bookkeeping of every node's parameters
PARAMETER_EVENTS = reliable_volatile(1000)

# messages per topic the recorder may fall behind without a loss (20 s at 1 kHz)
RECORDER_DEPTH = 20000


def recorder_qos(offered) -> QoSProfile:
    """
    Return the recorder's QoS for a topic: one that matches every offered publisher QoS.

    Reliable if they all are, transient-local if they all are, KEEP_LAST RECORDER_DEPTH:
    KEEP_ALL would make reliable publishers wait for a lagging recorder, and in realtime
    that stalls the plant's timer.
    """
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    transient = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORDER_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
                      else DurabilityPolicy.VOLATILE)
