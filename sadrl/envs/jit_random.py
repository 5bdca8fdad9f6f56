"""Random draws inside the compiled kernels, bit for bit numpy's ``Generator`` calls.

A kernel draws for arena i from ``rng``, one of two forms:

* ``(states, fns)``: real numpy generators, drawn through their bit generators' own C
  functions (``bit_generator.ctypes``): ``states`` (N,) uint64 holds each arena's state
  address, ``fns`` its ``next_double`` and ``next_uint32`` (the same for all). The
  generators advance exactly as ``random()`` and ``integers(n)`` would advance them
  (the single envs, whose generator an opponent's refits share).
* ``(hi, lo, inc_hi, inc_lo, uinteger, has_uint32)``: the PCG64 streams of
  :class:`~sadrl.envs.streams.ArenaStreams` as arrays, stepped here as it steps them
  (the batched VecEnvs).

``draw_double(rng, i)`` is ``random()``; ``draw_bounded(rng, i, n)`` is ``integers(n)``
(numpy's Lemire rejection on 32-bit draws; ``n = 1`` draws nothing).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload

__all__ = ["GeneratorForm", "draw_bounded", "draw_double", "generator_rng", "stream_rng"]

_VOIDP = ir.IntType(8).as_pointer()


@intrinsic
def _call_double(typingctx: Any, fn: Any, state: Any) -> Any:
    """``((double (*)(void *)) fn)((void *) state)``."""
    sig = types.float64(types.uint64, types.uint64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.DoubleType(), [_VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], _VOIDP)])

    return sig, codegen


@intrinsic
def _call_uint32(typingctx: Any, fn: Any, state: Any) -> Any:
    """``((uint32_t (*)(void *)) fn)((void *) state)``."""
    sig = types.uint32(types.uint64, types.uint64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.IntType(32), [_VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], _VOIDP)])

    return sig, codegen


def generator_rng(generators: list[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
    """The ``(states, fns)`` form of ``generators`` (which must outlive its use)."""
    first = generators[0].bit_generator.ctypes
    fns = np.array(
        [
            ctypes.cast(first.next_double, ctypes.c_void_p).value,
            ctypes.cast(first.next_uint32, ctypes.c_void_p).value,
        ],
        dtype=np.uint64,
    )
    states = []
    for gen in generators:
        c = gen.bit_generator.ctypes
        if ctypes.cast(c.next_uint32, ctypes.c_void_p).value != fns[1]:
            raise TypeError("the arenas' generators must share one kind of bit generator")
        states.append(c.state_address)
    return np.array(states, dtype=np.uint64), fns


class GeneratorForm:
    """The ``(states, fns)`` form of ``generators`` (:attr:`rng`), kept with them.

    The form holds raw addresses, valid only while these generator objects live in this
    process; a pickled or copied form is rebuilt from the generators it was made of
    (their copies), never from the old addresses.
    """

    def __init__(self, generators: list[np.random.Generator]) -> None:
        self.generators = list(generators)
        self.rng = generator_rng(self.generators)

    def __reduce__(self) -> tuple[Any, ...]:
        return (GeneratorForm, (self.generators,))


def stream_rng(streams: Any) -> tuple[np.ndarray, ...]:
    """The array form of an :class:`~sadrl.envs.streams.ArenaStreams` (its arrays, which a
    kernel advances in place; the streams' draws ahead are dropped)."""
    streams._ahead = None
    return (
        streams.hi,
        streams.lo,
        streams.inc_hi,
        streams.inc_lo,
        streams.uinteger,
        streams.has_uint32,
    )


_MULT_HI = np.uint64(0x2360ED051FC65DA4)
_MULT_LO = np.uint64(0x4385DF649FCCF645)
_MASK32 = np.uint64(0xFFFF_FFFF)
_S32 = np.uint64(32)
_S11 = np.uint64(11)
_S58 = np.uint64(58)
_S63 = np.uint64(63)
_S64 = np.uint64(64)
_TWO32 = np.uint64(1 << 32)


@njit(cache=True)
def _mulhi(a: np.uint64, b: np.uint64) -> np.uint64:
    """The high word of the 128-bit product of two uint64 (from 32-bit halves)."""
    a0, a1 = a & _MASK32, a >> _S32
    b0, b1 = b & _MASK32, b >> _S32
    t = a1 * b0 + ((a0 * b0) >> _S32)
    u = a0 * b1 + (t & _MASK32)
    return a1 * b1 + (t >> _S32) + (u >> _S32)


@njit(cache=True)
def _stream_next64(rng: Any, i: int) -> np.uint64:
    """PCG64: state = state * MULT + inc (mod 2**128), then the XSL-RR output."""
    hi, lo, inc_hi, inc_lo = rng[0], rng[1], rng[2], rng[3]
    h, l_ = hi[i], lo[i]
    new_lo = l_ * _MULT_LO + inc_lo[i]
    carry = np.uint64(1) if new_lo < inc_lo[i] else np.uint64(0)
    new_hi = _mulhi(l_, _MULT_LO) + h * _MULT_LO + l_ * _MULT_HI + inc_hi[i] + carry
    hi[i], lo[i] = new_hi, new_lo
    x = new_hi ^ new_lo
    rot = new_hi >> _S58
    return (x >> rot) | (x << ((_S64 - rot) & _S63))


def draw_double(rng: Any, i: int) -> float:
    """``random()`` of arena ``i``'s generator (compiled only; see the module)."""
    raise NotImplementedError


def _next_uint32(rng: Any, i: int) -> int:
    raise NotImplementedError


@overload(draw_double, jit_options={"cache": True})
def _draw_double(rng, i):  # type: ignore[no-untyped-def]
    if len(rng) == 2:

        def by_pointer(rng, i):  # type: ignore[no-untyped-def]
            return _call_double(rng[1][0], rng[0][i])

        return by_pointer

    def by_stream(rng, i):  # type: ignore[no-untyped-def]
        return np.float64(_stream_next64(rng, i) >> _S11) * (1.0 / 9007199254740992.0)

    return by_stream


@overload(_next_uint32, jit_options={"cache": True})
def _next_uint32_impl(rng, i):  # type: ignore[no-untyped-def]
    if len(rng) == 2:

        def by_pointer(rng, i):  # type: ignore[no-untyped-def]
            return np.uint64(_call_uint32(rng[1][1], rng[0][i]))

        return by_pointer

    def by_stream(rng, i):  # type: ignore[no-untyped-def]
        uinteger, has = rng[4], rng[5]
        if has[i]:
            has[i] = False
            return uinteger[i]
        word = _stream_next64(rng, i)
        uinteger[i] = word >> _S32
        has[i] = True
        return word & _MASK32

    return by_stream


@njit(cache=True)
def draw_bounded(rng: Any, i: int, n: int) -> int:
    """``integers(n)`` of arena ``i``'s generator, 1 <= n < 2**32 (n = 1 draws nothing)."""
    if n <= 1:
        return 0
    bound = np.uint64(n)
    m = _next_uint32(rng, i) * bound
    leftover = m & _MASK32
    if leftover < bound:
        threshold = (_TWO32 - bound) % bound
        while leftover < threshold:
            m = _next_uint32(rng, i) * bound
            leftover = m & _MASK32
    return np.int64(m >> _S32)
