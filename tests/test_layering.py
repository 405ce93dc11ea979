"""The package layering: what each layer may import, which way imports go, how big a module gets.

Every rule below is a function ``check_*(root=ROOT) -> list[str]`` of violations
(``path:line: what``), so that the test of the test can run it on a copy of pact/ and sim/
with a violation planted. "Import" means every one a module contains, found with ``ast.walk``:
module level, inside functions, classes and methods, in try / if / with blocks, under
``if TYPE_CHECKING:``, and ``importlib.import_module("x")`` / ``import_module("x")`` /
``__import__("x")`` with a literal name; relative imports are resolved.

- sim/ imports nothing from pact: it is the harness, pact drives it;
- pact/control (the 500 Hz loop a real robot runs) imports no torch, Hydra, OmegaConf, PyBullet,
  Lightning or sim anywhere, not even inside a function: a robot controller must not be one
  call away from loading them;
- only the layers in SIM_LAYERS import ``sim`` (the model, data and training layers run on a
  robot or a GPU box without the simulator);
- every pact import goes down or sideways in LAYERS, and pact's imports form no cycle;
- ``__main__`` entry points sit at pact/*.py only (except SUBPACKAGE_ENTRY_POINTS), and a
  pact/*.py module is only a thin (<= 40 lines) ``python -m pact.<verb>`` entry point;
- no module under pact/ or sim/ is longer than MAX_LINES;
- fresh interpreters check what importing the model, control and sim layers actually loads.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 400
MAX_ENTRY_POINT_LINES = 40

# Lowest first. A module may import its own layer and the layers below it, never one above.
# A component's typed config (pact.<package>.config) belongs to the config layer, which
# assembles them, so it may import only common and control.
LAYERS = ("common", "control", "config", "data", "model", "training", "reporting", "experiment",
          "robot", "benchmarks", "<entry points>")
COMPONENT_CONFIGS = ("pact.model.config", "pact.robot.config")

# The layers that may import sim, as today's code does: config (the Hydra schema embeds
# sim.config's dataclasses; pact.robot.config, a component config, its sensor configs),
# reporting (sim.task.Phase in the trial measures), experiment (rollouts, calibration and the
# scripted experts) and benchmarks (simulation timings). Not common, control, data, model,
# training or robot: those run on a robot or a training box without the simulator.
SIM_LAYERS = ("config", "reporting", "experiment", "benchmarks")
CONTROL_FORBIDDEN = ("torch", "hydra", "omegaconf", "pybullet", "lightning", "pytorch_lightning",
                     "sim")
# ``python -m`` helpers below the top level that exist today: the policy worker process
# (started by pact.robot.policy_process itself), franky-sim as a stand-in robot (started by
# the bench and the robot tests, documented in the README) and the control-tick microbenchmark.
SUBPACKAGE_ENTRY_POINTS = ("pact.robot.policy_process", "pact.robot.sim_server",
                           "pact.control.microbench")

Import = tuple[int, str, bool]  # line, dotted name (a module or module.attribute), deferred


# ----------------------------------------------------------------------------- parsing


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _python_files(root: Path, package: str) -> list[Path]:
    return sorted(p for p in (root / package).rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: Path, root: Path) -> str:
    return path.relative_to(root).as_posix()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _is_main_guard(node: ast.AST) -> bool:
    if not isinstance(node, ast.If) or not isinstance(node.test, ast.Compare):
        return False
    sides = [node.test.left, *node.test.comparators]
    return (any(isinstance(s, ast.Name) and s.id == "__name__" for s in sides)
            and any(isinstance(s, ast.Constant) and s.value == "__main__" for s in sides))


def _resolve(name: str, level: int, package: str) -> str:
    if not level:
        return name
    anchor = package.split(".")[: max(len(package.split(".")) - (level - 1), 0)]
    return ".".join([*anchor, name] if name else anchor)


def _dynamic_import(call: ast.Call) -> str | None:
    """The literal name of ``[importlib.]import_module("x")`` or ``__import__("x")``."""
    func, args = call.func, call.args
    if (isinstance(func, ast.Name) and func.id in ("import_module", "__import__")
            or isinstance(func, ast.Attribute) and func.attr in ("import_module", "__import__")) \
            and args and isinstance(args[0], ast.Constant) and isinstance(args[0].value, str):
        return args[0].value
    return None


def _imports(path: Path, root: Path) -> list[Import]:
    """Every import ``path`` contains; deferred: not run when the module is imported (inside a
    function or lambda, or under ``if TYPE_CHECKING:``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    module = _module_name(path, root)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}

    def deferred(node: ast.AST) -> bool:
        while (parent := parents.get(node)) is not None:
            if isinstance(parent, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) or (
                    isinstance(parent, ast.If) and _is_type_checking(parent.test)
                    and node in parent.body):
                return True
            node = parent
        return False

    found: list[Import] = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node.module or "", node.level, package)
            names = [base, *(f"{base}.{a.name}" for a in node.names if a.name != "*")]
        elif isinstance(node, ast.Call) and (name := _dynamic_import(node)) is not None:
            stripped = name.lstrip(".")  # import_module(".x", __package__)
            names = [_resolve(stripped, len(name) - len(stripped), package)]
        found += [(node.lineno, n, deferred(node)) for n in names if n]
    return found


