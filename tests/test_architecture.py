"""The import structure: no import circle, no upward import, and the lower package alone.

Imports are read from the source with ``ast`` (module level and inside functions alike; only
those under ``if TYPE_CHECKING:`` are left out, as they never run). ``from a.b import c``
counts as an import of ``a.b.c`` when that is a module, else of ``a.b``. docs/architecture.md
draws the layers checked here.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rover_terrain_env", "optim", "validation")

#: the layers of each package, lowest first: a module may import its own layer and those below
LAYERS: dict[str, list[tuple[str, ...]]] = {
    "rover_terrain_env": [
        ("_version", "validation", "fidelity"),
        ("terrain",),
        ("vehicle", "control", "metrics"),
        ("cosim",),
        ("scenarios",),
        ("inputs", "results", "progress"),
        ("episode",),
        ("env", "render", "plotting"),
        ("commands", "cli", ""),
    ],
    "optim": [
        ("runs.tables", "runs.reference", "bo"),
        ("runs",),
        ("studies", "sensitivity", "rl"),
        ("commands", ""),
    ],
    "validation": [
        ("result", "journal", "checkpoint", "deposit", "figures", "variants"),
        ("cases",),
        ("registry", "sweep", "report"),
        ("commands", ""),
    ],
}


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> source file, for every module of :data:`PACKAGES` under ``root``."""
    modules = {}
    for package in PACKAGES:
        for path in (root / package).rglob("*.py"):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _longest_module(name: str, files: dict[str, Path]) -> str | None:
    """The longest prefix of the dotted ``name`` that is a project module."""
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in files:
            return ".".join(parts[:end])
    return None


def _imports(tree: ast.AST, module: str, is_package: bool, files: dict[str, Path]) -> set[str]:
    """The project modules a module's source imports (relative imports resolved)."""
    targets: set[str] = set()

    def add(name: str) -> None:
        if (found := _longest_module(name, files)) is not None:
            targets.add(found)

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".") if is_package else module.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                add(submodule if submodule in files else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    targets.discard(module)
    return targets


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    files = module_files(root)
    return {
        module: _imports(ast.parse(path.read_text()), module, path.name == "__init__.py", files)
        for module, path in files.items()
    }


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*stack[stack.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def layer_of(module: str) -> int:
    """Index of ``module``'s layer in :data:`LAYERS` (longest matching prefix wins)."""
    package, _, rest = module.partition(".")
    best, best_len = None, -1
    for index, prefixes in enumerate(LAYERS[package]):
        for prefix in prefixes:
            matches = rest == prefix or rest.startswith(prefix + ".") or prefix == rest == ""
            if matches and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    assert best is not None, f"{module} is in no layer of LAYERS[{package!r}]"
    return best


def test_there_is_no_import_circle() -> None:
    assert find_cycle(import_graph()) is None, f"import circle: {find_cycle(import_graph())}"


def test_no_module_imports_an_upper_layer() -> None:
    upward = []
    for module, targets in import_graph().items():
        for target in targets:
            same_package = target.split(".")[0] == module.split(".")[0]
            if same_package and layer_of(target) > layer_of(module):
                upward.append(f"{module} -> {target}")
    assert upward == []


def _reaching(source: str, forbidden: tuple[str, ...]) -> list[str]:
    return [
        f"{module} -> {target}"
        for module, targets in import_graph().items()
        if module.split(".")[0] == source
        for target in targets
        if target.split(".")[0] in forbidden
    ]


def test_the_simulator_package_never_imports_optim_or_validation() -> None:
    assert _reaching("rover_terrain_env", ("optim", "validation")) == []


def test_validation_never_imports_optim() -> None:
    """The validation suite checks the simulator only; optim may change without it."""
    assert _reaching("validation", ("optim",)) == []
    assert _reaching("optim", ("validation",)) == []


def test_the_walker_sees_a_circle_and_an_upward_import() -> None:
    graph = {"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": {"p.a"}}
    assert find_cycle(graph) == ["p.a", "p.b", "p.c", "p.a"]
    assert find_cycle({"p.a": {"p.b"}, "p.b": set()}) is None
    assert layer_of("rover_terrain_env.terrain.sph.forces") < layer_of("rover_terrain_env.cosim")
    assert layer_of("rover_terrain_env.episode.rig") > layer_of("rover_terrain_env.scenarios")


BLOCK_OPTIM = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "optim" or name.startswith("optim."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, Block())
"""


@pytest.mark.parametrize(
    "code",
    [
        "import rover_terrain_env, rover_terrain_env.env, rover_terrain_env.episode",
        "from rover_terrain_env.cli import main; "
        "assert main(['simulate', '--scenario', 'nope']) == 2; "
        "p = __import__('rover_terrain_env.cli').cli.build_parser(); "
        "names = p._subparsers._group_actions[0].choices; "
        "assert {'simulate', 'wheel'} <= set(names) <= {'simulate', 'wheel', 'validate'}, names",
    ],
)
def test_the_simulator_and_its_cli_run_with_optim_absent(code: str) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", BLOCK_OPTIM + code], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0, done.stderr
