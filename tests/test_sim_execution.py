"""How a run uses the machine (sim/engine/_execution.py): threads from the CPUs free to the
process, never changing a history."""

import os

import pytest

from cellsynth.cli import main
from cellsynth.sim import Execution, ScenarioError
from cellsynth.sim.engine._execution import available_cpus

AFFINITY = len(os.sched_getaffinity(0))


@pytest.mark.parametrize("files, cpus", [
    ({"cpu.max": "150000 100000\n"}, 1),                # 1.5 CPUs: one whole thread
    ({"cpu.max": "max 100000\n"}, AFFINITY),            # no quota
    ({"cpu/cpu.cfs_quota_us": "100000\n", "cpu/cpu.cfs_period_us": "100000\n"}, 1),
    ({"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"}, AFFINITY),
    ({}, AFFINITY),                                     # no cgroup files at all
])
def test_threads_follow_the_affinity_within_the_cgroup_quota(tmp_path, files, cpus):
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert available_cpus(tmp_path) == min(cpus, AFFINITY)


def test_the_environment_variable_sets_the_default(monkeypatch):
    monkeypatch.setenv("CELLSYNTH_THREADS", "1")
    assert Execution().threads_for(10**8) == 1
    monkeypatch.setenv("CELLSYNTH_THREADS", "0")
    with pytest.raises(ScenarioError, match=r"^CELLSYNTH_THREADS is '0', not a positive"):
        Execution().threads_for(10**8)


def test_threads_option_reaches_the_run(capsys, monkeypatch):
    import cellsynth._simulation as command
    seen = []
    real = command.sim.simulator

    def spy(name, **options):
        seen.append(options["execution"])
        return real(name, **options)

    monkeypatch.setattr(command.sim, "simulator", spy)
    assert main(["simulate", "two-path", "--cells", "100", "--loops", "1", "--threads",
                 "1"]) == 0
    assert main(["simulate", "two-path", "--cells", "100", "--loops", "1"]) == 0
    assert seen == [Execution(threads=1), Execution()]
