"""The import graph between the project's own modules, read from the source with :mod:`ast`.

Used by ``tests/test_layers.py``; run as ``python3 -m tests.import_graph`` it prints the figures the
test holds (imports between project modules, the share made inside functions, the circles, the loose
modules in ``auv_env/``).
"""

import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("auv_env", "controllers")

# the layers, lowest first: a module imports only modules of its own layer or of the layers before it
LAYERS = (
    "auv_env.core",
    "auv_env.sim",
    "auv_env.plants",
    "auv_env.task",
    "controllers",
    "auv_env.loop",
    "auv_env.scenario",
    "auv_env.views",
    "auv_env.runs",
    "auv_env.envs",
    "auv_env.analysis",
    "auv_env.cli",
)
# the package's own face: it registers the plugin and the Gymnasium ids on import (above every layer)
TOP = "auv_env"


@dataclass(frozen=True)
class Import:
    """One import of a project module: who imports what, where, and which names."""

    source: str  # dotted module name of the importing file
    target: str  # dotted module name imported (a module or a package's ``__init__``)
    names: tuple[str, ...]  # the names taken with ``from ... import``; () for ``import x``
    in_function: bool  # made inside a function or method body
    line: int
    reason: str  # the comment on the import's line or the line above it ("" if none)


def modules() -> dict[str, Path]:
    """Every project module by its dotted name (packages by their ``__init__``)."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The project module a dotted name lands in (the longest known prefix), or None."""
    parts = name.split(".")
    while parts:
        dotted = ".".join(parts)
        if dotted in known:
            return dotted
        parts.pop()
    return None


def _comment(lines: list[str], line: int) -> str:
    """The ``#`` comment on an import's line, or above the block of imports it belongs to."""
    if "#" in lines[line - 1]:
        return lines[line - 1].split("#", 1)[1].strip()
    above = line - 2
    while above >= 0 and lines[above].strip().startswith(("from ", "import ")):
        above -= 1
    if above >= 0 and lines[above].strip().startswith("#"):
        return lines[above].strip()[1:].strip()
    return ""


def imports() -> list[Import]:
    """Every import between project modules, those inside functions included."""
    known = modules()
    found = []
    for source, path in known.items():
        text = path.read_text()
        lines = text.splitlines()
        tree = ast.parse(text, filename=str(path))
        found.extend(_imports_of(tree, source, path, known, lines))
    return found


def _imports_of(tree, source, path, known, lines):
    is_package = path.name == "__init__.py"

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    target = _resolve(alias.name, known)
                    if target is not None:
                        yield Import(
                            source, target, (), in_function, child.lineno, _comment(lines, child.lineno)
                        )
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    anchor = source.split(".") if is_package else source.split(".")[:-1]
                    anchor = anchor[: len(anchor) - (child.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                if _resolve(base, known) is None:
                    continue
                by_target: dict[str, list[str]] = {}
                for alias in child.names:
                    sub = f"{base}.{alias.name}"
                    target = sub if sub in known else _resolve(base, known)
                    by_target.setdefault(target, []).append(alias.name)
                for target, names in by_target.items():
                    yield Import(
                        source, target, tuple(names), in_function, child.lineno, _comment(lines, child.lineno)
                    )
            elif isinstance(child, ast.If) and _type_checking(child.test):
                continue  # annotations only, never imported at run time
            else:
                yield from visit(child, inside)

    return list(visit(tree, False))


def _type_checking(test) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def layer_of(module: str) -> int | None:
    """The index of a module's layer in :data:`LAYERS` (None for the package's face)."""
    best = None
    for index, prefix in enumerate(LAYERS):
        if (module == prefix or module.startswith(prefix + ".")) and (
            best is None or len(prefix) > len(LAYERS[best])
        ):
            best = index
    return best


def cycles(edges: list[Import]) -> list[list[str]]:
    """The import circles: strongly connected components of more than one module (Tarjan)."""
    graph: dict[str, set[str]] = {}
    for edge in edges:
        if edge.source != edge.target:
            graph.setdefault(edge.source, set()).add(edge.target)
            graph.setdefault(edge.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []
    counter = [0]

    def connect(node):
        # iterative Tarjan: a frame is (node, iterator over its successors)
        work = [(node, iter(sorted(graph[node])))]
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        while work:
            current, successors = work[-1]
            advanced = False
            for nxt in successors:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter[0]
                    counter[0] += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[current] = min(low[current], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[current])
            if low[current] == index[current]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == current:
                        break
                if len(component) > 1:
                    components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            connect(node)
    return components


def loose_modules() -> list[str]:
    """The modules that sit directly in ``auv_env/`` (not in a subpackage), ``__init__`` included."""
    return sorted(p.name for p in (ROOT / "auv_env").glob("*.py"))


def main() -> None:
    """Print the figures ``tests/test_layers.py`` holds."""
    edges = [e for e in imports() if e.source != TOP]
    inside = [e for e in edges if e.in_function]
    print(f"imports between project modules: {len(edges)}")
    print(f"made inside functions: {len(inside)} ({len(inside) / len(edges):.2f})")
    for edge in inside:
        print(f"  {edge.source}:{edge.line} -> {edge.target}  # {edge.reason}")
    found = cycles(edges)
    print(f"import circles: {len(found)}")
    for component in found:
        print("  " + " ".join(component))
    print(f"modules loose in auv_env/: {len(loose_modules())} {loose_modules()}")


if __name__ == "__main__":
    main()
