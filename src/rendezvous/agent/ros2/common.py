"""What the ROS 2 nodes share: topics, message types, QoS, the lockstep phases, the
bundle encoding and the robot's configuration file.

Topics (every one reliable, keep-all history, volatile durability, so that in lockstep
no sample is dropped):

==========================  ===============================  ==========================
topic                       type                             from -> to
==========================  ===============================  ==========================
``/robot_<i>/sensing``      ``std_msgs/Float64MultiArray``   world -> robot ``i``
``/robot_<i>/cmd_vel``      ``geometry_msgs/Twist``          robot ``i`` -> world
``/world/tick``             ``std_msgs/Int32MultiArray``     world -> robots (lockstep)
``/swarm/messages``         ``std_msgs/UInt8MultiArray``     robot -> robots, world
==========================  ===============================  ==========================

* ``sensing``: ``[k, S, s_1 .. s_S, D, n_1 .. n_D, M, (id, x, y) x M]`` and, at a
  scheduled topology change (Scenario 3, lockstep), ``[E, (kind, other) x E, 1]``: the
  robot's own events of the step (the world's doing: its fault, reconnection or link
  event, kinds of :class:`~rendezvous.agent.messages.Topology`) and the flag "the
  topology changed at this step" (then every robot sends its notices and its
  membership in a round of its own, phase 0, before Algorithm 1).  The step; the
  ``S`` robots whose bundle of step ``k - 1`` the robot must have before it acts
  (lockstep; ``S = -1`` in realtime: act on what has arrived); the ``D`` robots detected
  within ``S_R`` (line of sight; the Algorithm 1 neighbours) and the ``M`` robots
  measured, with their positions in robot ``i``'s own frame (metres).  Receiving it
  starts step ``k``.  On a real robot this comes from its relative-position sensor.
* ``cmd_vel``: ``linear.x``, ``linear.y``: the velocity of the robot's controlled point
  in its own frame (m/s), one per step; the world bounds it to ``S_m`` (R2) and, for a
  unicycle, turns it into wheel speeds.  On a real robot: bridged to its driver.
* ``tick``: ``[k, phase, round, S, s_1 .. s_S]``: lockstep only, during Algorithm 1: the
  next round (``phase`` 1) or the control update (``phase`` 3) may start once the
  bundles of the ``S`` robots listed for the previous round have arrived; ``phase`` 9:
  stop.
* ``messages``: one *bundle* per robot per round: a 36-byte header ``<iiiiiiid``
  (sender, k, phase, round, flag, parent, root, send time in s; ``flag`` 1: Algorithm 1
  done; ``k = -1``: "ready", sent once every endpoint is matched) and the robot's
  records (:mod:`rendezvous.agent.messages`) each prefixed by its length (``<H``).  A
  robot publishes one bundle per step (its status, hand-over notices) and one per
  Algorithm 1 round.  Receivers keep the records addressed to them, the broadcasts, and
  Algorithm 1's deltas only from their sensing neighbours.

A step in lockstep is therefore one round of messages (plus one per Algorithm 1 round):
the world publishes the sensing of step ``k`` with the senders of step ``k - 1``; each
robot, once those bundles are in, runs its fault check and its control update and
publishes its ``cmd_vel`` and its bundle; the world advances step ``k`` once it has
every live robot's command and bundle of step ``k``.  A robot that publishes a bundle is
alive; the world lists only the robots whose bundle it received (it knows which
processes died, the robots do not): a silent robot simply misses its status, with no
wall-clock timeout, so a lockstep run is the same under any load; after
``heartbeat_timeout`` steps of silence its neighbours treat it as a communication fault.

In realtime (``--realtime HZ``) the world publishes the sensing of step ``k`` at
``t0 + k / HZ`` with ``S = -1`` and advances at ``t0 + (k + 1) / HZ`` whatever has
arrived: a robot whose bundle of step ``k`` is not in by then is *late*, and its last
command is held (the world applies the command it applied before, as a robot's driver
keeps its last ``cmd_vel``); the late commands are counted.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

__all__ = ["EV", "A1", "P1", "READY", "STOP", "qos", "drain", "Waiter", "pack_bundle", "unpack_bundle",
           "agent_config", "agent_from_config", "ros_env"]

# the rounds of a step (a bundle's and a tick's ``phase``): a scheduled topology
# change's notices and memberships, Algorithm 1, the control update; the stop tick; a
# ready bundle has k = -1
EV, A1, P1, STOP = 0, 1, 3, 9
READY = -1

_BHEAD = struct.Struct("<iiiiiiid")
_LEN = struct.Struct("<H")


def qos():
    """Reliable, keep-all, volatile: nothing dropped in lockstep."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, depth=1)


