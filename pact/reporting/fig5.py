"""The paper's Fig. 5 signal over many trials (issue 29): |tau_ext| at joints 2, 4 and 6 aligned
at the partner's onset, the median and inter-quartile band over trials, one column per condition.

The paper shows single representative trials; with hundreds of simulated trials per condition the
honest summary is the distribution at each time: the median line and the 25-75 % band, from each
trial's saved trace (``traces/trial_NNN.npz``), aligned at its first DETERMINATION row.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.paper import OBS_HZ  # the recorded rows' rate
from pact.reporting.figures import plt, save_figure
from pact.reporting.inputs import load_trace
from pact.reporting.measures import FIG5_JOINTS, fig5_series


def fig5_bands(runs_by_condition: dict[str, list]) -> dict[str, dict[str, Any]]:
    """{condition: {"t_s": (T,), "quartiles": (3, T, 3) [q25, median, q75] x time x joint,
    "trials": n}} from the saved traces of each condition's runs (pact.reporting.inputs
    EvalRun); a condition without traces is left out."""
    out = {}
    for condition, runs in runs_by_condition.items():
        series, t_s = [], None
        for run in runs:
            for trial in run.trials:
                path = run.trace_path(trial)
                if path is None or not path.is_file():
                    continue
                aligned = fig5_series(load_trace(path), OBS_HZ)
                if aligned is not None:
                    series.append(np.asarray(aligned["abs_tau_ext"], dtype=float))
                    t_s = aligned["t_s"]
        if series:
            stack = np.stack(series)  # (n, T, 3), NaN past a trial's end
            with warnings.catch_warnings():  # times after every trial's end: all NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                quartiles = np.nanpercentile(stack, [25, 50, 75], axis=0)
            out[condition] = {"t_s": t_s, "quartiles": quartiles.tolist(), "trials": len(series)}
    return out


def plot_fig5(bands: dict[str, dict[str, Any]], path: Path) -> Path | None:
    """Rows: joints 2, 4, 6; columns: conditions; the median and its IQR band."""
    if not bands:
        return None
    conditions = list(bands)
    fig, axes = plt.subplots(len(FIG5_JOINTS), len(conditions), sharex=True, sharey="row",
                             figsize=(2.6 * len(conditions), 5.5), squeeze=False)
    for c, condition in enumerate(conditions):
        t = np.asarray(bands[condition]["t_s"])
        q = np.asarray(bands[condition]["quartiles"])
        for j, joint in enumerate(FIG5_JOINTS):
            ax = axes[j][c]
            ax.fill_between(t, q[0, :, j], q[2, :, j], alpha=0.3, color="tab:blue", lw=0)
            ax.plot(t, q[1, :, j], color="tab:blue", lw=1.2)
            ax.axvline(0.0, color="k", lw=0.6, ls=":")
            if c == 0:
                ax.set_ylabel(f"|tau_ext| j{joint + 1} (N m)")
            if j == 0:
                ax.set_title(f"{condition} (n={bands[condition]['trials']})", fontsize=9)
            if j == len(FIG5_JOINTS) - 1:
                ax.set_xlabel("s from the partner's onset")
    fig.suptitle("|tau_ext| at joints 2, 4, 6: median and inter-quartile band over trials")
    return save_figure(fig, path)
