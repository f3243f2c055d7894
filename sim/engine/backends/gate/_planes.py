"""Bit planes of 64 cells in one vector operation: numba intrinsics written in LLVM IR.

A lane word holds one bit of 64 cells (:mod:`~cellsynth.sim.engine.state._lanes`); a
port's value per cell is an integer. Moving between the two is a transpose, which scalar
code does bit by bit. In LLVM's vector IR it is a few instructions on 64 values at once,
with no target-specific intrinsic: a vector compare yields 64 flags, and 64 flags bitcast to
an ``i64`` are a lane word (on AVX-512, ``vptestmb``; on AVX2 or NEON, LLVM lowers the
same IR to what those have). So:

- :func:`plane`: bit j of the 64 values ``values[64w : 64w + 64]`` as a lane word;
- :func:`equal`: which of those 64 values equal e, as a lane word;
- :func:`spread`: a lane word's 64 bits ORed, shifted to bit j, into those 64 values.

Each takes an array of any integer type (the vector's element), the word number w and
reads or writes the 64 elements from 64w; the caller keeps 64w + 64 within the array
(the tail word of an ensemble whose size is no multiple of 64 takes scalar code).
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["plane", "equal", "spread"]

_I32, _I64 = ir.IntType(32), ir.IntType(64)
_FLAGS = ir.VectorType(ir.IntType(1), 64)


def _vector(signature) -> ir.VectorType:
    """<64 x iN> for the element type of the signature's first argument (the array)."""
    return ir.VectorType(ir.IntType(signature.args[0].dtype.bitwidth), 64)


def _pointer(context, builder, signature, args, vty: ir.VectorType):
    """A pointer to the 64 elements from 64·w of the array ``args[0]``."""
    array = context.make_array(signature.args[0])(context, builder, args[0])
    first = builder.mul(args[1], ir.Constant(_I64, 64))
    return builder.bitcast(builder.gep(array.data, [first]), vty.as_pointer())


def _splat(builder, value, vty: ir.VectorType):
    """``value`` (an integer, truncated or extended to the element) in every element."""
    element = vty.element
    if value.type.width > element.width:
        value = builder.trunc(value, element)
    elif value.type.width < element.width:
        value = builder.zext(value, element)
    undef = ir.Constant(vty, ir.Undefined)
    one = builder.insert_element(undef, value, ir.Constant(_I32, 0))
    return builder.shuffle_vector(one, undef, ir.Constant(ir.VectorType(_I32, 64), [0] * 64))


def _integer_array(array) -> bool:
    """Whether ``array`` is one the intrinsics take: integers, C-contiguous (a vector load
    reads 64 adjacent elements)."""
    return (isinstance(array, types.Array) and isinstance(array.dtype, types.Integer)
            and array.layout == "C")


def _word_of(flags_of):
    """An intrinsic (values, w, x) -> uint64 whose bit c is ``flags_of(builder, vector,
    x, vty)``'s flag c, for the 64 values from ``values[64w]``."""
    def typer(typingctx, values, w, x):
        if not _integer_array(values):
            return None

        def codegen(context, builder, signature, args):
            vty = _vector(signature)
            vector = builder.load(_pointer(context, builder, signature, args, vty), align=1)
            return builder.bitcast(flags_of(builder, vector, args[2], vty), _I64)
        return types.uint64(values, types.int64, types.int64), codegen
    typer.__name__ = typer.__qualname__ = f"word_of{flags_of.__name__}"
    return typer


def _bit_set(builder, vector, j, vty):
    """Bit ``j`` of every value."""
    bit = builder.shl(ir.Constant(vty, [1] * 64), _splat(builder, j, vty))
    return builder.icmp_unsigned("!=", builder.and_(vector, bit), ir.Constant(vty, [0] * 64))


def _equal_to(builder, vector, e, vty):
    """Every value equal to ``e``."""
    return builder.icmp_unsigned("==", vector, _splat(builder, e, vty))


def _spread(typingctx, values, w, word, j):
    """``values[64w + c] |= (bit c of word) << j``, c = 0..63."""
    if not _integer_array(values):
        return None

    def codegen(context, builder, signature, args):
        vty = _vector(signature)
        pointer = _pointer(context, builder, signature, args, vty)
        bits = builder.zext(builder.bitcast(args[2], _FLAGS), vty)
        shifted = builder.shl(bits, _splat(builder, args[3], vty))
        builder.store(builder.or_(builder.load(pointer, align=1), shifted), pointer, align=1)
        return context.get_dummy_value()
    return types.none(values, types.int64, types.uint64, types.int64), codegen


# Typed as Any: called from compiled code only, where numba types them.
#: Bit j of ``values[64w + c]`` as bit c of a uint64, c = 0..63: ``plane(values, w, j)``.
plane: Any = intrinsic(_word_of(_bit_set))
#: Bit c of a uint64 set where ``values[64w + c] == e``: ``equal(values, w, e)``.
equal: Any = intrinsic(_word_of(_equal_to))
spread: Any = intrinsic(_spread)
