"""Each arena's random numbers: per-arena generators, drawn one call per arena and draw.

:class:`Draws` calls ``Generator.random()`` and ``Generator.integers(n)`` (the single envs,
whose generator is shared with an opponent's refits). :class:`ArenaStreams` holds the
same PCG64 streams as arrays and draws for many arenas in one vectorised call (the
batched VecEnvs), bit for bit what the per-arena Generators would give, so arena i of a
VecEnv replays the single env for its seed.
"""

from __future__ import annotations

import secrets
from collections.abc import Sequence

import numpy as np
from gymnasium.utils.seeding import np_random

from sadrl.errors import InvalidParameterError

__all__ = ["ArenaStreams", "Draws", "pick_columns"]


class Draws:
    """Each arena's generator, drawn from exactly as ``Generator.random()`` and
    ``Generator.integers(n)`` would be, one call per arena and draw (so a single env
    holding the same generator sees the same numbers)."""

    def __init__(self, generators: Sequence[np.random.Generator]) -> None:
        self.generators = list(generators)

    def uniform(self, rows: np.ndarray) -> np.ndarray:
        """One ``random()`` per arena of ``rows``."""
        gens = self.generators
        return np.array([gens[i].random() for i in rows.tolist()], dtype=np.float64)

    def uniforms(self, rows: np.ndarray, count: int) -> np.ndarray:
        """``count`` successive ``random()`` per arena of ``rows`` (count, k)."""
        gens = self.generators
        draws = [gens[i].random(count) for i in rows.tolist()]
        return np.array(draws, dtype=np.float64).reshape(len(rows), count).T

    def integers(self, rows: np.ndarray, highs: np.ndarray) -> np.ndarray:
        """One ``integers(high)`` per arena of ``rows`` (each high >= 1)."""
        gens = self.generators
        pairs = zip(rows.tolist(), highs.tolist(), strict=True)
        return np.array([gens[i].integers(h) for i, h in pairs], dtype=np.int64)


# PCG64 (numpy's default bit generator) and SeedSequence, for ArenaStreams: a 128-bit LCG
# state (high, low words) stepped as state * _PCG_MULT + inc, with the XSL-RR output.
_PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645
_MULT_HI = np.uint64(_PCG_MULT >> 64)
_MULT_LO = np.uint64(_PCG_MULT & 0xFFFF_FFFF_FFFF_FFFF)
_MULT_LO0 = np.uint64(_PCG_MULT & 0xFFFF_FFFF)
_MULT_LO1 = np.uint64((_PCG_MULT >> 32) & 0xFFFF_FFFF)
_MASK32 = np.uint64(0xFFFF_FFFF)
_U1, _U11, _U32, _U58, _U63, _U64 = (np.uint64(k) for k in (1, 11, 32, 58, 63, 64))
_TWO32 = np.uint64(1 << 32)
_SS_INIT_A, _SS_MULT_A = 0x43B0D7E5, 0x931E8875
_SS_INIT_B, _SS_MULT_B = 0x8B51F9DD, 0x58F38DED
_SS_MIX_L, _SS_MIX_R = np.uint32(0xCA01F9DD), np.uint32(0x4973F715)
_U16 = np.uint32(16)


