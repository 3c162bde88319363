"""The messages robots exchange: small typed records with a fixed wire size.

Every record names its ``sender`` (a robot id).  A record is addressed either to one robot
(``to >= 0``) or to ``BROADCAST``.  Who receives a broadcast depends on the record:
:class:`EdgeDelta` (Algorithm 1 flooding) is kept only by the sender's sensing neighbours
of the step; :class:`Status`, :class:`Membership` and :class:`Topology` reach every robot
in communication (a radio network wider than ``S_R``).  In the in-process runtime
(:mod:`rendezvous.agent.runtime`) the runtime delivers them so; over ROS 2
(:mod:`rendezvous.agent.ros2`) every record travels in its sender's bundle on one shared
topic and each receiver keeps what is meant for it by the same rule.

The sizes below are those of the records' wire encoding (:func:`encode`): little-endian,
``int32`` ids and step numbers, ``float64`` weights, a one-byte kind tag first.  They
are what the message counts and byte counts of a run add up.

==================  ======================================================  ==============
record              fields                                                  size (bytes)
==================  ======================================================  ==============
``EdgeDelta``       tag, sender, to, round, count, count x (a, b, w)        17 + 16 count
``Status``          tag, sender, to, step, parent, flags                    18
``HandOver``        tag, sender, to, step, old_parent, new_parent           21
``Membership``      tag, sender, to, step, root, parent                     21
``Topology``        tag, sender, to, step, kind, other, root                22
==================  ======================================================  ==============

A robot sends one :class:`Status` per step (it is also its heartbeat), its
:class:`HandOver` notices when it hands over, :class:`EdgeDelta` records while Algorithm 1
runs, and, at a scheduled topology change (Scenario 3's faults, reconnections, link
events), its :class:`Membership` and, if the event is its own, a :class:`Topology` notice.

References
----------
Algorithm 1 (Sec. IV-A, edge records), Algorithm 2 (Sec. IV-C, ``p(p(u))`` and the
hand-over ``p(u) <- p(p(u))``), Sec. IV-C Remarks 2-3 (faults); SEMANTICS R7
(synchronous update), R12 and R15-R18 (regeneration, events), R20 (Algorithm 1).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = [
    "BROADCAST",
    "EdgeDelta",
    "Status",
    "HandOver",
    "Membership",
    "Topology",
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

    Fields: ``sender``, ``to`` (``BROADCAST``: the sender's sensing neighbours),
    ``round`` (``c``: the changes ``L_{i,c} - L_{i,c-1}``, the whole local list in
    round 0), ``edges`` (a tuple of ``(a, b, w)`` with ``a < b`` robot ids and ``w`` the
    sensed distance in metres).  Size: ``17 + 16 len(edges)`` bytes.
    """

    sender: int
    to: int
    round: int
    edges: tuple

    TAG = 1


@dataclass(frozen=True)
class Status:
    """Sent at the end of every step ``k`` by every robot to every robot (``BROADCAST``),
    after its control update: its parent in ``T(k + 1)`` (after its own hand-over, if
    any), which its children of step ``k + 1`` read as their grandparent ``p(p(u))`` (R7).
    It is also the robot's heartbeat: a robot whose status stops arriving for the
    timeout is treated as a communication fault.

    Fields: ``sender``, ``to`` (``BROADCAST``), ``step`` (``k``), ``parent`` (``-1``:
    a root or an orphan), ``flags`` (bit 0: "all my children were within SSR at step
    ``k``", i.e. the sender was not blocked, R8).  Size: 18 bytes.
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
class Membership:
    """At a scheduled topology change (step ``k``), before Algorithm 1 runs again: the
    sender's group (its leader, ``root``) and its ``parent`` in ``T(k)`` before the
    regeneration, to every robot, so that each one can regenerate the affected trees as
    :func:`rendezvous.grouping.regenerate_groups` does (R12, R18).  The robots whose
    membership arrives are the robots in the graph.

    Fields: ``sender``, ``to`` (``BROADCAST``), ``step``, ``root``, ``parent``.
    Size: 21 bytes.
    """

    sender: int
    to: int
    step: int
    root: int
    parent: int

    TAG = 5


@dataclass(frozen=True)
class Topology:
    """A robot's own topology event at step ``k`` (R15-R17), to every robot: it leaves
    the graph (a mobility or communication fault: its last message), it comes back
    (reconnection), or one of its links fails or recovers (both ends send one).

    Fields: ``sender``, ``to`` (``BROADCAST``), ``step``, ``kind`` (``LEAVE``,
    ``REJOIN``, ``LINK_DOWN``, ``LINK_UP``), ``other`` (the link's other end, else -1),
    ``root`` (the sender's group: its leader before leaving, the group it rejoins, or its
    group at the link event; -1 for none): the groups whose trees are regenerated.
    Size: 22 bytes.
    """

    sender: int
    to: int
    step: int
    kind: int
    other: int
    root: int

    TAG = 6
    LEAVE, REJOIN, LINK_DOWN, LINK_UP = 0, 1, 2, 3


Message = EdgeDelta | Status | HandOver | Membership | Topology

_BODY = {
    Status.TAG: (Status, struct.Struct("<iiB")),
    HandOver.TAG: (HandOver, struct.Struct("<iii")),
    Membership.TAG: (Membership, struct.Struct("<iii")),
    Topology.TAG: (Topology, struct.Struct("<iBii")),
}
_FIELDS = {
    Status: ("step", "parent", "flags"),
    HandOver: ("step", "old_parent", "new_parent"),
    Membership: ("step", "root", "parent"),
    Topology: ("step", "kind", "other", "root"),
}
_SIZE = {cls: _HEAD.size + st.size for cls, st in _BODY.values()}


def encode(msg: Message) -> bytes:
    """The record's wire bytes (the table in the module docstring)."""
    head = _HEAD.pack(msg.TAG, msg.sender, msg.to)
    if isinstance(msg, EdgeDelta):
        body = struct.pack("<ii", msg.round, len(msg.edges))
        return head + body + b"".join(_EDGE.pack(int(a), int(b), float(w)) for a, b, w in msg.edges)
    cls = type(msg)
    return head + _BODY[msg.TAG][1].pack(*(getattr(msg, f) for f in _FIELDS[cls]))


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
    return _SIZE[type(msg)]
