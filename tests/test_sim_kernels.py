"""The gate backend's port transposes (64 cells a vector operation, the tail word cell by
cell) agree with numpy's bit packing on every size, tails included, for every integer
type they take; its exchange, straight or a share of the pairs a thread, on separate or
paired words, hands every cell its partner's word."""

import numba
import numpy as np
import pytest

from cellsynth.sim.engine.backends.gate import _exchange as _exchange
from cellsynth.sim.engine.backends.gate._exchange import (
    _paired,
    _shares,
    _straight,
    exchange_paired,
    exchange_rows,
    exchange_words,
    exchange_words_of,
    pair_array,
    paired_dtype,
)
from cellsynth.sim.engine.backends.gate._kernels import (
    PORT_BLOCK,
    drive_rows,
    pack_table,
    pack_values,
    pack_words,
    unpack_values,
)
from cellsynth.sim.engine.state._lanes import pack, unpack


def _rows(values: np.ndarray, bits: int) -> np.ndarray:
    """The reference: row j is bit j of every value, packed by numpy."""
    planes = (values.astype(np.uint64)[None, :] >> np.arange(bits, dtype=np.uint64)[:, None])
    return pack((planes & np.uint64(1)).astype(bool), len(values))


@pytest.mark.parametrize("cells", [1, 7, 8, 63, 64, 77, 1000, 4099, 16_385])
@pytest.mark.parametrize("dtype,bits", [(np.uint8, 1), (np.uint8, 3), (np.uint8, 8),
                                        (np.uint16, 9), (np.int64, 5), (np.uint64, 64)])
