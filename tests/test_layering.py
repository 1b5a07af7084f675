"""Imports run one way: no cycles, the env package never imports baselines or train, baselines never imports
train, and inside ``uav_threat_env`` each module imports only modules of lower layers. Every import is read
with ``ast`` (inside functions too, and ``importlib.import_module`` of a literal name), without importing
anything."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("uav_threat_env", "baselines", "train")
#: The layers of ``uav_threat_env``, lowest first; a module may import only modules of lower layers.
LAYERS = (
    ("arrays", "progress", "geometry"),
    ("config",),
    ("route", "scenarios"),  # scenarios are plain data
    ("world", "threats"),
    ("physics", "observation", "lidar", "wind", "sensing"),  # wind, sensing: the disturbance options
    ("view",),  # the public snapshots PlannerView and EpisodeLog
    ("render",),  # draws (view, log, overlay)
    ("env",),
    ("record", "vector", "wrappers"),  # vector: the batched env, pinned to env by tests/test_vector.py
    ("functional.bank",),  # the functional core's map bank (numpy, drawn by env.reset)
    ("functional.core",),  # the JAX core, pinned to env by tests/test_functional_core.py
    ("functional.envs",),  # the core behind gymnasium's FuncEnv and functional jax envs
    ("functional",),
    ("__init__",),
)
#: Packages each package must never import.
FORBIDDEN = {"uav_threat_env": ("baselines", "train"), "baselines": ("train",)}
#: Inside ``baselines``: each role's package and the packages it must never import (bench -> agents -> planners;
#: ``train`` may import all three).
ROLES = {"baselines.planners": ("baselines.agents", "baselines.bench"), "baselines.agents": ("baselines.bench",),
         "baselines.bench": ()}
#: The modules of ``baselines`` outside the role packages: the package's face and its table of deprecated paths.
ROLE_FREE = ("baselines", "baselines._aliases")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules) -> set[str]:
    """Every module ``path`` imports, at any depth (functions, ``if TYPE_CHECKING`` blocks included);
    ``from pkg import name`` imports the module ``pkg.name`` when there is one (of ``modules``), else ``pkg``."""
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    return _imports_in(ast.parse(path.read_text(), filename=str(path)), package, modules)


def _imports_in(tree: ast.AST, package: str, modules) -> set[str]:
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            for alias in node.names:
                found.add(f"{module}.{alias.name}" if f"{module}.{alias.name}" in modules else module)
        elif (isinstance(node, ast.Call) and node.args
              and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            found.add(node.args[0].value)  # importlib.import_module("a.literal.name")
    return found


def _graph() -> dict[str, set[str]]:
    """Module -> the modules of our packages it imports."""
    files = {_module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    graph = {}
    for name, path in files.items():
        graph[name] = {m for m in _imports(path, files) if m in files and m != name}
    return graph


GRAPH = _graph()


def test_the_walk_sees_function_level_relative_and_importlib_imports():
    assert "uav_threat_env.render" in GRAPH["uav_threat_env.env"]
    code = ("import importlib\ndef f():\n    from . import render\n"
            "    importlib.import_module('baselines.bench.benchmark')\n")
    found = _imports_in(ast.parse(code), "uav_threat_env", {"uav_threat_env.render"})
    assert found == {"importlib", "uav_threat_env.render", "baselines.bench.benchmark"}
    assert "baselines.agents.sb3_policy" in GRAPH["baselines.agents.policies"]


def _cycle(package: str) -> list[str] | None:
    """An import cycle among the modules of ``package``, or None."""
    state: dict[str, int] = {}
    nodes = sorted(m for m in GRAPH if m.split(".")[0] == package)

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(GRAPH[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt, stack + [nxt])
                if found:
                    return found
        state[node] = 2
        return None

    for node in nodes:
        if node not in state:
            found = visit(node, [node])
            if found:
                return found
    return None


@pytest.mark.parametrize("package", ["uav_threat_env", "baselines", "train"])
def test_no_import_cycles(package):
    cycle = _cycle(package)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_check_finds_a_cycle(monkeypatch):
    monkeypatch.setitem(GRAPH, "uav_threat_env.config", GRAPH["uav_threat_env.config"] | {"uav_threat_env.world"})
    assert _cycle("uav_threat_env") == ["uav_threat_env.config", "uav_threat_env.world", "uav_threat_env.config"]


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_upward_imports_between_packages(package):
    bad = [f"{module} imports {target}" for module, targets in sorted(GRAPH.items())
           if module.split(".")[0] == package for target in sorted(targets)
           if target.split(".")[0] in FORBIDDEN[package]]
    assert not bad, bad


def test_env_package_modules_import_only_lower_layers():
    rank = {f"uav_threat_env.{m}" if m != "__init__" else "uav_threat_env": i
            for i, layer in enumerate(LAYERS) for m in layer}
    modules = {m for m in GRAPH if m.split(".")[0] == "uav_threat_env"}
    assert modules == set(rank), f"put every module in a layer: {sorted(modules ^ set(rank))}"
    bad = [f"{module} (layer {rank[module]}) imports {target} (layer {rank[target]})"
           for module in sorted(modules) for target in sorted(GRAPH[module]) if rank[target] >= rank[module]]
    assert not bad, bad


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_every_baselines_module_has_a_role():
    modules = {m for m in GRAPH if m.split(".")[0] == "baselines"}
    homeless = sorted(m for m in modules if m not in ROLE_FREE and not any(_inside(m, role) for role in ROLES))
    assert not homeless, f"put these in baselines.planners, .agents or .bench: {homeless}"


@pytest.mark.parametrize("role", sorted(ROLES))
def test_roles_import_one_way(role):
    bad = [f"{module} imports {target}" for module, targets in sorted(GRAPH.items()) if _inside(module, role)
           for target in sorted(targets) if any(_inside(target, banned) for banned in ROLES[role])]
    assert not bad, bad


def test_the_alias_table_imports_nothing_of_ours():
    assert GRAPH["baselines._aliases"] == set()


def test_the_role_check_finds_a_planner_importing_the_benchmark(monkeypatch):
    monkeypatch.setitem(GRAPH, "baselines.planners.dwa", GRAPH["baselines.planners.dwa"] | {"baselines.bench.suites"})
    with pytest.raises(AssertionError, match="baselines.planners.dwa imports baselines.bench.suites"):
        test_roles_import_one_way("baselines.planners")
