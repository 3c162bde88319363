"""`rendezvous export mcap`: read the file back with the MCAP reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rendezvous as rv
from rendezvous.cli import app
from rendezvous.replay import parents_at_steps, status_at_steps
from rendezvous.results import RunResult

mcap_reader = pytest.importorskip("mcap.reader")
from rendezvous.export.mcap import export_mcap  # noqa: E402

LEGACY = Path(__file__).parent / "data" / "legacy_results"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("mcap") / "scenario3"
    rv.run("scenario3", seed=2).save(d, figures=False)
    return d


def _read(path):
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        msgs = [(ch.topic, sc.name, sc.encoding, ch.message_encoding, m.log_time,
                 json.loads(m.data)) for sc, ch, m in reader.iter_messages()]
    return summary, msgs


def test_channels_schemas_counts_and_poses(run_dir, tmp_path):
    r = RunResult.load(run_dir)
    out = tmp_path / "run.mcap"
    info = export_mcap(run_dir, out)
    summary, msgs = _read(out)
    topics = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    assert topics["/scene"] == "foxglove.SceneUpdate"
    assert topics["/robots/7/pose"] == "foxglove.PoseInFrame"
    assert topics["/events"] == "foxglove.Log"
    assert topics["/metrics"] == "rendezvous.Metrics"
    assert len(topics) == r.n_robots + 4 and topics == info["channels"]
    assert all(sc.encoding == "jsonschema" and json.loads(sc.data)["title"] == sc.name
               for sc in summary.schemas.values())
    assert {m[3] for m in msgs} == {"json"}
    frames = r.steps + 1
    count = {}
    for m in msgs:
        count[m[0]] = count.get(m[0], 0) + 1
    assert count["/scene"] == frames and count["/robots/0/pose"] == frames
    assert count["/metrics"] == frames and count["/events"] == len(r.events)
    assert summary.statistics.message_count == len(msgs) == info["messages"]
    # a decoded pose equals the result, at its step's time
    k, robot = 123, 17
    pose = [m for m in msgs if m[0] == f"/robots/{robot}/pose"][k]
    assert pose[4] == k * round(r.dt * 1e9)
    p = pose[5]["pose"]["position"]
    assert (p["x"], p["y"]) == tuple(r.trajectory[k, robot].tolist())  # exact
    # the metrics are plottable numbers equal to the result's L(k)
    met = [m[5] for m in msgs if m[0] == "/metrics"]
    np.testing.assert_array_equal([m["lyapunov"] for m in met], r.lyapunov)
    assert met[-1]["handovers"] == r.handover_k.size
    # the scene's tree at step k is the result's tree; static entities come first, once
    scenes = [m[5] for m in msgs if m[0] == "/scene"]
    ids0 = [e["id"] for e in scenes[0]["entities"]]
    assert "arena" in ids0 and ids0[-3:] == ["robots", "tree", "faults"]
    assert [e["id"] for e in scenes[1]["entities"]] == ["robots", "tree", "faults"]
    tree = next(e for e in scenes[k]["entities"] if e["id"] == "tree")["lines"][0]
    parent = parents_at_steps(r, [k])[0]
    assert tree["type"] == 2 and len(tree["points"]) == 2 * int((parent >= 0).sum())
    faults = next(e for e in scenes[k]["entities"] if e["id"] == "faults")["spheres"]
    assert len(faults) == int((status_at_steps(r, [k])[0] > 0).sum()) > 0
    robots = next(e for e in scenes[k]["entities"] if e["id"] == "robots")["spheres"]
    assert robots[robot]["pose"]["position"]["x"] == r.trajectory[k, robot, 0]


def test_subsampled_frames_and_obstacles_and_goals(tmp_path):
    r = RunResult.load(LEGACY / "obstacles")
    info = export_mcap(r, tmp_path / "o.mcap", max_frames=10)
    assert len(info["frames"]) == 10 and info["counts"]["/metrics"] == r.steps + 1
    _, msgs = _read(tmp_path / "o.mcap")
    first = next(m[5] for m in msgs if m[0] == "/scene")
    assert sum(e["id"].startswith("obstacle/") for e in first["entities"]) == len(r.obstacles)
    h = RunResult.load(LEGACY / "herding")
    export_mcap(h, tmp_path / "h.mcap", max_frames=5)
    _, msgs = _read(tmp_path / "h.mcap")
    first = next(m[5] for m in msgs if m[0] == "/scene")
    assert any(e["id"].startswith("goal/") for e in first["entities"])


def test_cli_export_mcap(run_dir, tmp_path):
    out = tmp_path / "cli.mcap"
    res = CliRunner().invoke(app, ["export", "mcap", str(run_dir), "--out", str(out),
                                   "--max-frames", "20"])
    assert res.exit_code == 0, res.output
    assert "messages on" in res.output and out.stat().st_size > 0
    res = CliRunner().invoke(app, ["export", "mcap", str(tmp_path), "--out", str(out)])
    assert res.exit_code == 2 and "holds no saved run" in res.output
    assert not list(tmp_path.glob(".*.tmp"))