def test_transposes_match_numpys_bit_packing(cells, dtype, bits):
    rng = np.random.default_rng(cells * 100 + bits)
    words = -(-cells // 64)
    nets = rng.integers(0, 2**63, (70, words)).astype(np.uint64)
    ids = rng.choice(70, bits, replace=False).astype(np.int64)
    top = 2**bits if bits < 64 else 2**64
    values = rng.integers(0, top, cells, dtype=np.uint64).astype(dtype)
    packed = nets.copy()
    pack_values(packed, ids, np.ascontiguousarray(values), 0)
    assert np.array_equal(packed[ids], _rows(values, bits))
    untouched = np.setdiff1d(np.arange(70), ids)
    assert np.array_equal(packed[untouched], nets[untouched])
    back = np.empty(cells, dtype)
    unpack_values(packed, ids, back)
    assert np.array_equal(back, values)           # pack then unpack is the identity
    expected = (unpack(nets[ids], cells).astype(np.uint64)
                << np.arange(bits, dtype=np.uint64)[:, None]).sum(axis=0, dtype=np.uint64)
    unpack_values(nets, ids, back)
    assert np.array_equal(back, expected.astype(dtype))


@pytest.mark.parametrize("cells", [5, 64, 200, 4099])
@pytest.mark.parametrize("entries", [1, 6, 64])
def test_looked_up_packing_packs_the_looked_up_values(cells, entries):
    # Each row the OR of the cells whose index is an entry with that bit, one compare per
    # entry and word: the same rows as packing the looked-up values.
    rng = np.random.default_rng(cells + entries)
    nets = np.zeros((12, -(-cells // 64)), dtype=np.uint64)
    ids = np.arange(2, 9)
    table = rng.integers(0, 128, entries).astype(np.uint8)
    index = rng.integers(0, entries, cells).astype(np.uint8)
    pack_table(nets, ids, table, index)
    assert np.array_equal(nets[ids], _rows(table[index], 7))


@pytest.mark.parametrize("parts", [1, 2, 3, 5])
@pytest.mark.parametrize("cells", [10, 1001, 200_003])
@pytest.mark.parametrize("columns, ahead", [(True, 16), (False, 0)])
def test_the_exchange_writes_each_cell_its_partners_word(parts, cells, columns, ahead):
    # Straight through, or a share of the pairs a thread: each cell gets its partner's tx
    # word with rx_valid and listen above, whatever the number of parts, on separate words
    # or paired ones (tx low, rx high), the pairs as the columns of one array (the
    # matching's) or not, their lines prefetched or not.
    rng = np.random.default_rng(cells + parts)
    order = rng.permutation(cells).astype(np.int32)
    a, b = order[0:cells - 1:2], order[1:cells:2]             # one cell may meet no one
    if not columns:
        a, b = a.copy(), b.copy()
    pairs = pair_array(a, b)
    assert pairs.shape == (len(a), 2) and np.shares_memory(pairs, order) == columns
    tx = rng.integers(0, 128, cells).astype(np.uint8)
    listen = rng.random(len(a)) < 0.5
    expected = np.zeros(cells, dtype=np.uint16)
    expected[a] = tx[b] | 1 << 7 | np.where(listen, 2 << 7, 0)
    expected[b] = tx[a] | 1 << 7 | np.where(listen, 0, 2 << 7)
    valid, hear = np.uint64(1 << 7), np.uint64(2 << 7)
    separate = np.zeros(cells, dtype=np.uint16)
    paired = tx.astype(np.uint32)                         # rx in the high half, zero
    halves = paired.view(np.uint16)
    if parts == 1:
        _straight(tx, separate, pairs, listen, valid, hear, ahead)
        _paired(halves, pairs, listen, valid, hear, ahead)
    else:
        _shares(tx, separate, pairs, listen, valid, hear, ahead, parts, False)
        _shares(halves, halves, pairs, listen, valid, hear, ahead, parts, True)
    assert np.array_equal(separate, expected)
    assert np.array_equal(paired >> 16, expected) and np.array_equal(paired & 0xFFFF, tx)
    # The words as the gate backend makes them: the rx half's bits packed into rows.
    words = exchange_words_of(cells, 7, 10)
    assert words.paired and words.words.dtype == np.uint32 and words.first == 16
    words.words[:] = tx
    exchange_paired(words.words, a, b, listen, 7)
    nets = np.full((12, -(-cells // 64)), 0xAAAA, dtype=np.uint64)
    pack_values(nets, np.arange(1, 11), words.words, words.first)
    assert np.array_equal(nets[1:11], _rows(expected, 10)) and (nets[[0, 11]] == 0xAAAA).all()
    without = np.ones(cells, dtype=np.uint8)          # no rx_valid bit: listen just above
    exchange_words(tx, a, b, listen, without, 7, valid=False)
    assert np.array_equal(without, (expected & 0x7F) | (expected >> 8 << 7))


def test_words_are_paired_where_both_fit_in_half_a_word():
    # A half the narrowest type that holds both words; past 32 bits a half, separate words
    # (tx and a zeroed rx) that the exchange reads and writes apart.
    assert paired_dtype(8, 8) == np.uint16 and paired_dtype(9, 3) == np.uint32
    assert paired_dtype(17, 32) == np.uint64 and paired_dtype(33, 1) is None
    wide = exchange_words_of(70, 40, 42)
    assert not wide.paired and wide.src is wide.words and wide.dst is wide.got
    assert wide.words.dtype == wide.dst.dtype == np.uint64 and not wide.dst.any()
    assert wide.nbytes == 2 * 70 * 8 and exchange_words_of(70, 7, 8).nbytes == 2 * 70


def test_pairs_are_read_in_place_only_where_they_are_the_columns_of_one_array():
    ids = np.arange(11, dtype=np.int32)
    grid = np.arange(20, dtype=np.int64).reshape(10, 2)
    cases = [(ids[0:10:2], ids[1:10:2], True), (ids[1::2], ids[2::2], True),
             (grid[:, 0], grid[:, 1], True), (grid[1:, 0], grid[1:, 1], True),
             (ids[2::2], ids[1:10:2], False), (ids[0:10:4], ids[1:10:4], False),
             (ids[1::2], ids[0:10:2], False), (ids[0:10:2].copy(), ids[1:10:2], False)]
    for a, b, in_place in cases:
        pairs = pair_array(a, b)
        assert pairs.shape == (len(a), 2) and pairs.flags.c_contiguous
        assert np.array_equal(pairs[:, 0], a) and np.array_equal(pairs[:, 1], b)
        assert np.shares_memory(pairs, a.base if a.base is not None else a) == in_place


@pytest.mark.parametrize("words", [3, PORT_BLOCK, 5 * PORT_BLOCK + 7])
def test_drives_clear_then_set_whole_rows(words):
    # One block on one thread, or blocks on several: rows cleared, then rows set (a row in
    # both ends set), every other row untouched.
    rng = np.random.default_rng(words)
    nets = rng.integers(0, 2**63, (9, words)).astype(np.uint64)
    expected = nets.copy()
    clear, ones = np.array([1, 4, 6]), np.array([6, 2])
    expected[clear], expected[ones] = 0, np.uint64(2**64 - 1)
    drive_rows(nets, clear, ones)
    assert np.array_equal(nets, expected)


def test_the_exchange_takes_a_share_of_the_pairs_a_thread_from_share_least():
    # Below SHARE_LEAST pairs one thread takes them all (no thread is started); from it,
    # every thread numba has takes a share.
    def parts(cells):
        ids = np.arange(cells, dtype=np.int32)
        return _exchange.exchange_plan(ids[0::2], ids[1::2], np.zeros(cells // 2, bool),
                                       cells, 7).parts
    assert parts(2 * _exchange.SHARE_LEAST) == numba.get_num_threads()
    assert parts(2 * _exchange.SHARE_LEAST - 2) == 1


@pytest.mark.parametrize("bits", [64, 100, 130])
def test_words_past_64_bits_are_packed_limb_by_limb(bits):
    # Limbs most significant first; the port's top rows take the top limb's low bits.
    rng = np.random.default_rng(bits)
    cells, L = 777, -(-bits // 64)
    limbs = rng.integers(0, 1 << 63, size=(cells, L), dtype=np.uint64) * np.uint64(2) + \
        rng.integers(0, 2, size=(cells, L), dtype=np.uint64)
    nets = np.zeros((bits + 3, -(-cells // 64)), dtype=np.uint64)
    pack_words(nets, np.arange(3, bits + 3), limbs)
    for j in range(bits):
        limb = limbs[:, L - 1 - j // 64]
        assert np.array_equal(nets[3 + j], _rows(limb >> np.uint64(j % 64), 1)[0]), j


def test_wide_ports_are_exchanged_through_gathered_words():
    # 70 tx rows (two words a cell), pairs (0, 5) and (2, 3) meeting; cells 1 and 4 alone.
    rng = np.random.default_rng(1)
    cells, width = 6, 70
    tx_bits = rng.integers(0, 2, size=(width, cells)).astype(bool)
    nets = np.zeros((2 * width + 2, 1), dtype=np.uint64)
    nets[:width] = pack(tx_bits, cells)
    tx, rx = np.arange(width), np.arange(width, 2 * width)
    flags = np.array([2 * width, 2 * width + 1])
    exchange_rows(nets, cells, tx, rx, flags, np.array([0, 2]), np.array([5, 3]),
                  np.array([True, False]))
    got = unpack(nets[rx], cells)
    partner = [5, -1, 3, 2, -1, 0]
    for c, p in enumerate(partner):
        assert np.array_equal(got[:, c], tx_bits[:, p] if p >= 0 else np.zeros(width, bool))
    assert unpack(nets[flags], cells).tolist() == [[True, False, True, True, False, True],
                                                  [True, False, False, True, False, False]]


def test_kernels_are_cached_outside_the_package_and_leave_numbas_setting():
    # A cache beside the sources would sit inside an installed package and outlive an
    # uninstall; the setting is the process's, so it must read the same after.
    from pathlib import Path

    import cellsynth
    from cellsynth.sim.engine._jit import jit, kernel_cache_dir

    before = numba.config.CACHE_DIR

    @jit()
    def increment(x):  # pragma: no cover
        return x + 1

    assert increment(1) == 2 and numba.config.CACHE_DIR == before
    folder = kernel_cache_dir()
    if folder is None:
        pytest.skip("no writable cache folder here: numba's default stands")
    cached = Path(increment._cache._cache_path)
    assert cached.is_relative_to(folder)
    assert not cached.is_relative_to(Path(cellsynth.__file__).parent)


def test_each_optimization_level_is_cached_in_a_folder_of_its_own(monkeypatch, tmp_path):
    # Numba's cache index does not record NUMBA_OPT: kernels the fast tier compiles at -O1
    # would otherwise be loaded, and run slower, by a user's next run at the default -O3.
    from numba.core.config import _OptLevel

    from cellsynth.sim.engine import _jit
    from cellsynth.sim.engine._jit import kernel_cache_dir

    monkeypatch.setattr(_jit, "SERIAL", False)
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    folders = {}
    for level in (0, 1, 3, "max"):
        monkeypatch.setattr(numba.config, "OPT", _OptLevel(level))
        folders[level] = kernel_cache_dir.__wrapped__()
    assert {level: f.name for level, f in folders.items()} == {
        0: "numba-O0", 1: "numba-O1", 3: "numba", "max": "numba-Omax"}
    assert all(f.parent == tmp_path / "cellsynth" and f.is_dir() for f in folders.values())


def test_kernels_without_threads_are_cached_in_a_folder_of_their_own(monkeypatch, tmp_path):
    # Nor does it record parallel=False: a serial kernel (the fast tier's) loaded by a
    # user's run would never start its threads.
    from numba.core.config import _OptLevel

    from cellsynth.sim.engine import _jit

    monkeypatch.setattr(_jit, "SERIAL", True)
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    names = []
    for level in (1, 3):
        monkeypatch.setattr(numba.config, "OPT", _OptLevel(level))
        names.append(_jit.kernel_cache_dir.__wrapped__().name)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "mine"))
    assert names == ["numba-O1-serial", "numba-serial"]
    assert _jit.kernel_cache_dir.__wrapped__() == tmp_path / "mine" / "serial"


def test_a_shared_kernel_without_threads_is_one_compiled_function(monkeypatch):
    from cellsynth.sim.engine import _jit

    def total(x, parts):  # pragma: no cover
        acc = 0
        for i in numba.prange(len(x)):
            acc += x[i]
        return acc

    monkeypatch.setattr(_jit, "SERIAL", True)
    kernel = _jit.shared(total)
    assert kernel.parallel is kernel.alone and not kernel.alone.targetoptions.get("parallel")
    assert kernel(np.arange(5), 2) == kernel(np.arange(5), 1) == 10
    monkeypatch.setattr(_jit, "SERIAL", False)
    assert _jit.shared(total).parallel.targetoptions["parallel"]


@pytest.mark.slow
def test_another_level_loads_what_the_default_level_compiled(tmp_path):
    # The fast tier (-O1, serial) reads the kernels an earlier run compiled at -O3, and
    # writes only its own folder: two processes, as a user's run and then the tests would
    # be.
    import os
    import subprocess
    import sys

    script = ("import sys, numpy as np\n"
              "from cellsynth.sim.engine.walks._nodes import _distinct, distinct_sets\n"
              "distinct_sets(np.array([[4], [1], [4]], dtype=np.uint64))\n"
              "print(sum(_distinct._cache_hits.values()), sum(_distinct._cache_misses.values()))")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_OPT", "NUMBA_CACHE_DIR", "CELLSYNTH_SERIAL_KERNELS")}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    counts = {}
    for level, serial in (("3", "0"), ("1", "1")):
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env={**env, "NUMBA_OPT": level, "CELLSYNTH_SERIAL_KERNELS": serial},
                             check=True).stdout.split()
        counts.setdefault(level, []).append(out)
    assert counts == {"3": [["0", "1"]], "1": [["1", "0"]]}
    assert not list((tmp_path / "cellsynth").glob("numba-O1*/*/*_distinct*"))
