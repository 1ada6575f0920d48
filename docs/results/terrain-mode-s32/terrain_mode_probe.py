"""Session 32 probe: what the controller's terrain mode (ground_model feet: the plane read from the feet, and the trot
of terrain_foot_placement) costs on the suite's terrain contexts, and which of its settings. Zero action (the spec's
gains, the gait box centre), the Trot env's distribution, seeds 1000000-1 (the suite's first two); walking rows at
0.3 m/s over steps, seeds 0-1. One JSON row per episode (cost = -reward summed, energy, mean rendering error, fall). The "mode" and "placement"
parts play the terrain trot as it was until session 32 (apex 14 cm), whatever configs/controller.yaml says now.

Usage: python terrain_mode_probe.py OUT.jsonl  (mode | placement | swing, default all)"""
import json
import sys

import gymnasium as gym
import numpy as np

import quadmanip_gym  # noqa: F401
from controllers.params import ControllerParams

PLACEMENT = {}  # the terrain trot's settings replaced for the "placement" and "swing" parts
_original = ControllerParams.trot_placement
ControllerParams.trot_placement = lambda self, reads: (
    _original(self, reads).model_copy(update=PLACEMENT) if reads else _original(self, reads))

SUITE = {"steps": {"kind": "steps", "height_m": 0.02}, "rough": {"kind": "rough", "amplitude_m": 0.02},
         "slippery": {"kind": "slippery"}, "slope": {"kind": "slope", "angle_deg": 10.0}}
FLAT_VALUES = {"swing_height": 0.08, "swing_lift": 0.0, "touchdown_speed": 0.3, "max_touchdown_delay": 0.1,
               "contact_decides": False}  # configs/controller.yaml foot_placement's values of the terrain keys
WALK = {"command_speed": [0.3, 0.3], "command_lateral": [0.0, 0.0]}


def play(kwargs, seed):
    env = gym.make("QuadManip-Trot-v0", **kwargs)
    env.reset(seed=seed)
    cost = energy = 0.0
    render = []
    while True:
        _, r, terminated, truncated, info = env.step(np.zeros(8, np.float32))
        cost, energy = cost - r, energy + info["energy_J"]
        render.append(info["render_error"])
        if terminated or truncated:
            return {"cost": round(cost, 2), "energy_J": round(energy), "render": round(float(np.mean(render)), 4),
                    "fell": bool(info["fell"])}


def runs(part):
    """(label, env kwargs, placement replacements, seeds) of one part."""
    if part == "mode":  # each suite terrain with the terrain mode (auto) and the flat-floor controller; flat both ways
        yield "flat", {}, {}, (1000000, 1000001)
        yield "flat, ground_model feet", {"controller": {"ground_model": "feet"}}, {}, (1000000, 1000001)
        for name, terrain in SUITE.items():
            yield name, {"terrain": terrain}, {}, (1000000, 1000001)
            yield f"{name}, ground_model flat", {"terrain": terrain, "controller": {"ground_model": "flat"}}, {}, (
                1000000, 1000001)
    elif part == "placement":  # the flat floor in the terrain mode, each terrain setting back at the flat trot's
        feet = {"controller": {"ground_model": "feet"}}
        yield "all terrain settings", feet, {}, (1000000, 1000001)
        yield "all at the flat trot's", feet, FLAT_VALUES, (1000000, 1000001)
        for key, value in FLAT_VALUES.items():
            yield f"{key} = {value}", feet, {key: value}, (1000000, 1000001)
    else:  # the terrain trot's swing apex
        for height in (0.14, 0.11, 0.08):
            for name, terrain in SUITE.items():
                yield f"{name}, swing {height}", {"terrain": terrain}, {"swing_height": height}, (1000000, 1000001)
            for cm in (2, 8):
                yield f"walk steps {cm} cm, swing {height}", {"terrain": {"kind": "steps", "height_m": cm / 100}, **WALK}, {
                    "swing_height": height}, (0, 1)


if __name__ == "__main__":
    parts = sys.argv[2:] or ["mode", "placement", "swing"]
    with open(sys.argv[1], "a") as out:
        for part in parts:
            for label, kwargs, replaced, seeds in runs(part):
                PLACEMENT.clear()
                PLACEMENT.update({"swing_height": 0.14, "swing_height_gain": 0.0, "swing_height_max": 0.3} | replaced)
                for seed in seeds:
                    row = {"part": part, "run": label, "seed": seed} | play(kwargs, seed)
                    out.write(json.dumps(row) + "\n")
                    out.flush()
                    print(row, flush=True)
