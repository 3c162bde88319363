"""One robot's ROS 2 node: a :class:`~rendezvous.agent.agent.RobotAgent` behind topics.

Run it alone with ``rendezvous ros2-robot ROBOT_ID --config FILE`` (or
``python -m rendezvous.agent.ros2.robot ROBOT_ID FILE``).  It subscribes to its
``/robot_<i>/sensing``, to ``/world/tick`` and to ``/swarm/messages``, and publishes its
``/robot_<i>/cmd_vel``, ``/robot_<i>/ack`` and its bundles on ``/swarm/messages``
(:mod:`rendezvous.agent.ros2.common`).  It holds nothing but its agent.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from .common import A1, FAULTS, P0, P1, STOP, agent_from_config, load_config, pack_bundle, qos, unpack_bundle

__all__ = ["run_robot", "run_robot_quietly"]


def run_robot(robot_id: int, cfg: dict) -> int:
    """Run robot ``robot_id``'s node until the world's stop tick; returns 0."""
    import rclpy
    from geometry_msgs.msg import Twist
    from std_msgs.msg import Float64MultiArray, Int32MultiArray, UInt8MultiArray

    from ..agent import Sensing
    from ..messages import BROADCAST, EdgeDelta, Heartbeat

    agent = agent_from_config(robot_id, cfg)
    n = agent.params.n_robots
    me = robot_id
    ppid = os.getppid()
    from rclpy.signals import SignalHandlerOptions

    # no rclpy signal handlers: SIGTERM ends the process at once, SIGINT is a
    # KeyboardInterrupt (no half-shut-down context raising from inside spin_once)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"robot_{me}")
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    ex.add_node(node)
    q = qos()
    pub_cmd = node.create_publisher(Twist, f"/robot_{me}/cmd_vel", q)
    pub_ack = node.create_publisher(Int32MultiArray, f"/robot_{me}/ack", q)
    pub_msg = node.create_publisher(UInt8MultiArray, "/swarm/messages", q)
    events: list = []  # phases to run: (k, phase, round)
    sensing: dict = {}
    bundles: dict = {}  # (k, phase, round) -> {sender: records}
    stop = []

    def on_sensing(msg):
        d = np.asarray(msg.data, dtype=float)
        k = int(d[0])
        nd = int(d[1])
        nbrs = d[2:2 + nd].astype(np.intp)
        m = int(d[2 + nd])
        trip = d[3 + nd:3 + nd + 3 * m].reshape(m, 3)
        sensing[k] = Sensing(k, trip[:, 0].astype(np.intp), trip[:, 1:].copy(), nbrs)
        events.append((k, FAULTS, 0))

    def on_tick(msg):
        k, phase, rnd = (int(x) for x in msg.data)
        if phase == STOP:
            stop.append(True)
        else:
            events.append((k, phase, rnd))

    def on_bundle(msg):
        sender, k, phase, rnd, _stamp, recs = unpack_bundle(bytes(msg.data))
        if sender != me:
            bundles.setdefault((k, phase, rnd), {})[sender] = recs

    sub_sense = node.create_subscription(Float64MultiArray, f"/robot_{me}/sensing", on_sensing, q)
    sub_tick = node.create_subscription(Int32MultiArray, "/world/tick", on_tick, q)
    sub_msg = node.create_subscription(UInt8MultiArray, "/swarm/messages", on_bundle, q)

    def ack(k, phase, rnd, flag, missing=()):
        pub_ack.publish(Int32MultiArray(data=[k, phase, rnd, int(flag), agent.parent, agent.root,
                                              *missing]))

    def take(key):
        """Records delivered before phase ``key``: addressed to me, heartbeats, and
        broadcasts from my sensed neighbours, in (phase, sender) order."""
        nbrs = set(int(j) for j in agent.sensing.neighbors)
        out = []
        for kk in sorted(x for x in bundles if x < key):
            for sender in sorted(bundles[kk]):
                for r in bundles[kk][sender]:
                    if r.to == me or (r.to == BROADCAST and (isinstance(r, Heartbeat)
                                                             or sender in nbrs)):
                        out.append(r)
            del bundles[kk]
        return out

    def publish(key, records):
        k, phase, rnd = key
        pub_msg.publish(UInt8MultiArray(data=pack_bundle(me, k, phase, rnd, time.time(), records)))

    def wait_bundles(key, flag):
        """Ack the phase with the robots whose bundle has not arrived, again at each
        arrival, until none is missing or the world starts the next phase (it does so
        once every robot's missing ones are dead: they miss their heartbeat)."""
        sent = None
        while not stop:
            got = bundles.get(key, {})
            missing = [j for j in range(n) if j != me and j not in agent.faulty and j not in got]
            if missing != sent:
                ack(*key, flag, missing)
                sent = missing
            if not missing or events:
                return
            ex.spin_once(timeout_sec=0.005)
            if os.getppid() != ppid:
                stop.append(True)

    # ready once every endpoint is matched (all robots and the world on the shared topic)
    # (both ends: this robot's writers see their readers and its readers their writers)
    while not (pub_msg.get_subscription_count() >= n + 1 and pub_ack.get_subscription_count() >= 1
               and pub_cmd.get_subscription_count() >= 1 and sub_msg.get_publisher_count() >= n
               and sub_tick.get_publisher_count() >= 1 and sub_sense.get_publisher_count() >= 1):
        ex.spin_once(timeout_sec=0.01)
        if os.getppid() != ppid:
            return 1
    ack(-1, -1, 0, 1)
    last_phase = None
    try:
        while not stop:
            if not events:
                ex.spin_once(timeout_sec=0.01)
                if os.getppid() != ppid:  # the launcher is gone
                    return 1
                continue
            key = events.pop(0)
            k, phase, rnd = key
            if phase == FAULTS:
                agent.sense(sensing.pop(k))
                new = agent.check_faults(k) if agent.leaders is not None else set()
                ack(k, phase, rnd, bool(new))
            elif phase == A1:
                box = take(key)
                if rnd == 0:
                    out = agent.start_algorithm1()
                else:
                    out = agent.algorithm1_round([r for r in box if isinstance(r, EdgeDelta)])
                publish(key, [] if out is None else [out])
                wait_bundles(key, agent.a1_done)
            elif phase == P0:
                box = take(key)
                if last_phase == A1:
                    box = []  # deltas to robots already done carry nothing new
                agent.receive(box)
                publish(key, [agent.heartbeat(k)] + agent.status(k))
                wait_bundles(key, 0)
            elif phase == P1:
                agent.receive(take(key))
                v, out = agent.control(k)
                t = Twist()
                t.linear.x, t.linear.y = float(v[0]), float(v[1])
                pub_cmd.publish(t)
                publish(key, out)
                wait_bundles(key, 0)
            last_phase = phase
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    robot_id, path = int(argv[0]), argv[1]
    return run_robot_quietly(robot_id, load_config(path))


def run_robot_quietly(robot_id: int, cfg: dict) -> int:
    """:func:`run_robot`, ending without a traceback on SIGINT / SIGTERM (status 0)."""
    from rclpy.executors import ExternalShutdownException

    try:
        return run_robot(robot_id, cfg)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0


if __name__ == "__main__":
    sys.exit(main())
