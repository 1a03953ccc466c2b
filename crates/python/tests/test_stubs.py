"""The type stubs cover the native module: every public class and
function, every public attribute of each class."""

import ast
import os

import dfacs
import dfacs._native as native

STUB = os.path.join(os.path.dirname(dfacs.__file__), "_native.pyi")


def test_the_stubs_name_everything_the_native_module_has():
    with open(STUB, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    stubbed = {n.name: n for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    public = {k for k in dir(native) if not k.startswith("_")}
    assert public == set(stubbed)
    for name in public:
        item = getattr(native, name)
        if not isinstance(item, type):
            continue
        members = set()
        for node in stubbed[name].body:
            if isinstance(node, ast.FunctionDef):
                members.add(node.name)
            elif isinstance(node, ast.AnnAssign):
                members.add(node.target.id)
        have = {k for k in vars(item) if not k.startswith("_")}
        assert have <= members, f"{name}: {sorted(have - members)} not in the stub"
    # Everything public is exported by the package, with py.typed beside it.
    assert set(dfacs.__all__) >= public
    assert os.path.exists(os.path.join(os.path.dirname(dfacs.__file__), "py.typed"))
