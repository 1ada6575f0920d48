"""Impedance rendering metrics: the robot against the template driven by the same measured force.

Rendering error = simulated minus reference displacement (the template of eqs. 2-3, `controllers`).
NRMSE = RMSE / max |reference displacement|, per axis.
"""

from __future__ import annotations

import numpy as np

AXES = ("x", "y", "z")


def axis_errors(actual: np.ndarray, reference: np.ndarray) -> dict[str, dict[str, float]]:
    """Per-axis RMSE [m], peak |error| [m] and NRMSE [-] of (N, 3) trajectories."""
    error = actual - reference
    rmse = np.sqrt(np.mean(error**2, axis=0))
    peak = np.max(np.abs(error), axis=0)
    scale = np.max(np.abs(reference), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        nrmse = np.where(scale > 1e-6, rmse / scale, np.nan)  # no reference motion (< 1 um): undefined
    return {
        a: {"rmse": float(rmse[i]), "peak_error": float(peak[i]), "nrmse": float(nrmse[i]), "ref_max": float(scale[i])}
        for i, a in enumerate(AXES)
    }


def rendering_errors(actual: np.ndarray, reference: np.ndarray) -> dict[str, dict[str, float]]:
    """RMSE [m], peak |error| [m] and NRMSE [-] of (N, 3) trajectories per axis and of the 3D error vector,
    all normalised by one scale, the peak of the template's displacement magnitude max_t |reference(t)|
    (so an axis nobody pushed along is judged against the motion that was asked for, not against ~0)."""
    error = actual - reference
    scale = float(np.max(np.linalg.norm(reference, axis=1)))
    columns = {a: error[:, i] for i, a in enumerate(AXES)}
    out = {}
    for name, e in (*columns.items(), ("3d", np.linalg.norm(error, axis=1))):
        rmse = float(np.sqrt(np.mean(e**2)))
        out[name] = {"rmse": rmse, "peak_error": float(np.max(np.abs(e))),
                     "nrmse": rmse / scale if scale > 1e-6 else float("nan"), "ref_peak": scale}
    return out


def steady_state(
    t: np.ndarray, actual: np.ndarray, expected: np.ndarray, window: float = 0.5
) -> dict[str, dict[str, float]]:
    """Mean displacement over the last `window` seconds against the static value, per axis with a non-zero expectation."""
    tail = t >= t[-1] - window
    measured = actual[tail].mean(axis=0)
    out = {}
    for i, a in enumerate(AXES):
        if abs(expected[i]) > 1e-9:
            out[a] = {
                "measured": float(measured[i]),
                "expected": float(expected[i]),
                "rel_error": float((measured[i] - expected[i]) / expected[i]),
            }
    return out


def force_tracking(desired: np.ndarray, applied: np.ndarray) -> dict[str, dict[str, float]]:
    """Desired vs applied base force (the paper's Fig. 8 quantity): RMSE [N] and NRMSE per axis."""
    error = applied - desired
    rmse = np.sqrt(np.nanmean(error**2, axis=0))
    scale = np.nanmax(np.abs(desired), axis=0)
    return {a: {"rmse": float(rmse[i]), "nrmse": float(rmse[i] / scale[i]) if scale[i] > 0 else float("nan")}
            for i, a in enumerate(AXES)}


def frequency_response(
    t: np.ndarray, force: np.ndarray, displacement: np.ndarray, f_min: float, f_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement / force [m/N] from one chirp record: (frequencies [Hz], complex response).

    The ratio of the two spectra over the whole record, kept where the chirp put energy
    (within [f_min, f_max] and above 10 % of the force spectrum's peak), then averaged
    over 0.1 Hz bands to tame the leakage of a finite sweep.
    """
    dt = float(np.median(np.diff(t)))
    freqs = np.fft.rfftfreq(len(t), dt)
    f_spec, x_spec = np.fft.rfft(force), np.fft.rfft(displacement)
    keep = (freqs >= f_min) & (freqs <= f_max) & (np.abs(f_spec) > 0.1 * np.abs(f_spec).max())
    bands = np.floor(freqs[keep] / 0.1).astype(int)
    h = x_spec[keep] / f_spec[keep]
    centres, response = [], []
    for b in np.unique(bands):
        sel = bands == b
        centres.append(freqs[keep][sel].mean())
        response.append(h[sel].mean())
    return np.array(centres), np.array(response)


def template_response(a: np.ndarray, b: np.ndarray, output: int, freqs: np.ndarray) -> np.ndarray:
    """The template's analytic compliance C (jw I - A)^-1 B for one axis; output 0 base, 1 EE."""
    eye = np.eye(a.shape[0])
    return np.array([np.linalg.solve(2j * np.pi * f * eye - a, b[:, 0])[output] for f in freqs])


MIN_TRAVEL_FOR_COT = 0.05  # [m] below this a run is "in place" and has no cost of transport


def energy_figures(energy_J: float, duration_s: float, weight_N: float, travel_m: float) -> dict:
    """Mechanical work of the actuators (sum of |tau qd| dt) as energy [J], mean power [W] and cost of
    transport E / (m g d) [-]; the cost of transport is None for a run that travelled less than 5 cm."""
    return {
        "energy_J": float(energy_J),
        "mean_power_W": float(energy_J / duration_s) if duration_s > 0 else 0.0,
        "cost_of_transport": float(energy_J / (weight_N * travel_m)) if travel_m >= MIN_TRAVEL_FOR_COT else None,
    }
