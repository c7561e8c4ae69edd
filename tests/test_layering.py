"""The house rules of ``src/fttools``, read from the source (``shared/DESIGN.md``).

* The layers are subpackages, ranked by package prefix (:data:`LAYERS`): no
  import runs upward, and a module inside a layer never goes through the
  package's public facade (``from fttools import PlanarArm``) to reach a lower one.
  One exception: a result's ``plot`` method imports :mod:`fttools.plotting` in its
  body, to delegate its figure there (as python-control's ``.plot()`` does).
* No module imports or accesses another module's ``_private`` names (nor a
  private module): every name used across modules is public and documented.
* The independent reference (``fttools.reference``) reaches none of the code it
  checks, by any route: it imports only the modules of :data:`REFERENCE_MAY_IMPORT`
  (statically, including ``import fttools`` + attribute access and ``importlib``),
  and importing and running it loads no other fttools module (at run time).
* No module is longer than :data:`MAX_LINES` (the reference excepted).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "fttools"


def _module_name(path: Path) -> str:
    parts = ["fttools", *path.relative_to(SRC).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


FILES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}
MODULES = sorted(FILES)

#: The layers, lowest first: a module may import its own layer and those below.
#: A layer is a list of package prefixes (a module belongs to the longest match).
LAYERS = {
    "base": ["fttools.errors", "fttools.paper"],
    "util": ["fttools.util"],
    "engine": ["fttools.engine"],
    "model": ["fttools.model"],
    "theory": ["fttools.theory"],
    "analysis": ["fttools.analysis"],
    "reference": ["fttools.reference"],
    "top": ["fttools", "fttools.plotting", "fttools.cli", "fttools.__main__", "fttools.compat"],
}
_PREFIXES = sorted(
    ((prefix, rank) for rank, layer in enumerate(LAYERS.values()) for prefix in layer),
    key=lambda item: -len(item[0]),
)

#: All the independent reference may import from fttools: the exceptions, the
#: paper's facts, angle sets (to *return* ranges in the engine's type), input
#: checks, and the control law as a container of parameters (with the weight
#: check it runs on construction). Nothing that computes what the reference checks.
REFERENCE_MAY_IMPORT = frozenset(
    {
        "fttools",
        "fttools.compat",
        "fttools.errors",
        "fttools.paper",
        "fttools.util",
        "fttools.util.circle",
        "fttools.util.validation",
        "fttools.util.lazy",
        "fttools.model",
        "fttools.model.law",
        "fttools.reference",
    }
)

#: The longest module (lines); the reference, written plainly on purpose, is excepted.
MAX_LINES = 700
LONG_MODULES_ALLOWED = {"fttools.reference"}


def rank(module: str) -> int:
    for prefix, r in _PREFIXES:
        if module == prefix or module.startswith(prefix + "."):
            return r
    raise KeyError(module)


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    package = module.split(".") if FILES[module].name == "__init__.py" else module.split(".")[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _imports(module: str, tree: ast.Module):
    """``(line, imported module, names)`` of every import of an fttools module, at any depth.

    ``from fttools.engine import ode`` imports the module ``fttools.engine.ode`` (a
    name that is a module of ours is read as that module); other names are
    attributes of the module they come from.
    """
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source = _resolve(module, node)
            if source.split(".")[0] != "fttools":
                continue
            plain = []
            for a in node.names:
                if f"{source}.{a.name}" in FILES:
                    yield node.lineno, f"{source}.{a.name}", []
                else:
                    plain.append(a.name)
            if plain:
                yield node.lineno, source, plain
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "fttools":
                    yield node.lineno, a.name, []


def _is_plotting(target: str) -> bool:
    return target == "fttools.plotting" or target.startswith("fttools.plotting.")


def _plot_delegations(module: str, tree: ast.Module) -> set[int]:
    """Lines of the imports of :mod:`fttools.plotting` in the body of a function named ``plot``.

    The one import that may run upward: a result drawing itself by delegating to
    its plotting function, imported when called, so that no lower layer loads the
    top when it is imported. An import of anything else there counts as usual.
    """
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name == "plot":
            body = ast.Module(body=node.body, type_ignores=[])
            by_line = {}
            for line, target, _ in _imports(module, body):
                by_line.setdefault(line, []).append(target)
            lines |= {line for line, targets in by_line.items() if all(map(_is_plotting, targets))}
    return lines


def _upward_imports(module: str, tree: ast.Module) -> list[str]:
    """The imports of ``module`` from a higher layer (but a ``plot`` method's of plotting)."""
    delegations = _plot_delegations(module, tree)
    upward = []
    for line, target, names in _imports(module, tree):
        if names == ["__version__"]:
            continue  # the package's version, read where a result records it
        if rank(target) > rank(module) and not (_is_plotting(target) and line in delegations):
            upward.append(f"line {line}: {target}")
    return upward


def _bound_names(tree: ast.Module) -> set[str]:
    """Local names bound to fttools modules or to names imported from them."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (
            node.level > 0 or (node.module or "").startswith("fttools")
        ):
            names.update(a.asname or a.name for a in node.names)
        elif isinstance(node, ast.Import):
            ours = [a for a in node.names if a.name.split(".")[0] == "fttools"]
            names.update(a.asname or a.name.split(".")[0] for a in ours)
    return names


def _tree(module: str) -> ast.Module:
    return ast.parse(FILES[module].read_text())


@pytest.mark.parametrize("module", MODULES)
def test_no_private_names_of_other_modules(module):
    tree = _tree(module)
    found = []
    for line, target, names in _imports(module, tree):
        if any(_private(part) for part in target.split(".")):
            found.append(f"line {line}: imports the private module {target}")
        found += [f"line {line}: imports {target}.{n}" for n in names if _private(n)]
    bound = _bound_names(tree)
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and _private(node.attr)
            and isinstance(node.value, ast.Name)
            and node.value.id in bound
        ):
            found.append(f"line {node.lineno}: accesses {node.value.id}.{node.attr}")
    assert not found, f"{module}: " + "; ".join(found)


def test_every_module_has_a_layer():
    for module in MODULES:
        rank(module)


@pytest.mark.parametrize("module", MODULES)
def test_no_import_runs_upward(module):
    upward = _upward_imports(module, _tree(module))
    assert not upward, f"{module} imports from a higher layer: " + "; ".join(upward)


@pytest.mark.parametrize("module", [m for m in MODULES if m not in LONG_MODULES_ALLOWED])
def test_modules_are_short(module):
    lines = len(FILES[module].read_text().splitlines())
    assert lines <= MAX_LINES, f"{module}: {lines} lines (at most {MAX_LINES}: one idea per module)"


def _reference_violations(tree: ast.Module, module: str) -> list[str]:
    """Every route by which reference code could reach a module it may not import."""
    found = []
    for line, target, names in _imports(module, tree):
        if target not in REFERENCE_MAY_IMPORT:
            found.append(f"line {line}: imports {target}")
        elif target == "fttools" and set(names) - {"errors", "paper", "__version__"}:
            found.append(f"line {line}: imports {names} from the package's facade")
    package_names = {
        a.asname or a.name.split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for a in node.names
        if a.name.split(".")[0] == "fttools"
    }
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in package_names
        ):
            found.append(
                f"line {node.lineno}: reaches {node.value.id}.{node.attr} through the package"
            )
        if isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in {"import_module", "__import__", "getattr"}:
                for arg in node.args:
                    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                        if (
                            arg.value.startswith("fttools")
                            and arg.value not in REFERENCE_MAY_IMPORT
                        ):
                            found.append(f"line {node.lineno}: {name}({arg.value!r})")
                    if isinstance(arg, ast.Name) and arg.id in package_names:
                        found.append(f"line {node.lineno}: {name} on the package")
    return found


@pytest.mark.parametrize("module", [m for m in MODULES if rank(m) == rank("fttools.reference")])
def test_the_reference_imports_no_engine_code(module):
    found = _reference_violations(_tree(module), module)
    assert not found, f"{module}: " + "; ".join(found)


def test_the_reference_loads_no_engine_code_when_it_runs():
    """Importing the reference and running it end to end loads only what it may import."""
    script = """
import json, sys
import numpy as np
import fttools.reference as ref
from fttools.model.law import ControlLaw
target = ref.reference_target([1.0, 1.0, 1.0], [1.5, 1.5])
q = ref.reference_samples([1.0, 1.0, 1.0], np.array([1.2, 1.0]), 4)
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] == "fttools")))
"""
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=600
    )
    loaded = set(json.loads(done.stdout.splitlines()[-1]))
    assert "fttools.reference" in loaded
    assert loaded <= REFERENCE_MAY_IMPORT, sorted(loaded - REFERENCE_MAY_IMPORT)


def test_the_checks_see_a_violation():
    """The rules above flag what they should (so a passing run means something)."""
    module = "fttools.theory.motion"
    tree = ast.parse(
        "from fttools.model._hidden import x\nfrom fttools.model.field import _law\n"
        "from fttools.engine import ode\node._secret\nfrom fttools.cli import main\n"
        "from fttools import PlanarArm\n"
    )
    targets = [(t, n) for _, t, n in _imports(module, tree)]
    assert ("fttools.model._hidden", ["x"]) in targets
    assert ("fttools.model.field", ["_law"]) in targets
    assert ("fttools.engine.ode", []) in targets
    assert "ode" in _bound_names(tree)
    assert rank("fttools.cli") > rank(module) and rank("fttools") > rank(module)
    assert rank("fttools.model.field") < rank(module) < rank("fttools.analysis.sweep")
    sneaky = ast.parse(
        "import fttools\nimport importlib\nfrom fttools.theory import motion\n"
        "fttools.theory.motion\nimportlib.import_module('fttools.engine.ode')\n"
        "getattr(fttools, 'theory')\nfrom fttools import PlanarArm\n"
    )
    found = _reference_violations(sneaky, "fttools.reference")
    assert len(found) == 5, found
    # A result may draw itself: plotting imported in the body of its plot method, and only there.
    drawing = ast.parse(
        "from fttools.plotting import plot_sequence\n"  # line 1: at module level
        "class Result:\n"
        "    def plot(self, ax=None):\n"
        "        from fttools.plotting import plot_joint_path\n"  # line 4: accepted
        "        import fttools.plotting.arm\n"  # line 5: accepted
        "        from fttools.cli import main\n"  # line 6: not plotting
        "        from fttools.plotting import arm; from fttools.cli import options\n"  # line 7
        "    def draw(self):\n"
        "        from fttools.plotting import plot_arm\n"  # line 9: not a plot method
        "def plot():\n"
        "    def inner():\n"
        "        from fttools import plotting\n"  # line 12: accepted, within plot's body
    )
    assert _upward_imports(module, drawing) == [
        "line 1: fttools.plotting",
        "line 6: fttools.cli",
        "line 7: fttools.plotting.arm",
        "line 7: fttools.cli.options",
        "line 9: fttools.plotting",
    ]
