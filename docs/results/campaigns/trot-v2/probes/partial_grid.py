"""The headroom of one context from the grid rows played so far (vectors with all their episodes): GP4, Optuna's
vector, the tuners, the best single vector, the per-episode oracle. Cost = -reward; rendering error; energy."""
import json, sys, collections
import numpy as np
cache, ctx = sys.argv[1], sys.argv[2]
rows = collections.defaultdict(dict)
for line in open(cache):
    r = json.loads(line); k = json.loads(r['key'])
    if k[0] != ctx: continue
    name = k[2] if not k[2].startswith('tuner') else f"tuner:{str(k[3])[:12]}"
    rows[name][k[-1]] = r['result']
seeds = sorted(rows['gp4'])
full = {n: v for n, v in rows.items() if all(s in v for s in seeds)}
grid = {n: v for n, v in full.items() if n.startswith('grid:')}
def stats(v, key):
    return float(np.mean([v[s][key] if key != 'cost' else -v[s]['reward'] for s in seeds]))
def line(name, v):
    return f"{name:44s} {stats(v, 'cost'):7.2f} / {stats(v, 'render_err'):.4f} / {stats(v, 'energy_J'):4.0f} J ticks {sum(v[s]['velocity_limit_hits'] for s in seeds)}"
gp4 = stats(rows['gp4'], 'cost')
oracle_cost = [min(-v[s]['reward'] for v in grid.values()) for s in seeds]
oracle = float(np.mean(oracle_cost))
print(f"{ctx}: {len(grid)} complete grid vectors of {len(seeds)} episodes")
for n in sorted(full, key=lambda n: stats(full[n], 'cost')):
    if not n.startswith('grid:'):
        share = (gp4 - stats(full[n], 'cost')) / (gp4 - oracle) if gp4 > oracle else float('nan')
        print(line(n, full[n]), f"  {100 * share:.0f} % of the headroom")
best = min(grid, key=lambda n: stats(grid[n], 'cost'))
print(line('best single grid vector ' + best[5:30], grid[best]), f"  {100 * (gp4 - stats(grid[best], 'cost')) / (gp4 - oracle):.0f} %")
print(f"oracle (per-episode best of {len(grid)}) {oracle:.2f} ({100 * (oracle / gp4 - 1):+.1f} % from GP4)")
