"""The bench's goals (met / missed) and the printed table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pact.common.errors import PactError
from pact.common.utils import atomic_write_text

# The budgets: one inference every 133 ms sampling M = 10, one control tick every 2 ms.
BATCHED_RATIO_GOAL = 0.25  # batched M = 10 / ten sequential single-sample calls
# Issue 31: the small preset's M = 10 median (one thread, float32),
# the paper size's p90 inside the 133 ms inference period (an AVX-512 machine), and on any
# machine within 1.5x of its own matmul peak.
SMALL_M10_GOAL_MS = 20.0
PAPER_M10_P90_GOAL_MS = 133.0
ROOFLINE_RATIO_GOAL = 1.5
CONTROL_TICK_GOAL_US = 20.0  # 1 % of the 2 ms period
# The bridge's 500 Hz reference against franky-sim (issue 30): lateness against the robot's clock
BRIDGE_TICK_P99_GOAL_MS = 2.0
BRIDGE_TICK_MAX_GOAL_MS = 5.0
GOAL_SIZE = "small"


def _goal(name: str, value: float | None, limit: float, unit: str, where: str) -> dict[str, Any]:
    return {"name": name, "value": value, "limit": limit, "unit": unit, "where": where,
            "met": None if value is None else bool(value <= limit)}


def goals(sections: dict[str, Any]) -> list[dict[str, Any]]:
    """Each goal with its measured value; ``met`` is None where its section did not run."""
    out = []
    inference = sections.get("inference", {})
    for size, result in inference.items():
        cpu = result.get("devices", {}).get("cpu") if "error" not in result else None
        out.append(_goal(f"batched_over_sequential/{size}",
                         cpu["batched_over_sequential"] if cpu else None, BATCHED_RATIO_GOAL,
                         "ratio", f"inference.{size}.devices.cpu"))
    speed = {size: result for size, result in sections.get("speed", {}).items()
             if "error" not in result}
    small = speed.get(GOAL_SIZE)
    quickest = fastest_within_tolerance(small, "median") if small else None
    out.append(_goal(f"m10_median_ms/{GOAL_SIZE}", quickest[1]["median"] if quickest else None,
                     SMALL_M10_GOAL_MS, "ms",
                     f"speed.{GOAL_SIZE}.{quickest[0]}" if quickest else f"speed.{GOAL_SIZE}"))
    paper = speed.get("paper")
    fastest = fastest_within_tolerance(paper, "p90") if paper else None
    out.append(_goal("m10_p90_ms/paper", fastest[1]["p90"] if fastest else None,
                     PAPER_M10_P90_GOAL_MS, "ms",
                     f"speed.paper.{fastest[0]}" if fastest else "speed.paper"))
    # the same pass against the machine's float32 peak (the fastest library's matmul)
    ratio = None
    if fastest:
        ratio = (paper["roofline"]["roofline_ratio"] if fastest[0] == "float32"
                 else fastest[1]["roofline_ratio"])
    out.append(_goal("m10_roofline_ratio/paper", ratio, ROOFLINE_RATIO_GOAL, "ratio",
                     f"speed.paper.{fastest[0]}" if fastest else "speed.paper.roofline"))
    control = sections.get("control")
    value = control.get("worst_median_us") if control and "error" not in control else None
    out.append(_goal("control_tick_us", value, CONTROL_TICK_GOAL_US, "us",
                     "control.worst_median_us"))
    for name, trial in _bridge_trials(sections):
        late = trial.get("tick_late_ms") or {}
        out.append(_goal(f"bridge_tick_late_p99_ms/{name}", late.get("p99"),
                         BRIDGE_TICK_P99_GOAL_MS, "ms", f"bridge.{name}.tick_late_ms"))
        out.append(_goal(f"bridge_tick_late_max_ms/{name}", late.get("max"),
                         BRIDGE_TICK_MAX_GOAL_MS, "ms", f"bridge.{name}.tick_late_ms"))
    return out


def fastest_within_tolerance(speed: dict[str, Any], statistic: str
                             ) -> tuple[str, dict[str, Any]]:
    """(where, timing) of the M = 10 pass within tolerance of float32 (float32 itself counts)
    with the least ``statistic`` (median or p90)."""
    options = [("float32", speed["float32"])]
    options += [(f"candidates.{name}", c) for name, c in speed["candidates"].items()
                if c["within_tolerance"]]
    return min(options, key=lambda option: option[1][statistic])


def speed_rows(speed: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """The speed section's rows, each beside its float32 baseline."""
    rows: list[tuple[str, str, str, str, str]] = []
    for size, result in speed.items():
        if "error" in result:
            rows.append(("speed", f"{size}: FAILED", result["error"][:60], "", ""))
            continue
        roof = result["roofline"]
        rows.append(("speed", f"{size} M=10 float32 ({result['multiply_adds_g']:.3g} G "
                     "multiply-adds)", *_stat(result["float32"])))
        peaks = roof["peak_gmacs_per_s"]
        machine = roof.get("machine_float32_peak", "float32")
        rows.append(("speed", f"{size} achieved / machine float32 matmul peak ({machine})",
                     f"{roof['achieved_gmacs_per_s']:.3g} / {peaks[machine]:.3g}",
                     f"x{roof['roofline_ratio']:.2f}", "GMAC/s"))
        rows.append(("speed", f"{size} matmul peaks: " + ", ".join(
            f"{name} {value:.3g}" for name, value in peaks.items()), "", "", "GMAC/s"))
        for name, c in result["candidates"].items():
            ratio = c.get("roofline_ratio")
            if name == "defaults" and "defaults" in result:  # what auto picked
                name = f"defaults (auto = {result['defaults']['inference_runtime']})"
            rows.append(("speed", f"{size} {name} (max |dq| {c['max_abs_dq_rad']:.1e} rad, "
                         f"sigma {c['sigma_rel_error']:.1%}"
                         + (f"; x{ratio:.2f} of its peak" if ratio else "")
                         + (f"; prepared in {c['prepare_s']:.0f} s" if "prepare_s" in c else "")
                         + f"){'' if c['within_tolerance'] else ' OUT OF TOLERANCE'}",
                         *_stat(c)))
    return rows


