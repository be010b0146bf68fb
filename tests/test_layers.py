"""The package's imports point down its layers, at the top of each module (docs/pipeline.md#layers).

Every module of ``pipeline/`` is parsed (``ast``, nothing is imported). A module belongs to a unit:
its sub-package (``pipeline.sim.plant`` → ``sim``) or, at the top level, itself (``pipeline.arm`` →
``arm``). A module may import its own unit and any unit of a lower layer; an import between two
units of one layer must be one of ``SIDEWAYS``. Imports sit at module level, except those of the
optional heavy dependencies in ``LAZY``; and the module-level imports form no cycle.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pipeline"

#: Top to bottom; ``stages`` may import anything below it, nothing imports a stage.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("stages",),
    ("report", "study", "sweep"),
    ("evaluate",),
    ("train",),
    ("agent", "sim"),
    ("imu", "tremor"),
    ("arm", "body", "config", "errors", "io", "signal"),
)

#: The imports allowed between two units of one layer, importer → imported, and why.
SIDEWAYS: dict[tuple[str, str], str] = {
    ("report", "study"): "the project's report carries the study's section",
    ("tremor", "imu"): "the tremor identification reads the IMU side's full-rate joint angles, subject.yaml and the ingest table",
    ("config", "errors"): "configuration errors are ConfigErrors",
    ("config", "io"): "params.yaml is written atomically",
}

#: Imports that may sit inside a function (module prefix → why): optional heavy dependencies only.
LAZY: dict[str, str] = {
    "hydra": "Hydra's composition, needed by pipeline.config.compose alone, not by every stage that imports the module",
    "skdh": "scikit-digital-health (seconds to import), needed only to read an Axivity .cwa subject",
    "pipeline.sim.bullet": "pybullet's renderer, loaded only where frames are drawn (a failing renderer leaves no animation)",
}

LAYER_OF = {unit: depth for depth, units in enumerate(LAYERS) for unit in units}


@dataclass(frozen=True)
class Import:
    importer: str  # module name
    imported: str  # module name (a module of the package where the name is one, else its package)
    path: Path
    line: int
    nested: bool  # inside a function


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _targets(node: ast.Import | ast.ImportFrom, importer: str, is_package: bool) -> list[str]:
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    if node.level:
        base = base[: len(base) - node.level + 1]
        prefix = ".".join(base + ([node.module] if node.module else []))
    else:
        prefix = node.module or ""
    return [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in MODULES else prefix for a in node.names]


def _is_main_guard(node: ast.AST) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__")


def imports_of(module: str, path: Path) -> list[Import]:
    """Every import statement of ``module`` but those under ``if __name__ == "__main__"``."""
    out: list[Import] = []

    def visit(node: ast.AST, nested: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if _is_main_guard(child):
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                targets = dict.fromkeys(_targets(child, module, path.name == "__init__.py"))
                out.extend(Import(module, t, path, child.lineno, nested) for t in targets)
            visit(child, nested or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(path.read_text(), str(path)), False)
    return out


IMPORTS = [imp for module, path in MODULES.items() for imp in imports_of(module, path)]
INTERNAL = [imp for imp in IMPORTS if imp.imported == "pipeline" or imp.imported.startswith("pipeline.")]


def _where(imp: Import) -> str:
    return f"{imp.path.relative_to(PACKAGE.parent)}:{imp.line} imports {imp.imported}"


def against_layers(imports: list[Import]) -> list[str]:
    """The imports of package modules that do not point down the layers."""
    wrong = []
    for imp in imports:
        src, dst = unit(imp.importer), unit(imp.imported)
        if imp.imported == "pipeline":
            wrong.append(f"{_where(imp)}: import the module itself, not the root package")
        elif src == dst or LAYER_OF[dst] > LAYER_OF[src]:
            continue
        elif LAYER_OF[dst] < LAYER_OF[src]:
            wrong.append(f"{_where(imp)}: {src} imports {dst}, a higher layer")
        elif (src, dst) not in SIDEWAYS:
            wrong.append(f"{_where(imp)}: {src} imports {dst} of its own layer (not in SIDEWAYS)")
    return wrong


def _lazy_allowed(imp: Import) -> bool:
    return any(imp.imported == p or imp.imported.startswith(p + ".") for p in LAZY)


def inside_functions(imports: list[Import]) -> list[str]:
    """The imports inside functions that are not of an optional heavy dependency (``LAZY``)."""
    return [_where(imp) for imp in imports if imp.nested and not _lazy_allowed(imp)]


def test_every_unit_of_the_package_has_a_layer():
    units = {unit(m) for m in MODULES if m != "pipeline"}
    assert units <= set(LAYER_OF), f"units without a layer in LAYERS: {sorted(units - set(LAYER_OF))}"
    assert set(LAYER_OF) <= units, f"LAYERS names units that do not exist: {sorted(set(LAYER_OF) - units)}"


def test_imports_point_down_the_layers():
    wrong = against_layers(INTERNAL)
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_nothing_imports_a_stage():
    wrong = [_where(imp) for imp in INTERNAL
             if unit(imp.imported) == "stages" and unit(imp.importer) != "stages"]
    wrong += [_where(imp) for imp in INTERNAL if imp.importer.startswith("pipeline.stages.")
              and imp.imported.startswith("pipeline.stages.") and imp.imported != "pipeline.stages._cli"]
    assert not wrong, "stage modules imported (a stage only parses arguments and calls the library):\n" + "\n".join(wrong)


def test_imports_sit_at_module_top_but_for_the_optional_heavy_dependencies():
    wrong = inside_functions(IMPORTS)
    assert not wrong, "imports inside functions (move them to the module's top):\n" + "\n".join(wrong)
    unused = [p for p in LAZY if not any(i.nested and (i.imported == p or i.imported.startswith(p + "."))
                                         for i in IMPORTS)]
    assert not unused, f"LAZY names dependencies that no function imports any more: {unused}"


def test_the_module_level_imports_form_no_cycle():
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for imp in INTERNAL:
        if not imp.nested and imp.imported in MODULES:
            graph[imp.importer].add(imp.imported)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state and (cycle := visit(n)):
                return cycle
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


@pytest.mark.parametrize("unit_name, source, check, problem", [
    ("train", "from pipeline.evaluate.metrics import effort\n", against_layers, "a higher layer"),
    ("tremor", "from pipeline.sim.anatomy import JointDynamics\n", against_layers, "a higher layer"),
    ("tremor", "from pipeline.sim.wrist_rate import free_arm_sensor\n", against_layers, "a higher layer"),
    ("imu", "from pipeline.tremor.sensors import tremor_paths\n", against_layers, "of its own layer"),
    ("sim", "from pipeline.agent import TD7\n", against_layers, "of its own layer"),
    ("study", "from pipeline.stages.train import main\n", against_layers, "a higher layer"),
    ("sim", "def f():\n    from pipeline.arm import JOINTS\n", inside_functions, "_probe.py:2 imports pipeline.arm"),
    ("evaluate", "def f():\n    import torch\n", inside_functions, "_probe.py:2 imports torch"),
])
def test_the_checks_catch_what_they_guard_against(unit_name, source, check, problem, tmp_path):
    probe = PACKAGE / unit_name / "_probe.py"  # never written: the source is parsed from tmp_path
    written = tmp_path / "_probe.py"
    written.write_text(source)
    found = [Import(i.importer, i.imported, probe, i.line, i.nested)
             for i in imports_of(f"pipeline.{unit_name}._probe", written)]
    assert any(problem in line for line in check(found)), check(found)
