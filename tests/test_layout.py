"""The layout of analysis/: imports run downward only (README, Layout) and never in a circle."""
import ast
from pathlib import Path

ANALYSIS = Path(__file__).resolve().parent.parent / "analysis"
# A room may import only rooms of a lower rank (and, inside a wing, its own modules).
RANK = {"errors": 0, "files": 1, "pdf": 1, "buildings": 1, "reference": 1, "motions": 1,
        "runs": 2, "rerun_log": 2, "study": 3, "paper": 3, "crosscheck": 3, "against": 3,
        "cli": 4}


def _module(path: Path) -> list[str]:
    parts = list(path.relative_to(ANALYSIS).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imports(path: Path) -> set[str]:
    """The analysis modules a file imports, as dotted names below analysis."""
    here = _module(path)
    package = here if path.name == "__init__.py" else here[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package[:len(package) - node.level + 1]
        elif node.module and node.module.split(".")[0] == "analysis":
            base = []
        else:
            continue
        module = (node.module or "").split(".")
        module = module[1:] if not node.level else module
        target = base + [m for m in module if m]
        if node.module is None:  # from . import a, b: a and b are modules
            found.update(".".join(target + [a.name]) for a in node.names)
        else:
            found.add(".".join(target))
    return found


def _graph() -> dict[str, set[str]]:
    return {".".join(_module(p)): _imports(p) for p in ANALYSIS.glob("**/*.py") if _module(p)}


def test_every_room_has_a_rank():
    rooms = {m.split(".")[0] for m in _graph()}
    assert rooms == set(RANK)


def test_imports_run_downward():
    upward = [f"{m} imports {d}" for m, deps in _graph().items() for d in deps
              if d.split(".")[0] != m.split(".")[0] and RANK[d.split(".")[0]] >= RANK[m.split(".")[0]]]
    assert upward == []


def test_no_import_circle():
    graph = _graph()
    known = lambda d: d if d in graph else d.rsplit(".", 1)[0]  # noqa: E731 (a name in a module)
    done, path = set(), []

    def visit(m):
        assert m not in path, "import circle: " + " -> ".join(path[path.index(m):] + [m])
        if m in done:
            return
        path.append(m)
        for d in graph[m]:
            visit(known(d))
        path.pop()
        done.add(m)

    for m in graph:
        visit(m)
