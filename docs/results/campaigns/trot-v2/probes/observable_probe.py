"""Issue 29 probe (session 30). Can the tuner's observation (layout v4) tell a terrain episode from a flat one? Observations of Optuna's vector
(the residuals' origin) on the suite's flat train_like and its 4 terrain contexts, fresh seeds; a linear and a small
MLP classifier trained on half the episodes, scored on the other half (per env step after the first). argv[1]: episodes per class (a multiple of 8). Output: observable-s30.txt."""
import json, sys
from multiprocessing import Pool
import numpy as np

TERRAINS = [None, {"kind": "slope", "angle_deg": 10.0}, {"kind": "steps", "height_m": 0.02},
            {"kind": "rough", "amplitude_m": 0.02}, {"kind": "slippery"}]


def play(args):
    import torch
    torch.set_num_threads(1)
    from agents.optuna_baseline import fixed_policy
    from quadmanip_gym.envs.factory import make_env
    i, terrain = args
    env = make_env("QuadManip-Trot-v0", **({"terrain": terrain} if terrain else {}))
    origin = json.load(open("docs/results/campaigns/trot-v2/paired-ppo-s28/origin.json"))
    pol = fixed_policy(env, origin)
    obs, _ = env.reset(seed=7_300_000 + i + (100_000 if terrain else 0))
    rows, sat = [], []
    while True:
        obs, _, term, trunc, info = env.step(pol(obs))
        rows.append(obs); sat.append(info["torque_saturation"])
        if term or trunc:
            break
    return i, terrain is not None, np.array(rows[1:]), np.array(sat[1:])


def split(eps, test):
    x = np.concatenate([e[2] for e in eps if ((e[0] // 4) % 2 == 1) == test])
    y = np.concatenate([np.full(len(e[2]), e[1], float) for e in eps if ((e[0] // 4) % 2 == 1) == test])
    s = np.concatenate([e[3] for e in eps if ((e[0] // 4) % 2 == 1) == test])
    return x, y, s


if __name__ == "__main__":
    n = int(sys.argv[1])
    jobs = [(i, None) for i in range(n)] + [(i, TERRAINS[1 + i % 4]) for i in range(n)]  # n a multiple of 8
    with Pool(2) as p:
        eps = p.map(play, jobs)
    # blocks of 4 episodes alternate train / test: every kind in both halves
    xtr, ytr, str_ = split(eps, False)
    xte, yte, ste = split(eps, True)
    mu, sd = xtr.mean(0), xtr.std(0) + 1e-6
    a, b = (xtr - mu) / sd, (xte - mu) / sd
    w = np.linalg.lstsq(np.c_[a, np.ones(len(a))], 2 * ytr - 1, rcond=None)[0]
    lin = np.mean((np.c_[b, np.ones(len(b))] @ w > 0) == (yte > 0.5))
    import torch
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(a.shape[1], 64), torch.nn.Tanh(), torch.nn.Linear(64, 64), torch.nn.Tanh(),
                              torch.nn.Linear(64, 1))
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
    ta, ty = torch.tensor(a, dtype=torch.float32), torch.tensor(ytr, dtype=torch.float32)
    for _ in range(2000):
        opt.zero_grad(); loss = torch.nn.functional.binary_cross_entropy_with_logits(net(ta)[:, 0], ty); loss.backward(); opt.step()
    mlp = np.mean((net(torch.tensor(b, dtype=torch.float32))[:, 0].detach().numpy() > 0) == (yte > 0.5))
    base = max(yte.mean(), 1 - yte.mean())
    print(f"{len(eps)} episodes, {len(a)} train / {len(b)} test steps; majority {base:.3f}, linear {lin:.3f}, MLP {mlp:.3f}")
    print(f"torque saturation share per step: flat {np.r_[str_[ytr == 0], ste[yte == 0]].mean():.3f}, "
          f"terrain {np.r_[str_[ytr == 1], ste[yte == 1]].mean():.3f}")
    # add the saturation share as a feature: does it tell them apart better?
    a2, b2 = np.c_[a, str_], np.c_[b, ste]
    w2 = np.linalg.lstsq(np.c_[a2, np.ones(len(a2))], 2 * ytr - 1, rcond=None)[0]
    print(f"linear with the segment's saturation share: {np.mean((np.c_[b2, np.ones(len(b2))] @ w2 > 0) == (yte > 0.5)):.3f}")
