"""The world node and the launcher of ``rendezvous ros2``.

The world is the engine (:class:`rendezvous.sim.engine.Simulation`) with
:class:`RosTransport` in place of the controller: each step it publishes every robot's
sensing, runs the lockstep phases (``/world/tick``: fault check, Algorithm 1 rounds when
needed, status round, control), takes every robot's ``/robot_<i>/cmd_vel`` and advances
step ``k`` once it has every command of step ``k``; the result equals the in-process
runtime's (:mod:`rendezvous.agent.runtime`).  Topics: :mod:`rendezvous.agent.ros2.common`.

:func:`run_ros2` starts one OS process per robot, waits until every publisher and
subscriber is matched, runs the world, and stops every process it started at the end, on
an error, on Ctrl-C and when a robot crashes.  A planned fault (``kill``) sends SIGKILL
to one robot's process at the start of a step; the survivors notice it only through its
missed heartbeats.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ...controllers.base import Command, Controller, Observation
from ...errors import RendezvousError
from .common import A1, FAULTS, P0, P1, STOP, agent_config, qos, ros_env, unpack_bundle

__all__ = ["RosTransport", "run_ros2"]

WAIT_LIMIT = 300.0  # s with no message arriving before the world gives up


class RobotCrashError(RendezvousError):
    """A robot's process ended when nobody asked it to."""


