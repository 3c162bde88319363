"""The event kinds: one class each, with its checks and its effect.

Adding a kind is one class here: derive from :class:`~rendezvous.sim.events.base.Event`
(or :class:`RobotEvent`), set ``kind``, ``reads`` and ``changes_topology``, write
``resolve`` (the checks, one-line :class:`~rendezvous.errors.ScenarioError` messages) and
``apply`` (the effect, through :class:`~rendezvous.sim.events.base.EventState`), and
decorate it with :func:`~rendezvous.sim.events.base.register`.  (The scenario model
``EventConfig`` lists the kinds and their keys for the file's first check.)

Kinds
-----
``mobility_fault`` (R16)
    The robot leaves the graph and its tree and follows a sinusoid
    ``v = (S_m / sqrt 2) [sin(w0 tau + phi0), sin(w1 tau + phi1)]``,
    ``tau = (k - t - 1) dt``, reflected at the arena walls; ``w ~ U(0.5, 2) rad/s`` and
    ``phi ~ U(0, 2 pi)`` are drawn from the seed, or given (``omega: [w0, w1]``,
    ``phase: [p0, p1]``, to reproduce a logged experiment).  Excluded from ``L``,
    ``D_sum`` and the stop from then on.
``comm_fault`` / ``reconnect`` (R17)
    The robot is removed from the graph and stands still; on reconnection it re-enters
    the graph and its group's tree is regenerated (or it is re-grouped, R18).
``link_failure`` / ``link_recovery``
    One edge ``(i, j)`` is removed from (restored to) the sensing graph ``A(k)``.
``herding_start`` (R14)
    The herding leaders (all, or those named in ``leaders``) start toward their goals.

Every kind but ``herding_start`` changes the topology: the engine re-runs Algorithm 1 on
the new graph and regenerates the affected trees (R12).

References
----------
Sec. IV-C Remarks 2-3, Sec. V-F, V-G; SEMANTICS R14-R18.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from ...errors import ScenarioError
from .base import Event, EventState, ResolveContext, register, spec_get

__all__ = [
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


# ------------------------------------------------------------------ robot events --
_STATE_NAMES = {"mobility": "mobility", "comm": "communication"}


@dataclass(frozen=True)
class RobotEvent(Event):
    """An event on one robot: ``robot`` (an id), given as ``robot: id``, ``robot:
    random`` (a seeded draw among non-leaders no other robot event names) or
    ``robot_of: label`` (the robot of an earlier robot event)."""

    robot: int = -1

    reads = ("robot", "robot_of")
    # may this kind pick ``robot: random``?
    random_pick = True
    # the fault state the event leaves its robot in (resolve's state machine)
    fault_state = "fault"

    def details(self) -> dict:
        return {"robot": self.robot}

    @classmethod
    def resolve(cls, spec, *, t, index, where, ctx):
        robot = cls._pick_robot(spec, where, ctx)
        cls._check_state(robot, t, where, ctx)
        extra = cls._resolve_extra(spec, where, ctx)
        label = spec_get(spec, "label")
        if label is not None:
            if label in ctx.labels:
                raise ScenarioError(f"{where}: label {label!r} is used twice")
            ctx.labels[label] = robot
        return cls(t=t, label=label, index=index, robot=robot, **extra)

    @classmethod
    def _pick_robot(cls, spec, where: str, ctx: ResolveContext) -> int:
        r = spec_get(spec, "robot")
        ref = spec_get(spec, "robot_of")
        n = ctx.n_robots
        lead = ctx.leader_set
        if (r is None) == (ref is None):
            raise ScenarioError(f"{where}: give exactly one of 'robot' or 'robot_of'")
        if ref is not None:
            if ref not in ctx.labels:
                raise ScenarioError(
                    f"{where}: robot_of {ref!r} is not the label of an earlier robot "
                    f"event (labels so far: {', '.join(ctx.labels) or 'none'})"
                )
            robot = ctx.labels[ref]
        elif r == "random":
            pool = [u for u in range(n) if u not in lead and u not in ctx.named
                    and u not in ctx.used_random]
            if not cls.random_pick:
                raise ScenarioError(
                    f"{where}: a reconnection cannot pick a random robot; name it "
                    "(robot: id) or refer to the fault (robot_of: label)"
                )
            if not pool:
                raise ScenarioError(f"{where}: no non-leader robot left to pick at random")
            robot = int(ctx.rng.choice(pool))
            ctx.used_random.add(robot)
        elif isinstance(r, (int, np.integer)) and not isinstance(r, bool):
            robot = int(r)
        else:
            raise ScenarioError(f"{where}: robot must be an id or 'random', got {r!r}")
        if not 0 <= robot < n:
            raise ScenarioError(
                f"{where}: robot {robot} does not exist: robots are numbered 0..{n - 1}"
            )
        return robot

    @classmethod
    def _check_state(cls, robot: int, t: int, where: str, ctx: ResolveContext) -> None:
        """The robot's fault state machine (faults here; :class:`Reconnect` overrides)."""
        if robot in ctx.leader_set and ctx.leader_policy == "off":
            raise ScenarioError(
                f"{where}: robot {robot} is a leader; faults on leaders are off "
                "(the paper injects faults into non-leaders only); set "
                "faults.leader_policy: elect or merge to allow them"
            )
        cur = ctx.robot_state.get(robot)
        if cur is not None:
            raise ScenarioError(
                f"{where}: robot {robot} already has a "
                f"{_STATE_NAMES.get(cur, cur)} fault"
            )
        ctx.robot_state[robot] = cls.fault_state

    @classmethod
    def _resolve_extra(cls, spec, where: str, ctx: ResolveContext) -> dict:
        """The kind's own fields beyond the robot (none here)."""
        return {}


