"""The messages robots exchange: small typed records with a fixed wire size.

Every record names its ``sender`` (a robot id).  A record is addressed either to one robot
(``to >= 0``) or to every robot within communication range (``to == BROADCAST``); in the
in-process runtime (:mod:`rendezvous.agent.runtime`) "within range" is the sensing graph
of the current step, over ROS 2 (:mod:`rendezvous.agent.ros2`) it is the topic the record
is published on.

The sizes below are those of the records' wire encoding (:func:`encode`): little-endian,
``int32`` ids and step numbers, ``float64`` weights, a one-byte kind tag first.  They
are what the message counts and byte counts of a run add up.

==================  ======================================================  ==============
record              fields                                                  size (bytes)
==================  ======================================================  ==============
``EdgeDelta``       tag, sender, to, round, count, count x (a, b, w)        17 + 16 count
``Status``          tag, sender, to, step, parent, flags                    18
``HandOver``        tag, sender, to, step, old_parent, new_parent           21
``Heartbeat``       tag, sender, to, step                                   13
==================  ======================================================  ==============

References
----------
Algorithm 1 (Sec. IV-A, edge records), Algorithm 2 (Sec. IV-C, ``p(p(u))`` and the
hand-over ``p(u) <- p(p(u))``); SEMANTICS R7 (synchronous update), R20 (Algorithm 1).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = [
    "BROADCAST",
    "EdgeDelta",
    "Status",
    "HandOver",
    "Heartbeat",
    "Message",
    "encode",
    "decode",
    "size_of",
]

#: ``to`` of a record meant for every robot within communication range
BROADCAST = -1

_HEAD = struct.Struct("<Bii")  # tag, sender, to: 9 bytes
_EDGE = struct.Struct("<iid")  # a, b, w: 16 bytes


@dataclass(frozen=True)
class EdgeDelta:
    """Algorithm 1, Step 2: the edge records a robot learnt in the previous round.

    Fields: ``sender``, ``to`` (``BROADCAST``), ``round`` (``c``: the changes
    ``L_{i,c} - L_{i,c-1}``, the whole local list in round 0), ``edges`` (a tuple of
    ``(a, b, w)`` with ``a < b`` robot ids and ``w`` the sensed distance in metres).
    Size: ``17 + 16 len(edges)`` bytes.
    """

    sender: int
    to: int
    round: int
    edges: tuple

    TAG = 1


@dataclass(frozen=True)
class Status:
    """Sent each step, before the control update, by every robot to each of its children.

    Fields: ``sender``, ``to`` (the child), ``step`` (``k``), ``parent`` (the sender's
    parent in ``T(k)``, ``-1`` for a root: the child's grandparent ``p(p(u))``, R7),
    ``flags`` (bit 0: "all my children are within SSR", i.e. the sender is not blocked,
    R8).  Size: 18 bytes.
    """

    sender: int
    to: int
    step: int
    parent: int
    flags: int

    TAG = 2
    CHILDREN_WITHIN_SSR = 1


@dataclass(frozen=True)
class HandOver:
    """Algorithm 2's hand-over ``p(u) <- p(p(u))`` (R9), sent at the end of step ``k`` to
    the old and to the new parent, who update their children lists before step ``k + 1``.

    Fields: ``sender`` (the child), ``to``, ``step`` (``k``), ``old_parent``,
    ``new_parent``.  Size: 21 bytes.
    """

    sender: int
    to: int
    step: int
    old_parent: int
    new_parent: int

    TAG = 3


@dataclass(frozen=True)
class Heartbeat:
    """"I am alive at step ``k``": broadcast every step; a neighbour that misses them for
    longer than its timeout treats the sender as a communication fault (R15-R16).

    Fields: ``sender``, ``to`` (``BROADCAST``), ``step``.  Size: 13 bytes.
    """

    sender: int
    to: int
    step: int

    TAG = 4


Message = EdgeDelta | Status | HandOver | Heartbeat

_BODY = {
    Status.TAG: (Status, struct.Struct("<iiB")),
    HandOver.TAG: (HandOver, struct.Struct("<iii")),
    Heartbeat.TAG: (Heartbeat, struct.Struct("<i")),
}


def encode(msg: Message) -> bytes:
    """The record's wire bytes (the table in the module docstring)."""
    head = _HEAD.pack(msg.TAG, msg.sender, msg.to)
    if isinstance(msg, EdgeDelta):
        body = struct.pack("<ii", msg.round, len(msg.edges))
        return head + body + b"".join(_EDGE.pack(int(a), int(b), float(w)) for a, b, w in msg.edges)
    if isinstance(msg, Status):
        return head + _BODY[Status.TAG][1].pack(msg.step, msg.parent, msg.flags)
    if isinstance(msg, HandOver):
        return head + _BODY[HandOver.TAG][1].pack(msg.step, msg.old_parent, msg.new_parent)
    return head + _BODY[Heartbeat.TAG][1].pack(msg.step)


def decode(data: bytes) -> Message:
    """Inverse of :func:`encode`."""
    tag, sender, to = _HEAD.unpack_from(data, 0)
    off = _HEAD.size
    if tag == EdgeDelta.TAG:
        rnd, count = struct.unpack_from("<ii", data, off)
        off += 8
        edges = tuple(_EDGE.unpack_from(data, off + 16 * i) for i in range(count))
        return EdgeDelta(sender, to, rnd, edges)
    cls, body = _BODY[tag]
    return cls(sender, to, *body.unpack_from(data, off))


def size_of(msg: Message) -> int:
    """Wire size in bytes (without encoding)."""
    if isinstance(msg, EdgeDelta):
        return 17 + 16 * len(msg.edges)
    return {Status: 18, HandOver: 21, Heartbeat: 13}[type(msg)]
