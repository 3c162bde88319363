"""One robot's ROS 2 node: a :class:`~rendezvous.agent.agent.RobotAgent` behind topics.

Run it alone with ``rendezvous ros2-robot ROBOT_ID --config FILE`` (or
``python -m rendezvous.agent.ros2.robot ROBOT_ID FILE``).  It subscribes to its
``/robot_<i>/sensing``, to ``/world/tick`` and to ``/swarm/messages``, and publishes its
``/robot_<i>/cmd_vel`` and its bundles on ``/swarm/messages``
(:mod:`rendezvous.agent.ros2.common`).  It holds nothing but its agent.

The node is event-driven: one single-threaded executor, no sleeps; after each callback
it checks whether what it waits for (the sensing of the next step and the bundles of
the robots listed with it; in Algorithm 1, the tick of the next round and the bundles
of the previous one) is complete, and then acts at once.  In realtime (the sensing lists
no senders) it acts on the sensing as soon as it arrives with what has arrived, and runs
Algorithm 1's rounds as its neighbours' bundles come in (a round waits at most
``A1_WAIT`` seconds for a silent neighbour).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from .common import (A1, EV, P1, READY, STOP, Waiter, agent_from_config, load_config, pack_bundle,
                     qos, unpack_bundle)

__all__ = ["run_robot", "run_robot_quietly", "A1_WAIT"]

A1_WAIT = 1.0  # s: realtime only, the longest an Algorithm 1 round waits for a neighbour


def run_robot(robot_id: int, cfg: dict) -> int:
    """Run robot ``robot_id``'s node until the world's stop tick; returns 0 (1 when the
    launcher disappeared)."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray, Int32MultiArray, UInt8MultiArray

    from ..agent import Sensing
    from ..messages import BROADCAST, EdgeDelta

    agent = agent_from_config(robot_id, cfg)
    n = agent.params.n_robots
    me = robot_id
    ppid = os.getppid()
    # no rclpy signal handlers: SIGTERM ends the process at once, SIGINT is a
    # KeyboardInterrupt (no half-shut-down context raising from inside spin_once)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"robot_{me}")
    q = qos()
    pub_cmd = node.create_publisher(Twist, f"/robot_{me}/cmd_vel", q)
    pub_msg = node.create_publisher(UInt8MultiArray, "/swarm/messages", q)
    sensing: dict = {}  # k -> (senders or None, Sensing)
    ticks: dict = {}  # (k, phase, round) -> senders
    bundles: dict = {}  # (k, phase, round) -> {sender: records}: the steps' bundles
    a1b: dict = {}  # (run, round) -> {sender: (flag, records)}: Algorithm 1's bundles
    stop = []

    def on_sensing(msg):
        d = np.asarray(msg.data, dtype=float)
        k = int(d[0])
        ns = int(d[1])
        off = 2 + max(ns, 0)
        senders = None if ns < 0 else d[2:off].astype(np.intp).tolist()
        nd = int(d[off])
        nbrs = d[off + 1:off + 1 + nd].astype(np.intp)
        off += 1 + nd
        m = int(d[off])
        trip = d[off + 1:off + 1 + 3 * m].reshape(m, 3)
        off += 1 + 3 * m
        events, flag = [], False
        if off < d.size:  # a scheduled topology change (lockstep)
            ne = int(d[off])
            events = [(int(a), int(b)) for a, b in d[off + 1:off + 1 + 2 * ne].reshape(ne, 2)]
            flag = bool(d[off + 1 + 2 * ne])
        sensing[k] = (senders, Sensing(k, trip[:, 0].astype(np.intp), trip[:, 1:].copy(), nbrs),
                      events, flag)

    def on_tick(msg):
        k, phase, rnd, _ns, *senders = (int(x) for x in msg.data)
        if phase == STOP:
            stop.append(True)
        else:
            ticks[(k, phase, rnd)] = senders

    def on_bundle(msg):
        (sender, k, phase, rnd, flag, _p, _r, _t), recs = unpack_bundle(bytes(msg.data))
        if sender == me or k == READY:
            return
        if phase == A1:
            a1b.setdefault((k, rnd), {})[sender] = (flag, recs)
        else:
            bundles.setdefault((k, phase, rnd), {})[sender] = recs

    sub_sense = node.create_subscription(Float64MultiArray, f"/robot_{me}/sensing", on_sensing, q)
    sub_tick = node.create_subscription(Int32MultiArray, "/world/tick", on_tick, q)
    sub_msg = node.create_subscription(UInt8MultiArray, "/swarm/messages", on_bundle, q)
    ex = Waiter(node, [(sub_sense, on_sensing), (sub_tick, on_tick), (sub_msg, on_bundle)])

    def publish(k, phase, rnd, records, flag=0):
        pub_msg.publish(UInt8MultiArray(data=pack_bundle(
            me, k, phase, rnd, int(flag), agent.parent, agent.root, time.time(), records)))

    def take(before) -> list:
        """Records of the steps' bundles before ``before``, addressed to me or
        broadcast, in (step, sender) order."""
        out = []
        for key in sorted(x for x in bundles if x < before):
            got = bundles.pop(key)
            for sender in sorted(got):
                out.extend(r for r in got[sender] if r.to == me or r.to == BROADCAST)
        return out

    def deltas(key) -> list:
        """Algorithm 1's deltas of one round from my sensing neighbours."""
        nbrs = set(int(j) for j in agent.sensing.neighbors)
        got = a1b.get(key, {})
        return [r for j in sorted(got) if j in nbrs for r in got[j][1]
                if isinstance(r, EdgeDelta)]

    def control(k):
        v, out = agent.control(k)
        t = Twist()
        t.linear.x, t.linear.y = float(v[0]), float(v[1])
        pub_cmd.publish(t)
        publish(k, P1, 0, out)

    def a1_round(run, rnd):
        """Round ``rnd`` of Algorithm 1 run ``run`` (lockstep: the step)."""
        out = agent.start_algorithm1() if rnd == 0 else agent.algorithm1_round(deltas((run, rnd - 1)))
        publish(run, A1, rnd, [] if out is None else [out], agent.a1_done)

    # ready once every endpoint is matched (all robots and the world on the shared topic,
    # both ends: this robot's writers see their readers and its readers their writers)
    # (a real robot's configuration may say "world": false: no world node, no ticks; the
    # robot then waits for its peers, its driver's reader and its sensor's writer)
    world = 1 if cfg.get("world", True) else 0
    while not (pub_msg.get_subscription_count() >= n + world
               and pub_cmd.get_subscription_count() >= 1
               and sub_msg.get_publisher_count() >= n
               and sub_tick.get_publisher_count() >= world
               and sub_sense.get_publisher_count() >= 1):
        ex.spin_once(timeout_sec=0.05)
        if os.getppid() != ppid:
            return 1
    publish(READY, 0, 0, [], 1)

    state = {"wait": "sense", "k": 1, "run": 0, "rnd": 0, "t": 0.0, "realtime": False}
    quiet: set = set()  # realtime: neighbours that had their quiet round in this run

    def step_once() -> bool:
        """Act if what the robot waits for is complete; ``True`` when it acted."""
        st = state
        k = st["k"]
        if st["wait"] == "sense":
            if sensing and sensing[max(sensing)][0] is None:
                k = max(k, max(sensing))  # realtime: the newest sensing
            elif sensing and min(sensing) > k:
                k = min(sensing)  # back in the graph after a scheduled fault (lockstep)
            if k not in sensing:
                return False
            senders, sens, events, changed = sensing[k]
            if senders is not None:
                got = bundles.get((k - 1, P1, 0), {})
                if not all(j in got for j in senders if j != me):
                    return False
            for kk in [x for x in sensing if x <= k]:
                del sensing[kk]
            st["realtime"] = senders is None
            if changed:  # a scheduled topology change: notices and memberships first
                from ..messages import Topology

                kinds = [e[0] for e in events]
                if Topology.REJOIN in kinds:  # nothing reached it while it was out
                    for key in [x for x in bundles if x < (k, 0, 0)]:
                        del bundles[key]
                agent.receive(take((k, 0, 0)))
                agent.sense(sens)
                notes = [agent.own_event(k, kind, other) for kind, other in events]
                st["k"] = k
                if Topology.LEAVE in kinds:  # its last message; out of the graph
                    publish(k, EV, 0, notes)
                    st["k"] = k + 1
                    return True
                publish(k, EV, 0, notes + [agent.membership(k)])
                st.update(wait="ev", run=k, rnd=0)
                return True
            agent.receive(take((k, 0, 0)))
            agent.sense(sens)
            new = agent.check_faults(k) if agent.leaders is not None else set()
            st["k"] = k
            if agent.leaders is None or new:
                run = k if senders is not None else st["run"]
                st.update(wait="a1", run=run, rnd=0, t=time.monotonic())
                quiet.clear()
                a1_round(run, 0)
            else:
                control(k)
                st["k"] = k + 1
            return True
        run, rnd = st["run"], st["rnd"]
        if st["wait"] == "ev":  # the round-0 tick once the notices and memberships are in
            key = (k, A1, 0)
            if key not in ticks:
                return False
            got = bundles.get((k, EV, 0), {})
            if not all(j in got for j in ticks[key] if j != me):
                return False
            del ticks[key]
            agent.receive(take((k, A1, 0)))
            agent.check_faults(k)
            agent.begin_regeneration()
            st.update(wait="a1", rnd=0)
            a1_round(run, 0)
            return True
        if not st["realtime"]:  # lockstep: the world's tick of the next round
            key = next((x for x in ticks if x[0] == k and x[1] in (A1, P1)), None)
            if key is None:
                return False
            got = a1b.get((run, rnd), {})
            if not all(j in got for j in ticks[key] if j != me):
                return False
            del ticks[key]
            if key[1] == A1:
                st["rnd"] = key[2]
                a1_round(run, key[2])
            else:  # deltas to robots already done carry nothing new
                for x in [x for x in a1b if x[0] <= run]:
                    del a1b[x]
                st["wait"] = "sense"
                control(k)
                st["k"] = k + 1
            return True
        # realtime: the next round once the neighbours still flooding have sent theirs
        got = a1b.get((run, rnd), {})
        for j, (flag, _) in got.items():
            if flag:
                quiet.add(j)
        waiting = [int(j) for j in agent.sensing.neighbors
                   if int(j) not in got and int(j) not in quiet and int(j) not in agent.faulty]
        if waiting and time.monotonic() - st["t"] < A1_WAIT:
            return False
        st.update(rnd=rnd + 1, t=time.monotonic())
        a1_round(run, rnd + 1)
        if agent.a1_done:
            for x in [x for x in a1b if x[0] <= run]:
                del a1b[x]
            st.update(wait="sense", run=run + 1)
            control(k)
            st["k"] = k + 1
        return True

    ready_at = time.monotonic()
    try:
        while not stop:
            while not stop and step_once():
                pass
            if stop:
                break
            if state["k"] == 1 and not sensing and time.monotonic() - ready_at > 0.5:
                # until the first sensing: "ready" again (a sample published before the
                # world's reader matched this writer would be lost: volatile durability)
                publish(READY, 0, 0, [], 1)
                ready_at = time.monotonic()
            ex.spin_once(timeout_sec=0.02 if state["realtime"] and state["wait"] == "a1" else 0.5)
            if os.getppid() != ppid:  # the launcher is gone
                return 1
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
