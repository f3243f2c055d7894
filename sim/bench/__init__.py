"""cellsynth.sim.bench: ``cellsynth bench``, the backends and the machine measured side by
side in one run (its figures are the bench's output, docs/figures/bench/bench.md), and the
timings of the gate backend's own kernel. Not part of the simulation API."""

from ._bench import (
    TARGET_BYTES_PER_CELL,
    TARGET_GATE_RATE,
    bench_report,
    count_against_ppsim,
    end_to_end,
    run_bench,
    stimulus,
    stimulus_ports,
)
from ._large import LARGE_MAZES, large_mazes
from ._machine import compute_rate, exchange_rate, machine_scaling, stream_rate
from ._timing import step, time_block_evaluations, time_evaluations, word_operations

__all__ = ["run_bench", "bench_report", "end_to_end", "count_against_ppsim", "stimulus",
           "stimulus_ports", "TARGET_GATE_RATE", "TARGET_BYTES_PER_CELL", "machine_scaling",
           "compute_rate", "stream_rate", "exchange_rate", "step", "time_evaluations",
           "time_block_evaluations", "word_operations", "large_mazes", "LARGE_MAZES"]
