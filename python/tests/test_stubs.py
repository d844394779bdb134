"""The type stubs describe exactly what the compiled module has, and every
public function carries a docstring."""

import ast
import inspect
from pathlib import Path

import adhsmm
from adhsmm import _adhsmm

STUBS = Path(adhsmm.__file__).with_name("_adhsmm.pyi")


def public(names):
    return {n for n in names if not n.startswith("_")}


def test_stubs_match_the_module():
    tree = ast.parse(STUBS.read_text())
    top = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top[node.name] = public(
                n.name for n in node.body if isinstance(n, ast.FunctionDef)
            )
        elif isinstance(node, ast.FunctionDef):
            top[node.name] = None
    # The package adds, in Python, the estimator (typed in its own module).
    assert set(top) == public(dir(_adhsmm)) == set(adhsmm.__all__) - {"ADHSMM"}
    for name, members in top.items():
        obj = getattr(_adhsmm, name)
        if members is None:
            assert obj.__doc__
            continue
        # An exception's own members, past those of every exception (its
        # attributes `step`, `h` are set on the instance it raises).
        inherited = public(dir(BaseException)) if issubclass(obj, BaseException) else set()
        assert members == public(dir(obj)) - inherited, name
        for m in members:
            assert getattr(obj, m).__doc__, f"{name}.{m}"


def test_signatures_match_the_stubs():
    tree = ast.parse(STUBS.read_text())
    stubs = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for f in node.body:
                if isinstance(f, ast.FunctionDef):
                    stubs[f"{node.name}.{f.name}"] = f
        elif isinstance(node, ast.FunctionDef) and node.col_offset == 0:
            stubs[node.name] = node
    for key, f in stubs.items():
        obj = _adhsmm
        for part in key.split("."):
            obj = getattr(obj, part)
        if isinstance(obj, property) or not callable(obj) or key.endswith("__init__"):
            continue
        params = [a.arg for a in f.args.args + f.args.kwonlyargs if a.arg != "self"]
        actual = [p for p in inspect.signature(obj).parameters if p != "self"]
        assert params == actual, key
