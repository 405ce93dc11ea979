"""README.md's commands work as written: every ``python -m pact.<verb> ...`` line in a ```bash
block or an inline code span composes with conf/ and passes ``validate_config``, and every
``jobs/<name>.sh`` it names exists and reads the variables and arguments the README passes it.

The checker is a function of the README's text (:func:`check_readme`), so the test of the test
feeds it strings. How a line is read:

- a ```bash block's lines (a trailing ``\\`` joins the next line), and inline code spans that
  start with ``python -m pact.`` / ``.venv/bin/python -m pact.``, ``jobs/`` (optionally after
  ``VAR=value`` prefixes) or ``wandb sync``, that name a bare ``<name>.sh`` (it must be in
  jobs/), or that hold Hydra overrides alone (``controller=fixed_medium``: each group option
  must exist, the value overrides compose);
- placeholders (``<dir>``, ``<policy dir>``, ``<ip>``, ``<new>``, ...) become a dummy value of
  their kind; a placeholder module (``python -m pact.<verb>``) is prose, not a command;
- each line is split with shlex, and at ``&&``, ``||``, ``;``, ``|``, ``&`` into commands;
- the flags an entry point handles itself are dropped (Hydra's ``-m``, ``--cfg job``, ...;
  pact.deploy's ``--dry-run`` becomes the ``robot.dry_run=true`` it adds); any other flag is a
  problem;
- a sweep (``a,b``, ``range(..)``) needs ``-m``; under ``-m`` every combination is composed (or,
  beyond ``MAX_COMBINATIONS``, each value once), in this process with Hydra's compose API
  (:func:`compose`: the group choices composed once each, the rest applied as Hydra applies
  them, so the file takes seconds);
- on the composed config: a policy folder under ``paths.output_dir`` must be where the layout
  puts one; pact.deploy against franky-sim needs its rehearsal thresholds; pact.train on DAgger
  stores must not train over the policy that drove them; ``wandb sync`` must name the folders
  logger=wandb writes;
- one real subprocess (a README line with ``--cfg job`` appended) shows the CLI path works.
"""

from __future__ import annotations

import contextlib
import copy
import fnmatch
import itertools
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

SHELL_LANGS = {"bash", "sh", "shell", "zsh"}
OPERATORS = {"&&", "||", ";", "|", "&", ";;", "(", ")"}
REDIRECTS = {">", ">>", "<", ">&", "&>", "<<", "<<<", ">|"}
PYTHONS = {"python", "python3", ".venv/bin/python", "./.venv/bin/python", "$PY"}
# Hydra's own flags: (name, takes a value).
HYDRA_FLAGS = {"-m": False, "--multirun": False, "--cfg": True, "-c": True, "--resolve": False,
               "--package": True, "-p": True, "--info": False, "-i": False, "--help": False,
               "-h": False, "--hydra-help": False, "--run": False, "-r": False}
# A flag an entry point takes out of sys.argv itself, and the override it stands for.
MODULE_FLAGS = {("deploy", "--dry-run"): "robot.dry_run=true"}
# Variables read by the programs a job runs rather than by its script.
TOOL_ENV = {"WANDB_MODE", "HYDRA_FULL_ERROR", "CUDA_VISIBLE_DEVICES", "OMP_NUM_THREADS"}
# Keys whose value is an exported policy folder (checked against the artefact layout).
POLICY_KEYS = ("policy", "data.dagger.policy", "trainer.init_from", "bench.speed_policy")
SIM_HOSTS = ("127.0.0.1", "localhost")  # where pact.robot.sim_server serves franky-sim
MAX_COMBINATIONS = 4  # a larger multirun: each value of each sweep once, not the product

INLINE_COMMAND = re.compile(
    r"^(?:[A-Za-z_]\w*=\S*\s+)*(?:(?:\./)?\.venv/bin/python3?|python3?)\s+-m\s+pact\.|"
    r"^(?:[A-Za-z_]\w*=\S*\s+)*(?:(?:bash|sh)\s+)?(?:\./)?jobs/\S+\.sh\b|"
    r"^(?:(?:\./)?\.venv/bin/)?wandb\s+sync\b")
