"""Regenerate the golden numbers of ``rendezvous reproduce --quick``.

    python scripts/regenerate_golden.py [--check]

Runs ``reproduce --quick`` (fixed seeds) in a temporary folder and writes its numbers to
``src/rendezvous/data/golden_quick.json``, printing the keys that changed.  Run it only when
a change of the algorithms' behaviour is intended, and say why in the commit: the test
``tests/test_reproduce.py::test_golden_numbers`` fails on any other change.  ``--check``
prints the differences and exits 1 when there are any, writing nothing.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from rendezvous import __version__
from rendezvous.reproduce import compare_numbers, format_differences, reproduce

GOLDEN = Path(__file__).resolve().parents[1] / "src" / "rendezvous" / "data" / "golden_quick.json"


def main() -> int:
    check = "--check" in sys.argv[1:]
    with tempfile.TemporaryDirectory() as tmp:
        numbers = reproduce(Path(tmp) / "report", quick=True, jobs=2).numbers
    old = json.loads(GOLDEN.read_text())["numbers"] if GOLDEN.exists() else {}
    diffs = compare_numbers(numbers, old)
    print(format_differences(diffs))
    if check:
        return 1 if diffs else 0
    GOLDEN.write_text(json.dumps({
        "about": "The numbers of `rendezvous reproduce --quick` at its fixed seeds; written by "
                 "scripts/regenerate_golden.py, checked by tests/test_reproduce.py.",
        "version": __version__,
        "numbers": numbers,
    }, indent=1) + "\n")
    print(f"{len(numbers)} numbers written to {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
