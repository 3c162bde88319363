"""The engine's contract: reset / step / run, terminated vs truncated, determinism, the
log record it fills, the failed-link mask it shares with the sensors, the dynamics seam."""

import dataclasses

import numpy as np
import pytest

import rendezvous as rv
from rendezvous.graph import disk_edges, drop_links
from rendezvous.results import RunResult
from rendezvous.sim import RunLog, Simulation, StepInfo

from conftest import make_sim, tiny_scenario

LINE = [[0, 0], [0.5, 0], [1.0, 0], [1.5, 0]]  # a path 0-1-2-3, leader 0


# ------------------------------------------------------------------ failed links --
def test_drop_links_removes_exactly_the_failed_pairs_in_either_orientation():
    e = np.array([[0, 1], [0, 2], [1, 2], [2, 3]])
    assert drop_links(e, [(2, 0), (3, 2)], 4).tolist() == [True, False, True, False]
    assert drop_links(e, np.array([[1, 2]]), 4).tolist() == [True, True, False, True]
    assert drop_links(e, {(0, 1)}, 4).tolist() == [False, True, True, True]
    assert drop_links(e, set(), 4).all() and drop_links(e, None, 4).all()
    assert drop_links(np.empty((0, 2), dtype=int), [(0, 1)], 4).shape == (0,)
    # a failed pair that is no edge removes nothing
    assert drop_links(e, [(1, 3)], 4).all()


def test_engine_graph_and_sensor_drop_the_same_failed_link():
    tri = [[0, 0], [0.5, 0], [0.25, 0.4]]
    data = tiny_scenario(**{"robots.deployment.positions": tri})
    data["events"] = [{"t": 0, "kind": "link_failure", "link": [2, 1]}]
    sim = rv.setup(data).simulation()
    sim.step()
    g = sim._current_graph()
    graph_edges = {(int(i), int(j)) for i, j in zip(*g.nonzero()) if i < j}
    obs, tgt = sim.sensor.neighbor_pairs()
    sensed = {(int(i), int(j)) for i, j in zip(obs, tgt) if i < j}
    assert graph_edges == sensed == {(0, 1), (0, 2)}
    assert {tuple(x) for x in disk_edges(sim.q, 0.8).tolist()} == {(0, 1), (0, 2), (1, 2)}
