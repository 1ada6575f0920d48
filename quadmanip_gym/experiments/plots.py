"""Figures in the paper's layout: reference dashed, simulated solid."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from controllers.template import template_state_matrices  # noqa: E402
from quadmanip_gym import metrics  # noqa: E402

VARIANT_COLORS = {"low": "tab:blue", "nominal": "black", "high": "tab:red"}
AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _variant(run_id: str) -> str:
    return run_id.rsplit("-", 1)[-1]


def _color(run_id: str) -> str:
    return VARIANT_COLORS.get(_variant(run_id), None)


def step_figure(results, path: Path, title: str, label) -> Path:
    """Base (top) and EE (bottom) x displacement for each variant, as the paper's Figs. 2 and 5."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for r in results:
        t, c = r.column("t"), _color(r.run_id)
        for ax, name in zip(axes, ("base", "ee")):
            ax.plot(t, 1e3 * r.block(name)[:, 0], color=c, label=f"{label(r)} simulated")
            ax.plot(t, 1e3 * r.block(f"{name}_ref")[:, 0], color=c, ls="--", label=f"{label(r)} reference")
    axes[0].set_ylabel("base x [mm]")
    axes[1].set_ylabel("end-effector x [mm]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=3)
    fig.suptitle(title)
    return _save(fig, path)


def chirp_figure(results, path: Path, name: str, title: str) -> Path:
    """Rows: base masses; columns: chirp along x and y (the paper's Figs. 3 and 4)."""
    variants = list(dict.fromkeys(_variant(r.run_id) for r in results))
    fig, axes = plt.subplots(len(variants), 2, figsize=(10, 2.4 * len(variants)), sharex=True, squeeze=False)
    for r in results:
        row, col = variants.index(_variant(r.run_id)), AXIS_INDEX[r.run.force.axis]
        ax = axes[row, min(col, 1)]
        t = r.column("t")
        ax.plot(t, 1e3 * r.block(name)[:, col], color="black", lw=0.8, label="simulated")
        ax.plot(t, 1e3 * r.block(f"{name}_ref")[:, col], color="tab:red", ls="--", lw=0.8, label="reference")
        ax.set_title(f"{r.run_id}: M_b = {r.run.base[0]:g} kg", fontsize=9)
        ax.set_ylabel(f"{'base' if name == 'base' else 'EE'} {r.run.force.axis} [mm]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


GP_COLORS = {"gp1": "tab:blue", "gp2": "black", "gp3": "tab:orange", "gp4": "tab:red"}


def trot_figure(results, path: Path, title: str) -> Path:
    """Base (top) and EE (bottom) x while trotting for GP1-GP4: raw (left) and gait-subtracted (right)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex=True)
    for r in results:
        t, c = r.column("t"), GP_COLORS.get(_variant(r.run_id))
        g = r.run.gait
        label = f"{_variant(r.run_id).upper()} (df {g.duty_factor:g}, fs {g.step_frequency:g})"
        for row, name in enumerate(("base", "ee")):
            ref = 1e3 * r.block(f"{name}_ref")[:, 0]
            axes[row, 0].plot(t, 1e3 * r.block(name)[:, 0], color=c, lw=0.9, label=label)
            sub = 1e3 * r.gait_subtracted(name)[:, 0]
            axes[row, 1].plot(t[: len(sub)], sub, color=c, lw=0.9, label=label)
            for ax in axes[row]:
                ax.plot(t, ref, color=c, ls="--", lw=0.8)
    for col, kind in enumerate(("raw", "gait-subtracted")):
        axes[0, col].set_title(f"{kind} (reference dashed)", fontsize=9)
        axes[1, col].set_xlabel("time [s]")
    axes[0, 0].set_ylabel("base x [mm]")
    axes[1, 0].set_ylabel("end-effector x [mm]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def base_force_figure(results, path: Path) -> Path:
    """Fig. 8: desired vs applied base force along x for each trot run, with the tracking error."""
    cols = 4
    rows = int(np.ceil(len(results) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(14, 2.8 * rows), sharex=True, squeeze=False)
    for ax, r in zip(axes.flat, results):
        t = r.column("t")
        ax.plot(t, r.block("fb_des")[:, 0], color="tab:red", ls="--", lw=0.8, label="desired F_b^d")
        ax.plot(t, r.block("fb_app")[:, 0], color="black", lw=0.6, label="applied M_b xdd_b")
        err = r.metrics["base_force"]["x"]
        ax.set_title(f"{r.run_id}: RMSE {err['rmse']:.1f} N ({100 * err['nrmse']:.0f} %)", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].set_ylabel("base force x [N]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Fig. 8: desired vs applied base force along x while trotting")
    return _save(fig, path)


def paper_figures(results, out: Path) -> list[Path]:
    """Every paper figure whose runs are in `results`."""
    by_fig: dict[str, list] = {}
    for r in results:
        by_fig.setdefault(r.run.figure, []).append(r)
    made = []
    if "fig2" in by_fig:
        made.append(step_figure(by_fig["fig2"], out / "fig2.png", "Fig. 2: base inertia shaping, 50 N step",
                                lambda r: f"M_b {r.run.base[0]:g} kg"))
    if "fig3" in by_fig:
        made.append(chirp_figure(by_fig["fig3"], out / "fig3.png", "base", "Fig. 3: base under a 0-5 Hz chirp"))
        made.append(chirp_figure(by_fig["fig3"], out / "fig4.png", "ee", "Fig. 4: end-effector under a 0-5 Hz chirp"))
    if "fig5" in by_fig:
        made.append(step_figure(by_fig["fig5"], out / "fig5.png", "Fig. 5: end-effector inertia shaping, 50 N step",
                                lambda r: f"M_e {r.run.ee[0]:g} kg"))
    for fig_id, inertia in (("fig6", "low (0.4 kg)"), ("fig7", "high (10 kg)")):
        if fig_id in by_fig:
            made.append(trot_figure(by_fig[fig_id], out / f"{fig_id}.png",
                                    f"Fig. {fig_id[-1]}: trotting in place, 50 N step, {inertia} EE inertia"))
    trots = by_fig.get("fig6", []) + by_fig.get("fig7", [])
    if trots:
        made.append(base_force_figure(trots, out / "fig8.png"))
    return made


def bode(chirps, path: Path) -> Path:
    """Rendered base and EE compliance (H1 estimate from the chirps) against the template's analytic one."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for r in chirps:
        axis = AXIS_INDEX[r.run.force.axis]
        t, force = r.column("t"), r.block("fe")[:, axis]
        a, b = template_state_matrices(r.run.impedance())
        for col, name in enumerate(("base", "ee")):
            f, h = metrics.frequency_response(t, force, r.block(name)[:, axis], max(r.run.force.f0, 0.2), r.run.force.f1)
            ref = metrics.template_response(a[axis], b[axis], col, f)
            color = _color(r.run_id)
            style = "-" if r.run.force.axis == "x" else ":"
            label = f"{r.run_id} robot"
            axes[0, col].semilogx(f, 20 * np.log10(np.abs(h)), color=color, ls=style, label=label)
            axes[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(h))), color=color, ls=style)
            if r.run.force.axis == "x":
                axes[0, col].semilogx(f, 20 * np.log10(np.abs(ref)), color=color, ls="--", lw=2, alpha=0.5,
                                      label=f"M_b {r.run.base[0]:g} template")
                axes[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(ref))), color=color, ls="--", lw=2, alpha=0.5)
    for col, name in enumerate(("base", "end-effector")):
        axes[0, col].set_title(f"{name} compliance |X/F_e|")
        axes[0, col].set_ylabel("magnitude [dB re 1 m/N]")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("frequency [Hz]")
        for ax in axes[:, col]:
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=6, ncol=2)
    fig.suptitle("Rendered compliance from the 0-5 Hz chirps (solid x, dotted y) vs template (dashed)")
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def demo_figure(t: np.ndarray, blocks: dict, path: Path) -> Path:
    """Base (top) and EE (bottom) displacement per axis, actual solid, reference dashed."""
    fig, axes = plt.subplots(2, 3, figsize=(12, 5.5), sharex=True)
    for row, part in enumerate(("base", "ee")):
        for col, axis in enumerate("xyz"):
            ax = axes[row, col]
            ax.plot(t, 1e3 * blocks[part][:, col], color="black", lw=0.9, label="robot")
            ax.plot(t, 1e3 * blocks[f"{part}_ref"][:, col], color="tab:red", ls="--", lw=1.0, label="template")
            ax.set_title(f"{'base' if part == 'base' else 'end-effector'} {axis}", fontsize=9)
            ax.set_ylabel("[mm]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Demo: trot in place (df 0.65, fs 1.4 Hz), 50 N step along x at the EE, nominal gains")
    return _save(fig, path)