def _imports_of(root: Path, package: str, tops: tuple[str, ...]) -> Iterator[tuple[Path, str]]:
    """(file, "path:line: name"): the imports in ``package`` of modules under ``tops``, one a
    line (``from sim.task import Phase`` names sim.task and sim.task.Phase)."""
    for path in _python_files(root, package):
        seen = set()
        for line, name, _ in _imports(path, root):
            if name.split(".")[0] in tops and line not in seen:
                seen.add(line)
                yield path, f"{_rel(path, root)}:{line}: imports {name}"


# ----------------------------------------------------------------------------- the layers


def _layer(module: str, root: Path = ROOT) -> int | None:
    """The LAYERS index of a pact module, None for a package LAYERS does not name."""
    if module in COMPONENT_CONFIGS:
        return LAYERS.index("config")
    parts = module.split(".")
    if module == "pact" or len(parts) == 2 and not (root / "pact" / parts[1]).is_dir():
        return LAYERS.index("<entry points>")
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else None


# importer, imported, "path:line", deferred, and the module the import names (imported is
# one of its packages where they differ)
Edge = tuple[str, str, str, bool, str]


def _edges(root: Path) -> list[Edge]:
    """pact module -> pact module it loads. Importing a.b.c runs a's and a.b's __init__ first
    (unless the importer lives in them)."""
    modules = {_module_name(p, root) for p in _python_files(root, "pact")}
    edges: list[Edge] = []
    for path in _python_files(root, "pact"):
        name = _module_name(path, root)
        own_packages = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 1)}
        for line, imported, is_deferred in _imports(path, root):
            parts = imported.split(".")
            targets = [t for i in range(1, len(parts) + 1)
                       if (t := ".".join(parts[:i])) in modules]
            for target in targets:
                if target != name and target not in own_packages:
                    edges.append((name, target, f"{_rel(path, root)}:{line}", is_deferred,
                                  targets[-1]))
    return edges


def module_import_graph(root: Path = ROOT, module_level: bool = True) -> dict[str, set[str]]:
    """pact module -> the pact modules it imports; module_level: only the imports that run
    when the module is imported, else every one."""
    graph: dict[str, set[str]] = {_module_name(p, root): set()
                                  for p in _python_files(root, "pact")}
    for importer, imported, _, is_deferred, _ in _edges(root):
        if not (module_level and is_deferred):
            graph[importer].add(imported)
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


# ----------------------------------------------------------------------------- the rules


def check_sim_imports_no_pact(root: Path = ROOT) -> list[str]:
    return [f"{found} (sim/ imports nothing from pact)"
            for _, found in _imports_of(root, "sim", ("pact",))]


def check_control_imports_nothing_heavy(root: Path = ROOT) -> list[str]:
    return [f"{found} (pact.control imports none of {', '.join(CONTROL_FORBIDDEN)})"
            for _, found in _imports_of(root, "pact/control", CONTROL_FORBIDDEN)]


def check_only_sim_layers_import_sim(root: Path = ROOT) -> list[str]:
    found = []
    for path, what in _imports_of(root, "pact", ("sim",)):
        layer = _layer(_module_name(path, root), root)
        if layer is None or LAYERS[layer] not in SIM_LAYERS:
            found.append(f"{what} (a {'?' if layer is None else LAYERS[layer]} module; only "
                         f"{', '.join(SIM_LAYERS)} may import sim)")
    return found


def check_imports_go_down_the_layers(root: Path = ROOT) -> list[str]:
    edges, config = _edges(root), LAYERS.index("config")
    # Importing pact.model.config runs pact.model's __init__: that edge is exempt while the
    # __init__ loads nothing above config when imported (it loads only pact.model.config).
    # ``from pact.model import load_policy`` is not exempt.
    light_inits = {c.rpartition(".")[0] for c in COMPONENT_CONFIGS} - {
        importer for importer, imported, _, deferred, _ in edges
        if not deferred and (_layer(imported, root) or 0) > config}
    found: dict[str, str] = {}  # one a line
    for importer, imported, where, _, via in edges:
        low, high = _layer(importer, root), _layer(imported, root)
        if low is None or high is None:
            found.setdefault(where, f"{where}: {importer if low is None else imported} is in "
                                    "no layer of LAYERS")
        elif high > low and imported != "pact" and not (
                via in COMPONENT_CONFIGS and via != imported and imported in light_inits):
            found.setdefault(where, f"{where}: {importer} -> {imported} "
                                    f"({LAYERS[low]} imports {LAYERS[high]}, a layer above)")
    return sorted(found.values())


