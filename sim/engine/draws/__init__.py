"""The harness's draws: the counter-based stream, and every draw a run makes of it
(initial states, physics, losses and detections, matchings and meetings)."""

from ._cells import (
    ONE,
    ExecutionPlan,
    bernoulli,
    execute,
    fields_of,
    initial_fields,
    initial_success,
    plan_execution,
)
from ._matching import (
    alive_ids,
    bucket_bits,
    buckets_of,
    match,
    meetings,
    pair_levels,
    pair_meets,
    random_pairs,
    round_keys,
    shuffle_buckets,
)
from ._stream import GAMMA, PURPOSES, below, bit, coin, draw, loop_keys, mix, subkey, uniform

__all__ = ["GAMMA", "PURPOSES", "mix", "draw", "uniform", "below", "bit", "coin", "subkey",
           "loop_keys", "initial_fields", "fields_of", "initial_success", "bernoulli",
           "ExecutionPlan", "plan_execution", "execute", "ONE", "alive_ids", "match", "bucket_bits",
           "buckets_of", "shuffle_buckets", "meetings", "pair_meets",
           "random_pairs", "pair_levels", "round_keys"]
