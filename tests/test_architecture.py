"""The architecture's rules, read from the code's own imports (issue 19):

* no import circle between modules of master/, vehicle_fmu/, bridge_fmu/;
* no project import inside a function (lazy imports only of heavy third-party libraries);
* no private (underscore) name imported from another module;
* the master's levels: a module imports only from its own subpackage or a lower level.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("master", "vehicle_fmu", "bridge_fmu")
# the master's levels, top to bottom (DESIGN.md §1); the model packages are below them all
LEVELS = [("cli",), ("studies",), ("uq",), ("crossing", "reference"), ("results",), ("cosim", "fmi"),
          ("excitation",), ("scenario",), ("errors", "paths")]


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            mods[name] = p
    return mods


MODULES = _modules()


def _target(name: str) -> str | None:
    """The project module an import names (a module, or a package's __init__)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(path: Path):
    """(line, target module, imported names, inside a function) of every project import."""
    tree = ast.parse(path.read_text())
    func_lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            func_lines.update(range(node.lineno, node.end_lineno + 1))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [a.name for a in node.names]
            full = [f"{node.module}.{n}" for n in names]
            targets = {_target(f) for f in full} | {_target(node.module)}
            for t in targets - {None}:
                out.append((node.lineno, t, names, node.lineno in func_lines))
        elif isinstance(node, ast.Import):
            for a in node.names:
                t = _target(a.name)
                if t:
                    out.append((node.lineno, t, [], node.lineno in func_lines))
    return out


GRAPH = {m: _imports(p) for m, p in MODULES.items()}


def _level(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "master" or len(parts) < 2:
        return None
    for i, names in enumerate(LEVELS):
        if parts[1] in names:
            return len(LEVELS) - i
    return -1


def test_every_master_module_has_a_level():
    assert [m for m in MODULES if m.startswith("master.") and _level(m) == -1] == []


def test_no_import_circle():
    edges = {m: {t for _, t, _, _ in GRAPH[m] if t != m} for m in MODULES}
    # a package's __init__ importing its own submodules is not a circle of the architecture
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 1
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack + [t])
        state[m] = 2

    for m in sorted(MODULES):
        if m not in state:
            visit(m, [m])
    assert cycles == [], "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_project_import_inside_a_function():
    bad = [f"{MODULES[m].relative_to(ROOT)}:{line} imports {t}" for m in MODULES
           for line, t, _, inner in GRAPH[m] if inner]
    assert bad == [], "\n".join(bad)


def test_no_private_name_imported_from_another_module():
    bad = [f"{MODULES[m].relative_to(ROOT)}:{line} imports {t}.{n}" for m in MODULES
           for line, t, names, _ in GRAPH[m] for n in names
           if n.startswith("_") and not n.startswith("__") and t != m]
    assert bad == [], "\n".join(bad)


def test_master_imports_only_below_itself():
    bad = []
    for m in MODULES:
        lm = _level(m)
        if lm is None:
            continue
        for line, t, _, _ in GRAPH[m]:
            lt = _level(t)
            same_room = t.split(".")[:2] == m.split(".")[:2]
            if lt is not None and not same_room and lt >= lm:
                bad.append(f"{MODULES[m].relative_to(ROOT)}:{line} ({m}) imports {t} at the same or a higher level")
    assert bad == [], "\n".join(bad)


def test_model_packages_do_not_import_the_master():
    bad = [f"{MODULES[m].relative_to(ROOT)}:{line} imports {t}" for m in MODULES
           if not m.startswith("master") for line, t, _, _ in GRAPH[m] if t.startswith("master")]
    assert bad == [], "\n".join(bad)


@pytest.mark.parametrize("rule", ["circle", "inner", "private", "level"])
def test_the_checks_can_fail(rule, monkeypatch):
    """Each rule, fed a made-up violation, reports it (a check that cannot fail is no check)."""
    fake = {"circle": ("master.cosim.loop", (1, "master.cosim.loop", [], False)),
            "inner": ("master.cosim.loop", (1, "master.errors", [], True)),
            "private": ("master.cosim.loop", (1, "master.errors", ["_x"], False)),
            "level": ("master.errors", (1, "master.cli", [], False))}[rule]
    graph = {m: list(v) for m, v in GRAPH.items()}
    if rule == "circle":
        graph["master.errors"] = graph["master.errors"] + [(1, "master.cosim.loop", [], False)]
        graph["master.cosim.loop"] = graph["master.cosim.loop"] + [(1, "master.errors", [], False)]
    else:
        graph[fake[0]] = graph[fake[0]] + [fake[1]]
    monkeypatch.setattr(sys.modules[__name__], "GRAPH", graph)
    check = {"circle": test_no_import_circle, "inner": test_no_project_import_inside_a_function,
             "private": test_no_private_name_imported_from_another_module,
             "level": test_master_imports_only_below_itself}[rule]
    with pytest.raises(AssertionError):
        check()


def test_no_function_over_80_lines_outside_tests():
    """Long functions hide pipelines (issue 19): name their steps instead."""
    bad = []
    for m, p in MODULES.items():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 80:
                    bad.append(f"{p.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert bad == [], "\n".join(bad)


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").rglob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path):
    """Every scenario file we ship reads and checks without a problem; the model config files
    beside them (a scenario's [vehicle] or [bridge] config) are read by their model."""
    from bridge_fmu.slab import SlabParams
    from master.scenario.load import load_scenario
    from master.scenario.resolve import read_config
    from vehicle_fmu.factory import build_vehicle
    from vehicle_fmu.ice3 import resolve_profile_paths
    cfg = read_config(str(path))
    if {"run", "vehicle", "bridge"} & set(cfg):
        assert load_scenario(path).path == str(path)
    elif {"ice3_3d", "sprung_mass"} & set(cfg):
        cfg = resolve_profile_paths(cfg, path.parent)
        kind = "ice3_3d" if "ice3_3d" in cfg else "sprung_mass"
        assert build_vehicle(kind, 1, 50.0, 0.0, cfg).n_wheels > 0
    else:
        assert SlabParams.resolve({}, cfg, source=str(path)).problems() == []