def gait_feasibility_figure(doc: dict, path: Path) -> Path:
    """Heat maps over (step frequency, duty factor): the legs' peak speed demand (worst condition) and the
    mean power trotting in place without a push, with the feasible gaits outlined."""
    dfs = sorted({r["duty_factor"] for r in doc["runs"]})
    fss = sorted({r["step_frequency"] for r in doc["runs"]})
    demand = np.zeros((len(dfs), len(fss)))
    power = np.full_like(demand, np.nan)
    feasible = np.ones_like(demand, dtype=bool)
    for r in doc["runs"]:
        i, j = dfs.index(r["duty_factor"]), fss.index(r["step_frequency"])
        demand[i, j] = max(demand[i, j], r["unlimited"]["peak_leg_speed_ratio"])
        if r["condition"] == "in_place":
            power[i, j] = r["limited"]["mean_power_W"]
        feasible[i, j] &= r["feasible"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    panels = ((axes[0], demand, "legs' peak |qd| / qd_max, speed bounds off (worst condition)", "RdYlGn_r", 0, 2, "{:.2f}"),
              (axes[1], power, "mean mechanical power [W], bounds on, in place, no push", "viridis", None, None, "{:.0f}"))
    for ax, values, title, cmap, vmin, vmax, fmt in panels:
        image = ax.imshow(values, origin="lower", aspect="auto", cmap=cmap, vmin=vmin,
                          vmax=vmax if vmax is not None else np.nanpercentile(values, 90))
        fig.colorbar(image, ax=ax)
        for i in range(len(dfs)):
            for j in range(len(fss)):
                ax.text(j, i, fmt.format(values[i, j]), ha="center", va="center", fontsize=8)
                if feasible[i, j]:
                    ax.add_patch(plt.Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False, lw=2, ec="black"))
        ax.set_xticks(range(len(fss)), [f"{f:g}" for f in fss])
        ax.set_yticks(range(len(dfs)), [f"{d:g}" for d in dfs])
        ax.set_xlabel("step frequency [Hz]")
        ax.set_ylabel("duty factor")
        ax.set_title(title, fontsize=9)
    fig.suptitle("Trot gaits within the joint speed limits (outlined: feasible in every condition)")
    return _save(fig, path)


