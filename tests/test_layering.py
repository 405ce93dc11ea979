"""The package layering: what each layer may load, which way imports go, how big a module gets.

- the model layer (inference on a robot) loads no Hydra; the control layer (the 500 Hz loop)
  loads no torch, Hydra, OmegaConf or PyBullet: each checked in a fresh interpreter;
- the simulator (sim/) never imports pact: it is the harness, pact drives it;
- every import statement inside pact/ (module level, inside functions, under TYPE_CHECKING)
  goes down or sideways in LAYERS, and together they form no cycle;
- the top level of pact/ holds only the ``python -m pact.<verb>`` entry points;
- no module under pact/ or sim/ is longer than MAX_LINES.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 400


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


# ---------------------------------------------------------------------------- import graph


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _python_files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(body: list[ast.stmt], module_level: bool) -> list[ast.Import | ast.ImportFrom]:
    """Import statements of ``body``; module_level: only those run when the module is imported
    (not inside functions, not under ``if TYPE_CHECKING:``)."""
    found: list[ast.Import | ast.ImportFrom] = []
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            if not module_level:
                found += _import_nodes(node.body, module_level)
        elif isinstance(node, ast.If) and module_level and _is_type_checking(node.test):
            found += _import_nodes(node.orelse, module_level)
        else:
            for field in ("body", "orelse", "finalbody", "handlers"):
                children = getattr(node, field, None)
                if isinstance(children, list):
                    found += _import_nodes([c for c in children if isinstance(c, ast.AST)
                                            and not isinstance(c, ast.expr)], module_level)
    return found


def _imported_names(path: Path, module_level: bool) -> list[str]:
    """Dotted names (modules, or module.attribute) that ``path`` imports."""
    tree = ast.parse(path.read_text(), filename=str(path))
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: list[str] = []
    for node in _import_nodes(tree.body, module_level):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
            continue
        base = node.module or ""
        if node.level:
            anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            base = ".".join([*anchor, base] if base else anchor)
        names += [base, *(f"{base}.{alias.name}" for alias in node.names)]
    return names


def _module_import_graph(module_level: bool = True) -> dict[str, set[str]]:
    """pact module -> the pact modules its imports load (with their packages); module_level:
    only the imports that run when the module is imported, else every import statement."""
    modules = {_module_name(p): p for p in _python_files("pact")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        own_packages = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 1)}
        edges: set[str] = set()
        for imported in _imported_names(path, module_level=module_level):
            parts = imported.split(".")
            for i in range(1, len(parts) + 1):
                target = ".".join(parts[:i])
                # importing a.b.c runs a.b's __init__ first, unless the importer lives in a.b
                if target in modules and target != name and target not in own_packages:
                    edges.add(target)
        graph[name] = edges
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


def test_the_cycle_finder_finds_cycles() -> None:
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_cli_and_config_do_not_import_each_other_at_module_level() -> None:
    graph = _module_import_graph()
    assert "pact.config.registry" not in graph["pact.config.cli"]
    assert "pact.config.cli" not in graph["pact.config.registry"]


def test_imports_of_pact_form_no_cycle_function_level_included() -> None:
    cycle = _find_cycle(_module_import_graph(module_level=False))
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


# Lowest first. A module may import its own layer and the layers below it, never one above.
# A component's typed config (pact.<package>.config) belongs to the config layer, which
# assembles them, so it may import only common and control.
LAYERS = ("common", "control", "config", "data", "model", "training", "reporting", "experiment",
          "robot", "benchmarks", "<entry points>")
COMPONENT_CONFIGS = ("pact.model.config", "pact.robot.config")


def _layer(module: str) -> int:
    if module in COMPONENT_CONFIGS:
        return LAYERS.index("config")
    parts = module.split(".")
    if module == "pact" or len(parts) == 2 and parts[1] not in LAYERS:
        return LAYERS.index("<entry points>")
    return LAYERS.index(parts[1])


def test_every_import_goes_down_the_layers() -> None:
    upward = [f"{importer} -> {imported} ({LAYERS[_layer(importer)]} < "
              f"{LAYERS[_layer(imported)]})"
              for importer, edges in _module_import_graph(module_level=False).items()
              for imported in sorted(edges)
              if imported != "pact" and _layer(imported) > _layer(importer)
              # importing pact.model.config runs pact.model's __init__, which loads only it
              and not any(c.startswith(imported + ".") and c in edges
                          for c in COMPONENT_CONFIGS)]
    assert upward == []


def test_the_layer_test_sees_function_level_imports() -> None:
    graph = _module_import_graph(module_level=False)
    # pact.experiment.pipeline imports the stage modules inside a function only
    assert "pact.training.runner" in graph["pact.experiment.pipeline"]
    assert "pact.training.runner" not in _module_import_graph()["pact.experiment.pipeline"]


def test_the_top_level_holds_only_entry_points() -> None:
    top = sorted(p.stem for p in (ROOT / "pact").glob("*.py") if p.stem != "__init__")
    not_commands = [name for name in top
                    if "__main__" not in (ROOT / "pact" / f"{name}.py").read_text()]
    assert not_commands == [], f"pact/ top-level modules that are not commands: {not_commands}"
    too_long = {name: n for name in top
                if (n := len((ROOT / "pact" / f"{name}.py").read_text().splitlines())) > 40}
    assert too_long == {}, f"entry points should be thin (<= 40 lines): {too_long}"


def test_sim_never_imports_pact() -> None:
    offenders = []
    for path in _python_files("sim"):
        for name in _imported_names(path, module_level=False):
            if name == "pact" or name.startswith("pact."):
                offenders.append(f"{path.relative_to(ROOT)} imports {name}")
                break
    assert offenders == []


@pytest.mark.parametrize("package", ["pact", "sim"])
def test_no_module_is_longer_than_the_limit(package: str) -> None:
    too_long = {str(p.relative_to(ROOT)): n for p in _python_files(package)
                if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert too_long == {}, f"modules over {MAX_LINES} lines: {too_long}"