BARE_SCRIPT = re.compile(r"^[\w.-]+\.sh$")
# An inline span of Hydra overrides only (`controller=fixed_medium`, `robot.camera.kind=opencv
# robot.camera.device=0`); lower-case keys, so `TAG=` (a variable) is none.
OVERRIDE_SPAN = re.compile(r"^[+~]{0,2}[a-z_][\w.@/]*=\S*(?:\s+[+~]{0,2}[a-z_][\w.@/]*=\S*)*$")
PLACEHOLDER = re.compile(r"<([^<>\s`!][^<>`]*)>")
FENCE = re.compile(r"^\s*```\s*([\w+-]*)")
CODE_SPAN = re.compile(r"(?<!`)`([^`]+)`(?!`)")


@dataclass
class Line:
    """One command line of the README: where it is and its text (continuations joined)."""

    lineno: int
    text: str
    where: str  # "bash block" | "inline" | "inline override"

    def __str__(self) -> str:
        return f"README line {self.lineno} ({self.where}): `{self.text}`"


@dataclass
class Command:
    """One simple command of a line: env prefixes, then a python module or a jobs script."""

    line: Line
    env: dict[str, str]
    kind: str  # "module" | "job" | "overrides" (an inline span of overrides alone) | "wandb"
    target: str  # pact.<verb> or jobs/<name>.sh ("" for overrides)
    args: list[str] = field(default_factory=list)
    direct: bool = True  # a job run as ./jobs/x.sh (needs the executable bit), not bash jobs/x.sh


def dummy(name: str) -> str:
    """A value of the placeholder's kind: an address, a count, else a name / relative path."""
    word = name.strip().lower()
    if word in {"ip", "host", "address", "robot ip"}:
        return "192.0.2.1"  # TEST-NET-1: an address, and not franky-sim's loopback
    if word in {"n", "int", "count", "number", "seed", "steps", "rounds"}:
        return "1"
    return "readme_" + (re.sub(r"\W+", "_", word).strip("_") or "value")


def readme_lines(text: str) -> list[Line]:
    """The shell lines of fenced shell blocks, and the inline code spans that are commands."""
    lines: list[Line] = []
    prose: list[str] = []
    fence: str | None = None
    pending: tuple[int, str] | None = None
    for number, raw in enumerate(text.splitlines(), start=1):
        opened = FENCE.match(raw)
        if opened and fence is None:
            fence = opened.group(1).lower() or "text"
            prose.append("")
            continue
        if opened and fence is not None:
            fence = None
            pending = None
            prose.append("")
            continue
        if fence is None:
            prose.append(raw)
            continue
        prose.append("")
        if fence not in SHELL_LANGS:
            continue
        start, body = pending if pending else (number, "")
        body = f"{body} {raw.strip()}".strip() if pending else raw.strip()
        if body.endswith("\\") and not body.endswith("\\\\"):
            pending = (start, body[:-1].rstrip())
            continue
        pending = None
        if body and not body.startswith("#"):
            lines.append(Line(start, body, "bash block"))
    joined = "\n".join(prose)
    for match in CODE_SPAN.finditer(joined):
        span = " ".join(match.group(1).split())
        number = joined.count("\n", 0, match.start()) + 1
        if INLINE_COMMAND.match(span) or BARE_SCRIPT.match(span):
            lines.append(Line(number, span, "inline"))
        elif OVERRIDE_SPAN.match(span):
            lines.append(Line(number, span, "inline override"))
    return sorted(lines, key=lambda line: line.lineno)


