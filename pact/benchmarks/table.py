"""The bench's goals (met / missed) and the printed table."""

from __future__ import annotations

from typing import Any

# The budgets: one inference every 133 ms sampling M = 10, one control tick every 2 ms.
BATCHED_RATIO_GOAL = 0.25  # batched M = 10 / ten sequential single-sample calls
SMALL_M10_GOAL_MS = 30.0  # small-size batched M = 10 median on this CPU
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
    small = inference.get(GOAL_SIZE, {})
    cpu = small.get("devices", {}).get("cpu") if "error" not in small else None
    out.append(_goal(f"m10_median_ms/{GOAL_SIZE}", cpu["batched"]["median"] if cpu else None,
                     SMALL_M10_GOAL_MS, "ms", f"inference.{GOAL_SIZE}.devices.cpu.batched"))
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
                     "seconds per step", *_stat(result["seconds_per_step"])))
        rows.append(("training", f"{size} samples per second", f"{result['samples_per_s']:.3g}",
                     "", "1/s"))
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
