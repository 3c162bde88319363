"""Scheduled events: faults, reconnection, link failures and the start of herding.

Events are data.  A scenario lists them (``events:``), :func:`resolve_events` turns the
list into an :class:`EventSchedule` once, when the run is set up (``robot: random`` is
drawn there, from the run's seeded ``events`` stream, and the whole sequence is checked
against the leaders), and the simulator applies each event at its step.  Controllers
never see an event: they only see the tree, the masks and the task velocity the engine
hands them.

Timing (R15): an event scheduled at ``t`` ("t = 25+") acts from step ``t + 1``; it is
applied at the start of that step, before the controller reads ``q(t)`` and ``T``.

Kinds
-----
``mobility_fault`` (R16)
    The robot leaves the graph and its tree and follows a seeded sinusoid
    ``v = (S_m / sqrt 2) [sin(w0 tau + phi0), sin(w1 tau + phi1)]``,
    ``tau = (k - t - 1) dt``, ``w ~ U(0.5, 2) rad/s``, ``phi ~ U(0, 2 pi)``, reflected at
    the arena walls.  Excluded from ``L``, ``D_sum`` and the stop from then on.
``comm_fault`` / ``reconnect`` (R17)
    The robot is removed from the graph and stands still; on reconnection it re-enters
    the graph and its group's tree is regenerated (or it is re-grouped, R18).
``link_failure`` / ``link_recovery``
    One edge ``(i, j)`` is removed from (restored to) the sensing graph ``A(k)``.
``herding_start`` (R14)
    The herding leaders (all, or those named in ``leaders``) start toward their goals.

Every event but ``herding_start`` changes the topology: the engine re-runs Algorithm 1
on the new graph and regenerates the affected trees (R12).

References
----------
Sec. IV-C Remarks 2-3, Sec. V-F, V-G; SEMANTICS R14-R18.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ScenarioError, did_you_mean

__all__ = [
    "KINDS",
    "ROBOT_KINDS",
    "TOPOLOGY_KINDS",
    "Event",
    "EventSchedule",
    "Herding",
    "resolve_events",
    "wander_velocity",
    "LEADER_POLICIES",
]

KINDS = (
    "mobility_fault",
    "comm_fault",
    "reconnect",
    "link_failure",
    "link_recovery",
    "herding_start",
)
ROBOT_KINDS = ("mobility_fault", "comm_fault", "reconnect")
LINK_KINDS = ("link_failure", "link_recovery")
TOPOLOGY_KINDS = ROBOT_KINDS + LINK_KINDS
LEADER_POLICIES = ("off", "elect", "merge")


@dataclass(frozen=True)
class Event:
    """One resolved event.

    Attributes
    ----------
    t : int
        Scheduled time; the event acts from step ``t + 1`` (R15).
    kind : str
        One of :data:`KINDS`.
    robot : int
        The robot (robot events), else ``-1``.
    link : (int, int) or None
        The edge (link events).
    leaders : tuple of int or None
        ``herding_start``: the leaders that start (``None``: every herding leader).
    omega, phase : (float, float) or None
        ``mobility_fault``: the sinusoid's angular rates (rad/s) and phases.
    label : str or None
    index : int
        Position in the scenario's list.
    """

    t: int
    kind: str
    robot: int = -1
    link: tuple[int, int] | None = None
    leaders: tuple[int, ...] | None = None
    omega: tuple[float, float] | None = None
    phase: tuple[float, float] | None = None
    label: str | None = None
    index: int = 0

    @property
    def step(self) -> int:
        """First step the event acts on (R15)."""
        return self.t + 1

    @property
    def changes_topology(self) -> bool:
        return self.kind in TOPOLOGY_KINDS

    def to_dict(self) -> dict:
        d: dict = {"index": self.index, "t": self.t, "step": self.step, "kind": self.kind}
        if self.kind in ROBOT_KINDS:
            d["robot"] = self.robot
        if self.link is not None:
            d["link"] = list(self.link)
        if self.kind == "herding_start":
            d["leaders"] = None if self.leaders is None else list(self.leaders)
        if self.omega is not None:
            d["omega"] = list(self.omega)
            d["phase"] = list(self.phase)
        if self.label is not None:
            d["label"] = self.label
        return d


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


def _get(spec, key, default=None):
    if isinstance(spec, Mapping):
        return spec.get(key, default)
    return getattr(spec, key, default)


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
        ``leaders`` (``herding_start``), ``label``.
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
        that is not a pair of distinct robots, ...

    Examples
    --------
    >>> s = resolve_events([{"t": 25, "kind": "comm_fault", "robot": 3},
    ...                     {"t": 100, "kind": "reconnect", "robot": 3}],
    ...                    n_robots=5, leaders=[0], k_max=1000)
    >>> s.steps.tolist(), s.last_step
    ([26, 101], 101)
    """
    if rng is None:
        rng = np.random.default_rng(0)
    leaders = [int(x) for x in leaders]
    lead = set(leaders)
    n = int(n_robots)
    specs = list(specs or [])
    named = {int(_get(s, "robot")) for s in specs
             if _get(s, "kind") in ROBOT_KINDS and isinstance(_get(s, "robot"), (int, np.integer))}
    used_random: set[int] = set()
    labels: dict[str, int] = {}
    state: dict[int, str] = {}  # robot -> "mobility" | "comm" (static state machine)
    failed_links: set[tuple[int, int]] = set()
    out = []
    for idx, s in enumerate(specs):
        t = _get(s, "t")
        kind = _get(s, "kind")
        if kind not in KINDS:
            raise ScenarioError(
                f"events[{idx}]: unknown kind {kind!r}{did_you_mean(str(kind), KINDS)}; "
                f"use one of {', '.join(KINDS)}"
            )
        if not isinstance(t, (int, np.integer)) or isinstance(t, bool) or t < 0:
            raise ScenarioError(f"events[{idx}] ({kind} at t = {t}): t must be a non-negative integer step")
    # the state machine below follows time, not the order of the file (ties: file order)
    order = sorted(range(len(specs)), key=lambda i: (int(_get(specs[i], "t")), i))
    for idx in order:
        s = specs[idx]
        t = int(_get(s, "t"))
        kind = _get(s, "kind")
        where = f"events[{idx}] ({kind} at t = {t})"
        if k_max is not None and t >= k_max:
            raise ScenarioError(
                f"{where}: acts from step {t + 1} (R15), beyond k_max = {k_max}; "
                f"use t <= {k_max - 1}"
            )
        label = _get(s, "label")
        robot = -1
        link = None
        ev_leaders = None
        omega = phase = None
        if kind in ROBOT_KINDS:
            r = _get(s, "robot")
            ref = _get(s, "robot_of")
            if (r is None) == (ref is None):
                raise ScenarioError(f"{where}: give exactly one of 'robot' or 'robot_of'")
            if ref is not None:
                if ref not in labels:
                    raise ScenarioError(
                        f"{where}: robot_of {ref!r} is not the label of an earlier robot "
                        f"event (labels so far: {', '.join(labels) or 'none'})"
                    )
                robot = labels[ref]
            elif r == "random":
                pool = [u for u in range(n) if u not in lead and u not in named
                        and u not in used_random]
                if kind == "reconnect":
                    raise ScenarioError(
                        f"{where}: a reconnection cannot pick a random robot; name it "
                        "(robot: id) or refer to the fault (robot_of: label)"
                    )
                if not pool:
                    raise ScenarioError(f"{where}: no non-leader robot left to pick at random")
                robot = int(rng.choice(pool))
                used_random.add(robot)
            elif isinstance(r, (int, np.integer)) and not isinstance(r, bool):
                robot = int(r)
            else:
                raise ScenarioError(f"{where}: robot must be an id or 'random', got {r!r}")
            if not 0 <= robot < n:
                raise ScenarioError(
                    f"{where}: robot {robot} does not exist: robots are numbered 0..{n - 1}"
                )
            if robot in lead and kind != "reconnect" and leader_policy == "off":
                raise ScenarioError(
                    f"{where}: robot {robot} is a leader; faults on leaders are off "
                    "(the paper injects faults into non-leaders only); set "
                    "faults.leader_policy: elect or merge to allow them"
                )
            cur = state.get(robot)
            if kind == "reconnect":
                if cur != "comm":
                    raise ScenarioError(
                        f"{where}: robot {robot} is not disconnected at t = {t} "
                        "(a reconnection needs an earlier comm_fault)"
                    )
                del state[robot]
            else:
                if cur is not None:
                    raise ScenarioError(
                        f"{where}: robot {robot} already has a "
                        f"{'mobility' if cur == 'mobility' else 'communication'} fault"
                    )
                state[robot] = "mobility" if kind == "mobility_fault" else "comm"
            if kind == "mobility_fault":
                w = rng.uniform(0.5, 2.0, 2)
                ph = rng.uniform(0.0, 2.0 * np.pi, 2)
                omega, phase = (float(w[0]), float(w[1])), (float(ph[0]), float(ph[1]))
            if label is not None:
                if label in labels:
                    raise ScenarioError(f"{where}: label {label!r} is used twice")
                labels[label] = robot
        elif kind in LINK_KINDS:
            lk = _get(s, "link")
            if lk is None or len(lk) != 2:
                raise ScenarioError(f"{where}: needs 'link: [i, j]'")
            i, j = (int(lk[0]), int(lk[1]))
            if i == j:
                raise ScenarioError(f"{where}: a link joins two different robots, got [{i}, {j}]")
            for u in (i, j):
                if not 0 <= u < n:
                    raise ScenarioError(
                        f"{where}: robot {u} does not exist: robots are numbered 0..{n - 1}"
                    )
            link = (min(i, j), max(i, j))
            if kind == "link_failure":
                if link in failed_links:
                    raise ScenarioError(f"{where}: link {list(link)} has already failed")
                failed_links.add(link)
            else:
                if link not in failed_links:
                    raise ScenarioError(
                        f"{where}: link {list(link)} has not failed before t = {t}"
                    )
                failed_links.discard(link)
        else:  # herding_start
            ls = _get(s, "leaders")
            if not len(herding_groups):
                raise ScenarioError(f"{where}: no herding goals are given (herding.goals)")
            if ls is not None:
                bad = [x for x in ls if int(x) not in lead]
                if bad:
                    raise ScenarioError(
                        f"{where}: robot {bad[0]} is not a leader (leaders: "
                        f"{', '.join(map(str, leaders))})"
                    )
                nogoal = [x for x in ls if leaders.index(int(x)) not in set(herding_groups)]
                if nogoal:
                    raise ScenarioError(f"{where}: leader {nogoal[0]} has no herding goal")
                ev_leaders = tuple(int(x) for x in ls)
        out.append(Event(t=t, kind=kind, robot=robot, link=link, leaders=ev_leaders,
                         omega=omega, phase=phase, label=label, index=idx))
    return EventSchedule(tuple(out), leader_policy)


def wander_velocity(
    q: np.ndarray,
    omega: np.ndarray,
    phase: np.ndarray,
    tau: np.ndarray,
    max_speed: float,
    dt: float,
    arena: np.ndarray | None,
) -> np.ndarray:
    """R16 sinusoid for the ``(F,)`` mobility-faulty robots at positions ``q`` ``(F, 2)``.

    ``v = (S_m / sqrt 2) sin(omega tau + phase)`` per axis; a component that would take
    the robot out of ``arena`` (``[[x0, x1], [y0, y1]]``) this step is reversed.
    """
    v = (max_speed / np.sqrt(2.0)) * np.sin(omega * tau[:, None] + phase)
    if arena is not None:
        nxt = q + dt * v
        out = (nxt < arena[:, 0]) | (nxt > arena[:, 1])
        v = np.where(out, -v, v)
    return v
