"""What every event kind shares: the base class, the registry, the schedule, resolution.

An event kind is one class derived from :class:`Event` and registered with
:func:`register` (see :mod:`rendezvous.sim.events.kinds`).  The class carries

- its fields (a frozen dataclass) and :meth:`Event.to_dict` (its record in the run's
  event log),
- :meth:`Event.resolve`: the checks of one scenario entry against the run (robots,
  leaders, the state of earlier events), raising :class:`~rendezvous.errors.ScenarioError`
  with one line naming the event,
- :meth:`Event.apply`: its effect, through the narrow :class:`EventState` interface the
  engine gives it at the event's step.

:func:`resolve_events` checks what is common to every kind (a known kind, a step ``t``
within the run) and visits the entries in time order, handing each to its class.

References
----------
Sec. IV-C Remarks 2-3, Sec. V-F, V-G; SEMANTICS R14-R18.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Protocol

import numpy as np

from ...errors import ScenarioError, did_you_mean

__all__ = [
    "Event",
    "EventState",
    "ResolveContext",
    "EVENT_TYPES",
    "register",
    "EventSchedule",
    "Herding",
    "resolve_events",
    "LEADER_POLICIES",
]

LEADER_POLICIES = ("off", "elect", "merge")

#: kind name -> event class, in the order of registration
EVENT_TYPES: dict[str, type["Event"]] = {}

# keys every entry may carry, whatever its kind
_COMMON_KEYS = ("t", "kind", "label")


def register(cls: type["Event"]) -> type["Event"]:
    """Class decorator: make ``cls`` the event class of the kind ``cls.kind``."""
    if not getattr(cls, "kind", ""):
        raise TypeError(f"{cls.__name__} needs a class attribute 'kind'")
    if cls.kind in EVENT_TYPES:
        raise TypeError(f"event kind {cls.kind!r} is registered twice")
    EVENT_TYPES[cls.kind] = cls
    return cls


class EventState(Protocol):
    """The engine's state as an event sees it at its step (R15): what an event may do.

    The engine (:class:`~rendezvous.sim.engine.Simulation`) gives one object with these
    methods to every event of a step; the trees of the groups the calls touched are
    regenerated after the step's last event (R12).
    """

    def is_active(self, robot: int) -> bool:
        """Whether the robot is in the graph (neither faulty nor disconnected)."""

    def is_disconnected(self, robot: int) -> bool:
        """Whether the robot has a communication fault (R17)."""

    def remove_robot(self, robot: int) -> None:
        """Take the robot out of the graph and its tree; a leader's group elects a new
        leader or merges (``faults.leader_policy``, R18)."""

    def set_wandering(self, robot: int, t: int, omega, phase) -> None:
        """Move the (removed) robot along the R16 sinusoid from step ``t + 1``."""

    def set_disconnected(self, robot: int) -> None:
        """Mark the (removed) robot disconnected: it stands still (R17)."""

    def readmit_robot(self, robot: int) -> None:
        """Put a disconnected robot back into the graph, in the group it left (R17)."""

    def set_link(self, i: int, j: int, up: bool) -> None:
        """Take the edge ``(i, j)`` out of (``up=False``) or back into ``A(k)``."""

    def start_herding(self, leaders) -> None:
        """Start herding for the groups of these initial leaders (``None``: every group
        with a goal, R14)."""


@dataclass
class ResolveContext:
    """What :meth:`Event.resolve` checks an entry against, and the state the entries
    before it (in time order) left.

    Attributes
    ----------
    n_robots : int
    leaders : list of int
        The initial leaders ``D``, in group order.
    k_max : int or None
    rng : numpy Generator
        Draws ``robot: random`` and the mobility sinusoids, in time order.
    leader_policy : str
    herding_groups : list of int
        Groups with a herding goal.
    named : set of int
        Robots named by id by any robot event (never drawn at random).
    used_random : set of int
        Robots drawn so far.
    labels : dict
        Label -> robot, of the robot events so far.
    robot_state : dict
        Robot -> ``"mobility"`` / ``"comm"``: the faults in force.
    failed_links : set of (int, int)
        Links down.
    """

    n_robots: int
    leaders: list
    k_max: int | None
    rng: np.random.Generator
    leader_policy: str = "off"
    herding_groups: list = field(default_factory=list)
    named: set = field(default_factory=set)
    used_random: set = field(default_factory=set)
    labels: dict = field(default_factory=dict)
    robot_state: dict = field(default_factory=dict)
    failed_links: set = field(default_factory=set)

    @property
    def leader_set(self) -> set:
        return set(self.leaders)


@dataclass(frozen=True)
class Event:
    """One resolved event (the base of every kind).

    Attributes
    ----------
    t : int
        Scheduled time; the event acts from step ``t + 1`` (R15).
    label : str or None
    index : int
        Position in the scenario's list.
    kind : str
        The kind's name (a class attribute).
    changes_topology : bool
        Whether the event changes the sensing graph, so that the engine re-runs
        Algorithm 1 and regenerates the trees after it (a class attribute, R12).
    reads : tuple of str
        The entry's keys this kind reads besides ``t``, ``kind`` and ``label`` (a class
        attribute).
    """

    t: int
    label: str | None = None
    index: int = 0

    kind: ClassVar[str] = ""
    changes_topology: ClassVar[bool] = True
    reads: ClassVar[tuple[str, ...]] = ()

    @property
    def step(self) -> int:
        """First step the event acts on (R15)."""
        return self.t + 1

    def details(self) -> dict:
        """The kind's own entries of :meth:`to_dict` (between ``kind`` and ``label``)."""
        return {}

    def to_dict(self) -> dict:
        """The event's record in the run's event log (``events`` in the JSON summary)."""
        d: dict = {"index": self.index, "t": self.t, "step": self.step, "kind": self.kind}
        d.update(self.details())
        if self.label is not None:
            d["label"] = self.label
        return d

    @classmethod
    def resolve(cls, spec, *, t: int, index: int, where: str, ctx: ResolveContext) -> "Event":
        """Check one scenario entry and return the resolved event.

        ``where`` names the entry in messages (``events[2] (comm_fault at t = 50)``);
        ``ctx`` is updated with the state the event leaves.
        """
        raise NotImplementedError

    def apply(self, state: EventState, k: int) -> bool:
        """Act on the engine at step ``k``; ``False`` when the event had nothing to act on
        (it is then not logged)."""
        raise NotImplementedError