def sinusoid_error(name: str, value, show_value: bool = True) -> str | None:
    """Why ``value`` is no valid ``omega`` / ``phase`` of a mobility fault, or ``None``.

    Both are two finite numbers: ``omega: [w0, w1]`` (rad/s) and ``phase: [p0, p1]``
    (rad), one per axis of the R16 sinusoid.  ``show_value``: end the message with the
    value given.

    Examples
    --------
    >>> sinusoid_error("omega", [0.7, 1.9]) is None
    True
    >>> sinusoid_error("phase", [1.0])
    'phase must be two finite numbers [p0, p1] (rad), got [1.0]'
    """
    ok = (
        isinstance(value, (list, tuple, np.ndarray)) and len(value) == 2
        and all(isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))
                and np.isfinite(x) for x in value)
    )
    if ok:
        return None
    form = "[w0, w1] (rad/s)" if name == "omega" else "[p0, p1] (rad)"
    shown = list(value) if isinstance(value, (tuple, np.ndarray)) else value
    return f"{name} must be two finite numbers {form}" + (f", got {shown!r}" if show_value else "")


@register
@dataclass(frozen=True)
class MobilityFault(RobotEvent):
    """``mobility_fault`` (R16): the robot leaves the graph and wanders.

    ``omega``, ``phase``: the sinusoid's angular rates (rad/s) and phases, drawn from the
    events stream (``U(0.5, 2)``, ``U(0, 2 pi)``), or given in the entry.  The draw is made
    even when they are given, so giving a logged fault's values changes no other draw.
    """

    omega: tuple[float, float] = (0.0, 0.0)
    phase: tuple[float, float] = (0.0, 0.0)

    kind = "mobility_fault"
    reads = RobotEvent.reads + ("omega", "phase")
    fault_state = "mobility"

    def details(self) -> dict:
        return {"robot": self.robot, "omega": list(self.omega), "phase": list(self.phase)}

    @classmethod
    def _resolve_extra(cls, spec, where, ctx):
        w = ctx.rng.uniform(0.5, 2.0, 2)
        ph = ctx.rng.uniform(0.0, 2.0 * np.pi, 2)
        drawn = {"omega": (float(w[0]), float(w[1])), "phase": (float(ph[0]), float(ph[1]))}
        for name in ("omega", "phase"):
            given = spec_get(spec, name)
            if given is not None:
                msg = sinusoid_error(name, given)
                if msg:
                    raise ScenarioError(f"{where}: {msg}")
                drawn[name] = (float(given[0]), float(given[1]))
        return drawn

    def apply(self, state: EventState, k: int) -> bool:
        if not state.is_active(self.robot):
            return False
        state.remove_robot(self.robot)
        state.set_wandering(self.robot, self.t, self.omega, self.phase)
        return True


@register
@dataclass(frozen=True)
class CommFault(RobotEvent):
    """``comm_fault`` (R17): the robot leaves the graph and stands still."""

    kind = "comm_fault"
    fault_state = "comm"

    def apply(self, state: EventState, k: int) -> bool:
        if not state.is_active(self.robot):
            return False
        state.remove_robot(self.robot)
        state.set_disconnected(self.robot)
        return True


