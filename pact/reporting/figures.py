"""The report's figures (PNG, matplotlib Agg backend: no display needed).

Each function takes the computed data (pact.reporting.analysis, traces) and a path, writes one
PNG at ``DPI`` without tight cropping (so its pixel size is figsize x DPI) and returns the path.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: set before pyplot is imported

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pact.reporting.analysis import (  # noqa: E402
    PHASE_NAMES,
    LatentVariance,
    PhaseSigma,
    SampledChunks,
    key_steps,
    phase_segments,
)

DPI = 100
PHASE_COLOURS = ["#f0f0f0", "#dbe9f6", "#e5f5e0", "#fde0c5", "#e3d7f2", "#fff7bc"]
# Paper Fig. 6 rows: external torque at joints 2, 4 and 6 (1-based).
TRACE_TORQUE_JOINTS = (2, 4, 6)


def save_figure(fig: plt.Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_latent_variance(sequences: list[LatentVariance], path: Path) -> Path:
    """Paper Fig. 4: sigma^2 per latent dimension over time, prior (top) and posterior (bottom).

    All panels share one y axis, as the paper compares the prior's and posterior's magnitudes.
    Thin lines: one per validation sequence; thick: the mean over the sequences at each step.
    The dotted line is the median onset of the direction-determination phase.
    """
    if not sequences:
        raise ValueError("plot_latent_variance: no sequences")
    latent_dim = sequences[0].prior_variance.shape[1]
    columns = min(8, latent_dim)
    rows_per_block = int(np.ceil(latent_dim / columns))
    fig, axes = plt.subplots(2 * rows_per_block, columns,
                             figsize=(2.5 * columns, 5 * rows_per_block),
                             sharex=True, sharey=True, squeeze=False, layout="constrained")
    onsets = [s.determination_onset for s in sequences if s.determination_onset is not None]
    for block, (key, colour, title) in enumerate((
        ("prior_variance", "tab:blue", "prior $\\sigma^2_{p}$"),
        ("posterior_variance", "tab:orange", "posterior $\\sigma^2_{q}$"),
    )):
        for dim in range(latent_dim):
            ax = axes[block * rows_per_block + dim // columns, dim % columns]
            for seq in sequences:
                ax.plot(seq.steps, getattr(seq, key)[:, dim], color=colour, lw=0.5, alpha=0.35)
            steps, mean = _mean_over_sequences([(s.steps, getattr(s, key)[:, dim])
                                                for s in sequences])
            ax.plot(steps, mean, color=colour, lw=2.0)
            if onsets:
                ax.axvline(float(np.median(onsets)), color="k", ls=":", lw=1.0)
            ax.set_title(f"{title}, z{dim + 1}", fontsize=9)
            # One y scale for all panels (prior vs posterior magnitude is the point), so also
            # print each panel's peak: a near-zero posterior still shows its size.
            ax.text(0.97, 0.95, f"max {np.nanmax(mean):.2g}", transform=ax.transAxes,
                    ha="right", va="top", fontsize=7)
            ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time step")
    fig.suptitle(f"Latent variance over {len(sequences)} validation sequences "
                 "(thin: each sequence, thick: mean; dotted: median determination onset)")
    return save_figure(fig, path)


def _mean_over_sequences(curves: list[tuple[np.ndarray, np.ndarray]]
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Mean at each step over the sequences that reach it (lengths differ)."""
    steps = np.unique(np.concatenate([s for s, _ in curves]))
    total = np.zeros(len(steps))
    count = np.zeros(len(steps))
    for s, v in curves:
        index = np.searchsorted(steps, s)
        total[index] += v
        count[index] += 1
    return steps, total / count


