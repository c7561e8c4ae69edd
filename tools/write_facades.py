"""Write the lazy facade of each layer (``src/fttools/<layer>/__init__.py``) from its modules.

A layer's facade offers every name in its modules' ``__all__`` (and the modules
themselves), imported on first use. The table is written out, not computed at
import time, so that reading one name never imports the whole layer;
``tests/test_facades.py`` fails when a module's ``__all__`` and its facade
disagree — run ``python tools/write_facades.py`` after changing one.
"""

from __future__ import annotations

import ast
import sys
import textwrap
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "fttools"

#: Each layer and what its docstring says it holds.
LAYERS = {
    "util": "Helpers every layer uses: input checks, angle sets on the circle, keyed result "
    "files, tables, lazy facades, deprecations.",
    "engine": "Integrators and compiled kernels: DOP853 and Dormand–Prince 5(4) steps, the "
    "stiff continuation, the healthy-path and failed-motion kernels of the planar 3R arm, the "
    "healthy-path and failed-motion kernels of any planar chain.",
    "model": "The arm and the control law (§II, eqs. 1–7): kinematics, generalized inverses, "
    "the one velocity field, checked targets, the attraction certificate.",
    "theory": "The failed arm's behaviour (§III–§IV): motion, self-motion manifolds and boxes, "
    "Theorem 1 and rest configurations, stability, sinks, basins, time to converge.",
    "analysis": "The workspace analysis of §V and the task class: settings, the grid, the target "
    "analysis, point flags, the six measures, the grid driver, sweeps, truth, sequences.",
}


def public_names(path: Path) -> list[str]:
    """The literal ``__all__`` of a module (empty when it has none)."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return list(ast.literal_eval(node.value))
    return []


def table(layer: str) -> tuple[list[str], dict[str, str]]:
    """``(modules, name → module)`` of a layer."""
    modules, names = [], {}
    for path in sorted((SRC / layer).glob("*.py")):
        if path.stem == "__init__":
            continue
        modules.append(path.stem)
        for name in public_names(path):
            if name in names:
                raise SystemExit(f"{name} is public in both {names[name]} and {path.stem}")
            names[name] = f"fttools.{layer}.{path.stem}"
    return modules, names


def facade(layer: str) -> str:
    modules, names = table(layer)
    summary = textwrap.wrap(LAYERS[layer], width=88)
    lines = ['"""' + summary[0], *summary[1:], ""]
    lines += ["Every public name of the layer's modules is available here, imported on first"]
    lines += ["use (this file is written by ``tools/write_facades.py``).", '"""', ""]
    lines += ["from fttools.util.lazy import attach", "", "_NAMES = {"]
    lines += [f'    "{name}": "{module}",' for name, module in sorted(names.items())]
    lines += ["}", "_MODULES = ("]
    lines += [f'    "{m}",' for m in modules]
    lines += [")", "", "__getattr__, __dir__, __all__ = attach(__name__, _MODULES, _NAMES)", ""]
    return "\n".join(lines)


def main(check: bool = False) -> int:
    stale = []
    for layer in LAYERS:
        path = SRC / layer / "__init__.py"
        text = facade(layer)
        if path.read_text() != text:
            stale.append(layer)
            if not check:
                path.write_text(text)
    if check and stale:
        print(f"stale facades: {', '.join(stale)} (run python tools/write_facades.py)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(check="--check" in sys.argv))
