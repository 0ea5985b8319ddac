"""The house rules of ARCHITECTURE.md, checked: no layer imports upward, modules stay short."""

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
#: Longest module (lines), as ARCHITECTURE.md says.
MODULE_LINES = 500


def _layer(module: str) -> int:
    top = module.split(".")[0]
    for i, (_, members) in enumerate(LAYERS):
        if top in members:
            return i
    raise AssertionError(f"module {module!r} is in no layer of ARCHITECTURE.md")


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        yield ".".join(path.relative_to(ROOT).with_suffix("").parts), path


def _imports(module: str, path: pathlib.Path):
    """Flatarm modules imported anywhere in ``path`` (top-level or inside functions)."""
    package = module.split(".")[:-1] if not path.name == "__init__.py" else module.split(".")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            names = [target] if node.module else [".".join(base + [a.name]) for a in node.names]
            yield from (n for n in names if n)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            mod = node.module if isinstance(node, ast.ImportFrom) else None
            for name in ([mod] if mod else [a.name for a in node.names]):
                if name.startswith("flatarm."):
                    yield name[len("flatarm."):]


@pytest.mark.parametrize("module, path", list(_modules()), ids=lambda x: str(x) if isinstance(x, str) else "")
def test_no_layer_imports_upward(module, path):
    if module == "__init__":  # the package exports its public API from every layer
        return
    own = _layer(module)
    upward = sorted({t for t in _imports(module, path) if t and _layer(t) > own})
    assert not upward, f"{module} ({LAYERS[own][0]}) imports upward: {upward}"


@pytest.mark.parametrize("module, path", list(_modules()), ids=lambda x: str(x) if isinstance(x, str) else "")
def test_modules_are_short(module, path):
    lines = len(path.read_text().splitlines())
    assert lines <= MODULE_LINES, f"{module} has {lines} lines (at most {MODULE_LINES})"