def _bridge_trials(sections: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    bridge = sections.get("bridge") or {}
    return [(name, trial) for name, trial in bridge.items()
            if isinstance(trial, dict) and "error" not in trial and "tick_late_ms" in trial]


def _stat(summary: dict[str, Any] | None) -> tuple[str, str, str]:
    if not summary:
        return "-", "-", ""
    return f"{summary['median']:.4g}", f"{summary['p90']:.4g}", summary["unit"]


def table_rows(report: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """(section, figure, median, p90, unit) rows of everything measured."""
    rows: list[tuple[str, str, str, str, str]] = []
    sections = report["sections"]
    for size, result in sections.get("inference", {}).items():
        if "error" in result:
            rows.append(("inference", f"{size}: FAILED", result["error"][:60], "", ""))
            continue
        model = result["model"]
        label = (f"{size} (d={model['d_model']}, img {model['image_size']}, ViT "
                 f"{model['vit']['width']}x{model['vit']['depth']}, dec "
                 f"{model['n_decoder_layers']})")
        for device, figures in result["devices"].items():
            m = result["num_samples"]
            for key, name in (("batched", f"M={m} batched"), ("sequential", f"{m} x M=1"),
                              ("deterministic", "deterministic"), ("encode", "encoder"),
                              ("decode_m", f"decoder M={m}"),
                              ("signal_spread", f"signal: spread of M={m} (Proposed)"),
                              ("signal_force", "signal: 1 sample + ||tau_ext|| (force)"),
                              ("signal_ensemble",
                               f"signal: {figures.get('ensemble_members', '?')} members "
                               "(ensemble)")):
                if key in figures:
                    rows.append(("inference", f"{label} {device} {name}",
                                 *_stat(figures[key])))
            rows.append(("inference", f"{size} {device} batched / sequential",
                         f"{figures['batched_over_sequential']:.3f}", "", "ratio"))
        for threads, figures in result.get("thread_sweep_batched", {}).items():
            rows.append(("inference", f"{size} cpu M={result['num_samples']} batched, "
                         f"{threads} threads", *_stat(figures)))
    rows += speed_rows(sections.get("speed", {}))
    control = sections.get("control")
    if control and "error" not in control:
        for name, figures in control["cases"].items():
            rows.append(("control", f"tick + impedance law, {name}", *_stat(figures)))
        rows.append(("control", "observe() per inference event",
                     *_stat(control["observe_per_inference"])))
    simulation = sections.get("simulation")
    if simulation and "error" not in simulation:
        contact = simulation["contact"]
        rows.append(("simulation", "World.tick in contact", *_stat(contact["world_tick_us"])))
        rows.append(("simulation", "ticks per second in contact (median tick)",
                     f"{contact['ticks_per_s']:.0f}", "", "1/s"))
        rows.append(("simulation", "ticks per second in contact (loop.run_step)",
                     f"{contact['loop_ticks_per_s']:.0f}", "", "1/s"))
        for key, name in (("scripted_trial", "expert trial, render 30 Hz"),
                          ("policy_trial", "eval trial (random-init policy)")):
            trial = simulation[key]
            rows.append(("simulation", f"{name}: real-time factor ({trial['steps']} steps)",
                         f"{trial['realtime_factor']:.3g}", "", "x"))
        rows.append(("simulation", "render one frame",
                     *_stat(simulation["scripted_trial"]["render_ms"])))
        rows.append(("simulation", "eval trial inference",
                     *_stat(simulation["policy_trial"]["inference_ms"])))
    for size, result in sections.get("training", {}).items():
        if "error" in result:
            rows.append(("training", f"{size}: FAILED", result["error"][:60], "", ""))
            continue
        rows.append(("training", f"{size} {result['device']} batch {result['batch_size']}: "
                     f"seconds per step ({result.get('precision', '32-true')}, baseline)",
                     *_stat(result["seconds_per_step"])))
        rows.append(("training", f"{size} samples per second", f"{result['samples_per_s']:.3g}",
                     "", "1/s"))
        base = result["seconds_per_step"]["median"]
        for name, step in result.get("candidates", {}).items():
            if name == "defaults" and "defaults" in result:  # what auto resolved to
                name = "defaults (auto = {precision} + {attention_kernel})".format(
                    **result["defaults"])
            rows.append(("training", f"{size} seconds per step, {name} "
                         f"(x{base / step['median']:.2f} the baseline's speed)", *_stat(step)))
    collection = sections.get("collection")
    if collection and "error" not in collection:
        rows.append(("collection", "seconds per episode",
                     *_stat(collection["seconds_per_episode"])))
        rows.append(("collection", "episodes per minute",
                     f"{collection['episodes_per_minute']:.3g}", "", "1/min"))
        rows.append(("collection", "bytes per episode",
                     f"{collection['bytes_per_episode']['median'] / 1e6:.3g}", "", "MB"))
    for name, trial in _bridge_trials(sections):
        late, gap = trial["tick_late_ms"], trial.get("reference_gap_wall_ms") or {}
        rows.append(("bridge", f"{name}: tick lateness (median / p99 / max)",
                     f"{late['median']:.3g}", f"{late['p99']:.3g} / {late['max']:.3g}", "ms"))
        if gap:
            rows.append(("bridge", f"{name}: wall gap between references (median / p99 / max)",
                         f"{gap['median']:.3g}", f"{gap['p99']:.3g} / {gap['max']:.3g}", "ms"))
        if trial.get("robot_clock_per_wall"):
            rows.append(("bridge", f"{name}: robot clock per wall second",
                         f"{trial['robot_clock_per_wall']:.3g}", "", ""))
        answer = trial.get("inference_latency_ms") or {}
        if answer:
            rows.append(("bridge", f"{name}: policy answer latency (median / max)",
                         f"{answer['median']:.3g}", f"{answer['max']:.3g}", "ms"))
    for key, mb in report["memory_peak_rss_mb"].items():
        rows.append(("memory", f"peak RSS {key}", f"{mb:.0f}", "", "MB"))
    for section, result in sections.items():
        if isinstance(result, dict) and "error" in result:
            rows.append((section, "FAILED", result["error"][:60], "", ""))
    return rows


def print_table(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    machine = report["machine"]
    table = Table(title=f"pact bench, preset {report['preset']}: {machine['cpu_model']}, "
                        f"{machine['torch_threads']} torch thread(s), torch "
                        f"{machine['torch_version']}, {machine['device']}")
    for column in ("section", "figure", "median", "p90", "unit"):
        table.add_column(column, justify="left" if column in ("section", "figure") else "right")
    for row in table_rows(report):
        table.add_row(*row)
    goals_table = Table(title="goals")
    for column in ("goal", "value", "limit", "met"):
        goals_table.add_column(column)
    for goal in report["goals"]:
        value = "-" if goal["value"] is None else f"{goal['value']:.4g} {goal['unit']}"
        met = {True: "met", False: "MISSED", None: "not measured"}[goal["met"]]
        goals_table.add_row(goal["name"], value, f"{goal['limit']} {goal['unit']}", met)
    console = Console(width=140)
    console.print(table)
    console.print(goals_table)


# The block of a markdown file (docs/results/performance.md) that ``bench.tables_md`` rewrites.
TABLES_BEGIN = "<!-- bench:begin (python -m pact.bench bench.tables_md=<file> writes this) -->"
TABLES_END = "<!-- bench:end -->"
# The markdown's share of the figures: the loop's budgets and issue 31's (the full table is in
# the printed output and bench.json).
TABLES_SECTIONS = ("speed", "training", "control")


def markdown_tables(report: dict[str, Any], source: str, sections: tuple[str, ...]) -> str:
    """The figures of ``sections`` and the goals as markdown, with the run they came from."""
    machine = report["machine"]
    lines = [f"Measured by `{source}` at commit {report['commit']} on {machine['cpu_model']} "
             f"({machine['cpu_count']} cores, {machine['torch_threads']} torch thread(s), torch "
             f"{machine['torch_version']}, load {machine['load_average_1min']:.2f}), "
             f"{report['created']}; each figure beside its baseline from the same run.", "",
             "| section | figure | median | p90 | unit |", "|---|---|---|---|---|"]
    lines += [f"| {' | '.join(cell.replace('|', chr(92) + '|') for cell in row)} |"
              for row in table_rows(report) if row[0] in sections]
    lines += ["", "| goal | value | limit | met |", "|---|---|---|---|"]
    for goal in report["goals"]:
        value = "-" if goal["value"] is None else f"{goal['value']:.4g} {goal['unit']}"
        met = {True: "met", False: "**missed**", None: "not measured"}[goal["met"]]
        lines.append(f"| {goal['name']} | {value} | {goal['limit']} {goal['unit']} | {met} |")
    return "\n".join(lines)


def write_tables_block(path: str, report: dict[str, Any], source: str) -> None:
    """Replace the bench block of ``path`` (between TABLES_BEGIN and TABLES_END)."""
    text = Path(path).read_text()
    begin, end = text.find(TABLES_BEGIN), text.find(TABLES_END)
    if begin < 0 or end < begin:
        raise PactError(f"bench.tables_md={path}: no block between {TABLES_BEGIN!r} and "
                        f"{TABLES_END!r} to write the tables into")
    block = f"{TABLES_BEGIN}\n{markdown_tables(report, source, TABLES_SECTIONS)}\n"
    atomic_write_text(Path(path), text[:begin] + block + text[end:])
