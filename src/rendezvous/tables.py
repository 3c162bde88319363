"""What ``compare`` and ``sweep`` share: one statistics helper, one CSV writer, and the
paper's reference tables.

* :func:`mean_std` is the mean and the **sample** standard deviation (``ddof = 1``) of a
  set of runs, the estimate of the spread of the population the runs are drawn from, as
  the paper's Table III reports it "over all the trials".  With fewer than two values the
  sample STD is undefined: it is ``None`` (an empty CSV cell, ``-`` in a text table), not
  ``0``, so that one run never looks like a perfectly repeatable one.
* :func:`csv_text` / :func:`write_csv` write a list of row dicts with the keys of the
  first row as the header, ``None`` as an empty cell.
* :func:`paper_tables` reads ``rendezvous/data/paper_tables.yaml``, the one file holding
  the paper's Tables I, II and III; :func:`table_i`, :func:`table_iii_reference` give
  their rows to ``compare`` and ``sweep``, beside the set-ups the tables describe only.

References
----------
Sec. V-D Table I, Sec. V-E Table II, Sec. V-H Table III of the paper; Eq. (14) ``D_sum``,
Eq. (15) ``k_stop``.
"""

from __future__ import annotations

import copy
import csv
import functools
import io
from collections.abc import Iterable
from importlib import resources
from typing import Any

import numpy as np
import yaml

from .io import atomic_write_text

__all__ = ["mean_std", "plural", "csv_text", "write_csv", "paper_tables", "table_i",
           "table_i_reference", "table_iii_reference", "PAPER_TABLES_FILE"]

#: the data file's name inside the package (``rendezvous/data/``)
PAPER_TABLES_FILE = "paper_tables.yaml"


