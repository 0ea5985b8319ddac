"""The house rules of ARCHITECTURE.md, checked: the packages are the layers, no layer imports upward, no import
cycle, and a function imports only optional heavy dependencies (the complexity gate is ruff's, tests/test_style.py)."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "src" / "flatarm"

#: The layers of ARCHITECTURE.md, lowest first; a module may import only from its own layer or below.
LAYERS = [
    ("base", {"base"}),
    ("model", {"model"}),
    ("planning", {"planning"}),
    ("dynamics", {"dynamics"}),
    ("control", {"control"}),
    ("geometry", {"geometry"}),
    ("files", {"files"}),
    ("analysis", {"analysis"}),
    ("bench", {"bench"}),
    ("drawing", {"drawing"}),
    ("paper", {"paper"}),
    ("edge", {"cli", "explorer", "__init__"}),
]


def _layer(module: str) -> int:
    top = module.split(".")[0]
    for i, (_, members) in enumerate(LAYERS):
        if top in members:
            return i
    raise AssertionError(f"module {module!r} is in no layer of ARCHITECTURE.md")


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        yield ".".join(parts[:-1] if parts[-1] == "__init__" and len(parts) > 1 else parts), path


def _module_names() -> set[str]:
    return {module for module, _ in _modules()}


def _resolve(name: str, known: set[str]) -> str | None:
    """The flatarm module that ``name`` (a module, or a name inside one) is, or None."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def _import_nodes(module: str, path: pathlib.Path):
    """``(node, inside_function, targets)`` for each import of ``path``; targets are flatarm modules (dotted, under
    flatarm) or, for other packages, ``"!" + top-level package``."""
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    package = module.split(".") if is_package and module != "__init__" else module.split(".")[:-1]
    if module == "__init__":
        package = []
    local = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
             for n in ast.walk(f) if n is not f}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            names = [target] if node.module else [".".join(base + [a.name]) for a in node.names]
            yield node, id(node) in local, [n for n in names if n]
        elif isinstance(node, ast.ImportFrom):
            name = node.module
            yield node, id(node) in local, [name[len("flatarm."):] if name.startswith("flatarm.") else "!" + name]
        elif isinstance(node, ast.Import):
            yield node, id(node) in local, [a.name[len("flatarm."):] if a.name.startswith("flatarm.")
                                            else "!" + a.name for a in node.names]


def _imports(module: str, path: pathlib.Path):
    """Flatarm modules imported anywhere in ``path`` (top-level or inside functions)."""
    for _, _, targets in _import_nodes(module, path):
        yield from (t for t in targets if not t.startswith("!"))


@pytest.mark.parametrize("module, path", list(_modules()), ids=lambda x: str(x) if isinstance(x, str) else "")
def test_no_layer_imports_upward(module, path):
    if module == "__init__":  # the package exports its public API from every layer
        return
    own = _layer(module)
    known = _module_names()
    targets = {_resolve(t, known) or "__init__" for t in _imports(module, path)}  # a name of the package: its root
    upward = sorted(t for t in targets if _layer(t) > own)
    assert not upward, f"{module} ({LAYERS[own][0]}) imports upward: {upward}"


def _graph() -> dict[str, set[str]]:
    known = _module_names()
    graph = {}
    for module, path in _modules():
        graph[module] = {m for t in _imports(module, path) if (m := _resolve(t, known)) and m != module}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], [0]

    def enter(node: str) -> None:  # number a module as first seen and put it on the stack
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)

    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        enter(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    enter(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle():
    """No circle of imports, function-local ones included (they only hide a circle from the interpreter)."""
    cycles = _cycles({m: {t for t in targets if not t.endswith("__init__")} for m, targets in _graph().items()})
    assert not cycles, f"import cycles: {cycles}"


#: The only imports a function may make: optional or heavy dependencies that most uses of flatarm never load,
#: each with the reason.  Everything else is imported at the top of its module, where the graph can be read.
LOCAL_IMPORTS_ALLOWED = {
    "!matplotlib": "figures: only drawing and paper need it, and it takes a second to import",
    "!mujoco": "the optional [mujoco] extra",
    "!yourdfpy": "the optional [models] extra (URDF)", "!trimesh": "the optional [models] extra (URDF meshes)",
    "!rosbags": "the optional [ros] extra", "!mcap": "the optional [ros] extra",
    "!mcap_ros2": "the optional [ros] extra",
    "!panel": "the explorer only", "!bokeh": "the explorer only", "!playwright": "the explorer's screenshot only",
    "!selenium": "the explorer's screenshot only",
    "!dask": "Dask executors only", "!distributed": "Dask executors only",
    "!ezdxf": "DXF files only",
    "!xarray": "gridded results only (NetCDF); about 0.5 s of import that `import flatarm` does not pay",
    "!pandas": "the paper's tables only; about 0.4 s of import", "!h5netcdf": "NetCDF files only",
    "!PIL": "images (the explorer's screenshot, the docs' frames) only",
    "!fcntl": "POSIX only (the study lock falls back where it is missing)",
    "explorer": "the explorer loads Panel and Bokeh",
    "drawing": "figures load matplotlib", "paper": "the paper's report loads matplotlib and Jinja2",
    "analysis.mujoco_replay": "loads mujoco",
}


def _allowed(target: str) -> bool:
    return any(target == key or target.startswith(key + ".") for key in LOCAL_IMPORTS_ALLOWED)


@pytest.mark.parametrize("module, path", list(_modules()), ids=lambda x: str(x) if isinstance(x, str) else "")
def test_function_local_imports_only_for_optional_heavy_dependencies(module, path):
    local = sorted({f"{t} (line {node.lineno})" for node, inside, targets in _import_nodes(module, path) if inside
                    for t in targets if not _allowed(t)})
    assert not local, f"{module} imports inside functions: {local}; import at the top, or name the dependency in " \
                      "LOCAL_IMPORTS_ALLOWED with the reason"