def plot_sampled_chunks(data: SampledChunks, path: Path) -> Path:
    """Paper Fig. 5: M prior samples decoded every few steps against the ground truth, 7 joints."""
    _, num_samples, chunk_size, action_dim = data.chunks.shape
    length = len(data.ground_truth)
    rows = int(np.ceil((action_dim + 1) / 2))
    fig, axes = plt.subplots(rows, 2, figsize=(14, 2.6 * rows), squeeze=False, sharex=True,
                             layout="constrained")
    colours = plt.get_cmap("viridis")(np.linspace(0, 1, len(data.starts)))
    for joint in range(action_dim):
        ax = axes[joint // 2, joint % 2]
        for start, chunks, colour in zip(data.starts, data.chunks, colours):
            steps = start + np.arange(chunk_size)
            inside = steps < length
            ax.plot(steps[inside], chunks[:, inside, joint].T, color=colour, lw=0.6, alpha=0.6)
        ax.plot(np.arange(length), data.ground_truth[:, joint], color="k", lw=2.0, label="GT")
        ax.set_title(f"Joint {joint + 1}", fontsize=10)
        ax.set_ylabel("normalised target")
    legend_ax = axes.flat[action_dim] if rows * 2 > action_dim else None
    if legend_ax is not None:
        legend_ax.axis("off")
        handles = [plt.Line2D([], [], color="k", lw=2, label="ground truth (GT)")]
        handles += [plt.Line2D([], [], color=c, lw=1.5, label=f"samples at t={s}")
                    for s, c in list(zip(data.starts, colours))[:: max(1, len(colours) // 6)]]
        legend_ax.legend(handles=handles, loc="center", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time step")
    fig.suptitle(f"{num_samples} prior samples decoded every {_every(data.starts)} steps, "
                 f"episode {data.name}")
    return save_figure(fig, path)


def _every(starts: np.ndarray) -> int:
    return int(starts[1] - starts[0]) if len(starts) > 1 else 0


def _shade_phases(ax: plt.Axes, steps: np.ndarray, phase: np.ndarray) -> None:
    for start, stop, value in phase_segments(np.asarray(phase).astype(int)):
        colour = PHASE_COLOURS[value % len(PHASE_COLOURS)]
        ax.axvspan(steps[start], steps[stop - 1] + 1, color=colour, lw=0, zorder=0)


def plot_trial_traces(direction: str, columns: list[tuple[str, dict[str, np.ndarray]]],
                      path: Path) -> Path:
    """Paper Fig. 6: per condition (column), tau_ext at joints 2/4/6, sigma_norm, alpha, frames.

    columns: (title, trace) per condition; the trace arrays are as in docs/architecture.md.
    """
    if not columns:
        raise ValueError("plot_trial_traces: no trial to draw")
    has_frames = any("frames" in trace for _, trace in columns)
    row_names = [f"$\\tau_{{ext}}$ J{j} (N m)" for j in TRACE_TORQUE_JOINTS]
    row_names += ["$\\sigma_{norm}$", "stiffness blend $\\alpha$"]
    heights = [1.0] * len(row_names) + ([2.6] if has_frames else [])
    fig = plt.figure(figsize=(5.5 * len(columns), 14), layout="constrained")
    grid = fig.add_gridspec(len(heights), len(columns), height_ratios=heights)
    for col, (title, trace) in enumerate(columns):
        steps = np.asarray(trace["step"])
        phase = np.asarray(trace["phase"])
        marks = key_steps(phase)
        series = [trace["external_torque"][:, j - 1] for j in TRACE_TORQUE_JOINTS]
        series += [trace["sigma_norm"], trace["alpha"]]
        first = None
        for row, (name, values) in enumerate(zip(row_names, series)):
            ax = fig.add_subplot(grid[row, col], sharex=first)
            first = first or ax
            _shade_phases(ax, steps, phase)
            ax.plot(steps, values, color="tab:red" if row < 3 else "tab:blue", lw=1.2)
            for m in marks:
                ax.axvline(steps[m], color="grey", ls=":", lw=0.8)
            if row >= 3:
                ax.set_ylim(-0.05, 1.05)
            if col == 0:
                ax.set_ylabel(name)
            if row == 0:
                ax.set_title(title, fontsize=10)
            if row < len(row_names) - 1:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("time step (30 Hz)")
        if has_frames:
            _frame_grid(fig.add_subplot(grid[-1, col]), trace, marks)
    handles = [plt.Rectangle((0, 0), 1, 1, color=PHASE_COLOURS[i]) for i in range(len(PHASE_NAMES))]
    fig.legend(handles, [n.lower() for n in PHASE_NAMES], loc="outside lower center",
               ncols=len(PHASE_NAMES), fontsize=9, title="phase")
    fig.suptitle(f"Representative trials, direction {direction} (first trial of that direction)")
    return save_figure(fig, path)


def _frame_grid(ax: plt.Axes, trace: dict[str, np.ndarray], marks: list[int],
                columns: int = 3) -> None:
    """Camera frames at the key steps, in a grid of ``columns``, each labelled with its step."""
    ax.axis("off")
    frames = trace.get("frames")
    if frames is None:
        ax.text(0.5, 0.5, "no camera frames in this trace", ha="center", va="center")
        return
    h, w = frames.shape[1:3]
    rows = int(np.ceil(len(marks) / columns))
    grid = np.full((rows * h, columns * w, 3), 255, np.uint8)
    for i, m in enumerate(marks):
        r, c = divmod(i, columns)
        grid[r * h:(r + 1) * h, c * w:(c + 1) * w] = frames[m]
    ax.imshow(grid)
    for i, m in enumerate(marks):
        r, c = divmod(i, columns)
        ax.text(c * w + 2, r * h + 2, f"t={int(trace['step'][m])}", color="white", fontsize=8,
                va="top", bbox={"facecolor": "black", "alpha": 0.5, "pad": 1, "lw": 0})


def plot_sigma_vs_phase(data: PhaseSigma, path: Path) -> Path:
    """sigma_norm per task phase pooled over trials: box plot, and its profile in phase time."""
    present = [name for name in PHASE_NAMES if len(data.values[name])]
    fig, (box_ax, line_ax) = plt.subplots(1, 2, figsize=(15, 5), layout="constrained")
    if present:
        box_ax.boxplot([data.values[n] for n in present], showfliers=False)
        box_ax.set_xticks(range(1, len(present) + 1), [n.lower() for n in present])
        means = [data.mean(n) for n in present]
        box_ax.plot(range(1, len(present) + 1), means, "D", color="tab:red", label="mean")
        box_ax.legend()
    else:
        box_ax.text(0.5, 0.5, "no finite sigma_norm in any trace", ha="center")
    box_ax.set_ylabel("$\\sigma_{norm}$")
    box_ax.set_title(f"per phase, pooled over {data.trials} trials (whiskers 1.5 IQR)")
    for i, name in enumerate(PHASE_NAMES):
        line_ax.axvspan(i, i + 1, color=PHASE_COLOURS[i], lw=0, zorder=0)
        profile = data.profile[name]
        x = i + (np.arange(len(profile)) + 0.5) / len(profile)
        line_ax.plot(x, profile, "o-", color="tab:blue", ms=3)
    line_ax.set_xticks(np.arange(len(PHASE_NAMES)) + 0.5, [n.lower() for n in PHASE_NAMES])
    line_ax.set_xlim(0, len(PHASE_NAMES))
    line_ax.set_ylim(-0.05, 1.05)
    line_ax.set_ylabel("mean $\\sigma_{norm}$")
    line_ax.set_title("against normalised time within each phase")
    return save_figure(fig, path)


def plot_calibration(traces: dict[str, list[float]], sigma_min: float, sigma_max: float,
                     paper: dict[str, float], path: Path) -> Path:
    """sigma_EMA of each calibration episode per inference event, with the chosen thresholds."""
    fig, ax = plt.subplots(figsize=(10, 5), layout="constrained")
    for name, values in traces.items():
        ax.plot(values, lw=0.9, alpha=0.8, label=name if len(traces) <= 10 else None)
    ax.axhline(sigma_min, color="tab:green", lw=2, label=f"sigma_min = {sigma_min:.3f}")
    ax.axhline(sigma_max, color="tab:red", lw=2, label=f"sigma_max = {sigma_max:.3f}")
    for key, colour in (("sigma_min", "tab:green"), ("sigma_max", "tab:red")):
        if key in paper:
            ax.axhline(paper[key], color=colour, ls="--", lw=1,
                       label=f"paper {key} = {paper[key]:.3f}")
    ax.set_xlabel("inference event (every 4 steps)")
    ax.set_ylabel("$\\sigma_{EMA}$")
    ax.set_title(f"Calibration: sigma_EMA over {len(traces)} validation episodes")
    ax.legend(fontsize=7, ncols=2)
    return save_figure(fig, path)
