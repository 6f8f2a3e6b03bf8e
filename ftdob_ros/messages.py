"""
Reading and stamping the graph's messages, whichever library made them.

The nodes get rclpy messages, the bag reader gets rosbags messages and the tests build
their own; all have the same fields, and each kind of message is checked here once, so a
sample the controller refuses is also the one the bag reader leaves out. No rclpy import.

A check returns ``(values, kind, reason)``: the values, or None with the kind of the
rejection (one of :data:`KINDS`, counted per topic in /diagnostics) and a reason to log.
"""

from __future__ import annotations

import math

from ftdob_ros.core import _num
from ftdob_ros.core.timebase import ns_to_stamp

# the kinds of rejected messages (the diagnostics keys 'rejected <topic>: <kind>')
NON_FINITE = 'non-finite value'
EMPTY = 'empty arrays'
WRONG_JOINT = 'wrong joint name'
MISMATCHED = 'mismatched arrays'
MALFORMED = 'malformed message'
KINDS = (NON_FINITE, EMPTY, WRONG_JOINT, MISMATCHED, MALFORMED)


def finite(*values) -> bool:
    """Tell whether every value (a number, or an array of them) is finite."""
    return all(_num.finite(v) for v in values)


def set_stamp(header, ns: int):
    """Write integer nanoseconds into a header's stamp."""
    stamp = header.stamp
    stamp.sec, stamp.nanosec = ns_to_stamp(ns)


def read_joints(msg, joints, fields=('position', 'velocity')):
    """
    Return the named fields of the given joints of a JointState, checked.

    The message may carry more joints, in any order: each is picked by name. Returns
    (values, kind, reason): values a tuple (one per field) of tuples of floats (one per
    joint, in the order of ``joints``), or None with the rejection kind and reason (no
    names, a joint missing, arrays not one entry per name, non-finite).
    """
    names = msg.name
    n = len(names)
    if not n:
        return None, EMPTY, 'the name array is empty'
    # the usual message names exactly the joints, in order: no search (called per sample)
    index = None if n == len(joints) and list(names) == list(joints) \
        else _index(list(names), joints)
    if isinstance(index, str):
        return None, WRONG_JOINT, index
    arrays = [getattr(msg, f) for f in fields]
    for f, arr in zip(fields, arrays):
        if len(arr) != n:
            return None, MISMATCHED, f'{f} has {len(arr)} entries for {n} names'
    values = tuple(tuple(map(float, arr)) if index is None else
                   tuple([float(arr[i]) for i in index]) for arr in arrays)
    for f, v in zip(fields, values):
        if not all(map(math.isfinite, v)):
            return None, NON_FINITE, f'{f} {v}'
    return values, '', ''


def _index(names, joints):
    """Return the index of each joint in ``names``, or the reason one is missing."""
    try:
        return [names.index(j) for j in joints]
    except ValueError:
        missing = [j for j in joints if j not in names]
        return (f'no joint {", ".join(map(repr, missing))} (names: '
                f'{", ".join(names)})')


def read_joint(msg, joint_name: str, fields=('position', 'velocity')):
    """
    Return the named fields of one joint of a JointState, checked (:func:`read_joints`).

    Returns (values, kind, reason): values a tuple of floats, one per field.
    """
    values, kind, why = read_joints(msg, (joint_name,), fields)
    return (None if values is None else tuple(v[0] for v in values)), kind, why


def read_reference(msg, joints):
    """
    Return (x1d, x1d', x1d'') of the given joints of a reference, checked.

    A reference (trajectory_msgs/JointTrajectory) is one point with a position, a velocity
    and an acceleration per joint: the controller's law (35) needs all three, and a missing
    derivative is not zero. Joints are picked by ``joint_names``; a message without names
    is read as one joint's. Returns (values, kind, reason) as :func:`read_joints` does:
    values (positions, velocities, accelerations), each a tuple of floats per joint.
    """
    if len(msg.points) != 1:
        return None, MALFORMED, f'{len(msg.points)} points (expected one)'
    p = msg.points[0]
    names = list(msg.joint_names)
    if names:
        missing = [j for j in joints if j not in names]
        if missing:
            return None, WRONG_JOINT, (f'no joint {", ".join(map(repr, missing))} (names: '
                                       f'{", ".join(names)})')
        index = [names.index(j) for j in joints]
    elif len(joints) == 1:
        index = [0]
    else:
        return None, MALFORMED, 'no joint_names for several joints'
    size = max(index) + 1
    if len(p.positions) < size or len(p.velocities) < size or len(p.accelerations) < size:
        return None, MALFORMED, ('the point needs positions, velocities and accelerations '
                                 'for every joint')
    r = tuple(tuple(float(arr[i]) for i in index)
              for arr in (p.positions, p.velocities, p.accelerations))
    if not all(finite(*v) for v in r):
        return None, NON_FINITE, f'reference {r}'
    return r, '', ''
