"""The layers of the package, read from the source: every import of every module (those inside
functions too) is resolved and checked against the layer rules of ``wavecosim/__init__.py``, the
import graph must have no cycle, and what an FMU carries must import only what it carries.

A failure names the importing module, the line and the module imported.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import wavecosim
from wavecosim.fmus import build

ROOT = Path(wavecosim.__file__).resolve().parent
SUBPACKAGES = ("plant", "controllers", "fmus", "cosim")
#: The old top-level names: importing one would pick up whatever the host has under that name.
OLD_NAMES = ("plant", "controllers", "fmus", "cosim", "parameters")

#: Layer of a module, and the layers it may import.
ALLOWED = {
    "foundation": {"foundation"},
    "plant": {"foundation", "plant"},
    "controllers": {"foundation", "plant", "controllers"},
    "fmu": {"foundation", "plant", "controllers", "fmu"},
    "fmu-build": {"foundation", "plant", "controllers", "fmu", "fmu-build", "engine"},
    "engine": {"foundation", "engine"},
    "app": {"foundation", "plant", "controllers", "fmu", "fmu-build", "engine", "app"},
    "main": {"app"},
}


#: The application's folders, by job (cosim/app/<group>/): the command line, the systems it
#: runs (scenarios, contact, networks, SSP export), the studies over many runs, the report and
#: its figures, the benchmark.
APP_GROUPS = ("cli", "system", "studies", "report", "bench")
#: The folders of C sources (no Python module in them): the one FMI shell and the embedding of
#: Python, and the compiled flavour's model (the C ports of plant/ and controllers/).
C_FOLDERS = ("fmus/shell", "fmus/compiled")


def layer(module: str) -> str:
    parts = module.split(".")[1:]
    if parts in ([], ["parameters"], ["ccompile"]):
        return "foundation"
    if parts == ["__main__"]:
        return "main"
    if parts[0] in ("plant", "controllers"):
        return parts[0]
    if parts[0] == "fmus":
        # build and cbuild (the one compiler of every C part) run at build time, never in an FMU
        return "fmu-build" if parts[1:2] in (["build"], ["cbuild"]) else "fmu"
    if parts[0] == "cosim":
        if parts[1:2] != ["app"]:
            return "engine"
        if parts[2:] and parts[2] not in APP_GROUPS:
            raise AssertionError(f"module {module} is in no group of the application "
                                 f"({', '.join(APP_GROUPS)}): move it into one, or add a "
                                 "group to the rules of this test")
        return "app"
    raise AssertionError(f"module {module} is in no layer: add it to the rules of this test")


def package_modules() -> dict[str, Path]:
    """Every module the wheel installs, by dotted name."""
    files = [ROOT / "__init__.py", ROOT / "__main__.py", ROOT / "parameters.py", ROOT / "ccompile.py"]
    for sub in SUBPACKAGES:
        files += sorted((ROOT / sub).rglob("*.py"))
    out = {}
    for f in files:
        parts = ["wavecosim", *f.relative_to(ROOT).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


MODULES = package_modules()


def imports(module: str, path: Path) -> list[tuple[int, str, bool]]:
    """``(line, imported module, absolute?)`` for every import statement of a module.

    ``from X import name`` counts as an import of ``X.name`` when that is a module, else of
    ``X``.
    """
    is_package = path.name == "__init__.py"
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, True) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((node.lineno, sub if sub in MODULES else target, node.level == 0))
    return found


GRAPH = {m: [(line, t, absolute) for line, t, absolute in imports(m, p)]
         for m, p in MODULES.items()}


def test_every_module_is_in_a_layer_and_the_layers_hold():
    """Each import inside the package goes to an allowed layer (the engine never imports the
    robot, the controllers, the FMUs or the application)."""
    assert len(MODULES) > 40 and "wavecosim.cosim.app.cli.cli" in MODULES
    wrong = []
    for module, edges in GRAPH.items():
        for line, target, _ in edges:
            if target in MODULES and layer(target) not in ALLOWED[layer(module)]:
                wrong.append(f"{MODULES[module].relative_to(ROOT)}:{line}: {module} "
                             f"({layer(module)}) imports {target} ({layer(target)})")
    assert wrong == []


def test_no_module_imports_the_package_by_an_absolute_or_old_name():
    """Inside the package every import of its own modules is relative: the FMUs carry the core
    under a private name, so ``import wavecosim...`` or an old top-level name (``plant``...)
    would reach whatever the host process has under that name."""
    wrong = [f"{MODULES[m].relative_to(ROOT)}:{line}: import {t}"
             for m, edges in GRAPH.items() for line, t, absolute in edges
             if absolute and t.split(".")[0] in ("wavecosim", *OLD_NAMES)]
    assert wrong == []


def test_import_graph_has_no_cycle():
    """No two modules import each other, directly or through others (imports inside functions
    included): each layer can be read, and loaded, on its own."""
    edges = {m: sorted({t for _, t, _ in e if t in MODULES and t != m}) for m, e in GRAPH.items()}
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):       # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                cycles.append(sorted(scc))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(edges)))
    for v in edges:
        if v not in index:
            visit(v)
    assert cycles == []


def test_what_an_fmu_carries_imports_only_what_it_carries():
    """Everything the FMU shell reaches is among the files the build puts in the FMU, and
    outside the package it imports only the standard library and pythonfmu (numpy is not
    needed inside an FMU), but for a spatial robot's model (`plant.spatial`, imported only when
    one is built), which needs MuJoCo and numpy."""
    carried = {".".join(["wavecosim", *f.relative_to(ROOT).with_suffix("").parts])
               .removesuffix(".__init__") for f in build._source_files()}
    assert {"wavecosim.fmus.python_fmu", "wavecosim.fmus.blocks", "wavecosim.parameters",
            "wavecosim.plant.arm", "wavecosim.controllers.qbar"} <= carried
    reached, todo, outside, spatial = set(), ["wavecosim.fmus.python_fmu"], set(), set()
    while todo:
        m = todo.pop()
        if m in reached:
            continue
        reached.add(m)
        for _, t, _ in GRAPH[m]:
            if t in MODULES:
                todo.append(t)
            elif not t.startswith("wavecosim"):
                (spatial if m == "wavecosim.plant.spatial" else outside).add(t.split(".")[0])
    assert reached - carried == set()
    assert outside - set(sys.stdlib_module_names) - {"__future__"} == {"pythonfmu"}
    assert spatial - set(sys.stdlib_module_names) - {"__future__"} == {"mujoco", "numpy"}


@pytest.mark.parametrize("module", ["wavecosim.cosim.system", "wavecosim.cosim.fmu",
                                    "wavecosim.cosim.scenario_file", "wavecosim.cosim.ssp"])
def test_the_engine_loads_without_the_application(module):
    """Importing an engine module in a fresh interpreter loads nothing of the robot, the
    controllers, the FMUs or the application (the static rules above, seen at run time)."""
    import subprocess
    probe = (f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith("
             f"('wavecosim.plant', 'wavecosim.controllers', 'wavecosim.fmus', "
             f"'wavecosim.cosim.app'))))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=600)   # a guard against a hang only
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_c_folders_hold_c_only_and_the_app_groups_exist():
    """The C sources live in their folders by role (the FMI shell with the embedding, the
    compiled model), with no Python module among them, and no C file is left elsewhere in
    fmus/; every group of the application is a package."""
    for folder in C_FOLDERS:
        files = sorted(p.name for p in (ROOT / folder).iterdir() if p.is_file())
        assert files and all(f.endswith((".c", ".h")) for f in files), (folder, files)
    stray = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "fmus").rglob("*.[ch]")
                   if str(p.parent.relative_to(ROOT)) not in C_FOLDERS)
    assert stray == []
    for group in APP_GROUPS:
        assert (ROOT / "cosim" / "app" / group / "__init__.py").is_file(), group
    flat = sorted(p.name for p in (ROOT / "cosim" / "app").glob("*.py") if p.name != "__init__.py")
    assert flat == []