def _pcg_step(
    hi: np.ndarray, lo: np.ndarray, inc_hi: np.ndarray, inc_lo: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One PCG64 state step, ``state * MULT + inc`` mod 2**128, on (high, low) uint64 words
    (the high word of ``low * MULT_LO`` from 32-bit halves, as numpy has no 128-bit type);
    in place on temporaries, as allocations cost as much as the arithmetic."""
    a0 = lo & _MASK32
    a1 = lo >> _U32
    u = a0 * _MULT_LO0
    u >>= _U32
    tmp = a1 * _MULT_LO0
    u += tmp  # a1 * LO0 + (a0 * LO0 >> 32), below 2**64
    v = a0
    v *= _MULT_LO1
    np.bitwise_and(u, _MASK32, out=tmp)
    v += tmp  # a0 * LO1 + (u & MASK32), below 2**64
    new_hi = a1
    new_hi *= _MULT_LO1
    u >>= _U32
    new_hi += u
    v >>= _U32
    new_hi += v  # the high word of lo * MULT_LO
    new_hi += np.multiply(hi, _MULT_LO, out=tmp)
    new_hi += np.multiply(lo, _MULT_HI, out=tmp)
    new_hi += inc_hi
    new_lo = lo * _MULT_LO
    new_lo += inc_lo
    new_hi += new_lo < inc_lo  # the carry out of the low word
    return new_hi, new_lo


def _xsl_rr(hi: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """PCG64's output of a state: (high ^ low) rotated right by the top 6 bits."""
    x = hi ^ lo
    rot = hi >> _U58
    out = x >> rot
    np.subtract(_U64, rot, out=rot)
    rot &= _U63
    x <<= rot
    out |= x
    return out


def _unit(words: np.ndarray) -> np.ndarray:
    """``random()`` of raw 64-bit words: the top 53 bits over 2**53."""
    return (words >> _U11).astype(np.float64) * (1.0 / 9007199254740992.0)


def _seed_words(seeds: Sequence[int]) -> np.ndarray:
    """``SeedSequence(seed).generate_state(4, uint64)`` for each seed (k, 4), the hashing
    vectorised over the seeds below 2**128 (at most the pool's 4 words of entropy)."""
    k, top = len(seeds), max(seeds, default=0)
    if top >= 1 << 128:
        rows = [np.random.SeedSequence(s).generate_state(4, np.uint64) for s in seeds]
        return np.array(rows, dtype=np.uint64).reshape(k, 4)
    entropy = np.zeros((k, 4), dtype=np.uint32)  # each seed's 32-bit words, low first
    if top < 1 << 64:
        low = np.array(seeds, dtype=np.uint64).reshape(k)
        entropy[:, 0] = low & _MASK32
        entropy[:, 1] = low >> _U32
    else:
        wide = [[(s >> (32 * j)) & 0xFFFF_FFFF for j in range(4)] for s in seeds]
        entropy[:] = np.array(wide, dtype=np.uint64).reshape(k, 4)
    return _pool_words(entropy)


def _pool_words(entropy: np.ndarray) -> np.ndarray:
    """SeedSequence's hashing (``mix_entropy``, then ``generate_state(4, uint64)``) of
    each row of 4 uint32 entropy words (k, 4), low word first; a seed with fewer words
    is the same as one padded with zeros (numpy hashes missing words as 0)."""
    k = len(entropy)
    hash_const = _SS_INIT_A

    def hashmix(value: np.ndarray) -> np.ndarray:
        nonlocal hash_const
        value = value ^ np.uint32(hash_const)
        hash_const = (hash_const * _SS_MULT_A) & 0xFFFF_FFFF
        value *= np.uint32(hash_const)
        value ^= value >> _U16
        return value

    pool = [hashmix(entropy[:, i]) for i in range(4)]
    for src in range(4):
        for dst in range(4):
            if src != dst:
                mixed = _SS_MIX_L * pool[dst] - _SS_MIX_R * hashmix(pool[src])
                mixed ^= mixed >> _U16
                pool[dst] = mixed
    words = np.empty((k, 8), dtype=np.uint32)
    hash_const = _SS_INIT_B
    for i in range(8):
        value = pool[i % 4] ^ np.uint32(hash_const)
        hash_const = (hash_const * _SS_MULT_B) & 0xFFFF_FFFF
        value *= np.uint32(hash_const)
        value ^= value >> _U16
        words[:, i] = value
    w = words.astype(np.uint64)
    return w[:, 0::2] | (w[:, 1::2] << _U32)


class ArenaStreams:
    """N arenas' PCG64 generators held as arrays, each drawn from exactly as its own
    ``np.random.Generator(np.random.PCG64(seed))`` would be by ``random()`` and
    ``integers(n)``, but for many arenas in one vectorised call.

    The batched VecEnvs draw through it (a :class:`Draws` stand-in): a Generator per
    arena costs a Python call per arena and draw, and seeding 2048 of them dominates a
    reset. The single envs keep :class:`Draws` (their generator is shared with an
    opponent's refits). Rows passed to one call must be distinct.

    :meth:`uniforms` draws ahead: with at least ``AHEAD_MIN_ARENAS`` arenas it steps
    every arena's stream ``AHEAD_DRAWS`` times at once and hands out those draws (and
    the states after them) as arenas ask, so a reset of a few arenas gathers its draws
    instead of running the ~30 small array operations of two PCG64 steps. Any other
    draw or seeding drops what was drawn ahead; ``hi``/``lo`` always hold each stream's
    current state (write them only through the methods).
    """

    #: Arenas below which :meth:`uniforms` does not draw ahead (a refill costs about as
    #: much as the draws it saves would).
    AHEAD_MIN_ARENAS = 16
    #: Draws per arena stepped ahead at once (a refill is due when an arena asks for
    #: more than it has left: every ~200 steps of 2048 Sharks and Minnows arenas).
    AHEAD_DRAWS = 4

    def __init__(self, n: int) -> None:
        self.n = n
        self.hi = np.zeros(n, dtype=np.uint64)
        self.lo = np.zeros(n, dtype=np.uint64)
        self.inc_hi = np.zeros(n, dtype=np.uint64)
        self.inc_lo = np.ones(n, dtype=np.uint64)
        # next_uint32's buffer: the unused upper half of the last 64-bit word
        self.has_uint32 = np.zeros(n, dtype=bool)
        self.uinteger = np.zeros(n, dtype=np.uint64)
        # uniforms' draws ahead: random() values and the states after them (draws, n),
        # and how many of them each arena has used; None when dropped
        self._ahead: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._used = np.zeros(n, dtype=np.int64)

    def seed(self, rows: np.ndarray, seeds: Sequence[int]) -> None:
        """Reseed arenas ``rows`` as ``PCG64(seed)`` (seeds are ints >= 0, see gymnasium's
        ``np_random``)."""
        seeds = list(seeds)
        if not (set(map(type, seeds)) <= {int} and min(seeds, default=0) >= 0):
            for s in seeds:  # the slow check, for seeds other than plain ints >= 0
                if not (isinstance(s, int) and s >= 0):
                    np_random(s)  # raises gymnasium's error for what it refuses as a seed
            seeds = [int(s) for s in seeds]
        self._set(rows, _seed_words(seeds))

    def _set(self, rows: np.ndarray, val: np.ndarray) -> None:
        """Seed arenas ``rows`` from their ``generate_state(4, uint64)`` words (k, 4)."""
        self._ahead = None
        # pcg64_set_seed: initstate = (val[0], val[1]), inc = (val[2], val[3]) << 1 | 1
        inc_hi = (val[:, 2] << _U1) | (val[:, 3] >> _U63)
        inc_lo = (val[:, 3] << _U1) | _U1
        hi, lo = inc_hi.copy(), inc_lo.copy()  # state 0, stepped once
        lo += val[:, 1]
        hi += val[:, 0] + (lo < val[:, 1])
        hi, lo = _pcg_step(hi, lo, inc_hi, inc_lo)
        self.hi[rows], self.lo[rows] = hi, lo
        self.inc_hi[rows], self.inc_lo[rows] = inc_hi, inc_lo
        self.has_uint32[rows] = False
        self.uinteger[rows] = 0

    def seed_from_entropy(self, rows: np.ndarray) -> None:
        """Seed arenas ``rows`` from fresh OS entropy, as ``np_random(None)`` does (128 bits
        each)."""
        entropy = np.frombuffer(secrets.token_bytes(16 * len(rows)), dtype="<u4")
        self._set(rows, _pool_words(entropy.reshape(len(rows), 4).astype(np.uint32)))

    def next64(self, rows: np.ndarray) -> np.ndarray:
        """One raw 64-bit word per arena of ``rows`` (``bit_generator.random_raw()``)."""
        self._ahead = None
        if len(rows) == self.n:  # every arena, in some order: step all in place
            self.hi, self.lo = _pcg_step(self.hi, self.lo, self.inc_hi, self.inc_lo)
            return _xsl_rr(self.hi, self.lo)[rows]
        if 2 * len(rows) > self.n:  # most arenas: step all, keep the steps of ``rows``
            hi, lo = _pcg_step(self.hi, self.lo, self.inc_hi, self.inc_lo)
            hi, lo = hi[rows], lo[rows]
            self.hi[rows], self.lo[rows] = hi, lo
            return _xsl_rr(hi, lo)
        hi, lo = _pcg_step(self.hi[rows], self.lo[rows], self.inc_hi[rows], self.inc_lo[rows])
        self.hi[rows], self.lo[rows] = hi, lo
        return _xsl_rr(hi, lo)

    def uniform(self, rows: np.ndarray) -> np.ndarray:
        """One ``random()`` per arena of ``rows``: the word's top 53 bits over 2**53."""
        return _unit(self.next64(rows))

    def uniforms(self, rows: np.ndarray, count: int) -> np.ndarray:
        """``count`` successive ``random()`` per arena of ``rows`` (count, k): from the
        draws ahead (see the class), or the states gathered and stored once for all the
        steps."""
        if self.n >= self.AHEAD_MIN_ARENAS and 0 < count <= self.AHEAD_DRAWS:
            return self._uniforms_ahead(rows, count)
        self._ahead = None
        hi, lo = self.hi[rows], self.lo[rows]
        inc_hi, inc_lo = self.inc_hi[rows], self.inc_lo[rows]
        out = np.empty((count, len(rows)), dtype=np.float64)
        for j in range(count):
            hi, lo = _pcg_step(hi, lo, inc_hi, inc_lo)
            out[j] = _unit(_xsl_rr(hi, lo))
        self.hi[rows], self.lo[rows] = hi, lo
        return out

    def _uniforms_ahead(self, rows: np.ndarray, count: int) -> np.ndarray:
        """:meth:`uniforms` from the draws ahead, refilled first when an arena of ``rows``
        has fewer than ``count`` left (or none are held)."""
        used = self._used[rows]
        end = used + count
        if self._ahead is None or (len(end) and end.max() > self.AHEAD_DRAWS):
            self._draw_ahead()
            used = self._used[rows]
            end = used + count
        values, his, los = self._ahead  # type: ignore[misc]
        # flat indices into the (draws, n) tables: draw used + j of arena row
        at = np.add.outer(np.arange(0, count * self.n, self.n), used * self.n + rows)
        out = values.take(at)
        last = at[-1]
        self.hi[rows], self.lo[rows] = his.take(last), los.take(last)
        self._used[rows] = end
        return out

    def _draw_ahead(self) -> None:
        """Step every arena's stream ``AHEAD_DRAWS`` times from its current state (which
        stays current), keeping each ``random()`` and the state after it."""
        shape = (self.AHEAD_DRAWS, self.n)
        values = np.empty(shape, dtype=np.float64)
        his, los = np.empty(shape, dtype=np.uint64), np.empty(shape, dtype=np.uint64)
        hi, lo = self.hi, self.lo
        for j in range(self.AHEAD_DRAWS):
            hi, lo = _pcg_step(hi, lo, self.inc_hi, self.inc_lo)
            his[j], los[j] = hi, lo
            values[j] = _unit(_xsl_rr(hi, lo))
        self._ahead = (values, his, los)
        self._used[:] = 0

    def _next32(self, rows: np.ndarray) -> np.ndarray:
        """PCG64's ``next_uint32`` per arena: the buffered upper half of the last word if
        there is one, else the low half of a new word (its upper half buffered)."""
        has = self.has_uint32[rows]
        if not has.any():
            word = self.next64(rows)
            self.uinteger[rows] = word >> _U32
            self.has_uint32[rows] = True
            return word & _MASK32
        out = self.uinteger[rows]
        fresh = rows[~has]
        if len(fresh):
            word = self.next64(fresh)
            out[~has] = word & _MASK32
            self.uinteger[fresh] = word >> _U32
        self.has_uint32[rows] = ~has
        return out

    def integers(self, rows: np.ndarray, highs: np.ndarray) -> np.ndarray:
        """One ``integers(high)`` per arena of ``rows`` (1 <= high <= 2**32): numpy's
        Lemire rejection on 32-bit draws; ``high = 1`` draws nothing."""
        highs = np.asarray(highs, dtype=np.int64)
        if not len(rows):
            return np.zeros(0, dtype=np.int64)
        low = highs.min()
        if low < 1 or highs.max() > 1 << 32:
            raise InvalidParameterError("ArenaStreams.integers needs 1 <= high <= 2**32")
        if low > 1:  # every arena draws (the common case: no index arrays)
            return self._lemire(rows, highs.astype(np.uint64))
        out = np.zeros(len(rows), dtype=np.int64)
        todo = np.flatnonzero(highs > 1)
        if len(todo):
            out[todo] = self._lemire(rows[todo], highs[todo].astype(np.uint64))
        return out

    def _lemire(self, rows: np.ndarray, n: np.ndarray) -> np.ndarray:
        """``integers(n)`` per arena of ``rows`` for uint64 bounds 2 <= n <= 2**32: the
        high half of ``next_uint32 * n``, drawn again while the low half is below
        ``(2**32 - n) % n``."""
        m = self._next32(rows) * n
        out = (m >> _U32).view(np.int64)
        todo = np.flatnonzero((m & _MASK32) < (_TWO32 - n) % n)
        while len(todo):
            bound = n[todo]
            m = self._next32(rows[todo]) * bound
            out[todo] = m >> _U32
            todo = todo[(m & _MASK32) < (_TWO32 - bound) % bound]
        return out

    def generator(self, i: int) -> np.random.Generator:
        """A ``Generator`` at arena ``i``'s current state (to check or hand on a stream)."""
        gen = np.random.Generator(np.random.PCG64(0))
        gen.bit_generator.state = {
            "bit_generator": "PCG64",
            "state": {
                "state": (int(self.hi[i]) << 64) | int(self.lo[i]),
                "inc": (int(self.inc_hi[i]) << 64) | int(self.inc_lo[i]),
            },
            "has_uint32": int(self.has_uint32[i]),
            "uinteger": int(self.uinteger[i]),
        }
        return gen


def pick_columns(
    groups: Sequence[tuple[np.ndarray, np.ndarray]], draws: Draws
) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each group (arenas ``rows``, a ``mask`` (k, m)): a uniformly random True column
    per row, drawn as ``cells[integers(len(cells))]`` over the row's True columns in
    order (no draw for a row with none), and whether the row had one.

    The groups' arenas are distinct, so one ``integers`` call draws for them all: an
    arena's draw is the same whichever call makes it, and a call costs about the same
    for few arenas as for many.
    """
    # The True cells of all the groups' rows laid end to end: a row's k-th is the k-th
    # after those before the row's first cell.
    trues = np.flatnonzero(np.concatenate([mask.reshape(-1) for _, mask in groups]))
    spans, offset = [], 0
    for _, mask in groups:  # each row's first cell and the next row's
        spans.append(np.arange(offset, offset + mask.size + 1, mask.shape[1]))
        offset += mask.size
    starts = np.concatenate([span[:-1] for span in spans])
    before = np.searchsorted(trues, starts)
    counts = np.searchsorted(trues, np.concatenate([span[1:] for span in spans]))
    counts -= before
    rows = np.concatenate([g[0] for g in groups])
    ok = counts > 0
    if ok.all():
        col = trues.take(before + draws.integers(rows, counts)) - starts
    else:
        col = np.zeros(len(rows), dtype=np.int64)  # a row with none gives column 0
        col[ok] = trues.take(before[ok] + draws.integers(rows[ok], counts[ok])) - starts[ok]
    picks, start = [], 0
    for _, mask in groups:
        end = start + len(mask)
        picks.append((col[start:end], ok[start:end]))
        start = end
    return picks
