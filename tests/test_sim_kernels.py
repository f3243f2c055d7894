"""The gate backend's port transposes: the byte paths (eight cells a multiply or a table
look-up) agree with the cell-by-cell ones on every size, tails included."""

import numpy as np
import pytest

from cellsynth.sim.engine._kernels import (
    _pack_values,
    _unpack_values,
    pack_lookup,
    pack_values,
    unpack_values,
)


@pytest.mark.parametrize("cells", [1, 7, 8, 63, 64, 77, 1000, 4099])
@pytest.mark.parametrize("bits", [1, 3, 8])
def test_byte_transposes_match_the_cell_by_cell_ones(cells, bits):
    rng = np.random.default_rng(cells * 10 + bits)
    words = -(-cells // 64)
    nets = rng.integers(0, 2**63, (30, words)).astype(np.uint64)
    ids = rng.choice(30, bits, replace=False).astype(np.int64)
    fast, slow = np.empty(cells, np.uint8), np.empty(cells, np.uint8)
    unpack_values(nets, ids, fast)
    _unpack_values(nets, ids, slow)
    assert np.array_equal(fast, slow)
    values = rng.integers(0, 1 << bits, cells).astype(np.uint8)
    a, b = nets.copy(), nets.copy()
    pack_values(a, ids, values)
    _pack_values(b, ids, values)
    assert np.array_equal(a, b)
    table = rng.integers(0, 1 << bits, 5).astype(np.uint8)
    index = rng.integers(0, 5, cells).astype(np.uint8)
    c = nets.copy()
    pack_lookup(c, ids, table, index)
    _pack_values(b, ids, table[index])
    assert np.array_equal(c, b)
    back = np.empty(cells, np.uint8)
    unpack_values(a, ids, back)
    assert np.array_equal(back, values)          # pack then unpack is the identity
