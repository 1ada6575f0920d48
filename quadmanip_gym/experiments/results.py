"""What a paper run leaves: its per-tick table (the CSV's columns), metrics and events (quadmanip_gym.experiments.runs
makes them, .report and .plots read them)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadmanip_gym.experiments.paper import PaperRun

CSV_COLUMNS = (
    ["t"]
    + [f"{name}_{a}" for name in ("fe", "base", "base_ref", "ee", "ee_ref", "fb_des", "fb_app", "fe_used") for a in "xyz"]
)  # fe: the force that acted on the EE (the truth); fe_used: the force the controller used (sensed or observed)


@dataclass
class RunResult:
    run_id: str
    run: PaperRun
    table: np.ndarray  # (ticks, len(CSV_COLUMNS))
    metrics: dict
    events: dict
    twin: np.ndarray | None = None  # trot only: the same run without the force (same columns)

    def column(self, name: str) -> np.ndarray:
        return self.table[:, CSV_COLUMNS.index(name)]

    def block(self, name: str, table: np.ndarray | None = None) -> np.ndarray:
        """(ticks, 3) of base, base_ref, ee, ee_ref, fe, fb_des or fb_app (of `table`, default the run's)."""
        i = CSV_COLUMNS.index(f"{name}_x")
        return (self.table if table is None else table)[:, i : i + 3]

    def gait_subtracted(self, name: str) -> np.ndarray:
        """Trot: displacement minus the no-force twin's, the force response without the gait's own sway."""
        n = min(len(self.table), len(self.twin))
        return self.block(name)[:n] - self.block(name, self.twin)[:n]