class RosTransport(Controller):
    """The engine's controller slot, filled by the robots' processes over ROS 2."""

    name = "hierarchical"

    def __init__(self, node, n: int, procs: list, kill: dict | None = None):
        from geometry_msgs.msg import Twist
        from std_msgs.msg import Float64MultiArray, Int32MultiArray, UInt8MultiArray

        from rclpy.executors import SingleThreadedExecutor

        self.node, self.n, self.procs = node, n, procs
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.kill = dict(kill or {})
        self.world = None
        q = qos()
        self._F64, self._I32 = Float64MultiArray, Int32MultiArray
        self.pub_sense = [node.create_publisher(Float64MultiArray, f"/robot_{i}/sensing", q)
                          for i in range(n)]
        self.pub_tick = node.create_publisher(Int32MultiArray, "/world/tick", q)
        self.acks: dict = {}  # (k, phase, round) -> {robot: (flag, parent, root)}
        self.ready: set = set()
        self.cmds = [[] for _ in range(n)]
        self.counts, self.bytes = Counter(), Counter()
        self.latency: list[float] = []
        self.step_wall: list[float] = []
        self.dead: set[int] = set()
        self.rebuilds: list = []
        self.algorithm1_rounds = 0
        self._seen = 0  # messages received (progress, for WAIT_LIMIT)
        for i in range(n):
            node.create_subscription(Int32MultiArray, f"/robot_{i}/ack", self._on_ack(i), q)
            node.create_subscription(Twist, f"/robot_{i}/cmd_vel", self._on_cmd(i), q)
        node.create_subscription(UInt8MultiArray, "/swarm/messages", self._on_bundle, q)

    # ------------------------------------------------------------------ callbacks --
    def _on_ack(self, i):
        def cb(msg):
            self._seen += 1
            k, phase, rnd, flag, parent, root, *missing = (int(x) for x in msg.data)
            if k < 0:
                self.ready.add(i)
            else:  # the latest ack of the phase wins (fewer robots missing)
                self.acks.setdefault((k, phase, rnd), {})[i] = (flag, parent, root,
                                                                  frozenset(missing))
        return cb

    def _on_cmd(self, i):
        def cb(msg):
            self.cmds[i].append((msg.linear.x, msg.linear.y))
        return cb

    def _on_bundle(self, msg):
        from ..messages import size_of

        self._seen += 1
        data = bytes(msg.data)
        sender, k, phase, rnd, stamp, recs = unpack_bundle(data)
        self.latency.append(time.time() - stamp)
        self.counts["bundles"] += 1
        self.bytes["bundles"] += len(data)
        for r in recs:
            self.counts[type(r).__name__] += 1
            self.bytes[type(r).__name__] += size_of(r)

    # -------------------------------------------------------------------- helpers --
    def _check_procs(self) -> None:
        for i, p in enumerate(self.procs):
            if i not in self.dead and p.poll() is not None:
                raise RobotCrashError(f"robot {i}'s process ended (status {p.returncode})")

    def spin_until(self, cond, what: str) -> None:
        t0 = time.monotonic()
        seen = self._seen
        while not cond():
            self.executor.spin_once(timeout_sec=0.005)
            self._check_procs()
            if self._seen != seen:  # something arrived: progress
                seen, t0 = self._seen, time.monotonic()
            if time.monotonic() - t0 > WAIT_LIMIT:
                raise RendezvousError(f"ROS 2 world: no progress for {WAIT_LIMIT:.0f} s ({what})")

    def _alive(self):
        return [i for i in range(self.n) if i not in self.dead]

    def _phase(self, key, tick=True) -> dict:
        if tick:
            self.pub_tick.publish(self._I32(data=list(key)))
        def done():
            got = self.acks.get(key, {})
            return all(i in got and got[i][3] <= self.dead for i in self._alive())

        self.spin_until(done, f"acks of step {key[0]} phase {key[1]}")
        return self.acks.pop(key)

    def wait_ready(self) -> None:
        self.spin_until(lambda: len(self.ready) == self.n, "robots ready")
        self.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in self.pub_sense)
                        and self.pub_tick.get_subscription_count() >= self.n, "matching")

    def stop(self) -> None:
        self.pub_tick.publish(self._I32(data=[0, STOP, 0]))

    def reset(self, problem, rng) -> None:
        super().reset(problem, rng)
        self._started = False

    # ----------------------------------------------------------------------- step --
    def _die(self, k: int) -> None:
        for r, step in self.kill.items():
            if step == k and r not in self.dead:
                os.kill(self.procs[r].pid, signal.SIGKILL)
                self.procs[r].wait()
                self.dead.add(r)
                w = self.world
                w.active[r] = False
                w.comm_down[r] = True
                w._refresh_masks()

    def _algorithm1(self, k: int) -> tuple[int, dict]:
        rnd = 0
        acks = self._phase((k, A1, 0))
        while not all(acks[i][0] for i in self._alive()):
            rnd += 1
            acks = self._phase((k, A1, rnd))
        return rnd, acks

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        k = obs.k
        w = self.world
        self._die(k)
        sensor = obs.sensor
        n = self.n
        oi, tgt = sensor.neighbor_pairs()
        cut = np.searchsorted(oi, np.arange(n + 1))
        me = np.repeat(np.arange(n), n)
        other = np.tile(np.arange(n), n)
        keep = me != other
        rel = sensor.relative(me[keep], other[keep]).reshape(n, n - 1, 2)
        ids = other[keep].reshape(n, n - 1)
        for i in self._alive():
            nb = tgt[cut[i]:cut[i + 1]]
            trip = np.column_stack([ids[i], rel[i]]).ravel()
            data = np.concatenate([[k, nb.size], nb, [n - 1], trip]).astype(float)
            self.pub_sense[i].publish(self._F64(data=data.tolist()))
        acks = self._phase((k, FAULTS, 0), tick=False)
        if not self._started:
            self.algorithm1_rounds, _ = self._algorithm1(k)
            self._started = True
        elif any(acks[i][0] for i in self._alive()):
            rounds, acks = self._algorithm1(k)
            self.rebuilds.append((k, sorted(self.dead), rounds))
            parent = w.parent.copy()
            root = w.root.copy()
            for i in self._alive():
                parent[i], root[i] = acks[i][1], acks[i][2]
            for r in self.dead:
                parent[r] = root[r] = -1
            changed = np.flatnonzero(parent != w.parent)
            if changed.size:
                w.log.regen_log.append((k, changed, w.parent[changed], parent[changed]))
            w.parent = parent
            w.root = root
            w._refresh_masks()
        self._phase((k, P0, 0))
        acks = self._phase((k, P1, 0))
        alive = self._alive()
        self.spin_until(lambda: all(len(self.cmds[i]) >= 1 for i in alive), "cmd_vel")
        v = np.zeros((n, 2))
        parent = w.parent.copy()
        for i in alive:
            v[i] = self.cmds[i].pop(0)
            parent[i] = acks[i][1]
        self.step_wall.append(time.perf_counter() - t0)
        return Command(v, parent)


