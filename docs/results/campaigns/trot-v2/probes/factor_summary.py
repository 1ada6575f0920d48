import collections, gzip, json, sys
import numpy as np
rs = [json.loads(l) for l in (gzip.open(sys.argv[1], "rt") if sys.argv[1].endswith(".gz") else open(sys.argv[1])) if l.startswith("{")]
by = collections.defaultdict(dict)
base = collections.defaultdict(dict)
for r in rs:
    by[(r["seed"], r["donor"], r["factor"])][r["role"]] = r["cost"]
    base[r["seed"]][r["role"]] = r["cost0"]
for f in ("plant", "spec", "push"):
    v = [(k, x) for k, x in by.items() if k[2] == f and len(x) == 3]
    if not v:
        continue
    adv = np.mean([x["gp4"] - x["oracle"] for _, x in v]); sadv = np.mean([x["gp4"] - x["single"] for _, x in v])
    adv0 = np.mean([base[k[0]]["gp4"] - base[k[0]]["oracle"] for k, _ in v])
    sadv0 = np.mean([base[k[0]]["gp4"] - base[k[0]]["single"] for k, _ in v])
    # the donor's own oracle advantage: is it the donor's factor that carries the choice?
    print(f"{f:6s} n={len(v):2d} oracle vec's advantage over GP4 {adv:.2f} (own episode {adv0:.2f}: {adv/adv0*100:.0f} % kept);"
          f" single's {sadv:.2f} (own {sadv0:.2f})")
