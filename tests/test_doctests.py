"""Run the docstring examples of every module of the package, layer by layer."""

import doctest
import importlib
import pkgutil

import pytest

import cellsynth
import cellsynth.compiler
import cellsynth.hdl
import cellsynth.sim

# Each layer installs from its own folder, so the packages are walked one by one.
PACKAGES = (cellsynth, cellsynth.compiler, cellsynth.hdl, cellsynth.sim)
MODULES = sorted({
    info.name for package in PACKAGES
    for info in pkgutil.walk_packages(package.__path__, f"{package.__name__}.")
    if not info.name.endswith("__main__")
} | {package.__name__ for package in PACKAGES})


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