def drain(sub, callback) -> int:
    """Take every sample waiting on ``sub`` and hand each to ``callback``: one executor
    wake-up then serves a burst of bundles (the executor's ``spin_once`` takes one sample
    per wait, and rebuilding its wait set costs more than the sample).  Returns the
    number taken."""
    count = 0
    while True:
        with sub.handle:
            got = sub.handle.take_message(sub.msg_type, sub.raw)
        if got is None:
            return count
        callback(got[0])
        count += 1


class Waiter:
    """A lean single-threaded executor for a node's subscriptions: one rcl wait set over
    just these subscriptions (no timers, guard conditions or QoS-event waitables, which
    rclpy's executor rebuilds on every ``spin_once``), then every waiting sample of every
    subscription handed to its callback (:func:`drain`).  No sleeps: :meth:`spin_once`
    returns as soon as something arrived, or after ``timeout_sec``.

    Parameters
    ----------
    node : rclpy Node
    subs : list of (subscription, callback)
    """

    def __init__(self, node, subs):
        from rclpy.impl.implementation_singleton import rclpy_implementation

        self._rclpy = rclpy_implementation
        self._context = node.context
        self.subs = list(subs)

    def spin_once(self, timeout_sec: float) -> int:
        """Wait up to ``timeout_sec`` for a sample, then take every waiting one; returns
        the number of samples taken."""
        from contextlib import ExitStack

        with ExitStack() as stack:
            stack.enter_context(self._context.handle)
            for sub, _ in self.subs:
                stack.enter_context(sub.handle)
            ws = self._rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, self._context.handle)
            ws.clear_entities()
            for sub, _ in self.subs:
                ws.add_subscription(sub.handle)
            ws.wait(int(max(timeout_sec, 0.0) * 1e9))
        return sum(drain(sub, cb) for sub, cb in self.subs)


def pack_bundle(sender: int, k: int, phase: int, rnd: int, flag: int, parent: int, root: int,
                stamp: float, records) -> bytes:
    from ..messages import encode

    parts = [_BHEAD.pack(sender, k, phase, rnd, flag, parent, root, stamp)]
    for m in records:
        b = encode(m)
        parts.append(_LEN.pack(len(b)) + b)
    return b"".join(parts)


def unpack_bundle(data: bytes):
    """``(header, records)``: header ``(sender, k, phase, round, flag, parent, root,
    stamp)``."""
    from ..messages import decode

    head = _BHEAD.unpack_from(data, 0)
    off = _BHEAD.size
    recs = []
    while off < len(data):
        (n,) = _LEN.unpack_from(data, off)
        off += 2
        recs.append(decode(data[off:off + n]))
        off += n
    return head, recs


def agent_config(setup, heartbeat_timeout: int | None) -> dict:
    """What a robot's program needs (``rendezvous ros2-robot --config FILE``): the
    resolved scenario and seed (for the leader rule), Algorithm 2's parameters and the
    fault timeouts.  No positions, no graph, no tree: the robot learns them."""
    from dataclasses import asdict

    from ..runtime import agent_params

    return {
        "scenario": setup.resolved_config(),
        "seed": setup.seed,
        "params": asdict(agent_params(setup, heartbeat_timeout)),
    }


def agent_from_config(robot_id: int, cfg: dict):
    """The :class:`~rendezvous.agent.agent.RobotAgent` of a configuration file."""
    from ...api import choose_leaders, seed_streams
    from ...scenarios import load_scenario
    from ..agent import AgentParams, RobotAgent

    scenario = load_scenario(cfg["scenario"])
    seed = int(cfg["seed"])

    def rule(graph):
        leaders, _ = choose_leaders(scenario, graph, seed_streams(seed)["leaders"])
        return leaders

    params = AgentParams(**cfg["params"])
    if not 0 <= robot_id < params.n_robots:
        from ...errors import RendezvousError

        raise RendezvousError(f"robot id {robot_id} out of range 0..{params.n_robots - 1}")
    return RobotAgent(robot_id, params, rule)


def load_config(path) -> dict:
    from ...errors import RendezvousError

    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise RendezvousError(f"cannot read the robot configuration {path}: {exc}") from None


def ros_env(env: dict, domain_id: int | None = None) -> dict:
    """The environment of the nodes: discovery on this host only, a fixed domain."""
    env = dict(env)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_DOMAIN_ID", "17")
    return env
