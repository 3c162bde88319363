"""ROS 2 transport figures (issue 10 item 7): one OS process per robot, lockstep.

For N = 5, 10, 20, 30 (scenario1_n10's settings with N robots: ``robots.count``,
the rest of the preset unchanged; an N whose deployment the preset cannot draw is
skipped) prints the per-step wall time of the world (p50 / p90, ms), records and bytes
per robot per step (bundles on the wire), bundle latency p50 / p99 (ms), start-up and
end-to-end seconds, beside the in-process runtime's wall time.  Run it as root inside a
private network namespace::

    unshare -n bash -c 'ip link set lo up; ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        ROS_DOMAIN_ID=51 python benchmarks/bench_ros2.py [N ...]'

The realtime mode (late commands at 30 Hz) is not implemented yet, so it is not measured.
"""

from __future__ import annotations

import sys

from rendezvous.agent.runtime import run_agents
from rendezvous.agent.ros2.world import run_ros2
from rendezvous.scenarios import load_scenario


def scenario(n: int):
    base = load_scenario("scenario1_n10").resolved()
    base["robots"]["count"] = n
    base["name"] = f"scenario1_n{n}"
    return load_scenario(base)


def main(argv) -> None:
    sizes = [int(a) for a in argv] or [5, 10, 20, 30]
    print(f"{'N':>3} {'steps':>5} {'step p50':>9} {'step p90':>9} {'rec/r/s':>8} "
          f"{'B/r/s':>7} {'lat p50':>8} {'lat p99':>8} {'start s':>8} {'total s':>8} "
          f"{'in-proc s':>9}")
    for n in sizes:
        try:
            sc = scenario(n)
            r0, s0 = run_agents(sc)
        except Exception as exc:  # a deployment the preset cannot draw at this N
            print(f"{n:>3} skipped: {exc}")
            continue
        r, st = run_ros2(sc)
        assert r.k_stop == r0.k_stop, (r.k_stop, r0.k_stop)
        print(f"{n:>3} {r.steps:>5} {st['step_wall_ms']['p50']:>9.1f} "
              f"{st['step_wall_ms']['p90']:>9.1f} {st['messages_per_robot_step']:>8.2f} "
              f"{st['bytes_per_robot_step']:>7.0f} {st['latency_ms']['p50']:>8.1f} "
              f"{st['latency_ms']['p99']:>8.1f} {st['startup_s']:>8.1f} "
              f"{st['end_to_end_s']:>8.1f} {s0['wall_time']:>9.2f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