def _percentiles(x) -> dict:
    if not len(x):
        return {"p50": None, "p90": None, "p99": None}
    a = np.asarray(x) * 1000.0
    return {f"p{p}": float(np.percentile(a, p)) for p in (50, 90, 99)}


def _terminate(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    t0 = time.monotonic()
    for p in procs:
        try:
            p.wait(timeout=max(0.1, 5.0 - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_ros2(scenario, seed: int | None = None, *, kill: dict | None = None,
             heartbeat_timeout: int | None = 3, domain_id: int | None = None, progress=None):
    """Run a scenario over ROS 2 in lockstep, one process per robot: ``(result, stats)``.

    ``result`` is the :class:`~rendezvous.results.RunResult` of the world (the same keys
    as ``rendezvous run``); ``stats`` the message counts and bytes by record kind (and of
    the bundles on the wire), bundle latency percentiles (ms), per-step wall time,
    Algorithm 1 rounds, rebuilds after faults and late commands (0 in lockstep).
    """
    try:
        import rclpy
    except ImportError:
        raise RendezvousError(
            "ROS 2 is not installed: pip install 'rendezvous[ros]' (rclpy and Fast DDS wheels)"
        ) from None
    from ...api import setup as make_setup
    from ..runtime import check_supported

    s = make_setup(scenario, seed)
    check_supported(s)
    n = s.positions.shape[0]
    for r in (kill or {}):
        if not 0 <= int(r) < n:
            raise RendezvousError(f"kill: robot {r} out of range 0..{n - 1}")
    env = ros_env(os.environ, domain_id)
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    procs: list = []
    node = None
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rendezvous-ros2-") as tmp:
        cfg_path = Path(tmp) / "robot.json"
        cfg_path.write_text(json.dumps(agent_config(s, heartbeat_timeout)))
        try:
            for i in range(n):
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "rendezvous.agent.ros2.robot", str(i), str(cfg_path)],
                    env=env, stdin=subprocess.DEVNULL,
                    start_new_session=True))  # Ctrl-C reaches the launcher, which stops them
            from rclpy.signals import SignalHandlerOptions

            # no rclpy signal handlers: Ctrl-C is a KeyboardInterrupt here
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            node = rclpy.create_node("world")
            transport = RosTransport(node, n, procs, kill)
            transport.wait_ready()
            t_ready = time.perf_counter()
            sim = s.simulation()
            sim.controller = transport
            transport.world = sim
            sim.reset()
            result = sim.run(progress=progress, config=s.resolved_config(), seed=s.seed)
            transport.stop()
            t_end = time.perf_counter()
            for p in procs:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    pass
        except Exception as exc:
            from rclpy.executors import ExternalShutdownException

            if isinstance(exc, ExternalShutdownException):  # rclpy's own SIGINT handler
                raise KeyboardInterrupt from None
            raise
        finally:
            _terminate(procs)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    steps = max(result.steps, 1)
    records = {k: v for k, v in transport.counts.items() if k != "bundles"}
    stats = {
        "transport": "ros2",
        "mode": "lockstep",
        "messages": records,
        "bytes": {k: v for k, v in transport.bytes.items() if k != "bundles"},
        "bundles": transport.counts["bundles"],
        "bundle_bytes": transport.bytes["bundles"],
        "messages_per_robot_step": sum(records.values()) / (n * steps),
        "bytes_per_robot_step": transport.bytes["bundles"] / (n * steps),
        "latency_ms": _percentiles(transport.latency),
        "step_wall_ms": _percentiles(transport.step_wall),
        "algorithm1_rounds": transport.algorithm1_rounds,
        "rebuilds": [[k, f, r] for k, f, r in transport.rebuilds],
        "killed": sorted(transport.dead),
        "late_commands": 0,
        "startup_s": t_ready - t_start,
        "end_to_end_s": t_end - t_start,
    }
    return result, stats