def limits_figure(doc: dict, path: Path) -> Path:
    """Heat maps of `quadmanip limits`: EE 3D NRMSE [%] by sensor delay and cut-off, one panel per EE mass;
    runs that fell or failed QPs are marked."""
    masses, delays, cutoffs = doc["ee_masses_kg"], doc["delays_ms"], doc["cutoffs_hz"]
    fig, axes = plt.subplots(1, len(masses), figsize=(3.2 * len(masses), 3.2), squeeze=False)
    values = np.array([[[100 * next(r["ee_nrmse"] for r in doc["runs"] if (r["ee_mass_kg"], r["delay_ms"],
                                                                            r["cutoff_hz"]) == (m, d, c))
                         for c in cutoffs] for d in delays] for m in masses])
    norm = matplotlib.colors.LogNorm(vmin=max(values.min(), 1e-2), vmax=values.max())
    for ax, mass, grid in zip(axes[0], masses, values):
        image = ax.imshow(grid, origin="lower", cmap="viridis", norm=norm, aspect="auto")
        for (i, j), v in np.ndenumerate(grid):
            r = next(r for r in doc["runs"] if (r["ee_mass_kg"], r["delay_ms"], r["cutoff_hz"]) == (mass, delays[i], cutoffs[j]))
            mark = "\nfell" if r["fell"] else ("\nQP fail" if r["qp_failures"] else "")
            ax.text(j, i, f"{v:.2g}{mark}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(cutoffs)), [f"{c:g}" for c in cutoffs])
        ax.set_yticks(range(len(delays)), [f"{d:g}" for d in delays])
        ax.set_xlabel("sensor cut-off [Hz]")
        ax.set_title(f"EE {mass:g} kg")
    axes[0][0].set_ylabel("sensor delay [ms]")
    fig.suptitle(f"What the wrist sensor leaves of the rendering ({doc['push_n']:g} N step)")
    fig.tight_layout()
    fig.subplots_adjust(right=0.9)
    fig.colorbar(image, cax=fig.add_axes([0.92, 0.18, 0.015, 0.64]), label="EE 3D NRMSE [%]")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
