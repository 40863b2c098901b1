"""The package itself: the stubs name exactly what the native module exports."""

import ast
import pathlib
import subprocess
import sys

import ibvs
import ibvs._ibvs as native


def stub_names():
    tree = ast.parse((pathlib.Path(ibvs.__file__).with_name("__init__.pyi")).read_text())
    names, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            names.add(node.name)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else getattr(n.target, "id", None)
                for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign))
            }
    return names, members


def test_stubs_match_the_module():
    names, members = stub_names()
    exported = {n for n in dir(native) if not n.startswith("_")}
    assert names == exported
    assert set(ibvs.__all__) - {"__version__"} == exported
    for cls, stubbed in members.items():
        real = {n for n in dir(getattr(native, cls)) if not n.startswith("_")}
        real -= set(dir(Exception)) if issubclass(getattr(native, cls), BaseException) else set()
        stubbed.discard("__new__")
        assert stubbed == real, cls


def test_py_typed_ships():
    assert pathlib.Path(ibvs.__file__).with_name("py.typed").exists()


def test_the_module_is_built_for_the_stable_abi():
    # One wheel for CPython >= 3.9: the extension is abi3 (`_ibvs.abi3.so`), not 3.x-specific.
    assert pathlib.Path(native.__file__).name.startswith("_ibvs.abi3."), native.__file__


def test_stubtest_finds_the_stubs_consistent_with_the_module():
    """mypy's stubtest: every stubbed signature, default and attribute as at runtime."""
    try:
        import mypy  # noqa: F401
    except ImportError:
        raise AssertionError("mypy is needed (pip install mypy, or ./python[test])") from None
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "ibvs"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stdout + r.stderr
