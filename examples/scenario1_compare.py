"""Scenario 1 (Sec. V-D): Algorithm 2 against consensus [11] and circumcenter [12].

Runs every algorithm on the same seeded deployments of N = 10, 20, 30 and prints a table
like Table I (the paper's values beside ours); figures like Fig. 3 go to OUT.

    python examples/scenario1_compare.py [DEPLOYMENTS] [OUT]
"""

import sys

from rendezvous.compare import compare

k = int(sys.argv[1]) if len(sys.argv) > 1 else 5
out = sys.argv[2] if len(sys.argv) > 2 else "scenario1_compare"
result = compare("scenario1_n10,scenario1_n20,scenario1_n30",
                 algorithms="hierarchical,consensus,circumcenter", deployments=k, seed=0)
print(result.format_table())
result.save(out)
print(f"tables and figures written to {out}/")
