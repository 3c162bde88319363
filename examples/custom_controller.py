"""A user-defined controller, run from a scenario file and compared with the baselines.

``CentroidPursuit`` moves every robot toward the centroid of itself and the robots it
senses (a classic rendezvous law), with the group's leader held still, and counts how many
steps each robot spent without a neighbour (state kept between steps).

Run it (from the repository root or from this folder)::

    python examples/custom_controller.py

or from the command line, with this folder on the import path::

    PYTHONPATH=examples rendezvous run examples/custom_controller.yaml
    PYTHONPATH=examples rendezvous compare examples/custom_controller.yaml \
        --algorithms custom_controller:CentroidPursuit,hierarchical,consensus --deployments 3

The scenario file names the class by import path: ``controller: {name:
custom_controller:CentroidPursuit, gain: 1.0}``.  See docs/controllers.md.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import ClassVar

import numpy as np

from rendezvous.controllers import Command, Controller, Observation, Problem


class CentroidPursuit(Controller):
    """``v_i = gain * mean_{j in N_i + {i}} (q_j - q_i)``; leaders have ``v = 0``.

    Parameters
    ----------
    gain : float
        In 1/s.  The engine bounds every speed to ``S_m`` afterwards.
    """

    name: ClassVar[str] = "centroid_pursuit"

    def __init__(self, gain: float = 1.0):
        if not gain > 0:
            raise ValueError(f"gain must be positive, got {gain}")  # -> a one-line error
        self.gain = float(gain)

    def reset(self, problem: Problem, rng: np.random.Generator) -> None:
        super().reset(problem, rng)  # keeps self.problem and self.rng
        self.lonely_steps = np.zeros(problem.n_robots, dtype=int)

    def step(self, obs: Observation) -> Command:
        n = self.problem.n_robots
        # who senses whom (both directions), and what each observer measures, in its frame
        observer, target = obs.sensor.neighbor_pairs()
        rel = obs.sensor.relative(observer, target)
        count = np.bincount(observer, minlength=n)
        v = np.stack(
            [np.bincount(observer, weights=rel[:, 0], minlength=n),
             np.bincount(observer, weights=rel[:, 1], minlength=n)], axis=1)
        v *= (self.gain / (count + 1.0))[:, None]  # +1: the robot itself, at its origin
        v[obs.is_leader | ~obs.active] = 0.0
        self.lonely_steps += count == 0
        return Command(v)


def main() -> None:
    import rendezvous as rv
    from rendezvous.compare import compare

    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))  # so that 'custom_controller:CentroidPursuit' imports
    result = rv.run(here / "custom_controller.yaml")
    d = result.to_dict()
    print(f"{result.controller}: converged={d['converged']} k_stop={d['k_stop']} "
          f"D_sum={d['d_sum']:.2f} m connected={d['group_graph_connected_every_step']}")
    c = compare(str(here / "custom_controller.yaml"),
                algorithms=["custom_controller:CentroidPursuit", "hierarchical", "consensus"],
                deployments=3, seed=0)
    print(c.format_table())


if __name__ == "__main__":
    main()
