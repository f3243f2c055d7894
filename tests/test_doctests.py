"""Run the docstring examples of every module of the three packages."""

import doctest
import importlib
import pkgutil

import pytest

import cellsynth.compiler
import cellsynth.hdl
import cellsynth.sim

MODULES = sorted(
    f"{package.__name__}.{info.name}"
    for package in (cellsynth.compiler, cellsynth.hdl, cellsynth.sim)
    for info in pkgutil.iter_modules(package.__path__)
    if info.name not in ("__main__",)
) + ["cellsynth.compiler", "cellsynth.hdl", "cellsynth.sim"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
