"""The package's layering, as ARCHITECTURE.md writes it down: no import cycle, no upward import,
the network layer never touches files or pandas, internal imports at module top.

Every module of ``rbfnet/`` is parsed with ``ast``: all its imports, relative and absolute, at
module top or inside functions. The layer table is read from ARCHITECTURE.md, its one home.
"""

from __future__ import annotations

import ast
import importlib
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

import rbfnet

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "ARCHITECTURE.md"


# ----------------------------------------------------------------------------------------------
# the checker
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Import:
    source: str  # the importing module, dotted
    target: str  # the imported module of the package, dotted
    where: str  # file:line
    local: bool  # inside a function or class body
    implicit: bool = False  # the package __init__ that importing one of its modules runs


@dataclass(frozen=True)
class Layer:
    name: str
    modules: tuple[str, ...]  # dotted names, "pkg.x.*" for every module under pkg.x
    may_import: tuple[str, ...]  # layer names, besides its own
    never: tuple[str, ...]  # top-level names of outside packages it must not import


def modules(pkg_dir: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package in ``pkg_dir``."""
    out = {}
    for p in sorted(pkg_dir.rglob("*.py")):
        parts = list(p.relative_to(pkg_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _top_level(body: list[ast.stmt]):
    """The statements that run when the module is imported (through if/try/with, not into defs)."""
    for n in body:
        yield n
        for field in ("body", "orelse", "finalbody", "handlers"):
            inner = getattr(n, field, None)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) or not inner:
                continue
            for item in inner:
                yield from _top_level(item.body if isinstance(item, ast.ExceptHandler) else [item])


def _resolve(node: ast.ImportFrom, source: str, is_pkg: bool) -> str:
    """The absolute module name that ``from ... import`` names."""
    if node.level == 0:
        return node.module or ""
    base = source.split(".") if is_pkg else source.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(pkg_dir: Path) -> tuple[list[Import], dict[str, list[tuple[str, str]]]]:
    """Internal imports of every module, and per module its imports of outside packages
    (top-level name, file:line)."""
    mods = modules(pkg_dir)
    pkg = pkg_dir.name
    internal: list[Import] = []
    outside: dict[str, list[tuple[str, str]]] = {}

    def known(name: str) -> str | None:
        """The longest prefix of ``name`` that is a module of the package."""
        parts = name.split(".")
        for k in range(len(parts), 0, -1):
            if ".".join(parts[:k]) in mods:
                return ".".join(parts[:k])
        return None

    for source, path in mods.items():
        is_pkg = path.name == "__init__.py"
        tree = ast.parse(path.read_text(), str(path))
        top = {id(n) for n in _top_level(tree.body)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, source, is_pkg)
                # `from pkg import sub` imports the module pkg.sub; `from pkg import name`, pkg
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            else:
                continue
            where = f"{path.relative_to(pkg_dir.parent)}:{node.lineno}"
            for name in names:
                if name.split(".")[0] != pkg:
                    outside.setdefault(source, []).append((name.split(".")[0], where))
                    continue
                target = known(name)
                assert target is not None, f"{where}: {name} is no module of {pkg}"
                local = id(node) not in top
                internal.append(Import(source, target, where, local))
                # importing pkg.a.b runs pkg.a's __init__ too, unless the importer lives in pkg.a
                parts = target.split(".")
                for k in range(2, len(parts)):
                    parent = ".".join(parts[:k])
                    if not (source == parent or source.startswith(parent + ".")):
                        internal.append(Import(source, parent, where, local, implicit=True))
    return [i for i in internal if i.source != i.target], outside


def parse_layers(text: str, pkg: str = "rbfnet") -> tuple[list[Layer], dict[tuple[str, str], str]]:
    """The layer table (bottom first) of the "Layers" section, and the allowed function-local
    internal imports ((module, target) -> why) of the "Imports inside functions" section."""

    def rows(heading: str) -> list[list[str]]:
        m = re.search(rf"^## {re.escape(heading)}\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
        assert m, f"ARCHITECTURE.md has no section '## {heading}'"
        out = []
        for line in m.group(1).splitlines():
            if not line.startswith("|"):
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if all(set(c) <= set("-: ") for c in cells):
                continue  # the separator row
            out.append(cells)
        return out[1:]  # without the header row

    def dotted(name: str) -> str:
        return pkg if name == pkg else f"{pkg}.{name}"

    def names(cell: str) -> tuple[str, ...]:
        return tuple(re.findall(r"`([^`]+)`", cell))

    layers = []
    for cells in rows("Layers"):
        _, name, mods, may, never = cells
        may_import = tuple(x.strip() for x in may.split(",") if x.strip() not in ("", "—", "-"))
        layers.append(Layer(name, tuple(dotted(n) for n in names(mods)), may_import, names(never)))
    lazy = {}
    for cells in rows("Imports inside functions"):
        module, targets, why = cells
        for t in names(targets):
            lazy[(dotted(names(module)[0]), dotted(t))] = why
    return layers, lazy


def layer_of(module: str, layers: list[Layer]) -> Layer | None:
    """The layer of a module: the row naming it, else the row whose wildcard is longest."""
    best, score = None, -1
    for layer in layers:
        for pat in layer.modules:
            if pat == module:
                return layer
            if pat.endswith(".*") and module.startswith(pat[:-1]) and len(pat) > score:
                best, score = layer, len(pat)
    return best


def cycles(edges: list[Import]) -> list[tuple[list[str], list[Import]]]:
    """Per strongly connected component of the import graph (Tarjan): its modules, and one
    shortest cycle through the first of them, as the imports that close it."""
    graph: dict[str, dict[str, Import]] = {}
    for e in edges:
        graph.setdefault(e.source, {}).setdefault(e.target, e)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[set[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(comp)

    for v in sorted(graph):
        if v not in index:
            strong(v)
    out = []
    for comp in comps:
        start = min(comp)
        # breadth first, inside the component, from start back to start
        paths = {start: []}
        queue = [start]
        while queue:
            v = queue.pop(0)
            for w, e in sorted(graph.get(v, {}).items()):
                if w == start:
                    out.append((sorted(comp), paths[v] + [e]))
                    queue = []
                    break
                if w in comp and w not in paths:
                    paths[w] = paths[v] + [e]
                    queue.append(w)
    return out


def describe(cycle: list[Import]) -> str:
    """``a -> b -> a (a.py:3, b.py:7)``."""
    chain = " -> ".join([cycle[0].source] + [e.target for e in cycle])
    return chain + " (" + ", ".join(e.where for e in cycle) + ")"


def upward(edges: list[Import], layers: list[Layer]) -> list[str]:
    """Every import of a layer that its row does not allow, as a message."""
    out = []
    for e in dict.fromkeys(edges):  # once per import statement and target
        a, b = layer_of(e.source, layers), layer_of(e.target, layers)
        if a is None or b is None or a is b or b.name in a.may_import:
            continue
        how = " (its __init__ runs on importing one of its modules)" if e.implicit else ""
        out.append(
            f"{e.where}: {e.source} ({a.name}) imports {e.target} ({b.name}){how}; "
            f"{a.name} may import {', '.join(a.may_import) or 'only its own layer'}"
        )
    return out


# ----------------------------------------------------------------------------------------------
# the package
# ----------------------------------------------------------------------------------------------

PKG_DIR = ROOT / "rbfnet"
LAYERS, LAZY = parse_layers(DOC.read_text())
EDGES, OUTSIDE = imports(PKG_DIR)


def test_the_table_reads_bottom_up():
    names = [layer.name for layer in LAYERS]
    assert len(names) == len(set(names)), f"a layer twice in ARCHITECTURE.md: {names}"
    for i, layer in enumerate(LAYERS):
        for other in layer.may_import:
            assert other in names[:i], f"layer {layer.name} may import {other!r}, which is not a layer below it"


def test_every_module_has_a_layer_and_every_entry_a_module():
    mods = modules(PKG_DIR)
    missing = [m for m in mods if layer_of(m, LAYERS) is None]
    assert not missing, f"modules in no layer of ARCHITECTURE.md (add them to the table): {missing}"
    for layer in LAYERS:
        for pat in layer.modules:
            hit = any(m.startswith(pat[:-1]) for m in mods) if pat.endswith(".*") else pat in mods
            assert hit, f"ARCHITECTURE.md, layer {layer.name}: {pat} names no module"


def test_no_import_cycle():
    found = cycles(EDGES)
    assert not found, "import cycles:\n" + "\n".join(
        f"{len(mods)} modules import each other ({', '.join(mods)}), e.g. {describe(c)}" for mods, c in found
    )


def test_no_upward_import():
    found = upward(EDGES, LAYERS)
    assert not found, "imports against the layers of ARCHITECTURE.md:\n" + "\n".join(found)


def test_layers_never_import_what_their_row_forbids():
    found = [
        f"{where}: {mod} ({layer.name}) imports {name}"
        for mod, names in OUTSIDE.items()
        if (layer := layer_of(mod, LAYERS)) is not None
        for name, where in names
        if name in layer.never
    ]
    assert not found, "\n".join(found)


def test_internal_imports_at_module_top():
    local = [e for e in EDGES if e.local and not e.implicit]
    stray = [f"{e.where}: {e.source} imports {e.target} inside a function" for e in local]
    stray = [s for s, e in zip(stray, local) if (e.source, e.target) not in LAZY]
    assert not stray, "move these to module top, or list them in ARCHITECTURE.md with a reason:\n" + "\n".join(stray)
    stale = set(LAZY) - {(e.source, e.target) for e in local}
    assert not stale, f"ARCHITECTURE.md lists function-local imports that are gone: {sorted(stale)}"


# ----------------------------------------------------------------------------------------------
# the checker can fail
# ----------------------------------------------------------------------------------------------

SYNTHETIC_DOC = """
## Layers

| # | layer | modules | may import | never imports |
|---|---|---|---|---|
| 1 | low | `b` `c` `sub.*` | — | `pandas` |
| 2 | high | `a` `fake` `sub` | low | — |

## Imports inside functions

| module | imports | why |
|---|---|---|
"""


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "fake"
    (pkg / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "a.py": "from . import b\n",
        "b.py": "def f():\n    from .c import x  # hidden in a function\n    return x\n",
        "c.py": "import pandas\n\nfrom fake.a import y\n\nx = 1\n",  # low imports high: upward, and closes a -> b -> c -> a
        "sub/__init__.py": "from .. import a\n",
        "sub/d.py": "from ..b import f\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    return pkg


def test_checker_finds_a_cycle_an_upward_import_and_a_local_import(tmp_path):
    pkg = _package(tmp_path)
    layers, lazy = parse_layers(SYNTHETIC_DOC, pkg="fake")
    edges, outside = imports(pkg)
    assert {(e.source, e.target, e.local) for e in edges if not e.implicit} == {
        ("fake.a", "fake.b", False),
        ("fake.b", "fake.c", True),
        ("fake.c", "fake.a", False),
        ("fake.sub", "fake.a", False),
        ("fake.sub.d", "fake.b", False),
    }
    found = cycles(edges)
    assert [(mods, describe(c).split(" (")[0]) for mods, c in found] == [
        (["fake.a", "fake.b", "fake.c"], "fake.a -> fake.b -> fake.c -> fake.a")
    ]
    assert "fake/b.py:2" in describe(found[0][1])
    ups = upward(edges, layers)
    assert len(ups) == 1 and ups[0].startswith("fake/c.py:3: fake.c (low) imports fake.a (high)"), ups
    assert outside["fake.c"] == [("pandas", "fake/c.py:1")]
    assert lazy == {}


def test_checker_counts_a_package_init_that_an_import_runs(tmp_path):
    pkg = _package(tmp_path)
    (pkg / "c.py").write_text("from .sub.d import f\n")  # runs fake/sub/__init__.py (high) as well
    layers, _ = parse_layers(SYNTHETIC_DOC, pkg="fake")
    edges, _ = imports(pkg)
    ups = upward(edges, layers)
    assert len(ups) == 1 and "fake.c (low) imports fake.sub (high) (its __init__ runs" in ups[0], ups


def test_the_layer_table_is_parsed():
    by_name = {layer.name: layer for layer in LAYERS}
    assert layer_of("rbfnet.narx", LAYERS) is by_name["network"]
    assert layer_of("rbfnet.fusion", LAYERS) is by_name["foundation"]
    assert layer_of("rbfnet.data.source", LAYERS) is not layer_of("rbfnet.data.history", LAYERS)
    assert "pandas" in by_name["network"].never
    assert layer_of("rbfnet", LAYERS).name == LAYERS[-1].name


@pytest.mark.parametrize(
    "name",
    [
        "rbfnet.training.Sequences",
        "rbfnet.training.prepare",
        "rbfnet.training.check_lengths",
        "rbfnet.training.pad",
        "rbfnet.evaluation.CHANNELS",
        "rbfnet.evaluation.rmse",
        "rbfnet.evaluation.envelope",
        "rbfnet.evaluation.loop_area",
        "rbfnet.evaluation.loop_area_error",
        "rbfnet.data.openfoam.read_tabulated6dof",
        "rbfnet.data.openfoam.write_tabulated6dof",
        "rbfnet.__version__",
    ],
)
@pytest.mark.filterwarnings("ignore:rbfnet.data.openfoam is renamed:DeprecationWarning")  # the old name warns
def test_moved_names_stay_importable_where_they_were(name):
    mod, attr = name.rsplit(".", 1)
    assert hasattr(importlib.import_module(mod), attr)


@pytest.mark.parametrize(
    "old, new, name",
    [
        ("rbfnet.validation", "rbfnet.cycles", "compare_frames"),
        ("rbfnet.data.openfoam", "rbfnet.data.forcecoeffs", "read_force_coeffs"),
    ],
)
def test_a_renamed_module_warns_and_gives_the_same_functions(old, new, name):
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        mod = importlib.reload(importlib.import_module(old))  # reload: the warning is on (re-)execution
    assert getattr(mod, name) is getattr(importlib.import_module(new), name)
    assert set(mod.__all__) == set(importlib.import_module(new).__all__)


def test_every_data_file_of_the_package_is_declared_package_data():
    # an editable install reads the source tree, so a file missing from package-data only shows
    # in a built wheel: every non-Python file under rbfnet/ must match a package-data glob
    root = Path(rbfnet.__file__).parent
    globs = tomllib.loads((root.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["rbfnet"]
    declared = {p for g in globs for p in root.glob(g) if p.is_file()}
    data = {
        p for p in root.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    }
    assert data - declared == set()