def spec_get(spec, key, default=None):
    """``spec[key]`` of a mapping or an attribute of a config model."""
    if isinstance(spec, Mapping):
        return spec.get(key, default)
    return getattr(spec, key, default)


def _spec_keys(spec) -> list[str]:
    if isinstance(spec, Mapping):
        return [k for k, v in spec.items() if v is not None]
    dump = getattr(spec, "model_dump", None)
    return [k for k, v in dump().items() if v is not None] if dump else []


@dataclass(frozen=True)
class Herding:
    """Herding goals (R14): ``goals[m]`` for group ``m`` (NaN row: no goal), gain ``k_p``."""

    goals: np.ndarray
    gain: float = 1.0

    @property
    def groups(self) -> np.ndarray:
        return np.flatnonzero(np.isfinite(self.goals).all(axis=1))


@dataclass(frozen=True)
class EventSchedule:
    """Events sorted by step (stable), with the steps at which something happens.

    ``steps`` is precomputed so that the engine's loop pays one integer comparison per
    step when no event is due.
    """

    events: tuple[Event, ...] = ()
    leader_policy: str = "off"
    steps: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.intp))

    def __post_init__(self):
        ev = tuple(sorted(self.events, key=lambda e: e.t))  # stable: list order within t
        object.__setattr__(self, "events", ev)
        object.__setattr__(
            self, "steps", np.unique(np.array([e.step for e in ev], dtype=np.intp))
        )
        if self.leader_policy not in LEADER_POLICIES:
            raise ScenarioError(
                f"faults.leader_policy must be one of {', '.join(LEADER_POLICIES)}, "
                f"got {self.leader_policy!r}"
            )

    def __len__(self) -> int:
        return len(self.events)

    def at(self, step: int) -> tuple[Event, ...]:
        return tuple(e for e in self.events if e.step == step)

    @property
    def last_step(self) -> int:
        """Step of the last event (0 without events); a run cannot stop before it (R17)."""
        return int(self.steps[-1]) if self.steps.size else 0

    def to_list(self) -> list[dict]:
        return [e.to_dict() for e in self.events]


