"""The type stubs describe the native module as it is."""

from __future__ import annotations

import ast
import pathlib

import flexrobot
from flexrobot import _core


def test_every_native_name_and_method_is_in_the_stub():
    tree = ast.parse((pathlib.Path(flexrobot.__file__).parent / "_core.pyi").read_text())
    top = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    native = {n for n in dir(_core) if not n.startswith("_") and callable(getattr(_core, n))}
    assert native <= top, f"missing from _core.pyi: {sorted(native - top)}"
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef) and hasattr(_core, n.name)):
        stubbed = {m.name for m in cls.body if isinstance(m, ast.FunctionDef)}
        real = {m for m in dir(getattr(_core, cls.name)) if not m.startswith("_")}
        assert real <= stubbed, f"{cls.name}: missing from the stub: {sorted(real - stubbed)}"
    assert (pathlib.Path(flexrobot.__file__).parent / "py.typed").exists()
