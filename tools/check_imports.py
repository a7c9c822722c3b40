"""The import contract of the package: its stage packages import one way, in the order data
flows (`make lint` runs this; `tests/test_layers.py` checks that it catches each kind of
breach).

Rules, for every module of ``src/holeseq`` (the root ``holeseq/__init__.py`` is the public
facade and exempt; nothing else may import it for a name of its own):

1. **Layers.** A module imports only from its own stage and the stages before it in
   `LAYERS`; stages on one line are independent (neither imports the other).
2. **Forbidden pairs** (`FORBIDDEN`): sequencing sees costs, never a machine or a path.
3. **No cycles** among modules (module-level imports; a stage's own modules import their
   siblings, not the stage's ``__init__``).
4. **No private names across stages** (``from holeseq.costs.matrix import _x`` in
   ``holeseq.pipeline``).
5. **Function-local imports only of what is loaded lazily on purpose** (`LAZY`: the plotting
   and table libraries, scipy's submodules, fast-tsp): never a holeseq module, never the
   standard library.

Usage: ``python tools/check_imports.py [SRC]``; prints one line per breach, exit 1 if any.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

# stages in the order data flows; a tuple is a set of independent stages
LAYERS: list[tuple[str, ...]] = [
    ("holeseq.errors", "holeseq.files", "holeseq.highs", "holeseq.version"),  # foundation
    ("holeseq.nc",),
    ("holeseq.machine",),
    ("holeseq.motion",),
    ("holeseq.costs",),
    ("holeseq.sequencing",),
    ("holeseq.pipeline",),
    ("holeseq.report", "holeseq.validation"),
    ("holeseq.fixtures",),
    ("holeseq.cli",),
]
FORBIDDEN = {"holeseq.sequencing": ("holeseq.machine", "holeseq.motion")}
# what a function may import itself: heavy or optional, and needed by few commands
LAZY = ("matplotlib", "mpl_toolkits", "plotly", "rich", "scipy", "fast_tsp")
ROOT = "holeseq"


def modules(src: Path) -> dict[str, Path]:
    """Module name -> file, for every module under ``src`` (the folder holding ``holeseq``)."""
    out = {}
    for f in sorted((src / ROOT).rglob("*.py")):
        parts = f.relative_to(src).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


FOUNDATION = "foundation"  # the modules of LAYERS[0] are one stage: they may import each other


def stage_of(module: str) -> str | None:
    for k, layer in enumerate(LAYERS):
        for stage in layer:
            if module == stage or module.startswith(stage + "."):
                return FOUNDATION if k == 0 else stage
    return None


def rank_of(stage: str) -> int:
    if stage == FOUNDATION:
        return 0
    return next(k for k, layer in enumerate(LAYERS) if stage in layer)


def _local_externals(tree: ast.Module):
    """(line, module) of every function-local import of a module outside holeseq."""
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if not a.name.startswith(ROOT):
                        yield node.lineno, a.name
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                if not node.module.startswith(ROOT):
                    yield node.lineno, node.module


def _imports(name: str, path: Path, tree: ast.Module, mods: dict[str, Path]):
    """(line, imported module, imported name or None, function-local) of every holeseq
    import of module ``name`` (file ``path``, parsed ``tree``)."""
    is_pkg = path.name == "__init__.py"
    local_nodes = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    local_nodes.add(id(sub))
    for node in ast.walk(tree):
        local = id(node) in local_nodes
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == ROOT or a.name.startswith(ROOT + "."):
                    yield node.lineno, a.name, None, local
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not (target == ROOT or target.startswith(ROOT + ".")):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in mods:
                    yield node.lineno, sub, None, local
                else:
                    yield node.lineno, target, a.name, local


def check(src: Path) -> list[str]:
    """Every breach of the contract in the package under ``src``, one line each."""
    mods = modules(src)
    problems: list[str] = []
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        if name == ROOT:
            continue
        here = stage_of(name)
        where = path.relative_to(src.parent) if src.parent in path.parents else path
        if here is None:
            problems.append(f"{where}: module {name} belongs to no stage of LAYERS")
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for line, module in sorted(set(_local_externals(tree))):
            if module.split(".")[0] not in LAZY:
                problems.append(f"{where}:{line}: function-local import of {module} (import it "
                                "at the top, or add it to LAZY if it must load late)")  # fmt: skip
        for line, target, imported, local in _imports(name, path, tree, mods):
            loc = f"{where}:{line}"
            if local:
                problems.append(f"{loc}: function-local import of {target} (import it at the top)")
            if target == ROOT:
                problems.append(f"{loc}: imports {imported!r} from the package root {ROOT}")
                continue
            there = stage_of(target)
            if there is None:
                continue
            if there != here:
                if rank_of(there) >= rank_of(here):
                    rel = "beside" if rank_of(there) == rank_of(here) else "after"
                    problems.append(f"{loc}: {here} imports {target}, a stage {rel} it")
                if there in FORBIDDEN.get(here, ()):
                    problems.append(f"{loc}: {here} may not import {there} (it sees costs only)")
                if (
                    imported is not None
                    and imported.startswith("_")
                    and not imported.endswith("__")
                ):
                    problems.append(f"{loc}: private name {imported} of {target} used in {here}")
            if not local and target in graph:
                graph[name].add(target)
    problems += [f"import cycle: {' -> '.join(c)}" for c in _cycles(graph)]
    return problems


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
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
                out.append(_one_cycle(graph, set(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _one_cycle(graph: dict[str, set[str]], comp: set[str]) -> list[str]:
    """A cycle through the component's first module, by breadth-first search."""
    start = min(comp)
    prev: dict[str, str] = {}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in sorted(graph[v] & comp):
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(prev[path[-1]])
                return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, v, start]
            if w not in prev:
                prev[w] = v
                todo.append(w)
    return sorted(comp)


def main(argv: list[str]) -> int:
    src = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "src"
    problems = check(src)
    for p in problems:
        print(p)
    if not problems:
        print(f"import contract kept: {len(modules(src))} modules, {len(LAYERS)} layers")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
