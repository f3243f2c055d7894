"""Shared fixtures: the bundled mazes, compiled once per session."""

import pytest

from cellsynth.compiler import compile_maze, load_maze


@pytest.fixture(scope="session", params=["two-path", "four-path", "circulatory"])
def bundled(request):
    """Each bundled maze, compiled."""
    return compile_maze(load_maze(request.param))


@pytest.fixture(scope="session")
def circulatory():
    return compile_maze(load_maze("circulatory"))