def check_no_import_cycle(root: Path = ROOT) -> list[str]:
    cycle = _find_cycle(module_import_graph(root, module_level=False))
    if cycle is None:
        return []
    files = {_module_name(p, root): _rel(p, root) for p in _python_files(root, "pact")}
    return [f"{files[cycle[0]]}: import cycle " + " -> ".join(cycle)]


def check_entry_points(root: Path = ROOT) -> list[str]:
    found = []
    for path in _python_files(root, "pact") + _python_files(root, "sim"):
        module, rel = _module_name(path, root), _rel(path, root)
        top_level = path.parent == root / "pact" and path.name != "__init__.py"
        tree = ast.parse(path.read_text(), filename=str(path))
        is_entry = path.name == "__main__.py" or any(map(_is_main_guard, ast.walk(tree)))
        if is_entry and not top_level and module not in SUBPACKAGE_ENTRY_POINTS:
            found.append(f"{rel}: a __main__ entry point outside pact/*.py")
        if top_level and not is_entry:
            found.append(f"{rel}: a pact/*.py module that is not a command (no __main__ guard)")
        if top_level and (n := len(path.read_text().splitlines())) > MAX_ENTRY_POINT_LINES:
            found.append(f"{rel}: entry points should be thin "
                         f"(<= {MAX_ENTRY_POINT_LINES} lines), it has {n}")
    return found


def check_module_length(root: Path = ROOT) -> list[str]:
    return [f"{_rel(p, root)}: {n} lines, over {MAX_LINES}"
            for p in _python_files(root, "pact") + _python_files(root, "sim")
            if (n := len(p.read_text().splitlines())) > MAX_LINES]


CHECKS: dict[str, Callable[[Path], list[str]]] = {
    "sim-imports-no-pact": check_sim_imports_no_pact,
    "control-stays-light": check_control_imports_nothing_heavy,
    "sim-layers": check_only_sim_layers_import_sim,
    "layers-go-down": check_imports_go_down_the_layers,
    "no-cycle": check_no_import_cycle,
    "entry-points": check_entry_points,
    "module-length": check_module_length,
}


@pytest.mark.parametrize("rule", CHECKS)
def test_the_tree_keeps_the_rule(rule: str) -> None:
    violations = CHECKS[rule](ROOT)
    assert violations == [], f"{rule}:\n" + "\n".join(violations)


def test_the_cycle_finder_finds_cycles() -> None:
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_cli_and_config_do_not_import_each_other_at_module_level() -> None:
    graph = module_import_graph()
    assert "pact.config.registry" not in graph["pact.config.cli"]
    assert "pact.config.cli" not in graph["pact.config.registry"]


def test_the_import_graph_sees_function_level_imports() -> None:
    # pact.experiment.pipeline imports the stage modules inside a function only
    assert "pact.training.runner" in module_import_graph(module_level=False)[
        "pact.experiment.pipeline"]
    assert "pact.training.runner" not in module_import_graph()["pact.experiment.pipeline"]


# ----------------------------------------------------------------------------- what loads


