"""gcs_tools speaks MAVLink only: no autopilot/plant/bus imports; mavutil only in link.py."""

import ast
from pathlib import Path

import gcs_tools

PACKAGE = Path(gcs_tools.__file__).parent
ALLOWED_TOP = {"gcs_tools", "pymavlink", "numpy", "matplotlib", "__future__"}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_only_pymavlink_numpy_matplotlib_and_the_standard_library_are_imported():
    import sys

    for path in PACKAGE.glob("*.py"):
        for name in _imports(path):
            top = name.split(".")[0]
            assert top in ALLOWED_TOP or top in sys.stdlib_module_names, (path.name, name)


def test_mavutil_is_used_in_the_link_module_only():
    users = {p.name for p in PACKAGE.glob("*.py")
             if any("mavutil" in n for n in _imports(p))}
    assert users == {"link.py"}
