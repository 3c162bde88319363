"""The paper's reference tables live in one data file (rendezvous/data/paper_tables.yaml):
it holds the paper's values, compare and sweep read it, and the docs quote it exactly."""

import re
from pathlib import Path

import pytest

from rendezvous.compare import PAPER_TABLE_I
from rendezvous.scenarios import load_scenario
from rendezvous.sweep import PAPER_TABLE3
from rendezvous.tables import (mean_std, paper_tables, table_i, table_i_reference,
                               table_iii_reference)

ROOT = Path(__file__).resolve().parents[1]
SEMANTICS = (ROOT / "docs" / "semantics.md").read_text()
README = (ROOT / "README.md").read_text()


def test_file_holds_the_papers_values():
    t = paper_tables()
    # Table I, Sec. V-D, as printed in the paper's text
    paper = (ROOT.parent / "shared" / "paper" / "multi-point-rendezvous.txt")
    if paper.exists():
        text = paper.read_text()
        assert "Ours\t$D_{sum}(m)$\t9.31\t23.11\t39.45" in text
    assert t["table_i"]["d_sum"]["circumcenter"] == {10: 12.76, 20: 30.69, 30: 58.7}
    assert t["table_i"]["k_stop"]["consensus"] == {10: 615, 20: 654, 30: None}
    assert t["table_ii"]["d_sum"] == {2: 29.51, 3: 21.81, 4: 15.62}
    assert t["table_ii"]["k_stop"] == {2: 199, 3: 182, 4: 131}
    assert t["table_ii"]["group_sizes"][3] == [16, 8, 6]
    assert t["table_iii"]["rows"]["random"] == {"d_sum_mean": 1747, "d_sum_std": 584,
                                                "k_stop_mean": 2316, "k_stop_std": 751}


def test_compare_and_sweep_read_the_file():
    t = paper_tables()
    assert PAPER_TABLE_I == table_i()
    assert PAPER_TABLE_I["hierarchical"][20] == (t["table_i"]["d_sum"]["hierarchical"][20],
                                                 t["table_i"]["k_stop"]["hierarchical"][20])
    assert PAPER_TABLE3 == t["table_iii"]["rows"]
    for preset in t["table_i"]["presets"].values():
        load_scenario(preset)  # the presets named exist
    for preset in t["table_iii"]["presets"]:
        load_scenario(preset)


def test_references_only_beside_the_papers_setups():
    s1 = load_scenario("scenario1_n10").resolved()
    assert table_i_reference(s1, "hierarchical") == (9.31, 549)
    assert table_i_reference(s1, "consensus") == (13.99, 615)
    assert table_i_reference(s1, "connectivity") == (None, None)  # not in Table I
    renamed = dict(s1, name="my_copy", seed=7)
    assert table_i_reference(renamed, "hierarchical") == (9.31, 549)
    assert table_i_reference(load_scenario("scenario1_n10", {"robots.max_speed": 0.2})
                             .resolved(), "hierarchical") == (None, None)
    s5 = load_scenario("scenario5").resolved()
    assert table_iii_reference(s5)["k_stop_mean"] == 1234
    assert table_iii_reference(load_scenario("scenario5_random").resolved())["k_stop_mean"] == 2316
    assert table_iii_reference(load_scenario("scenario5", {"leaders.min_group_size": 7})
                               .resolved()) is None
    given = load_scenario("scenario5").resolved()
    given["leaders"] = dict(given["leaders"], ids=[0, 1])  # as a resolved config holds them
    assert table_iii_reference(given) is None
    assert table_iii_reference(load_scenario("scenario2_m2").resolved()) is None


def test_mean_std_is_the_sample_std_and_undefined_for_one_value():
    assert mean_std([2.0, 4.0]) == (3.0, pytest.approx(2 ** 0.5))
    assert mean_std([2.0, None, 4.0]) == mean_std([2.0, 4.0])
    assert mean_std([3.0]) == (3.0, None)
    assert mean_std([None]) == (None, None)


# ---------------------------------------------------------------- the docs --
def _section(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return text[i:text.index(end, i + len(start))]


def _num(s: str):
    s = s.strip()
    return None if s == "-" else (float(s) if "." in s else int(s))


def test_docs_table_i_values_are_the_files():
    sec = _section(SEMANTICS, "**Scenario 1 (Table I).**", "Mean `k_stop / k_bound`")
    t = paper_tables()["table_i"]
    ns = [10, 20, 30]
    algorithm, seen = None, 0
    for line in sec.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 5 or cells[1] not in ("`D_sum` (m)", "`k_stop`"):
            continue
        if cells[0]:
            algorithm = cells[0].split(" ")[0]
        metric = "d_sum" if cells[1].startswith("`D_sum`") else "k_stop"
        quoted = [_num(re.search(r"\(([^)]*)\)\s*$", c).group(1)) for c in cells[2:]]
        assert quoted == [t[metric][algorithm][n] for n in ns], (algorithm, metric)
        seen += 1
    assert seen == 6


def test_docs_table_ii_values_are_the_files():
    sec = _section(SEMANTICS, "**`k_stop` is about twice the paper's.**", "The lower bound is")
    t = paper_tables()["table_ii"]
    seen = 0
    for line in sec.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or not cells[0].isdigit():
            continue
        m = int(cells[0])
        sizes = re.search(r"\(([^)]*)\)", cells[2]).group(1)
        assert [int(x) for x in sizes.split(",")] == t["group_sizes"][m]
        assert _num(re.search(r"\(([^)]*)\)", cells[3]).group(1)) == t["k_stop"][m]
        assert _num(re.search(r"\(([^)]*)\)", cells[4]).group(1)) == t["d_sum"][m]
        seen += 1
    assert seen == 3


@pytest.mark.parametrize("text, start", [
    (SEMANTICS, "**Scenario 5 (Table III).**"),
    (README, "Results of the command above"),
])
def test_docs_table_iii_values_are_the_files(text, start):
    sec = text[text.index(start):][:1500]  # the table follows the sentence
    rows = paper_tables()["table_iii"]["rows"]
    seen = 0
    for line in sec.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not cells or not (cells[0].startswith("random") or cells[0].startswith("optimized")):
            continue
        row = rows["random" if cells[0].startswith("random") else "optimal"]
        quoted = [_num(re.search(r"\((?:paper )?([^)]*)\)", c).group(1)) for c in cells[1:5]]
        assert quoted == [row[k] for k in ("d_sum_mean", "d_sum_std", "k_stop_mean",
                                           "k_stop_std")], cells[0]
        seen += 1
    assert seen == 2


def test_semantics_names_the_file():
    assert "src/rendezvous/data/paper_tables.yaml" in SEMANTICS
