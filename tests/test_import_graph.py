"""The package's import statements follow the stage order of docs/architecture.md.

Read with ``ast`` (nothing is imported): every ``import``/``from ... import`` of a myoforce module,
at module level or inside a function, is an edge from the importing module to the imported one.
Three rules, each a test:

- stage order: a module of stage S imports only modules of S or of the stages listed before S;
- no cycle between packages, and none between modules (function-level imports included: a cycle
  that is broken only by deferring an import is still two modules that need each other);
- no cross-package private import: outside its own package, no module imports a module whose name
  (below the package) starts with ``_`` nor a name that starts with ``_``.

The stage order is read from the ``stage-order`` block of docs/architecture.md, so the document
and the check cannot drift apart.
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path


_REPO = Path(__file__).resolve().parents[1]
_SRC = _REPO / "src" / "myoforce"
_DOC = _REPO / "docs" / "architecture.md"


def stage_order() -> list[str]:
    """Stages (top-level packages or root modules of myoforce) from first to last."""
    text = _DOC.read_text(encoding="utf-8")
    m = re.search(r"```stage-order\n(.*?)```", text, flags=re.S)
    if m is None:
        raise AssertionError(f"{_DOC}: no ```stage-order block")
    return [line.split("#")[0].strip() for line in m.group(1).splitlines() if line.split("#")[0].strip()]


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_edges(src: Path = _SRC) -> list[tuple[str, str, str | None, str]]:
    """(importer, imported module, imported name or None, "file:line") for every myoforce import."""
    edges = []
    for path in sorted(src.rglob("*.py")):
        mod = _module_name(path, src)
        package = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        where = lambda node: f"{path.relative_to(src.parent)}:{node.lineno}"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[: len(package) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != "myoforce":
                    continue
                for alias in node.names:
                    # "from . import x" may import the submodule x
                    sub = f"{target}.{alias.name}"
                    if (src.parent / Path(*sub.split("."))).with_suffix(".py").exists() or \
                            (src.parent / Path(*sub.split(".")) / "__init__.py").exists():
                        edges.append((mod, sub, None, where(node)))
                    else:
                        edges.append((mod, target, alias.name, where(node)))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == "myoforce":
                        edges.append((mod, alias.name, None, where(node)))
    return edges


def stage_of(module: str) -> str:
    """``myoforce.model.id`` -> ``model``; ``myoforce.errors`` -> ``errors``; ``myoforce`` -> ``myoforce``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "myoforce"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_stage_order_names_every_package():
    order = stage_order()
    present = {p.name for p in _SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    present |= {p.stem for p in _SRC.glob("*.py") if p.stem not in ("__init__",)}
    missing = sorted(present - set(order) - {"__main__"})
    assert not missing, f"stages not placed in docs/architecture.md's stage-order block: {missing}"


def test_no_import_against_the_stage_order():
    order = stage_order()
    rank = {s: i for i, s in enumerate(order)}
    rank["__main__"] = rank["myoforce"] = len(order)  # the entry points may import anything
    bad = []
    for importer, imported, name, where in import_edges():
        a, b = stage_of(importer), stage_of(imported)
        if a == b or b == "myoforce" and name in (None, "__version__"):
            continue
        if rank[b] > rank[a]:
            bad.append(f"{where}: {importer} ({a}) imports {imported} ({b})")
    assert not bad, "imports against the stage order:\n" + "\n".join(bad)


def test_no_import_cycles():
    package_graph: dict[str, set[str]] = defaultdict(set)
    module_graph: dict[str, set[str]] = defaultdict(set)
    for importer, imported, _, _ in import_edges():
        if stage_of(importer) != stage_of(imported):
            package_graph[stage_of(importer)].add(stage_of(imported))
        if importer != imported and not importer.startswith(imported + "."):
            # a module importing its own package's __init__ (``from . import x``) is resolved above
            module_graph[importer].add(imported)
    cycles = _cycles(package_graph) + _cycles(module_graph)
    assert not cycles, f"import cycles: {cycles}"


def test_no_cross_package_private_import():
    bad = []
    for importer, imported, name, where in import_edges():
        if stage_of(importer) == stage_of(imported):
            continue
        private_module = any(p.startswith("_") and not p.startswith("__") for p in imported.split(".")[1:])
        private_name = name is not None and name.startswith("_") and not name.startswith("__")
        if private_module or private_name:
            bad.append(f"{where}: {importer} imports {imported}{'' if name is None else '.' + name}")
    assert not bad, "cross-package private imports:\n" + "\n".join(bad)


def test_the_checker_sees_a_violation(tmp_path):
    """The rules can fail: a planted upward, cyclic, private import is reported."""
    pkg = tmp_path / "myoforce"
    for sub in ("io", "signal"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "io" / "reader.py").write_text("from ..signal._hidden import f\n")
    (pkg / "signal" / "_hidden.py").write_text("from ..io import reader\n")
    edges = import_edges(pkg)
    assert ("myoforce.io.reader", "myoforce.signal._hidden", "f") == edges[0][:3]
    graph = defaultdict(set)
    for a, b, _, _ in edges:
        graph[a].add(b)
    assert _cycles(graph) == [["myoforce.io.reader", "myoforce.signal._hidden"]]
