"""The package documents itself: every public name has a numpy-style docstring, and
every example in it runs as written."""

from __future__ import annotations

import doctest
import importlib
import inspect

import matplotlib.pyplot as plt
import pytest

MODULES = [
    "flexrobot",
    "flexrobot.data",
    "flexrobot.errors",
    "flexrobot.estimation",
    "flexrobot._estimates",
    "flexrobot.simulation",
    "flexrobot.tuning",
    "flexrobot.identification",
    "flexrobot.studies",
    "flexrobot.plots",
    "flexrobot.cli",
    "flexrobot.reproduce",
    "flexrobot.reproduce_six",
    "flexrobot.reproduce_identification",
    "flexrobot.study_engine",
    "flexrobot.study_engine.spec",
    "flexrobot.study_engine.design",
    "flexrobot.study_engine.task",
    "flexrobot.study_engine.runner",
    "flexrobot.study_engine.analysis",
]


def public_objects():
    """(qualified name, object) of every public function, class, method and property
    defined in the package's Python modules (the native ones have their stub)."""
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if getattr(obj, "__module__", None) != modname:
                continue  # re-exported or a constant
            if inspect.isfunction(obj):
                yield f"{modname}.{name}", obj
            elif inspect.isclass(obj):
                yield f"{modname}.{name}", obj
                for attr, member in vars(obj).items():
                    if attr.startswith("_") and attr != "__call__":
                        continue
                    if inspect.isfunction(member) or isinstance(member, (property, classmethod, staticmethod)):
                        yield f"{modname}.{name}.{attr}", member


def takes_parameters(obj) -> bool:
    fn = obj.__func__ if isinstance(obj, (classmethod, staticmethod)) else obj
    params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
    return bool(params)


@pytest.mark.parametrize("modname", MODULES)
def test_every_module_declares_all(modname):
    mod = importlib.import_module(modname)
    assert mod.__doc__, f"{modname} has no module docstring"
    assert isinstance(mod.__all__, list) and mod.__all__, f"{modname} has no __all__"
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"{modname}.__all__ names what it lacks: {missing}"


@pytest.mark.parametrize("modname", MODULES)
def test_every_public_function_and_class_is_in_all(modname):
    mod = importlib.import_module(modname)
    left_out = [
        name for name, obj in vars(mod).items()
        if not name.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
        and getattr(obj, "__module__", None) == modname and name not in mod.__all__
    ]
    assert not left_out, f"{modname} defines public names that its __all__ leaves out: {left_out}"


def test_the_package_namespace_has_no_stray_names():
    import subprocess
    import sys

    import flexrobot

    stray = [n for n in vars(flexrobot) if not n.startswith("_") and n not in flexrobot.__all__
             and not inspect.ismodule(getattr(flexrobot, n))]
    assert not stray, f"flexrobot exposes names outside its __all__: {stray}"
    # in a fresh interpreter: the plots and reports load on first use, not at import
    code = (
        "import sys, flexrobot\n"
        "assert 'flexrobot.plots' not in sys.modules and 'flexrobot.reproduce' not in sys.modules\n"
        "assert callable(flexrobot.plots.plot_path) and callable(flexrobot.reproduce.run)\n"
        "assert 'flexrobot.plots' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("qualname, obj", list(public_objects()), ids=lambda v: v if isinstance(v, str) else "")
def test_every_public_name_has_a_numpy_docstring(qualname, obj):
    target = obj.fget if isinstance(obj, property) else obj
    doc = inspect.getdoc(target)
    assert doc, f"{qualname} has no docstring"
    lines = doc.splitlines()
    assert len(lines) == 1 or not lines[1].strip(), f"{qualname}: the summary is not one line"
    if isinstance(obj, property):
        return
    if inspect.isclass(obj):
        if not issubclass(obj, Exception) and takes_parameters(obj.__init__):
            # a class one builds documents its Parameters; a result class its Attributes
            assert "Parameters\n----------" in doc or "Attributes\n----------" in doc, f"{qualname}: no Parameters or Attributes section"
        return
    if takes_parameters(obj):
        assert "Parameters\n----------" in doc, f"{qualname}: no Parameters section"
    fn = obj.__func__ if isinstance(obj, (classmethod, staticmethod)) else obj
    returns = inspect.signature(fn).return_annotation
    if returns not in ("None", None, inspect.Signature.empty):
        assert "Returns\n-------" in doc, f"{qualname}: no Returns section"


def test_every_public_signature_is_annotated():
    for qualname, obj in public_objects():
        if isinstance(obj, property):
            obj = obj.fget
        elif isinstance(obj, (classmethod, staticmethod)):
            obj = obj.__func__
        elif inspect.isclass(obj):
            if issubclass(obj, Exception):
                continue
            obj = obj.__init__
        sig = inspect.signature(obj)
        bare = [p.name for p in sig.parameters.values() if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty]
        assert not bare, f"{qualname}: parameters without a type hint: {bare}"
        assert sig.return_annotation is not inspect.Signature.empty, f"{qualname}: no return type hint"


@pytest.mark.parametrize("modname", MODULES)
def test_examples_run_as_written(modname):
    mod = importlib.import_module(modname)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    try:
        for test in finder.find(mod, modname):
            runner.run(test)
    finally:
        plt.close("all")
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {modname} failed (see above)"
