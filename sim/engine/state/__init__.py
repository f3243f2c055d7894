"""Cells' states and a run's record: state words and their layout, bit-parallel lanes,
the history and how each loop's words are counted into it."""

from ._history import DENSE_BITS, LISTED, MAX_TALLY, History, Tally, most_common
from ._lanes import pack, unpack, words_for
from ._layout import WORD_BITS, StateLayout, States, key_value, state_dtype, words_to_keys
from ._record import HistoryBuilder, count_words

__all__ = ["States", "StateLayout", "state_dtype", "WORD_BITS", "key_value", "words_to_keys",
           "pack", "unpack", "words_for", "History", "Tally", "HistoryBuilder", "count_words",
           "most_common", "MAX_TALLY", "DENSE_BITS", "LISTED"]