def _tokens(text: str) -> list[str]:
    lexer = shlex.shlex(text, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    return list(lexer)


def _segments(tokens: list[str]) -> list[list[str]]:
    segments: list[list[str]] = [[]]
    skip = False
    for token in tokens:
        if skip:
            skip = False
        elif token in OPERATORS:
            segments.append([])
        elif token in REDIRECTS:
            skip = True  # the redirection's target is no argument
        else:
            segments[-1].append(token)
    return [s for s in segments if s]


def parse_line(line: Line, root: Path = ROOT) -> tuple[list[Command], list[str]]:
    """(the commands of a line, its problems). Lines that run neither a pact module nor a jobs
    script (``wandb sync``, ``pip``) give no commands."""
    if BARE_SCRIPT.match(line.text):  # the name of a script in jobs/
        if not (root / "jobs" / line.text).is_file():
            return [], [f"{line}: jobs/{line.text} does not exist"]
        return [], []
    if re.search(r"-m\s+pact\.[\w.]*<", line.text):
        return [], []  # `python -m pact.<verb>`: prose about the entry points, not a command
    text = PLACEHOLDER.sub(lambda m: dummy(m.group(1)), line.text)
    try:
        tokens = _tokens(text)
    except ValueError as err:
        return [], [f"{line}: shell quoting: {err}"]
    if line.where == "inline override":
        return [Command(line, {}, "overrides", "", tokens)], []
    commands, problems = [], []
    for segment in _segments(tokens):
        env = {}
        while segment and re.match(r"^[A-Za-z_]\w*=", segment[0]):
            key, value = segment.pop(0).split("=", 1)
            env[key] = value
        if not segment:
            continue
        program, rest = segment[0], segment[1:]
        if program in PYTHONS or program.endswith("/python"):
            if len(rest) >= 2 and rest[0] == "-m" and rest[1].startswith("pact."):
                commands.append(Command(line, env, "module", rest[1], rest[2:]))
            continue
        if program.split("/")[-1] == "wandb" and rest[:1] == ["sync"]:
            commands.append(Command(line, env, "wandb", "wandb sync", rest[1:]))
            continue
        direct = True
        if program in {"bash", "sh"} and rest:
            program, rest, direct = rest[0], rest[1:], False
        if re.match(r"^(\./)?jobs/", program):
            commands.append(Command(line, env, "job", program.removeprefix("./"), rest,
                                    direct))
    return commands, problems


_BASES: dict[tuple[str, ...], object] = {}  # group choices -> their composed config


@contextlib.contextmanager
def _hydra():
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import pact.config.registry  # noqa: F401  (registers the schema)

    if GlobalHydra.instance().is_initialized():  # a caller's own Hydra: use it
        yield GlobalHydra.instance().hydra
        return
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        yield GlobalHydra.instance().hydra


def compose(overrides: list[str]):
    """``hydra.compose(config_name="config", overrides=overrides)``, the app's config without the
    hydra node, and faster: the group choices (``+exp=``, ``preset=``, ...: what builds the
    defaults list, the costly part at about 0.6 s) are composed once per distinct choice, then
    the value overrides are applied as Hydra's compose applies them (after the defaults, in
    struct mode, with ``ConfigLoaderImpl._apply_overrides_to_config``; the groups are told apart
    with the repository's ``group_exists``, as Hydra's ``Overrides`` does)."""
    from hydra import compose as hydra_compose
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf, open_dict

    with _hydra() as hydra:
        try:
            from hydra._internal.config_loader_impl import ConfigLoaderImpl

            apply = ConfigLoaderImpl._apply_overrides_to_config
            repo = hydra.config_loader.repository
        except (ImportError, AttributeError):  # another Hydra: the plain, slower compose
            return hydra_compose(config_name="config", overrides=overrides)
        parsed = OverridesParser.create().parse_overrides(overrides)
        groups = tuple(o.input_line for o in parsed if repo.group_exists(o.key_or_group)
                       and not isinstance(o.value(), dict))
        values = [o for o in parsed if o.input_line not in groups]
        if groups not in _BASES:
            _BASES[groups] = hydra_compose(config_name="config", overrides=list(groups),
                                           return_hydra_config=True)
        cfg = copy.deepcopy(_BASES[groups])
    OmegaConf.set_struct(cfg, True)
    OmegaConf.set_readonly(cfg.hydra, False)
    apply(values, cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg


def _first_line(err: BaseException) -> str:
    message = str(err).strip().splitlines()
    cause = err.__cause__ or err.__context__
    detail = message[0] if message else type(err).__name__
    if cause is not None and str(cause).strip() and str(cause).strip() not in str(err):
        detail += f" ({str(cause).strip().splitlines()[0]})"
    return f"{type(err).__name__}: {detail}"


def combinations(overrides: list[str], multirun: bool) -> tuple[list[list[str]], list[str]]:
    """(override lists to compose, problems): sweeps expanded under -m, refused without it."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except Exception as err:  # hydra's OverrideParseException names the override
        return [], [f"overrides do not parse: {_first_line(err)}"]
    choices = []
    for override in parsed:
        if override.is_sweep_override():
            if not multirun:
                return [], [f"{override.input_line}: a sweep needs -m (multirun)"]
            key = override.get_key_element()
            choices.append([f"{key}={value}" for value in override.sweep_string_iterator()])
        else:
            choices.append([override.input_line])
    total = 1
    for values in choices:
        total *= len(values)
    if total <= MAX_COMBINATIONS:
        return [list(c) for c in itertools.product(*choices)], []
    widest = max(len(values) for values in choices)
    return [[values[i % len(values)] for values in choices] for i in range(widest)], []


def training_dirs(cfg) -> list[Path]:
    """Every training run folder of this config, absolute: each kind's (pact.common.layout), in
    its own runs folder, the default one (round 0) and that of each of ``pipeline.dagger_rounds``
    (pact.experiment.pipeline.round_overrides)."""
    from omegaconf import open_dict

    from pact.common import layout
    from pact.config.stages import PathsConfig
    from pact.experiment.pipeline import round_overrides

    base = cfg.copy()
    with open_dict(base):
        base.paths.runs_dir = PathsConfig().runs_dir  # round 0's, under this output_dir
    runs = [Path(str(c.paths.runs_dir)).expanduser().resolve() for c in (cfg, base)]
    for r in range(1, int(cfg.pipeline.dagger_rounds) + 1):
        runs += [Path(o.split("=", 1)[1]) for o in round_overrides(base, r)
                 if o.startswith("paths.runs_dir=")]
    runs = list(dict.fromkeys(runs))
    kinds = [*layout.TRAIN_RUN_OF_MODEL_KIND.values(), layout.ENSEMBLE_RUN]
    return [r / layout.run_group(cfg) / kind for r in runs for kind in kinds]


def layout_problems(cfg, multirun: bool = False) -> list[str]:
    """A policy folder a command names under ``paths.output_dir`` must be one the artefact layout
    gives this config: a training run's ``policy/`` (pact.common.layout) under the runs folder of
    round 0 or of one of its ``pipeline.dagger_rounds`` (pact.experiment.pipeline)."""
    from omegaconf import OmegaConf

    from pact.common import layout

    problems = []
    for key in POLICY_KEYS:
        value = OmegaConf.select(cfg, key, default=None)
        if not isinstance(value, str) or not Path(value).is_relative_to(
                str(cfg.paths.output_dir)):
            continue
        allowed = [train / layout.POLICY_DIRNAME for train in training_dirs(cfg)]
        if Path(value).resolve() not in allowed:
            problems.append(f"{key}={value}: no stage writes a policy there (the layout's: "
                            f"{', '.join(os.path.relpath(p) for p in allowed[:2])}, ...)")
    return problems


def rehearsal_problems(cfg, multirun: bool = False) -> list[str]:
    """pact.deploy against franky-sim (``pact.robot.sim_server`` serves the loopback address)
    needs at least its rehearsal thresholds: franky-sim's tau_ext reads +22.5 N m on joint 4 at
    rest, over half the default reflex thresholds, and the bridge refuses such a bias."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from pact.robot.sim_server import REHEARSAL_THRESHOLDS

    if str(cfg.robot.host) not in SIM_HOSTS:
        return []
    (override,) = OverridesParser.create().parse_overrides([REHEARSAL_THRESHOLDS])
    have = list(cfg.robot.torque_thresholds)
    if all(h >= w for h, w in zip(have, override.value())):
        return []
    return [f"robot.host={cfg.robot.host} is franky-sim, whose tau_ext bias at rest the bridge "
            f"refuses under robot.torque_thresholds={have}: pass '{REHEARSAL_THRESHOLDS}' "
            "(pact.robot.sim_server.REHEARSAL_THRESHOLDS)"]


def dagger_training_problems(cfg, multirun: bool = False) -> list[str]:
    """pact.train on DAgger stores (``data.aggregate``) in the default runs folder overwrites
    the policy that drove their rollouts (the same ``runs/<preset>/train_<kind>/``; its DAgger
    store then no longer matches it); pact.pipeline trains round r into
    ``<paths.runs_dir>_dagger<r>``."""
    from pact.config.stages import PathsConfig

    default = PathsConfig().runs_dir.replace("${paths.output_dir}", str(cfg.paths.output_dir))
    if multirun or not list(cfg.data.aggregate) or str(cfg.paths.runs_dir) != default:
        return []  # a sweep job trains in its own Hydra folder
    return [f"data.aggregate={list(cfg.data.aggregate)} trains into paths.runs_dir="
            f"{cfg.paths.runs_dir}, over the policy that drove the DAgger rollouts: pass "
            "'paths.runs_dir=${paths.output_dir}/runs_dagger<r>' as pact.pipeline does"]


def compose_and_validate(overrides: list[str], multirun: bool = False,
                         checks: tuple = ()) -> list[str]:
    """Problems of composing these overrides (each sweep combination), validating them, of
    the artefact paths they name, and of the ``checks`` (functions of the config and of
    whether it runs under -m)."""
    from pact.config.registry import validate_config

    runs, problems = combinations(overrides, multirun)
    for run in runs:
        try:
            cfg = compose(run)
            validate_config(cfg)
        except Exception as err:  # composition (Hydra), interpolation (OmegaConf) or a value
            problems.append(f"{' '.join(run)}: {_first_line(err)}")
            continue
        for check in (layout_problems, *checks):
            problems += [f"{' '.join(run)}: {problem}" for problem in check(cfg, multirun)]
    return problems


def _module_problems(command: Command, root: Path) -> list[str]:
    parts = command.target.split(".")[1:]
    path = root.joinpath("pact", *parts[:-1], f"{parts[-1]}.py")
    if not path.is_file():
        return [f"{command.target}: no module {path.relative_to(root)}"]
    source = path.read_text()
    if len(parts) > 1:  # a helper module (pact.robot.sim_server): argparse flags, no Hydra
        if '__name__ == "__main__"' not in source:
            return [f"{command.target}: not runnable with python -m (no __main__ guard)"]
        return [f"{command.target}: no option {a}" for a in command.args
                if a.startswith("--") and f'"{a.split("=")[0]}"' not in source]
    if "entry_point(" not in source:
        return [f"{command.target}: pact/{parts[0]}.py is not an entry point (entry_point)"]
    verb, args, overrides, multirun = parts[0], list(command.args), [], False
    while args:
        arg = args.pop(0)
        if (verb, arg) in MODULE_FLAGS:
            if f'"{arg}"' not in source:
                return [f"{arg}: pact/{verb}.py does not handle it"]
            overrides.append(MODULE_FLAGS[verb, arg])
        elif arg.startswith("-") and arg.split("=")[0] in HYDRA_FLAGS:
            multirun |= arg in ("-m", "--multirun")
            if HYDRA_FLAGS[arg.split("=")[0]] and "=" not in arg and args:
                args.pop(0)
        elif arg.startswith("-"):
            return [f"{arg}: neither a Hydra flag nor one pact/{verb}.py handles"]
        else:
            overrides.append(arg)
    # deploy.py appends its flag's override after the others, as the command line does
    overrides.sort(key=lambda o: o in MODULE_FLAGS.values())
    return compose_and_validate(overrides, multirun, VERB_CHECKS.get(verb, ()))


def _override_problems(command: Command, root: Path) -> list[str]:
    """An inline span of overrides: each group choice names an option that exists (a span
    alone need not compose with the others a command would add, so no compose for groups);
    the value overrides compose on the default config. ``key=`` (an empty value) names the
    setting only."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(command.args)
    except Exception as err:  # hydra's OverrideParseException
        return [f"overrides do not parse: {_first_line(err)}"]
    problems, values = [], []
    with _hydra() as hydra:
        repo = hydra.config_loader.repository
        for override in parsed:
            if override.input_line.endswith("="):
                continue
            group = override.key_or_group
            if not repo.group_exists(group):
                values.append(override.input_line)
                continue
            choices = (list(override.sweep_string_iterator()) if override.is_sweep_override()
                       else [override.get_value_element_as_str()])
            problems += [f"{override.input_line}: no option {group}/{choice} (conf/{group}/)"
                         for choice in choices if not repo.config_exists(f"{group}/{choice}")]
    return problems + (compose_and_validate(values) if values else [])


def _glob_matches(pattern: str, path: str) -> bool:
    """The shell's glob: ``*`` never crosses a ``/``."""
    parts, names = pattern.strip("/").split("/"), path.strip("/").split("/")
    return len(parts) == len(names) and all(map(fnmatch.fnmatchcase, names, parts))


def _wandb_problems(command: Command, root: Path) -> list[str]:
    """``wandb sync <path>...``: each path (a glob) must match where logger=wandb writes an
    offline run, and together they must take in training's (its curves are the dashboard):
    training logs beside its run (``<train dir>/wandb/``, pact.common.loggers.lightning_logger),
    the report under ``logger.dir/report/`` (pact.reporting.build)."""
    cfg = compose([])
    run = "wandb/offline-run-20260101_000000-abcd1234"
    written = {"training": [f"{train}/{run}" for train in training_dirs(cfg)],
               "report": [f"{Path(str(cfg.logger.dir)).resolve()}/report/{run}"]}
    example = {k: os.path.relpath(v[0]) for k, v in written.items()}
    paths = [a for a in command.args if not a.startswith("-")]
    problems = [f"wandb sync {p}: matches no folder logger=wandb writes (training's: "
                f"{example['training']}; the report's: {example['report']})"
                for p in paths if not any(_glob_matches(os.path.abspath(p), w)
                                          for ws in written.values() for w in ws)]
    if paths and not problems and not any(_glob_matches(os.path.abspath(p), w)
                                          for p in paths for w in written["training"]):
        problems.append(f"wandb sync {' '.join(paths)}: leaves out training's runs "
                        f"({example['training']})")
    return problems


def _script_texts(script: Path, root: Path, seen: set[Path] | None = None) -> list[str]:
    """The script's text and those of the jobs scripts it sources or runs (the environment
    reaches both)."""
    seen = set() if seen is None else seen
    if script in seen or not script.is_file():
        return []
    seen.add(script)
    text = script.read_text()
    texts = [text]
    for name in re.findall(r"([\w.-]+\.sh)\b", text):
        texts += _script_texts(root / "jobs" / name, root, seen)
    return texts


def _job_problems(command: Command, root: Path) -> list[str]:
    script = root / command.target
    if not script.is_file():
        return [f"{command.target} does not exist"]
    problems = []
    if command.direct and not os.access(script, os.X_OK):
        problems.append(f"{command.target} is not executable (run it with bash, or chmod +x)")
    texts = _script_texts(script, root)
    everything = "\n".join(texts)
    for key in command.env:
        if key not in TOOL_ENV and not re.search(rf"\$\{{?{key}\b", everything):
            problems.append(f"{key}=: {command.target} never reads ${key}")
    if command.args:
        forwards = re.search(r'"\$(@|\{@\})"|\$@', texts[0]) or re.search(
            r'"\$(@|\{@\})"', everything)
        positional = [int(n) for n in re.findall(r"\$\{?([1-9])\b", texts[0])]
        if forwards:
            overrides = [a for a in command.args if "=" in a and not a.startswith("-")]
            if overrides and "-m pact." in everything:  # forwarded to a pact entry point
                problems += compose_and_validate(overrides)
        elif len(command.args) > max(positional, default=0):
            problems.append(f"{command.target} takes {max(positional, default=0)} "
                            f"argument(s), given {command.args}")
    return problems


def check_line(line: Line, root: Path = ROOT) -> list[str]:
    """Every problem of one README line, each naming the line."""
    commands, problems = parse_line(line, root)
    for command in commands:
        check = {"module": _module_problems, "job": _job_problems,
                 "overrides": _override_problems, "wandb": _wandb_problems}[command.kind]
        found = check(command, root)
        problems += [f"{line}: {problem}" for problem in found]
    return problems


def check_readme(text: str, root: Path = ROOT) -> list[str]:
    """Every problem of every command line in a README's text."""
    return [problem for line in readme_lines(text) for problem in check_line(line, root)]


VERB_CHECKS = {"deploy": (rehearsal_problems,), "train": (dagger_training_problems,)}


# ---- the README itself -------------------------------------------------------------------------

LINES = readme_lines(README.read_text())


def test_the_readme_has_commands() -> None:
    modules = [line for line in LINES if "-m pact." in line.text]
    jobs = [line for line in LINES if "jobs/" in line.text]
    assert len(modules) >= 10 and jobs, "the README's command lines were not found"


@pytest.mark.parametrize("line", LINES, ids=[f"L{line.lineno} {line.text[:48]}" for line in LINES])
def test_readme_line(line: Line) -> None:
    problems = check_line(line)
    assert not problems, "\n".join(problems)


def _cli_line() -> Line:
    """The line the subprocess runs: the first single-run pact command with a flag pact handles
    itself (--dry-run), else the first single-run pact command."""
    def single(line: Line) -> bool:
        commands, _ = parse_line(line)
        return (len(commands) == 1 and commands[0].kind == "module"
                and commands[0].target.count(".") == 1
                and not {"-m", "--multirun"} & set(commands[0].args))

    candidates = [line for line in LINES if single(line)]
    flagged = [line for line in candidates if " --dry-run" in line.text]
    return (flagged or candidates)[0]


def test_one_line_through_the_cli(tmp_path: Path) -> None:
    import yaml

    line = _cli_line()
    (command,), _ = parse_line(line)
    args = [a for a in command.args if a not in ("--cfg", "job")]
    env = {**os.environ, "WANDB_MODE": "offline", "HYDRA_FULL_ERROR": "0"}
    out = subprocess.run(
        [sys.executable, "-m", command.target, *args, f"paths.output_dir={tmp_path}",
         "--cfg", "job"],  # appended, as one would to a README line
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, f"{line}:\n{out.stderr}"
    cfg = yaml.safe_load(out.stdout)
    for arg in args:  # each plain key=value as printed (groups such as preset= are no keys)
        key, _, value = arg.partition("=")
        node = cfg
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if value and node is not None and not arg.startswith(("-", "+", "~")):
            assert node == yaml.safe_load(value) or str(node) == value, (
                f"{line}: {key} printed as {node!r}")
    if "--dry-run" in args:
        assert cfg["robot"]["dry_run"] is True, f"{line}: --dry-run did not set robot.dry_run"


# ---- the checker, on texts made for it ----------------------------------------------------------


def test_a_nonexistent_key_fails_naming_the_line() -> None:
    text = "# t\n\n```bash\npython -m pact.collect preset=smoke\npython -m pact.train \\\n" \
           "   trainer.nonexistent=1   # a typo\n```\n"
    problems = check_readme(text)
    assert len(problems) == 1, problems
    assert "README line 5" in problems[0] and "trainer.nonexistent" in problems[0]


def test_inline_commands_are_checked_and_placeholders_skipped() -> None:
    text = ("Each stage is `python -m pact.<verb>`; rehearse with\n"
            "`python -m pact.deploy --dry-run robot.host=<ip>\n robot.camera.kind=synthetic "
            "policy=<dir>`, then `python -m pact.eval +exp=nonexistent`.\n")
    lines = readme_lines(text)
    assert [line.lineno for line in lines] == [1, 2, 3]
    assert parse_line(lines[0]) == ([], [])  # `python -m pact.<verb>`: prose, no command
    problems = check_readme(text)
    assert len(problems) == 1 and "README line 3" in problems[0] and "exp" in problems[0]


def test_sweeps_need_multirun_and_bad_values_fail() -> None:
    assert check_readme("```bash\npython -m pact.train -m +exp=proposed,factr seed=0,1\n```") \
        == []
    (no_m,) = check_readme("```bash\npython -m pact.train seed=0,1\n```")
    assert "needs -m" in no_m
    (bad,) = check_readme("```bash\npython -m pact.train -m trainer.lr=1e-3,-1\n```")
    assert "trainer.lr=-1" in bad
    (flag,) = check_readme("```bash\npython -m pact.train --dry-run\n```")
    assert "--dry-run" in flag
    (quote,) = check_readme("```bash\npython -m pact.train 'seed=1\n```")
    assert "quoting" in quote


def test_inline_overrides_name_options_and_keys_that_exist() -> None:
    text = ("Pick `controller=fixed_medium`, `+reflex=libfranka_example` or `harness=v1`; "
            "`preset=` sets sizes; `robot.camera.kind=opencv robot.camera.device=0`; `TAG=`.\n"
            "Not `controller=fixed_mediun`, `+exp=proposed,nope` nor `robot.camera.kin=opencv`.\n")
    assert [line.where for line in readme_lines(text)].count("inline override") == 8
    problems = check_readme(text)
    assert len(problems) == 3 and all("README line 2" in p for p in problems), problems
    assert "controller/fixed_mediun" in problems[0] and "exp/nope" in problems[1]
    assert "robot.camera.kin" in problems[2]


def test_policy_paths_follow_the_artefact_layout() -> None:
    good = ("`python -m pact.deploy --dry-run policy=outputs/runs_dagger1/small/train_proposed/"
            "policy preset=small`")
    assert check_readme(good) == []
    (moved,) = check_readme(good.replace("runs_dagger1/small", "runs/dagger1/small"))
    assert "no stage writes a policy there" in moved and "README line 1" in moved
    (preset,) = check_readme(good.replace("preset=small", "preset=paper"))
    assert "(the layout's: outputs/runs/paper/train_proposed/policy" in preset  # no rounds


def test_a_rehearsal_against_franky_sim_raises_the_thresholds() -> None:
    from pact.robot.sim_server import REHEARSAL_THRESHOLDS

    command = ("python -m pact.deploy robot.host=127.0.0.1 robot.realtime=ignore "
               "robot.camera.kind=synthetic policy=<dir>")
    (problem,) = check_readme(f"`{command}`")
    assert "franky-sim" in problem and REHEARSAL_THRESHOLDS in problem
    assert check_readme(f"""`{command} "{REHEARSAL_THRESHOLDS}"`""") == []
    assert check_readme(f"`{command.replace('127.0.0.1', '172.16.0.2')}`") == []


def test_a_dagger_training_keeps_its_driver() -> None:
    text = "```bash\npython -m pact.train +exp=proposed data.aggregate=[<new>]\n```\n"
    (problem,) = check_readme(text)
    assert "over the policy that drove the DAgger rollouts" in problem
    fixed = text.replace("[<new>]", "[<new>] 'paths.runs_dir=${paths.output_dir}/runs_dagger1'")
    assert check_readme(fixed) == []


def test_wandb_sync_names_where_the_runs_are() -> None:
    (wrong,) = check_readme("Sync with `wandb sync outputs/logs/wandb/offline-run-*`.")
    assert "matches no folder" in wrong and "train_proposed/wandb/offline-run" in wrong
    (partial,) = check_readme("`wandb sync outputs/logs/report/wandb/offline-run-*`")
    assert "leaves out training's runs" in partial
    right = ("`wandb sync outputs/runs/*/train_*/wandb/offline-run-* "
             "outputs/logs/*/wandb/offline-run-*`")
    assert check_readme(right) == []


def test_jobs_scripts_their_variables_and_arguments(tmp_path: Path) -> None:
    jobs = tmp_path / "jobs"
    jobs.mkdir()
    (jobs / "lib.sh").write_text('STYLE="${STYLE:-x}"\n')
    (jobs / "run.sh").write_text('source "$(dirname "$0")/lib.sh"\nTAG="${TAG:-}"\n'
                                 'python -m pact.pipeline "$@"\n')
    (jobs / "plain.sh").write_text("echo $1\n")
    for script in jobs.iterdir():
        script.chmod(0o755)
    (jobs / "noexec.sh").write_text("true\n")
    good = ("```bash\nTAG=x STYLE=y jobs/run.sh harness=v2 && bash jobs/noexec.sh\n"
            "jobs/plain.sh one\n```\nAlso `lib.sh` and `jobs/run.sh preset=smoke`.\n")
    assert check_readme(good, tmp_path) == []
    bad = ("```bash\nNOPE=1 jobs/run.sh no_such_key=1\njobs/plain.sh one two\n"
           "jobs/noexec.sh\njobs/missing.sh\n```\nAnd `other.sh`.\n")
    problems = check_readme(bad, tmp_path)
    expected = ["never reads $NOPE", "no_such_key", "takes 1 argument", "not executable",
                "missing.sh does not exist", "jobs/other.sh does not exist"]
    assert len(problems) == len(expected), problems
    for problem, words in zip(problems, expected):
        assert words in problem, (words, problem)