def _loaded_in_fresh_interpreter(statement: str, modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` a fresh interpreter has loaded after running ``statement``."""
    code = (f"import sys\n{statement}\n"
            f"print(','.join(m for m in {modules!r} if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return [m for m in result.stdout.strip().split(",") if m]


def test_model_layer_loads_no_hydra() -> None:
    assert _loaded_in_fresh_interpreter("import pact.model", ("hydra",)) == []


def test_model_config_loads_no_torch() -> None:
    # pact.config.registry imports the model's dataclasses; every CLI start would pay for torch
    # otherwise.
    assert _loaded_in_fresh_interpreter("import pact.model.config", ("torch", "hydra")) == []


def test_control_layer_loads_no_torch_hydra_omegaconf_or_pybullet() -> None:
    # pact.control.loop (the 500 Hz loop a real robot runs) and its results types included.
    loaded = _loaded_in_fresh_interpreter(
        "import pact.control\nimport pact.control.config\nimport pact.control.microbench",
        ("torch", "hydra", "omegaconf", "pybullet", "lightning", "sim"))
    assert loaded == []


def test_every_sim_module_loads_neither_pact_nor_hydra() -> None:
    statement = ("import pkgutil, importlib, sim\n"
                 "for m in pkgutil.iter_modules(sim.__path__):\n"
                 "    importlib.import_module('sim.' + m.name)")
    assert _loaded_in_fresh_interpreter(statement, ("pact", "hydra", "omegaconf")) == []


# ----------------------------------------------------------------------------- test of the test

def _in_function(code: str) -> str:
    return "def _planted():\n" + "".join(f"    {line}\n" for line in code.splitlines())


LAYERS_DOWN, CONTROL, SIM_LAYER = "layers-go-down", "control-stays-light", "sim-layers"
PLANTED = {  # id: (the rule that must report it, file, code appended to it[, file, code])
    "sim-in-model": (SIM_LAYER, "pact/model/losses.py", "from sim.task import Phase"),
    "sim-in-data-function": (SIM_LAYER, "pact/data/split.py", _in_function("import sim.env")),
    "config-imports-model": (LAYERS_DOWN, "pact/config/registry.py",
                             "from pact.model import load_policy"),
    "relative-upward-import": (LAYERS_DOWN, "pact/config/registry.py",
                               "from ..model import policy"),
    "upward-under-type-checking": (LAYERS_DOWN, "pact/data/split.py",
                                   "from typing import TYPE_CHECKING\n"
                                   "if TYPE_CHECKING:\n    from pact.training import runner"),
    "importlib-experiment-in-control": (
        LAYERS_DOWN, "pact/control/loop.py",
        "import importlib\n" + _in_function("importlib.import_module('pact.experiment.trials')")),
    "torch-in-control-function": (CONTROL, "pact/control/loop.py", _in_function("import torch")),
    "dunder-import-torch-in-control": (CONTROL, "pact/control/signals.py",
                                       _in_function("return __import__('torch')")),
    "import-module-hydra-in-control-method": (
        CONTROL, "pact/control/signals.py", "from importlib import import_module\n"
        "class _C:\n    def m(self):\n        return import_module('hydra')"),
    "omegaconf-in-control-with-block": (
        CONTROL, "pact/control/recorder.py",
        _in_function("with open('x'):\n    from omegaconf import OmegaConf")),
    "pybullet-in-control-try": (CONTROL, "pact/control/replay.py",
                                "try:\n    import pybullet\nexcept ImportError:\n    pass"),
    "lightning-in-control-if": (CONTROL, "pact/control/replay.py",
                                "if True:\n    import lightning.pytorch as pl"),
    "sim-in-control": (CONTROL, "pact/control/replay.py", "from sim import task"),
    "sim-imports-pact": ("sim-imports-no-pact", "sim/task.py",
                         _in_function("from pact.common import utils")),
    "function-level-cycle": ("no-cycle",
                             "pact/common/errors.py", _in_function("import pact.common.paper"),
                             "pact/common/paper.py", _in_function("import pact.common.errors")),
    "entry-point-in-a-subpackage": ("entry-points", "pact/model/losses.py",
                                    "if __name__ == '__main__':\n    pass"),
    "top-level-module-not-a-command": ("entry-points", "pact/helpers.py", "X = 1"),
    "fat-entry-point": ("entry-points", "pact/train.py", "X = 1\n" * 40),
    "long-module": ("module-length", "sim/sensing.py", "X = 1\n" * MAX_LINES),
    "component-config-package-loads-more": (
        LAYERS_DOWN, "pact/config/registry.py", "",
        "pact/model/__init__.py", "from pact.model.policy import Policy"),
    "package-in-no-layer": (LAYERS_DOWN, "pact/common/utils.py", _in_function("import pact.extras"),
                            "pact/extras/__init__.py", ""),
}


def _copy_of_the_tree(tmp_path: Path) -> Path:
    for package in ("pact", "sim"):
        shutil.copytree(ROOT / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def test_an_unmodified_copy_has_no_violation(tmp_path: Path) -> None:
    root = _copy_of_the_tree(tmp_path)
    assert {rule: found for rule, check in CHECKS.items() if (found := check(root))} == {}


@pytest.mark.parametrize("planted", PLANTED)
def test_the_rules_catch_a_planted_violation(tmp_path: Path, planted: str) -> None:
    rule, *plants = PLANTED[planted]
    root = _copy_of_the_tree(tmp_path)
    already = set(CHECKS[rule](root))  # so that the real tree's state does not matter here
    for file, code in zip(plants[::2], plants[1::2]):
        path = root / file
        path.parent.mkdir(parents=True, exist_ok=True)
        text = path.read_text().rstrip("\n") + "\n" if path.exists() else ""
        path.write_text(text + code + "\n")
    found = [v for v in CHECKS[rule](root) if v not in already]
    assert any(v.startswith(plants[0]) for v in found), (rule, found)
