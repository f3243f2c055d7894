"""One ensemble over many partitions: in this process, or on a Dask cluster's workers
(docs/ensemble.md, "One ensemble over many workers")."""

from ._checkpoint import Checkpoint, run_identity
from ._dask import ActorPool, dask_client
from ._partition import Meetings, Partition, Piece, shares_of
from ._run import LocalPool, Pool, run_partitioned
from ._simulate import DISTRIBUTED_BACKENDS, check_distributed, simulate_distributed

__all__ = ["simulate_distributed", "check_distributed", "DISTRIBUTED_BACKENDS",
           "Partition", "Piece", "Meetings", "shares_of", "Pool", "LocalPool", "ActorPool",
           "dask_client", "run_partitioned", "Checkpoint", "run_identity"]
