"""The package's layers, read from the code with ``ast`` (``tests/import_graph.py``).

``auv_env`` is a stack of subpackages, lowest first (:data:`import_graph.LAYERS`): a module imports
only its own layer and the layers below it, no two modules import each other through any chain
(imports inside functions counted), an import inside a function is the exception (a heavy optional
dependency or a lazy CLI verb) and says why, and no module takes another's private name.
"""

import ast
import subprocess
import sys
import tomllib

import pytest

from tests import import_graph as ig

EDGES = [e for e in ig.imports() if e.source != ig.TOP]


def test_every_project_module_is_in_a_layer():
    outside = [m for m in ig.modules() if m != ig.TOP and ig.layer_of(m) is None]
    assert outside == []


def test_a_module_imports_only_its_own_layer_and_the_layers_below():
    upward = [
        f"{e.source}:{e.line} imports {e.target}"
        for e in EDGES
        if ig.layer_of(e.target) is None or ig.layer_of(e.target) > ig.layer_of(e.source)
    ]
    assert upward == []


def test_no_import_circle_counting_the_imports_inside_functions():
    assert ig.cycles(EDGES) == []


def test_imports_inside_functions_are_few_and_each_says_why():
    inside = [e for e in EDGES if e.in_function]
    assert len(inside) <= 0.15 * len(EDGES), f"{len(inside)} of {len(EDGES)} made inside functions"
    silent = [f"{e.source}:{e.line} -> {e.target}" for e in inside if not e.reason]
    assert silent == []


def test_no_private_name_crosses_a_module():
    private = [
        f"{e.source}:{e.line} takes {n} from {e.target}"
        for e in EDGES
        for n in e.names
        if n.startswith("_") and not n.startswith("__")
    ]
    private += [
        f"{e.source}:{e.line} imports {e.target}"
        for e in EDGES
        if e.target.rsplit(".", 1)[-1].startswith("_")
    ]
    assert private == []


def test_at_most_ten_modules_loose_in_the_package():
    assert len(ig.loose_modules()) <= 10, ig.loose_modules()


def test_a_face_has_a_map_and_no_side_effects():
    """Each subpackage's ``__init__`` documents its modules and only imports and lists names."""
    for name, path in ig.modules().items():
        if path.name != "__init__.py" or name == ig.TOP:
            continue
        tree = ast.parse(path.read_text())
        doc = ast.get_docstring(tree) or ""
        modules = {
            m.rsplit(".", 1)[-1]
            for m in ig.modules()
            if m.startswith(name + ".") and m.count(".") == name.count(".") + 1
        }
        missing = [m for m in sorted(modules) if f"{name}.{m}`" not in doc and m != "__main__"]  # :mod:`...`
        assert missing == [], f"{name}'s docstring does not map {missing}"
        body = tree.body[1:]  # after the docstring
        assert all(
            isinstance(n, ast.ImportFrom | ast.Import)
            or (isinstance(n, ast.Assign) and [t.id for t in n.targets] == ["__all__"])
            for n in body
        ), f"{name}/__init__.py does more than import and list names"


def test_the_version_is_the_projects():
    project = tomllib.loads((ig.ROOT / "pyproject.toml").read_text())["project"]["version"]
    from auv_env.core.version import __version__

    assert __version__ == project


def test_the_graph_reader_sees_what_python_imports():
    """The reader's edges out of one module are the project modules Python loads for it (sanity)."""
    code = (
        "import sys; before = set(sys.modules); import auv_env.task.verdict; "
        "print(sorted(m for m in set(sys.modules) - before if m.startswith(('auv_env', 'controllers'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ig.ROOT
    )
    loaded = set(ast.literal_eval(out.stdout.strip()))
    direct = {e.target for e in EDGES if e.source == "auv_env.task.verdict" and not e.in_function}
    assert direct <= loaded | {"auv_env"}


LAZY = """
import sys
{setup}
assert "casadi" not in sys.modules, [m for m in sys.modules if m.startswith(("casadi", "controllers"))]
print("no casadi")
"""


@pytest.mark.parametrize(
    "setup",
    [
        "import controllers.registry",
        "from controllers.registry import default_registry; r = default_registry(); r.get('atsmc_ndo')",
        "from auv_env.scenario import controllers as c; c.registered()",
        "from auv_env.scenario import load_scenario, build, single_run; "
        "build.make_run(single_run(load_scenario('scenarios/paper_case1.toml')).settings)",
    ],
    ids=["import-registry", "builtin-lookup", "list-controllers", "build-a-run"],
)
def test_the_registries_load_no_casadi(setup):
    """Built-ins are "module:attribute" strings: CasADi loads only when an NMPC controller is built."""
    code = LAZY.format(setup=setup)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ig.ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "no casadi", out.stderr


def test_auv_list_controllers_and_a_run_load_no_casadi(tmp_path):
    """`auv list controllers` and `auv run` of a scenario without NMPC never import CasADi."""
    code = (
        "import sys\n"
        "from auv_env.cli import main\n"
        "try:\n    main(sys.argv[1:], prog_name='auv')\nexcept SystemExit as e:\n    code = e.code\n"
        "print('casadi' in sys.modules, code)\n"
    )
    runs = [
        ["list", "controllers"],
        ["run", "paper_case1", "--set", "duration=2", "--out", str(tmp_path)],
    ]
    for args in runs:
        out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ig.ROOT)
        assert out.stdout.strip().splitlines()[-1] == "False 0", (args, out.stdout, out.stderr)
        if args[0] == "list":
            assert "nmpc_depth" in out.stdout  # listed, with its channels and doc line, unloaded
