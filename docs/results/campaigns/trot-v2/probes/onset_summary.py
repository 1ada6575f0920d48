import collections, gzip, json, sys
import numpy as np
rs = [json.loads(l) for l in (gzip.open(sys.argv[1], "rt") if sys.argv[1].endswith(".gz") else open(sys.argv[1])) if l.startswith("{")]
by = collections.defaultdict(dict)
for r in rs:
    by[(r["ctx"], r["seed"], r["shift"])][r["role"]] = r["cost"]
for ctx in sorted({k[0] for k in by}):
    for shift in sorted({k[2] for k in by if k[0] == ctx}):
        v = [x for k, x in by.items() if k[0] == ctx and k[2] == shift and len(x) == 3]
        g, o, s = (np.mean([x[r] for x in v]) for r in ("gp4", "oracle", "single"))
        print(f"{ctx:14s} shift {shift:+.2f} n={len(v):2d} gp4 {g:.2f} oracle vec {o:.2f} ({(o/g-1)*100:+.1f} %) single {s:.2f} ({(s/g-1)*100:+.1f} %)")
