"""Shared fixtures (the bundled mazes, compiled once per session) and the two tiers.

``python -m pytest`` runs the fast tier: every module and every backend on small cases, on
every core (``pyproject.toml``'s ``addopts``; ``-n 0`` for one process).
``--runslow`` adds the full tier, the tests marked ``slow`` (the whole golden grid,
whole-chain runs, statistical rates, measured resources, Verilator builds, Dask), and runs
the property tests at full strength and the tests marked ``threads``;
``-m "slow or hypothesis or threads" --runslow`` runs what the fast tier left out or ran
lightly, as ``.ci/run`` does after the fast one.

The fast tier compiles the kernels at LLVM's ``-O1`` (``NUMBA_OPT=1``, unless set) and
without threads (``CELLSYNTH_SERIAL_KERNELS=1``, unless set), into a cache folder of its
own (what a run compiled at ``-O3`` is loaded from the default one): it checks what they
compute, not how fast, and on a fresh machine compiling them at numba's default ``-O3``,
each threaded loop a second function, takes longer than the tests. Results do not depend
on threads, so the tests that run on several threads check that in the full tier. The
full tier keeps numba's defaults, so what users run is tested too.
"""

import os
import sys

import pytest
from hypothesis import HealthCheck, settings

from cellsynth.compiler import compile_maze, load_maze

# Property tests draw few examples in the fast tier and many in the full one; a test that
# needs a count of its own scales it by ``examples(n)``.
settings.register_profile("fast", max_examples=20, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("full", max_examples=150, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the full tier (tests marked slow), property tests at "
                          "full strength")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: the full tier, run with --runslow")
    config.addinivalue_line("markers", "threads: runs kernels on several threads (skipped "
                                       "where they are compiled without them)")
    if not config.getoption("--runslow"):
        # Before the first kernel is made (xdist's workers inherit the settings).
        if "NUMBA_OPT" not in os.environ:
            os.environ["NUMBA_OPT"] = "1"
            if "numba" in sys.modules:
                sys.modules["numba"].core.config.reload_config()
        os.environ.setdefault("CELLSYNTH_SERIAL_KERNELS", "1")
    settings.load_profile("full" if config.getoption("--runslow") else "fast")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="full tier: run with --runslow")
    from cellsynth.sim.engine._jit import SERIAL as serial  # (read now: set above)
    alone = pytest.mark.skip(reason="kernels compiled without threads here: run with "
                                    "--runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
        elif serial and "threads" in item.keywords:
            item.add_marker(alone)


@pytest.fixture(autouse=True)
def _commands_quiet_however_long(monkeypatch):
    # A command run in a test's process prints progress lines once it has run 2 s, which a
    # loaded machine (the tiers run a test a core) reaches at random: a test that a command
    # fails in one line would then pass or fail by the machine's speed. Tests of the lines
    # set the delay themselves.
    from cellsynth._options import ProgressBar

    monkeypatch.setattr(ProgressBar, "QUIET_SECONDS", float("inf"))


@pytest.fixture(scope="session", params=["two-path", "four-path", "circulatory"])
def bundled(request):
    """Each bundled maze, compiled."""
    return compile_maze(load_maze(request.param))


@pytest.fixture(scope="session")
def circulatory():
    return compile_maze(load_maze("circulatory"))
