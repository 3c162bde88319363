"""Tables and report of a sweep, always rebuilt from the trial records.

* ``results.csv`` (and ``results.parquet`` with pyarrow): one row per trial;
* ``aggregate.csv``, ``aggregate.md``: per grid point the trial counts, the mean and sample
  STD (``ddof = 1``, :func:`rendezvous.tables.mean_std`) of ``D_sum``, ``k_stop``
  (converged trials) and ``steps``, the fault figures, and, beside grid points that are
  Scenario 5's set-up only, the paper's Table III (read from
  ``rendezvous/data/paper_tables.yaml``);
* ``convergence.png``, ``deployment.png`` (:func:`rendezvous.plotting.save_sweep_figures`);
* :func:`summary_line`, the sweep's last line.

Since the tables are rebuilt from the records, an interrupted and resumed sweep ends with
the same tables as an uninterrupted one.

References
----------
Sec. V-H of the paper: Table III (``D_sum`` Eq. 14 and ``k_stop`` Eq. 15, mean and STD
over the trials), Fig. 9 (deployment), Fig. 10 (mean ``L(k)``, Eq. 13); SEMANTICS R5.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..io import atomic_write_bytes, atomic_write_text
from ..tables import mean_std, plural, paper_tables, table_iii_reference, write_csv
from .grid import SweepSpec
from .trial import FAULT_KEYS, TRIAL_KEYS

__all__ = ["PAPER_TABLE3", "table_rows", "aggregate", "markdown", "write_tables",
           "mean_curves", "write_figures", "summary_line", "plural"]

#: Table III of the paper (Scenario 5): ``D_sum`` and ``k_stop``, mean and STD over 50
#: trials, by leader selection (read from ``rendezvous/data/paper_tables.yaml``)
PAPER_TABLE3: dict[str, dict[str, float]] = paper_tables()["table_iii"]["rows"]

_REF_KEYS = ("d_sum_mean", "d_sum_std", "k_stop_mean", "k_stop_std")
_FAULT_COLUMNS = {"n_orphans": "orphans", "n_final_orphans": "final orphans",
                  "counted_robots": "counted robots", "algorithm1_reruns": "Algorithm 1 re-runs",
                  "n_regenerations": "regenerations"}


def table_rows(records: list[dict], grid_keys: list[str]) -> list[dict]:
    """One row per trial: point, grid values, trial, seed, status, metrics, error."""
    rows = []
    for r in records:
        row = {"point": r["point"], **{k: r["overrides"].get(k) for k in grid_keys},
               "trial": r["trial"], "seed": r["seed"], "status": r["status"]}
        for k in TRIAL_KEYS:
            v = r.get(k)
            row[k] = json.dumps(v) if isinstance(v, (list, dict)) else v
        row["error"] = r.get("error")
        for k in FAULT_KEYS:
            row[k] = r.get(k)
        rows.append(row)
    return rows


def aggregate(records: list[dict], spec: SweepSpec) -> list[dict]:
    """Per grid point: counts, mean and sample STD (ddof = 1) of the metrics.

    ``k_stop`` statistics are over converged trials; ``d_sum``, ``steps`` and the fault
    figures over every trial that ran (a truncated trial counts its ``D_sum`` up to
    ``k_max``, R5).  The ``paper_*`` columns (Table III) are there only when a grid
    point is Scenario 5's set-up (:func:`rendezvous.tables.table_iii_reference`).
    """
    from ..scenarios import load_scenario

    out = []
    refs = [table_iii_reference(load_scenario(spec.config, p).resolved()) for p in spec.points]
    with_ref = any(ref is not None for ref in refs)
    for pi, point in enumerate(spec.points):
        rs = [r for r in records if r["point"] == pi]
        ok = [r for r in rs if r["status"] == "ok"]
        conv = [r for r in ok if r["converged"]]
        row = {"point": pi, **point, "trials": len(rs), "ran": len(ok),
               "errors": len(rs) - len(ok), "converged": len(conv)}
        for key, pool in (("d_sum", ok), ("k_stop", conv), ("steps", ok)):
            row[f"{key}_mean"], row[f"{key}_std"] = mean_std(r[key] for r in pool)
        row["max_robots_inside_obstacle"] = max(
            (r["max_robots_inside_obstacle"] or 0 for r in ok), default=None)
        for key in FAULT_KEYS:
            row[f"{key}_mean"], row[f"{key}_std"] = mean_std(r.get(key) for r in ok)
        if with_ref:
            for k in _REF_KEYS:
                row[f"paper_{k}"] = None if refs[pi] is None else refs[pi][k]
        out.append(row)
    return out


def _fmt(v, digits=1) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _has_faults(agg: list[dict]) -> bool:
    return any((r.get("n_regenerations_mean") or 0) > 0 or (r.get("n_orphans_mean") or 0) > 0
               for r in agg)


def markdown(agg: list[dict], spec: SweepSpec) -> str:
    """``aggregate.md``: one row per grid point; fault columns when a trial had faults,
    Table III columns when a point is Scenario 5's set-up."""
    keys = list(spec.grid)
    head = keys + ["converged", "D_sum mean (m)", "D_sum STD", "k_stop mean", "k_stop STD"]
    faults = _has_faults(agg)
    if faults:
        head += list(_FAULT_COLUMNS.values())
    has_ref = any(r.get("paper_d_sum_mean") is not None for r in agg)
    if has_ref:
        head += ["paper D_sum mean", "paper D_sum STD", "paper k_stop mean", "paper k_stop STD"]
    lines = [
        f"# Sweep of {spec.config.get('name')}: {plural(spec.trials, 'trial')} per point, "
        f"base seed {spec.base_seed}, rendezvous {__version__}",
        "",
        "STD is the sample standard deviation (ddof = 1); k_stop over converged trials."
        + (" Fault figures: means over the trials that ran." if faults else ""),
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for r in agg:
        cells = [str(r[k]) for k in keys] + [
            f"{r['converged']}/{r['trials']}", _fmt(r["d_sum_mean"]), _fmt(r["d_sum_std"]),
            _fmt(r["k_stop_mean"]), _fmt(r["k_stop_std"]),
        ]
        if faults:
            cells += [_fmt(r[f"{k}_mean"], 2) for k in _FAULT_COLUMNS]
        if has_ref:
            cells += [_fmt(r.get(f"paper_{k}")) for k in _REF_KEYS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(out: Path, spec: SweepSpec, records: list[dict]) -> tuple[list, list]:
    """``results.csv`` (+ ``.parquet``), ``aggregate.csv``, ``aggregate.md``, atomically."""
    rows = table_rows(records, list(spec.grid))
    agg = aggregate(records, spec)
    write_csv(out / "results.csv", rows)
    write_csv(out / "aggregate.csv", agg)
    atomic_write_text(out / "aggregate.md", markdown(agg, spec))
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        buf = pa.BufferOutputStream()
        pq.write_table(pa.Table.from_pylist(rows), buf)
        atomic_write_bytes(out / "results.parquet", buf.getvalue().to_pybytes())
    return rows, agg


def mean_curves(records: list[dict], spec: SweepSpec) -> list[tuple[dict, np.ndarray, np.ndarray]]:
    """Mean ``L(k)`` per grid point over its trials (a finished trial holds its last value).

    Returns ``[(point, k, mean_L), ...]``.
    """
    out = []
    for pi, point in enumerate(spec.points):
        rs = [r for r in records if r["point"] == pi and r["status"] == "ok"]
        if not rs:
            continue
        every = rs[0]["lyapunov_every"]
        k_end = max(r["steps"] for r in rs)
        k = np.arange(0, k_end + every, every)
        k[-1] = min(k[-1], k_end)
        curves = np.empty((len(rs), k.size))
        for i, r in enumerate(rs):
            ks = np.arange(len(r["lyapunov"])) * every
            ks[-1] = r["steps"]
            curves[i] = np.interp(k, ks, r["lyapunov"], right=r["lyapunov"][-1])
        out.append((point, k, curves.mean(axis=0)))
    return out


def write_figures(out: Path, spec: SweepSpec, records: list[dict], progress=None) -> list[Path]:
    """``convergence.png`` (mean L(k) per point, Fig. 10 style) and ``deployment.png``
    (trial 0's deployment, from its record, of the first grid point that ran; Fig. 9)."""
    from ..plotting import save_sweep_figures

    first = next((r for r in records if r["trial"] == 0 and r.get("deployment")), None)
    deployment = None if first is None else first["deployment"]
    point = None if first is None else ", ".join(f"{k} = {v}" for k, v in first["overrides"].items())
    arena = (spec.config["arena"]["x"], spec.config["arena"]["y"])
    obstacles = (spec.config.get("obstacles") or {}).get("polygons")
    return save_sweep_figures(
        out, mean_curves(records, spec), deployment, trials=spec.trials, arena=arena,
        obstacles=obstacles, name=str(spec.config.get("name")), point=point or None,
        seed=spec.seeds[0], progress=progress)


def summary_line(result, folder) -> str:
    """The sweep's last line: trials run and already done, time, failures, the folder.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> summary_line(SimpleNamespace(ran=1, skipped=0, wall_time=2.0, failed=2), "s")
    '1 trial run, 0 already done, in 2.0 s; 2 failed at set-up: see aggregate.csv; results in s/'
    """
    failed = getattr(result, "failed", 0)
    text = (f"{plural(result.ran, 'trial')} run, {result.skipped} already done, "
            f"in {result.wall_time:.1f} s")
    if failed:
        text += f"; {failed} failed at set-up: see aggregate.csv"
    return f"{text}; results in {folder}/"