@register
@dataclass(frozen=True)
class Reconnect(RobotEvent):
    """``reconnect`` (R17): a disconnected robot re-enters the graph and its group."""

    kind = "reconnect"
    random_pick = False

    @classmethod
    def _check_state(cls, robot, t, where, ctx):
        if ctx.robot_state.get(robot) != "comm":
            raise ScenarioError(
                f"{where}: robot {robot} is not disconnected at t = {t} "
                "(a reconnection needs an earlier comm_fault)"
            )
        del ctx.robot_state[robot]

    def apply(self, state: EventState, k: int) -> bool:
        if not state.is_disconnected(self.robot):  # resolve() checked the schedule in time order
            raise RuntimeError(f"internal error: reconnect of robot {self.robot}, which is connected")
        state.readmit_robot(self.robot)
        return True


# ------------------------------------------------------------------- link events --
@dataclass(frozen=True)
class LinkEvent(Event):
    """An event on one edge ``link = (i, j)``, ``i < j``, of the sensing graph."""

    link: tuple[int, int] = (0, 1)

    reads = ("link",)
    link_up = True

    def details(self) -> dict:
        return {"link": list(self.link)}

    @classmethod
    def resolve(cls, spec, *, t, index, where, ctx):
        lk = spec_get(spec, "link")
        if lk is None or len(lk) != 2:
            raise ScenarioError(f"{where}: needs 'link: [i, j]'")
        i, j = (int(lk[0]), int(lk[1]))
        if i == j:
            raise ScenarioError(f"{where}: a link joins two different robots, got [{i}, {j}]")
        n = ctx.n_robots
        for u in (i, j):
            if not 0 <= u < n:
                raise ScenarioError(
                    f"{where}: robot {u} does not exist: robots are numbered 0..{n - 1}"
                )
        link = (min(i, j), max(i, j))
        cls._check_link(link, t, where, ctx)
        return cls(t=t, label=spec_get(spec, "label"), index=index, link=link)

    def apply(self, state: EventState, k: int) -> bool:
        state.set_link(*self.link, up=self.link_up)
        return True


@register
@dataclass(frozen=True)
class LinkFailure(LinkEvent):
    """``link_failure``: the edge leaves ``A(k)`` (both robots stop sensing each other)."""

    kind = "link_failure"
    link_up = False

    @classmethod
    def _check_link(cls, link, t, where, ctx):
        if link in ctx.failed_links:
            raise ScenarioError(f"{where}: link {list(link)} has already failed")
        ctx.failed_links.add(link)


@register
@dataclass(frozen=True)
class LinkRecovery(LinkEvent):
    """``link_recovery``: a failed edge is back in ``A(k)`` (when in range and sight)."""

    kind = "link_recovery"
    link_up = True

    @classmethod
    def _check_link(cls, link, t, where, ctx):
        if link not in ctx.failed_links:
            raise ScenarioError(f"{where}: link {list(link)} has not failed before t = {t}")
        ctx.failed_links.discard(link)


# ---------------------------------------------------------------------- herding --
@register
@dataclass(frozen=True)
class HerdingStart(Event):
    """``herding_start`` (R14): the herding leaders (all with a goal, or ``leaders``)
    start toward their goals.  It changes no topology."""

    leaders: tuple[int, ...] | None = None

    kind = "herding_start"
    changes_topology = False
    reads = ("leaders",)

    def details(self) -> dict:
        return {"leaders": None if self.leaders is None else list(self.leaders)}

    @classmethod
    def resolve(cls, spec, *, t, index, where, ctx):
        ls = spec_get(spec, "leaders")
        leaders = ctx.leaders
        if not len(ctx.herding_groups):
            raise ScenarioError(f"{where}: no herding goals are given (herding.goals)")
        ev_leaders = None
        if ls is not None:
            bad = [x for x in ls if int(x) not in ctx.leader_set]
            if bad:
                raise ScenarioError(
                    f"{where}: robot {bad[0]} is not a leader (leaders: "
                    f"{', '.join(map(str, leaders))})"
                )
            nogoal = [x for x in ls if leaders.index(int(x)) not in set(ctx.herding_groups)]
            if nogoal:
                raise ScenarioError(f"{where}: leader {nogoal[0]} has no herding goal")
            ev_leaders = tuple(int(x) for x in ls)
        return cls(t=t, label=spec_get(spec, "label"), index=index, leaders=ev_leaders)

    def apply(self, state: EventState, k: int) -> bool:
        state.start_herding(self.leaders)
        return True


# ---------------------------------------------------------------- R16 sinusoid --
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
