"""The package's modules and their imports, read with ``ast`` (nothing imported): the
module-level ones (``import_graph``), and every one, function bodies included
(``import_graph(lazy=True)``, ``lazy_imports``).

(A uniquely named module rather than conftest.py, as in ``tests/observables/obs_fields.py``.)
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("vertex_env", "agents")


def module_files() -> dict:
    """{dotted module name: path} of every module of the packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _is_package(name, files) -> bool:
    return files[name].name == "__init__.py"


def _resolve(module, level, name, files) -> str:
    """The absolute name of ``from <level dots><name> import ...`` inside ``module``."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if not _is_package(module, files):
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def module_level_nodes(tree):
    """Statements that run at import: the module body, including ``if``/``try``/``with``
    blocks, not function or class bodies."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, (ast.If, ast.Try, ast.With, ast.For, ast.While)):
            for field in ("body", "orelse", "finalbody", "handlers"):
                for child in getattr(node, field, []) or []:
                    stack.extend(child.body if isinstance(child, ast.ExceptHandler) else [child])


def _targets(module, node, files) -> list:
    """The modules an import node names (package modules as far as they exist, others as
    written)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = _resolve(module, node.level, node.module, files)
    out = []
    for a in node.names:
        sub = f"{base}.{a.name}" if base else a.name
        out.append(sub if sub in files else base)
    return out


def _own(target, files) -> str:
    """The package module ``target`` is or lies in ('' for another package's)."""
    while target and target not in files:  # import of a.b.c where a.b.c is not ours
        target = target.rpartition(".")[0]
    return target


def import_graph(lazy: bool = False) -> dict:
    """{module: set of package modules it imports}: at module level, or with ``lazy`` anywhere
    (function and class bodies too: every import node of the tree). ``from a import b``
    points at ``a.b`` when that is a module, else at ``a``; the implicit import of parent
    packages is not an edge (a parent is always initialised first)."""
    files = module_files()
    graph = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(), str(path))
        nodes = ast.walk(tree) if lazy else module_level_nodes(tree)
        edges = set()
        for node in nodes:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _targets(module, node, files):
                    t = _own(t, files)
                    if t and t != module:
                        edges.add(t)
        graph[module] = edges
    return graph


def lazy_imports() -> list:
    """``(module, line, imported name)`` of every import inside a function or class body of
    another package (``_own`` of it is empty)."""
    files = module_files()
    out = []
    for module, path in files.items():
        tree = ast.parse(path.read_text(), str(path))
        top = {id(n) for n in module_level_nodes(tree)}
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in top:
                if isinstance(node, ast.ImportFrom) and node.level > 0:
                    continue  # relative: the package's own
                for t in _targets(module, node, files):
                    if not _own(t, files):
                        out.append((module, node.lineno, t))
    return out


def cycles(graph) -> list:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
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


# names with a leading underscore that are public API (named tuples) or the language's own
PUBLIC_UNDERSCORE = {"_fields", "_replace", "_asdict", "_make", "_field_defaults"}


def _own_private_names(tree) -> set:
    """Underscore names a module defines for itself: module-level names, and the methods,
    class attributes and ``self.<name>`` attributes of its classes."""
    own = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
        elif (isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store)
              and isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
            own.add(node.attr)
        elif isinstance(node, ast.alias) and node.asname:
            own.add(node.asname)
    return {n for n in own if n.startswith("_")}


def private_uses() -> list:
    """``(module, line, text)`` for every read of another module's underscore name:
    ``x._name`` where ``x`` is not ``self``, ``cls`` or ``super()`` and ``_name`` is not one
    the module defines itself, and ``from m import _name`` (not a module) from another
    module. Dunder names and named-tuple API are public."""
    files = module_files()
    out = []
    for module, path in files.items():
        tree = ast.parse(path.read_text(), str(path))
        own = _own_private_names(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute):
                name = node.attr
                if not name.startswith("_") or name.startswith("__") or name in PUBLIC_UNDERSCORE:
                    continue
                base = node.value
                if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                    continue
                if (isinstance(base, ast.Call) and isinstance(base.func, ast.Name)
                        and base.func.id == "super"):
                    continue
                if name in own:
                    continue
                out.append((module, node.lineno, ast.unparse(node)))
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
                  and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
                  and isinstance(node.args[1].value, str)):
                name = node.args[1].value
                target = node.args[0]
                if (name.startswith("_") and not name.startswith("__") and name not in own
                        and not (isinstance(target, ast.Name) and target.id in ("self", "cls"))):
                    out.append((module, node.lineno, ast.unparse(node)))
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, node.level, node.module, files)
                for a in node.names:
                    if (a.name.startswith("_") and not a.name.startswith("__")
                            and f"{base}.{a.name}" not in files):
                        out.append((module, node.lineno, f"from {base} import {a.name}"))
    return out
