"""The one-way layout: definitions -> engines -> evaluation -> drivers -> faces, read from the code.

Every import of every module of ``workbench/`` and ``surrogates/`` is collected from its syntax
tree, at module level and inside functions alike, and checked against the layer of each module.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Each module's layer. A module imports only from its own layer or below, and never from a
# module that imports it back (no cycle, not even through a function-level import).
LAYERS = {
    "definitions": ["errors", "defaults", "settings", "blas", "_numba", "realizations", "elements", "statics", "vehicle", "model", "newmark", "conditions", "space", "road", "profiles", "_synthesis", "iri", "ride", "comfort",
                    "objectives", "results", "paper", "constraints", "schema", "curves", "vehiclefile", "study", "indicators", "control", "lqr"],
    "engines": ["timedomain", "transfer", "periodic", "kernels", "compiled", "controlled", "nonlinear", "equivalent", "frequency", "nlp", "modal"],
    "evaluation": ["evaluation", "parallel", "ridesummary", "roadsummary"],
    "surrogates": ["surrogates.gp", "surrogates.screening"],
    "drivers": ["archive", "nsga", "switch", "studyeval", "screened", "interest", "optimize", "problem", "refine", "compare", "whatif", "reproduce", "sobol", "bound"],
    "faces": ["report", "plotting", "interactive", "htmlreport", "output", "lab", "cli", "__main__"],
}
ORDER = list(LAYERS)
ENGINES = {"workbench." + m for m in LAYERS["engines"] + LAYERS["evaluation"]}
DRIVERS = ["optimize", "refine", "compare", "whatif", "reproduce"]


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    return ".".join(rel.parts).removesuffix(".__init__")


def sources() -> dict[str, ast.Module]:
    files = sorted((ROOT / "workbench").rglob("*.py")) + sorted((ROOT / "surrogates").glob("*.py"))
    return {module_name(p): ast.parse(p.read_text()) for p in files}


def _plot_methods(tree: ast.Module) -> set[ast.AST]:
    """The import nodes inside a result's ``plot`` method that import ``workbench.plotting``: the one
    import allowed upwards (python-control's pattern: a result hands itself to the face that draws it,
    and the face computes nothing)."""
    allowed = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == "plot":
            for inner in ast.walk(node):
                if isinstance(inner, ast.ImportFrom) and (inner.module == "workbench.plotting" or (
                        inner.module == "workbench" and [a.name for a in inner.names] == ["plotting"])):
                    allowed.add(inner)
    return allowed


def imports(tree: ast.Module) -> set[str]:
    """The project modules a module imports, anywhere in it (but a result's plot method's plotting)."""
    found = set()
    skip = _plot_methods(tree)
    for node in ast.walk(tree):
        if node in skip:
            continue
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}  # from workbench import plotting
    return {m for m in found if m.split(".")[0] in ("workbench", "surrogates")}


SOURCES = sources()
MODULES = set(SOURCES)
GRAPH = {m: {i for i in imports(t) if i in MODULES and i != m} for m, t in SOURCES.items()}


def layer(module: str) -> int:
    short = module.removeprefix("workbench.")
    for i, name in enumerate(ORDER):
        if short in LAYERS[name] or module in LAYERS[name] or short.split(".")[0] in LAYERS[name]:
            return i  # a package's modules (workbench.cli.*) are in the package's layer
    raise AssertionError(f"{module} has no layer in tests/test_layout.py")


def test_every_module_has_a_layer():
    for module in MODULES - {"workbench", "surrogates"}:
        layer(module)


def test_no_import_points_up():
    for module, targets in GRAPH.items():
        if module in ("workbench", "surrogates"):
            continue  # the package front doors re-export definitions
        for target in targets - {"workbench", "surrogates"}:
            assert layer(target) <= layer(module), f"{module} ({ORDER[layer(module)]}) imports {target} " \
                                                   f"({ORDER[layer(target)]})"


def test_no_import_cycle():
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for t in GRAPH.get(m, ()):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t, stack + [t])
        state[m] = 2
    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])


@pytest.mark.parametrize("face", ["workbench.plotting", "workbench.plotting.common", "workbench.plotting.fronts",
                                  "workbench.plotting.responses", "workbench.plotting.sweeps", "workbench.report"])
def test_faces_import_no_engine(face):
    assert not GRAPH[face] & ENGINES, GRAPH[face] & ENGINES


def test_no_command_imports_an_engine():
    # The commands reach the engines through the evaluation and driver layers only.
    commands = [m for m in MODULES if m == "workbench.cli" or m.startswith("workbench.cli.")]
    assert len(commands) >= 6
    engines = {"workbench." + m for m in LAYERS["engines"]}
    for module in commands:
        assert not GRAPH[module] & engines, f"{module} imports {GRAPH[module] & engines}"


def test_surrogates_import_only_definitions():
    allowed = {"workbench." + m for m in LAYERS["definitions"]} | {"surrogates.gp", "surrogates.screening"}
    for module in ("surrogates.gp", "surrogates.screening"):
        assert GRAPH[module] <= allowed, GRAPH[module] - allowed


@pytest.mark.parametrize("driver", DRIVERS)
def test_drivers_write_no_files(driver):
    # Drivers return results; workbench.output writes them (the archive of optimize is its store,
    # written through workbench.archive).
    writers = {"write_text", "write_bytes", "savefig", "atomic_write", "mkdtemp"}
    for node in ast.walk(SOURCES[f"workbench.{driver}"]):
        if isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            assert name not in writers | {"open"}, f"workbench.{driver} calls {name}"


def test_plotting_alone_imports_matplotlib():
    for module, tree in SOURCES.items():
        uses = any(isinstance(n, (ast.Import, ast.ImportFrom)) and "matplotlib" in ast.unparse(n) for n in ast.walk(tree))
        assert uses == module.startswith("workbench.plotting."), module  # the package's modules


def test_numba_is_imported_only_through_its_guard():
    # workbench._numba imports numba with Ctrl-C deferred (numba turns an interrupt during its
    # import into an ImportError); a direct import elsewhere would reopen that window.
    for module, tree in SOURCES.items():
        direct = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names} | \
                 {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        if module != "workbench._numba":
            assert not {m for m in direct if m.split(".")[0] == "numba"}, f"{module} imports numba directly"


def test_the_layers_table_in_the_docs_is_this_files():
    # docs/method.md's table of layers names each module of LAYERS in its layer's row, and nothing else
    # (a package's own modules may be listed beside it): the two cannot drift apart.
    import re
    text = (ROOT / "docs" / "method.md").read_text()
    rows = {}
    for line in text[text.index("| layer | modules |"):].splitlines()[2:]:
        if not line.startswith("| "):
            break
        layer, modules = [cell.strip() for cell in line.strip("|").split("|")[:2]]
        rows[layer] = set(re.findall(r"`([\w.]+)`", modules))
    assert list(rows) == ORDER
    for layer, names in LAYERS.items():
        packages = [n for n in names if (ROOT / "workbench" / n).is_dir()]
        inner = {p.stem for pkg in packages for p in (ROOT / "workbench" / pkg).glob("*.py")} - {"__init__"}
        assert set(names) <= rows[layer], (layer, set(names) - rows[layer])
        assert rows[layer] <= set(names) | inner, (layer, rows[layer] - set(names) - inner)


def test_no_assertion_call_is_hidden_in_a_boolean_expression():
    # assert_allclose(...) returns None: in "assert_allclose(a) and assert_allclose(b)" the second call never
    # runs, and "assert_allclose(a) and x == y" never checks x == y. Each such call is its own statement.
    def is_assertion(node) -> bool:
        func = node.func if isinstance(node, ast.Call) else None
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        return name.startswith("assert_")
    hidden = []
    for path in sorted((ROOT / "tests").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.BoolOp) and any(is_assertion(v) for v in node.values):
                hidden.append(f"{path.name}:{node.lineno}")
    assert not hidden, hidden


def test_no_test_is_shadowed_by_another_of_its_name():
    # A second def of the same name in a module replaces the first, which pytest then never runs.
    shadowed = []
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        seen = set()
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                if node.name in seen:
                    shadowed.append(f"{path.name}:{node.lineno} {node.name}")
                seen.add(node.name)
    assert not shadowed, shadowed
