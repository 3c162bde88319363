"""What the ROS 2 nodes share: topics, message types, QoS, the lockstep phases, the
bundle encoding and the robot's configuration file.

Topics (every one reliable, keep-all history, volatile durability, so that in lockstep
no sample is dropped):

==========================  ===============================  ==========================
topic                       type                             from -> to
==========================  ===============================  ==========================
``/robot_<i>/sensing``      ``std_msgs/Float64MultiArray``   world -> robot ``i``
``/robot_<i>/cmd_vel``      ``geometry_msgs/Twist``          robot ``i`` -> world
``/robot_<i>/ack``          ``std_msgs/Int32MultiArray``     robot ``i`` -> world
``/world/tick``             ``std_msgs/Int32MultiArray``     world -> robots
``/swarm/messages``         ``std_msgs/UInt8MultiArray``     robot -> robots
==========================  ===============================  ==========================

* ``sensing``: ``[k, D, n_1 .. n_D, M, (id, x, y) x M]``: the step, the ``D`` robots
  detected within ``S_R`` (line of sight; the Algorithm 1 neighbours) and the ``M``
  robots measured, with their positions in robot ``i``'s own frame (metres).  Receiving
  it starts step ``k`` (phase ``FAULTS``).  On a real robot this comes from its
  relative-position sensor.
* ``cmd_vel``: ``linear.x``, ``linear.y``: the velocity of the robot's controlled point
  in its own frame (m/s), one per step; the world bounds it to ``S_m`` (R2) and, for a
  unicycle, turns it into wheel speeds.  On a real robot: bridged to its driver.
* ``ack``: ``[k, phase, round, flag, parent, root, missing...]``: the robot published
  its bundle of the phase (``flag``: Algorithm 1 done / new faults seen) and still misses
  the bundles of the robots listed; it acks again at each arrival.  ``parent`` and
  ``root`` are logged by the world (the tree ``T(k)`` the robots hold).
* ``tick``: ``[k, phase, round]``: lockstep only, the next phase may start.
* ``messages``: one *bundle* per robot per phase: a 24-byte header ``<iiiid``
  (sender, k, phase, round, send time in s) and the robot's records
  (:mod:`rendezvous.agent.messages`) each prefixed by its length (``<H``).  Receivers keep
  the records addressed to them, heartbeats, and broadcasts from their sensed neighbours.

A robot that publishes a bundle is alive.  In lockstep the world starts the next phase
once every live robot has published and misses no bundle but those of dead processes (the
world, the environment, knows which processes died; the robots do not): a silent robot
thus misses its heartbeat in that phase, with no wall-clock timeout, so a lockstep run
is the same under any load; after ``heartbeat_timeout`` steps of silence its
neighbours treat it as a communication fault.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

__all__ = ["FAULTS", "A1", "P0", "P1", "STOP", "qos", "pack_bundle", "unpack_bundle",
           "agent_config", "agent_from_config", "ros_env"]

# lockstep phases of a step, in order (the tick's ``phase``)
FAULTS, A1, P0, P1, STOP = 0, 1, 2, 3, 9

_BHEAD = struct.Struct("<iiiid")
_LEN = struct.Struct("<H")


def qos():
    """Reliable, keep-all, volatile: nothing dropped in lockstep."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, depth=1)


def pack_bundle(sender: int, k: int, phase: int, rnd: int, stamp: float, records) -> bytes:
    from ..messages import encode

    parts = [_BHEAD.pack(sender, k, phase, rnd, stamp)]
    for m in records:
        b = encode(m)
        parts.append(_LEN.pack(len(b)) + b)
    return b"".join(parts)


def unpack_bundle(data: bytes):
    """``(sender, k, phase, round, stamp, records)``."""
    from ..messages import decode

    sender, k, phase, rnd, stamp = _BHEAD.unpack_from(data, 0)
    off = _BHEAD.size
    recs = []
    while off < len(data):
        (n,) = _LEN.unpack_from(data, off)
        off += 2
        recs.append(decode(data[off:off + n]))
        off += n
    return sender, k, phase, rnd, stamp, recs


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
