"""The type stubs (metaprim/_native.pyi) say what the extension module takes: every function,
method and constructor in the stubs has the runtime's parameters (names, kinds, defaults, as
`inspect.signature` reads them from the `__text_signature__` pyo3 writes), every property is a
runtime attribute, and every public name of the runtime is in the stubs."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Any, Dict, List, Tuple

import pytest

import metaprim
from metaprim import _native

STUB = Path(metaprim.__file__).with_name("_native.pyi")
TREE = ast.parse(STUB.read_text())
KINDS = inspect.Parameter

Param = Tuple[str, Any, Any]


def stub_params(fn: ast.FunctionDef) -> List[Param]:
    a = fn.args
    out: List[Param] = []
    positional = [(p, KINDS.POSITIONAL_ONLY) for p in a.posonlyargs] + [
        (p, KINDS.POSITIONAL_OR_KEYWORD) for p in a.args
    ]
    defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for (p, kind), d in zip(positional, defaults):
        out.append((p.arg, kind, inspect.Parameter.empty if d is None else ast.literal_eval(d)))
    if a.vararg:
        out.append((a.vararg.arg, KINDS.VAR_POSITIONAL, inspect.Parameter.empty))
    for p, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((p.arg, KINDS.KEYWORD_ONLY, inspect.Parameter.empty if d is None else ast.literal_eval(d)))
    if a.kwarg:
        out.append((a.kwarg.arg, KINDS.VAR_KEYWORD, inspect.Parameter.empty))
    return [p for p in out if p[0] != "self"]


def runtime_params(obj: Any) -> List[Param]:
    sig = inspect.signature(obj)
    return [(p.name, p.kind, p.default) for p in sig.parameters.values() if p.name not in ("self", "$self")]


def is_property(fn: ast.FunctionDef) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)


def stub_functions() -> Dict[str, ast.FunctionDef]:
    """Every function and method of the stubs, as `name` or `Class.name`."""
    out: Dict[str, ast.FunctionDef] = {}
    for node in TREE.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    out[f"{node.name}.{item.name}"] = item
    return out


FUNCTIONS = stub_functions()
CHECKED = sorted(
    name for name, fn in FUNCTIONS.items()
    if not is_property(fn) and (not name.split(".")[-1].startswith("__") or name.endswith(".__init__"))
)


@pytest.mark.parametrize("name", CHECKED)
def test_the_stub_has_the_runtime_signature(name: str) -> None:
    owner, _, attr = name.rpartition(".")
    obj: Any = getattr(_native, owner) if owner else _native
    target = obj if attr == "__init__" else getattr(obj, attr)
    assert stub_params(FUNCTIONS[name]) == runtime_params(target)


@pytest.mark.parametrize("name", sorted(n for n, f in FUNCTIONS.items() if is_property(f)))
def test_every_stub_property_is_a_runtime_attribute(name: str) -> None:
    owner, _, attr = name.rpartition(".")
    descriptor = inspect.getattr_static(getattr(_native, owner), attr)
    assert inspect.isdatadescriptor(descriptor), name


def test_every_public_runtime_name_has_a_stub() -> None:
    stubbed = {n.split(".")[0] for n in FUNCTIONS}
    for node in TREE.body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            stubbed.add(node.target.id)
        elif isinstance(node, ast.ClassDef):
            stubbed.add(node.name)
    missing = [n for n in dir(_native) if not n.startswith("__") and n not in stubbed]
    assert not missing, missing
    for cls in (_native.Crkr, _native.Dmp, _native._Task, _native.Board, _native.BoardServer):
        public = {n for n in vars(cls) if not n.startswith("__")}
        members = {n.split(".", 1)[1] for n in FUNCTIONS if n.startswith(cls.__name__ + ".")}
        assert public <= members, (cls.__name__, sorted(public - members))


def test_the_package_is_typed() -> None:
    assert STUB.with_name("py.typed").exists()