def resolve_events(
    specs: Sequence,
    *,
    n_robots: int,
    leaders: Sequence[int],
    k_max: int | None = None,
    rng: np.random.Generator | None = None,
    leader_policy: str = "off",
    herding_groups: Sequence[int] = (),
) -> EventSchedule:
    """Turn event specifications into a checked :class:`EventSchedule`.

    Parameters
    ----------
    specs : sequence of mappings (or :class:`~rendezvous.scenarios.config.EventConfig`)
        Keys ``t``, ``kind``, and by kind ``robot`` (an id or ``"random"``),
        ``robot_of`` (the label of an earlier robot event), ``link: [i, j]``,
        ``leaders`` (``herding_start``), ``omega`` and ``phase`` (``mobility_fault``),
        ``label``.
    n_robots : int
    leaders : sequence of int
        The initial leaders ``D``, in group order.
    k_max : int, optional
        Events must act within the run: ``t < k_max``.
    rng : numpy Generator
        Draws ``robot: random`` (uniform among non-leaders not named by any other robot
        event) and the sinusoids of mobility faults, in time order (ties in list
        order); the events are checked in that order too.
    leader_policy : {"off", "elect", "merge"}
        Faults on leaders are refused with ``off`` (the paper's setting).
    herding_groups : sequence of int
        Groups that have a herding goal (for ``herding_start``).

    Raises
    ------
    ScenarioError
        One clear message naming the event: unknown robot, a fault on a leader while
        leader faults are off, a step beyond ``k_max``, a reconnection of a robot that
        is not disconnected, a second fault on a faulty robot, an unknown label, a link
        that is not a pair of distinct robots, a key the kind does not read, ...

    Examples
    --------
    >>> s = resolve_events([{"t": 25, "kind": "comm_fault", "robot": 3},
    ...                     {"t": 100, "kind": "reconnect", "robot": 3}],
    ...                    n_robots=5, leaders=[0], k_max=1000)
    >>> s.steps.tolist(), s.last_step
    ([26, 101], 101)
    >>> [type(e).__name__ for e in s.events]
    ['CommFault', 'Reconnect']
    """
    if rng is None:
        rng = np.random.default_rng(0)
    kinds = tuple(EVENT_TYPES)
    specs = list(specs or [])
    robot_kinds = {k for k, c in EVENT_TYPES.items() if "robot" in c.reads}
    ctx = ResolveContext(
        n_robots=int(n_robots),
        leaders=[int(x) for x in leaders],
        k_max=k_max,
        rng=rng,
        leader_policy=leader_policy,
        herding_groups=list(herding_groups),
        named={int(spec_get(s, "robot")) for s in specs
               if spec_get(s, "kind") in robot_kinds
               and isinstance(spec_get(s, "robot"), (int, np.integer))},
    )
    for idx, s in enumerate(specs):
        t = spec_get(s, "t")
        kind = spec_get(s, "kind")
        if kind not in EVENT_TYPES:
            raise ScenarioError(
                f"events[{idx}]: unknown kind {kind!r}{did_you_mean(str(kind), kinds)}; "
                f"use one of {', '.join(kinds)}"
            )
        if not isinstance(t, (int, np.integer)) or isinstance(t, bool) or t < 0:
            raise ScenarioError(f"events[{idx}] ({kind} at t = {t}): t must be a non-negative integer step")
    # the checks follow time, not the order of the file (ties: file order)
    order = sorted(range(len(specs)), key=lambda i: (int(spec_get(specs[i], "t")), i))
    out = []
    for idx in order:
        s = specs[idx]
        t = int(spec_get(s, "t"))
        cls = EVENT_TYPES[spec_get(s, "kind")]
        where = f"events[{idx}] ({cls.kind} at t = {t})"
        if k_max is not None and t >= k_max:
            raise ScenarioError(
                f"{where}: acts from step {t + 1} (R15), beyond k_max = {k_max}; "
                f"use t <= {k_max - 1}"
            )
        for key in _spec_keys(s):
            if key not in _COMMON_KEYS and key not in cls.reads:
                raise ScenarioError(f"{where}: '{key}' is not read by a {cls.kind} event")
        out.append(cls.resolve(s, t=t, index=idx, where=where, ctx=ctx))
    return EventSchedule(tuple(out), leader_policy)
