"""Cells' states (docs/mazes.md): field codes and success bits, and the words they spell.

The backend protocol's unit is :class:`States`: for each of M cells its I field
codes and its S success bits, as cell-major arrays of shape (M, I) and (M, S). The
success register holds F success fields (I, or 1 under the ``whole`` and ``teach``
encounter rules), each one bit, or t bits where the cell has a timer (S = F·t; field c's
bits are columns c·t to c·t + t − 1, the most significant first). Nothing in
it grows with 2^B, so a maze of hundreds of intersections costs a few hundred
bytes a cell. Reports name a state by its **state word** (policy word, then the
success bits); :class:`StateLayout` converts, computed once per maze:

- :meth:`~StateLayout.words` and :meth:`~StateLayout.from_words`: state words as
  unsigned integers, for B <= 64;
- :meth:`~StateLayout.limbs` and :meth:`~StateLayout.planes`: state words of any B as
  64-bit limbs a cell, or as bit planes over the cells;
- :meth:`~StateLayout.bits` and :meth:`~StateLayout.from_bits`: the B bits of
  every word, column 0 the most significant (how the harness draws flips);
- :meth:`~StateLayout.keys`: every word as ⌈B/8⌉ big-endian bytes, right-aligned,
  so that comparing keys byte by byte compares the words as numbers (histories
  count states of any B by their keys).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from .._errors import ScenarioError
from .._jit import jit
from ._transpose import limbs_to_rows

__all__ = ["States", "StateLayout", "state_dtype", "WORD_BITS", "key_value", "words_to_keys"]

#: States up to this many bits also have integer words (:meth:`StateLayout.words`).
WORD_BITS = 64


class States(NamedTuple):
    """Field codes (M, I), unsigned, and success bits (M, S), bool, of M cells."""

    fields: np.ndarray
    success: np.ndarray

    @property
    def cells(self) -> int:
        return len(self.fields)

    def copy(self) -> States:
        return States(self.fields.copy(), self.success.copy())


_UNSIGNED = {w: np.dtype(f"uint{w}") for w in (8, 16, 32, 64)}


def state_dtype(bits: int) -> np.dtype:
    """The narrowest unsigned integer type holding ``bits`` bits."""
    for width in (8, 16, 32, 64):
        if bits <= width:
            return _UNSIGNED[width]
    raise ScenarioError(f"A value of {bits} bits does not fit a 64-bit word")


class StateLayout:
    """Where each field and success bit of ``compiled`` sits in a state word.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> layout = StateLayout(compile_maze(load_maze("circulatory")))
    >>> s = layout.from_words(np.array([0b1010111], dtype=np.uint64))
    >>> s.fields.tolist(), s.success.tolist(), layout.words(s).tolist()
    ([[5, 1]], [[True, True]], [87])
    >>> layout.keys(s).tolist()
    [[87]]
    """

    def __init__(self, compiled: CompiledMaze) -> None:
        self.I, self.S, self.B = compiled.I, compiled.success_bits, compiled.B
        #: Success fields, and each one's bits (1 without a timer); a timer's full count.
        self.F, self.t, self.timer = compiled.success_fields, compiled.timer_bits, compiled.timer
        #: For each field, the success column it reads (compiled.success_columns).
        self.columns = np.array(compiled.success_columns, dtype=np.int64)
        self.widths = [i.bits for i in compiled.intersections]
        self.radix = np.array([i.P for i in compiled.intersections], dtype=np.int64)
        #: Bit position of each field's least significant bit in the state word.
        self.shifts = [self.S + i.lsb for i in compiled.intersections]
        self.field_dtype = state_dtype(max(self.widths, default=1))
        self.key_bytes = max(1, -(-self.B // 8))
        # Policy-word columns (most significant first): their field and bit within it.
        self._field_of = np.repeat(np.arange(self.I), self.widths)
        self._bit_of = np.concatenate([np.arange(w - 1, -1, -1) for w in self.widths]
                                      or [np.zeros(0, dtype=np.int64)]).astype(np.int64)
        self._starts = np.concatenate([[0], np.cumsum(self.widths)[:-1]]).astype(np.int64)

    def empty(self, cells: int) -> States:
        """M cells with every field and success bit 0."""
        return States(np.zeros((cells, self.I), dtype=self.field_dtype),
                      np.zeros((cells, self.S), dtype=bool))

    def coerce(self, states: States) -> States:
        """``states`` as arrays of this layout's types and shapes (checked): the same
        arrays where they are (the backends read them; the model copies what it keeps)."""
        fields = np.asarray(states.fields)
        success = np.asarray(states.success, dtype=bool)
        if (fields.ndim != 2 or fields.shape[1] != self.I
                or success.shape != (len(fields), self.S)):
            raise ScenarioError(f"States need fields of shape (cells, {self.I}) and success "
                                f"bits of shape (cells, {self.S}), not {fields.shape} and "
                                f"{success.shape}")
        return States(fields.astype(self.field_dtype, copy=False), success)

    def words(self, states: States, dtype: np.dtype | type = np.uint64) -> np.ndarray:
        """Every cell's state word (B <= 64), as ``dtype`` (uint64 unless narrower is asked
        for), in one compiled pass."""
        if self.B > WORD_BITS:
            raise ScenarioError(f"A state of B = {self.B} bits has no integer word; "
                                f"use its key")
        out = np.empty(states.cells, dtype=dtype)       # the one limb of :meth:`limbs`
        _limbs(out.reshape(-1, 1), np.asarray(states.fields),
               np.asarray(states.success, dtype=bool),
               np.array(self.shifts, dtype=np.int64).reshape(-1),
               np.array(self.widths, dtype=np.int64).reshape(-1))
        return out

    def limbs(self, states: States) -> np.ndarray:
        """(M, ⌈B/64⌉) uint64: every state word as 64-bit limbs, the most significant
        first, so that rows compare as the words do (any B), in one compiled pass.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> layout = StateLayout(compile_maze(load_maze("circulatory")))
        >>> limbs = layout.limbs(layout.from_words(np.array([0b1010111], dtype=np.uint64)))
        >>> limbs.tolist(), layout.policy_limbs(limbs).tolist()
        ([[87]], [[21]])
        """
        out = np.empty((states.cells, max(1, -(-self.B // 64))), dtype=np.uint64)
        _limbs(out, np.asarray(states.fields), np.asarray(states.success, dtype=bool),
               np.array(self.shifts, dtype=np.int64).reshape(-1),
               np.array(self.widths, dtype=np.int64).reshape(-1))
        return out

    def planes(self, states: States) -> np.ndarray:
        """(B, ⌈M/64⌉) uint64: every state word as bit planes, row j bit j of every cell's
        word (the least significant first), 64 cells a lane word (:mod:`._lanes`).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> layout = StateLayout(compile_maze(load_maze("two-path")))
        >>> layout.planes(layout.from_words(np.array([0b10, 0b11]))).ravel().tolist()
        [2, 3]
        """
        planes = np.zeros((self.B, -(-states.cells // 64)), dtype=np.uint64)
        limbs_to_rows(planes, np.arange(self.B, dtype=np.int64), self.limbs(states))
        return planes

    def policy_limbs(self, limbs: np.ndarray) -> np.ndarray:
        """The policy words of state words given as :meth:`limbs`: each shifted right by
        the S success bits, in ⌈policy bits/64⌉ limbs."""
        n, W = limbs.shape
        out = np.zeros((n, max(1, -(-len(self._field_of) // 64))), dtype=np.uint64)
        q, r = divmod(self.S, 64)
        for i in range(out.shape[1]):                 # limb i from the least significant
            if i + q < W:
                out[:, -1 - i] = limbs[:, W - 1 - i - q] >> np.uint64(r)
            if r and i + q + 1 < W:
                out[:, -1 - i] |= limbs[:, W - 2 - i - q] << np.uint64(64 - r)
        return out

    def from_words(self, words: np.ndarray) -> States:
        """The states whose words are ``words`` (B <= 64), in one compiled pass."""
        words = np.asarray(words)
        if words.dtype.kind != "u":
            words = words.astype(np.uint64)
        states = self.empty(len(words))
        _from_words(states.fields, states.success.view(np.uint8), words,
                    np.array(self.shifts, dtype=np.int64).reshape(-1),
                    np.array(self.widths, dtype=np.int64).reshape(-1))
        return states

    def credit_columns(self, credit: np.ndarray) -> np.ndarray:
        """(n, F) bool: credit rows over the I intersections laid out as the success fields
        (under ``whole`` and ``teach``, any credit sets the one field)."""
        if self.F == self.I:
            return credit
        out = np.zeros((len(credit), self.F), dtype=bool)
        for c in range(self.F):
            out[:, c] = credit[:, self.columns == c].any(axis=1)
        return out

    def timers(self, success: np.ndarray) -> np.ndarray:
        """(M, F) int64: each success field's value (its bit, or its timer's count) of the
        success bits ``success`` (M, S).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> layout = StateLayout(compile_maze(load_maze("circulatory")).with_timer(5))
        >>> layout.timers(np.array([[0, 1, 1, 1, 0, 0]], dtype=bool)).tolist()
        [[3, 4]]
        """
        weights = np.int64(1) << np.arange(self.t - 1, -1, -1, dtype=np.int64)
        return np.asarray(success, dtype=np.int64).reshape(len(success), self.F, self.t) @ weights

    def from_timers(self, timers: np.ndarray) -> np.ndarray:
        """(M, S) bool: the success bits of success fields ``timers`` (M, F)."""
        shifts = np.arange(self.t - 1, -1, -1, dtype=np.int64)
        bits = (np.asarray(timers, dtype=np.int64)[:, :, None] >> shifts) & 1
        return bits.reshape(len(timers), self.S).astype(bool)

    def successful(self, success: np.ndarray) -> np.ndarray:
        """(M, F) bool: which success fields are set (a timer: not at 0)."""
        if self.t == 1:
            return np.asarray(success, dtype=bool)
        fields = np.asarray(success, dtype=bool).reshape(len(success), self.F, self.t)
        return np.asarray(fields.any(axis=2))

    def loaded(self, set_: np.ndarray) -> np.ndarray:
        """(M, S) bool: the success bits of fields set where ``set_`` (M, F) is: a bit, or a
        timer loaded with its full count (how a detection leaves it)."""
        if self.t == 1:
            return np.asarray(set_, dtype=bool)
        return self.from_timers(np.where(set_, self.timer, 0))

    def bits(self, states: States) -> np.ndarray:
        """(M, B) bool: the bits of every state word, column 0 the most significant."""
        policy = (states.fields[:, self._field_of] >> self._bit_of.astype(self.field_dtype)) & 1
        return np.concatenate([policy.astype(bool), states.success], axis=1)

    def from_bits(self, bits: np.ndarray) -> States:
        """The states whose word bits are ``bits`` (as :meth:`bits` gives them)."""
        pw = len(self._field_of)
        weighted = bits[:, :pw].astype(np.int64) << self._bit_of
        fields = (np.add.reduceat(weighted, self._starts, axis=1) if self.I else
                  np.zeros((len(bits), 0), dtype=np.int64))
        return States(fields.astype(self.field_dtype), bits[:, pw:].astype(bool).copy())

    def keys(self, states: States) -> np.ndarray:
        """(M, ⌈B/8⌉) uint8: every state word as big-endian bytes, right-aligned."""
        if self.B <= WORD_BITS:
            return words_to_keys(self.words(states), self.key_bytes)
        bits = self.bits(states)
        pad = np.zeros((len(bits), 8 * self.key_bytes - self.B), dtype=bool)
        return np.packbits(np.concatenate([pad, bits], axis=1), axis=1)

    def policy_keys(self, states: States) -> np.ndarray:
        """(M, ⌈policy bits/8⌉) uint8: every policy word as big-endian bytes."""
        pw = len(self._field_of)
        nbytes = max(1, -(-pw // 8))
        bits = self.bits(states)[:, :pw]
        pad = np.zeros((len(bits), 8 * nbytes - pw), dtype=bool)
        return np.packbits(np.concatenate([pad, bits], axis=1), axis=1)

    def policy_fields(self, keys: np.ndarray) -> np.ndarray:
        """(n, I) field codes of the policy words whose keys are ``keys``
        (:meth:`policy_keys`)."""
        pw = len(self._field_of)
        bits = np.unpackbits(np.asarray(keys, dtype=np.uint8), axis=1)[:, -pw:] if pw else \
            np.zeros((len(keys), 0), dtype=np.uint8)
        success = np.zeros((len(keys), self.S), dtype=bool)
        return self.from_bits(np.concatenate([bits.astype(bool), success], axis=1)).fields


def words_to_keys(words: np.ndarray, nbytes: int) -> np.ndarray:
    """uint64 words as (n, nbytes) big-endian byte rows (the low ``nbytes`` bytes)."""
    raw = np.asarray(words, dtype=">u8").view(np.uint8).reshape(-1, 8)
    return np.ascontiguousarray(raw[:, 8 - nbytes:])


def key_value(key: np.ndarray) -> int:
    """The word a key row spells, as a Python integer (any size)."""
    return int.from_bytes(bytes(np.asarray(key, dtype=np.uint8)), "big")


@jit(parallel=True)
def _from_words(fields, success, words, shifts, widths):  # pragma: no cover
    """Field k of word c at bit ``shifts[k]``, ``widths[k]`` bits; success column j at bit
    S − 1 − j."""
    S = success.shape[1]
    for c in numba.prange(len(words)):
        w = np.uint64(words[c])
        for k in range(len(shifts)):
            fields[c, k] = (w >> np.uint64(shifts[k])) & ((np.uint64(1) << np.uint64(
                widths[k])) - np.uint64(1))
        for j in range(S):
            success[c, j] = np.uint8((w >> np.uint64(S - 1 - j)) & np.uint64(1))


@jit(parallel=True)
def _limbs(out, fields, success, shifts, widths):  # pragma: no cover
    """Every cell's word as limbs (most significant first; ``out`` of any unsigned type wide
    enough): field k at bit ``shifts[k]``, success column j at S − 1 − j."""
    block = 1 << 8
    for blk in numba.prange((len(out) + block - 1) // block):
        lo, hi = blk * block, min(len(out), (blk + 1) * block)
        _limbs_block(out[lo:hi], fields[lo:hi], success[lo:hi], shifts, widths)


@jit()
def _limbs_block(out, fields, success, shifts, widths):  # pragma: no cover
    # Limb by limb into a row of the block's cells, field by field, so that each pass's
    # shift is fixed and its loop over cells vectorizes: bit p of the word is bit p mod 64
    # of limb W − 1 − p // 64, and a field may straddle two limbs.
    W, S = out.shape[1], success.shape[1]
    word = np.empty(len(out), dtype=np.uint64)
    for at in range(W):
        low = 64 * (W - 1 - at)                      # the limb's lowest bit in the word
        word[:] = 0
        for k in range(len(shifts)):
            p = shifts[k] - low
            if p >= 64 or p + widths[k] <= 0:
                continue
            if p >= 0:
                r = np.uint64(p)
                for c in range(len(out)):
                    word[c] |= np.uint64(fields[c, k]) << r
            else:                                     # its high bits, from the limb below
                r = np.uint64(-p)
                for c in range(len(out)):
                    word[c] |= np.uint64(fields[c, k]) >> r
        for j in range(S):
            p = S - 1 - j - low
            if 0 <= p < 64:
                r = np.uint64(p)
                for c in range(len(out)):
                    word[c] |= np.uint64(success[c, j]) << r
        for c in range(len(out)):
            out[c, at] = word[c]