# ----------------------------------------------------------------- statistics --
def mean_std(values: Iterable[float | None]) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation (``ddof = 1``) of the values that are not ``None``.

    Parameters
    ----------
    values : iterable of float or None
        ``None`` entries (a run that did not converge has no ``k_stop``) are left out.

    Returns
    -------
    mean, std : float or None
        ``(None, None)`` without values; ``std`` is ``None`` with a single value (the
        sample STD of one value is undefined).

    Examples
    --------
    >>> mean_std([1.0, 2.0, 3.0])
    (2.0, 1.0)
    >>> mean_std([5.0, None])
    (5.0, None)
    >>> mean_std([])
    (None, None)
    """
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return None, None
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else None)


def plural(n: int, word: str, words: str | None = None) -> str:
    """``"1 trial"``, ``"2 trials"``.

    Examples
    --------
    >>> plural(1, "trial"), plural(0, "trial"), plural(3, "run")
    ('1 trial', '0 trials', '3 runs')
    """
    return f"{n} {word if n == 1 else (words or word + 's')}"


# ------------------------------------------------------------------------ CSV --
def csv_text(rows: list[dict[str, Any]]) -> str:
    """CSV text of ``rows``: the first row's keys are the header, ``None`` an empty cell.

    Examples
    --------
    >>> print(csv_text([{"a": 1, "b": None}, {"a": 2.5, "b": "x"}]), end="")
    a,b
    1,
    2.5,x
    >>> csv_text([])
    ''
    """
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


def write_csv(path, rows: list[dict[str, Any]]) -> None:
    """Write :func:`csv_text` of ``rows`` to ``path`` atomically."""
    atomic_write_text(path, csv_text(rows))


# ------------------------------------------------------- the paper's tables --
@functools.lru_cache(maxsize=1)
def _load() -> dict:
    text = resources.files("rendezvous").joinpath("data", PAPER_TABLES_FILE).read_text("utf-8")
    return yaml.safe_load(text)


def paper_tables() -> dict:
    """The paper's Tables I-III as stored in ``rendezvous/data/paper_tables.yaml`` (a copy).

    Examples
    --------
    >>> t = paper_tables()
    >>> t["table_i"]["d_sum"]["hierarchical"][10], t["table_iii"]["rows"]["optimal"]["k_stop_mean"]
    (9.31, 1234)
    """
    return copy.deepcopy(_load())


def table_i() -> dict[str, dict[int, tuple[float, int | None]]]:
    """Table I as ``{algorithm: {N: (D_sum m, k_stop)}}``; ``k_stop`` ``None`` = "-".

    Examples
    --------
    >>> table_i()["consensus"][30]
    (46.9, None)
    """
    t = _load()["table_i"]
    return {a: {int(n): (float(d), None if t["k_stop"][a][n] is None else int(t["k_stop"][a][n]))
                for n, d in by_n.items()}
            for a, by_n in t["d_sum"].items()}


# keys of a resolved config that do not change a run's numbers or only name it
_NOT_THE_SETUP = ("name", "description", "seed", "output")


@functools.lru_cache(maxsize=8)
def _preset_config(name: str) -> dict:
    from .scenarios import load_scenario

    return load_scenario(name).resolved()


def _same_setup(config: dict, preset: str, also_ignore: tuple[str, ...] = ()) -> bool:
    """Whether ``config`` equals the preset's resolved config in everything that shapes a
    run (name, description, seed and output settings aside, and ``also_ignore``)."""
    ref = _preset_config(preset)
    skip = _NOT_THE_SETUP + also_ignore

    def dump(c):
        return yaml.safe_dump({k: v for k, v in c.items() if k not in skip}, sort_keys=True)

    return dump(config) == dump(ref)


def table_i_reference(config: dict, algorithm: str) -> tuple[float | None, int | None]:
    """Table I's ``(D_sum, k_stop)`` of ``algorithm`` for a resolved config that is a
    Scenario 1 set-up (a ``scenario1_nN`` preset's, whatever its controller), else
    ``(None, None)``; ``k_stop`` is ``None`` where the paper prints "-".

    Examples
    --------
    >>> from rendezvous.scenarios import load_scenario
    >>> table_i_reference(load_scenario("scenario1_n20").resolved(), "circumcenter")
    (30.69, 484)
    >>> table_i_reference(load_scenario("scenario1_n20", {"k_max": 50}).resolved(), "circumcenter")
    (None, None)
    """
    t = _load()["table_i"]
    n = (config.get("robots") or {}).get("count")
    preset = t["presets"].get(n)
    if preset is None or algorithm not in t["d_sum"]:
        return None, None
    if not _same_setup(config, preset, also_ignore=("controller",)):
        return None, None
    return table_i()[algorithm][n]


def table_iii_reference(config: dict) -> dict | None:
    """Table III's row for a resolved config that is Scenario 5's set-up, else ``None``.

    A config is Scenario 5's when everything that shapes a run (arena, robots, obstacles,
    controller, sensing, ``eps``, ``dt``, ``k_max``, events, ...) equals the ``scenario5``
    preset's, its leaders are chosen (not given by ``ids``), ``M`` is the preset's, and the
    selection is ``random`` or ``optimal`` with the preset's group-size bounds (Eq. 10);
    the row is the one of that selection.  The name does not matter: ``scenario5`` with
    ``--set robots.count=40`` is not Table III's set-up, a renamed copy of the file is.

    Examples
    --------
    >>> from rendezvous.scenarios import load_scenario
    >>> table_iii_reference(load_scenario("scenario5_random").resolved())["d_sum_mean"]
    1747
    >>> table_iii_reference(load_scenario("scenario5", {"robots.count": 40}).resolved()) is None
    True
    """
    t = _load()["table_iii"]
    preset = t["presets"][0]
    if not _same_setup(config, preset, also_ignore=("leaders",)):
        return None
    ld, ref_ld = config.get("leaders") or {}, _preset_config(preset)["leaders"]
    if ld.get("ids") is not None or ld.get("count") != ref_ld["count"]:
        return None
    selection = ld.get("selection")
    if selection == "optimal":
        bounds = ("min_group_size", "max_group_size", "max_tree_distance", "candidates")
        if any(ld.get(k) != ref_ld[k] for k in bounds):
            return None
    row = t["rows"].get(selection)
    return None if row is None else dict(row)
