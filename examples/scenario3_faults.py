"""Scenario 3 (Sec. V-F): multi-point rendezvous with mobility and communication faults.

Runs the preset and the same deployment without faults (scenario2_m2) and writes the
Fig. 6 / Fig. 7 style figures to OUT.

    python examples/scenario3_faults.py [SEED] [OUT]
"""

import sys

import rendezvous as rv

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
out = sys.argv[2] if len(sys.argv) > 2 else "scenario3"
faulty = rv.run("scenario3", seed=seed)
clean = rv.run("scenario2_m2", seed=seed)
d = faulty.to_dict()
print(f"with faults:    k_stop {faulty.k_stop}, D_sum {faulty.d_sum:.2f} m")
print(f"without faults: k_stop {clean.k_stop}, D_sum {clean.d_sum:.2f} m")
for e in d["events"]:
    print(f"  t = {e['t']:>3}: {e['kind']} robot {e.get('robot')}")
faulty.save(out)
print(f"results and figures written to {out}/")
