"""Scheduled events: faults, reconnection, link failures and the start of herding.

Events are objects, one class per kind (:mod:`~rendezvous.sim.events.kinds`), registered
in :data:`EVENT_TYPES`.  A scenario lists them (``events:``); :func:`resolve_events`
turns the list into an :class:`EventSchedule` once, when the run is set up (``robot:
random`` and the mobility sinusoids are drawn there, from the run's seeded ``events``
stream, and the whole sequence is checked against the leaders, each entry by its
class), and the simulator applies each event at its step (:meth:`Event.apply`, through
the engine's :class:`EventState`).  Controllers never see an event: they only see the
tree, the masks and the task velocity the engine hands them.

Timing (R15): an event scheduled at ``t`` ("t = 25+") acts from step ``t + 1``; it is
applied at the start of that step, before the controller reads ``q(t)`` and ``T``.

References
----------
Sec. IV-C Remarks 2-3, Sec. V-F, V-G; SEMANTICS R14-R18.
"""

from .base import (
    EVENT_TYPES,
    LEADER_POLICIES,
    Event,
    EventSchedule,
    EventState,
    Herding,
    ResolveContext,
    register,
    resolve_events,
)
from .kinds import (
    CommFault,
    HerdingStart,
    LinkEvent,
    LinkFailure,
    LinkRecovery,
    MobilityFault,
    Reconnect,
    RobotEvent,
    sinusoid_error,
    wander_velocity,
)

#: every kind's name, in the order of registration
KINDS = tuple(EVENT_TYPES)
#: kinds that act on one robot
ROBOT_KINDS = tuple(k for k, c in EVENT_TYPES.items() if issubclass(c, RobotEvent))
#: kinds that change the sensing graph (Algorithm 1 re-run and regeneration, R12)
TOPOLOGY_KINDS = tuple(k for k, c in EVENT_TYPES.items() if c.changes_topology)

__all__ = [
    "KINDS",
    "ROBOT_KINDS",
    "TOPOLOGY_KINDS",
    "EVENT_TYPES",
    "LEADER_POLICIES",
    "Event",
    "EventSchedule",
    "EventState",
    "Herding",
    "ResolveContext",
    "register",
    "resolve_events",
    "RobotEvent",
    "MobilityFault",
    "CommFault",
    "Reconnect",
    "LinkEvent",
    "LinkFailure",
    "LinkRecovery",
    "HerdingStart",
    "sinusoid_error",
    "wander_velocity",
]
