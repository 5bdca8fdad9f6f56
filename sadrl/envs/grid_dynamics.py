"""Adversarial Grid World (paper section 3.4) as batched array functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the batched
VecEnv run exactly the same code. Cells are ``(x, y)`` with ``y = 0`` the top row;
actions are 0 = up, 1 = down, 2 = left, 3 = right.

Each arena draws its random numbers from its own generator, one draw at a time in the
order the rules need them, so arena i of the VecEnv replays the single env's episodes
for the same seed and actions, whatever runs beside it. The single env draws through
:class:`Draws` (Generator calls); the VecEnv through :class:`ArenaStreams`, the same
PCG64 streams held as arrays and drawn for all arenas at once, bit for bit the same.
"""

from __future__ import annotations

import functools
import math
import secrets
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from gymnasium.utils.seeding import np_random

from sadrl.errors import InvalidParameterError

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "OBSERVER_RULES",
    "START",
    "ArenaStreams",
    "Cell",
    "Draws",
    "GridBatch",
    "GridParams",
    "GridStep",
    "batch_observation",
    "batch_predict_action",
    "blocked_at",
    "goal_blind",
    "goal_candidates",
    "in_bounds",
    "reset_arenas",
    "step_arenas",
]

Cell = tuple[int, int]
START: Cell = (0, 0)
DELTAS: tuple[Cell, ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))  # up, down, left, right
OBSERVER_RULES: tuple[str, ...] = ("predictive", "random", "surrogate")
N_FEATURES = 13
#: Observation indices that depend on the goal: its x, y, the offsets dx, dy, the distance.
GOAL_FEATURES: tuple[int, ...] = (2, 3, 4, 5, 11)
_D = np.array(DELTAS, dtype=np.int64)  # (4, 2) as (dx, dy)
_RING = np.array([(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)])
_NEIGHBOURS = np.concatenate([_D, _RING])  # (12, 2)


def _as_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise InvalidParameterError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _as_bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"{name} must be a bool, got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class GridParams:
    """Constants of one Adversarial Grid World; checked on construction."""

    width: int = 10
    height: int = 10
    min_goal_distance: int = 10
    observer_p: float = 0.15
    observer_rule: str = "predictive"
    observer_warmup: int = 5  # moves of history before the observer starts predicting
    observer_window: int = 8  # how many recent moves the prediction looks at
    # Observer strength: with probability observer_p after a move, it places this many
    # obstacles, one after another by its rule (the paper: p = 0.15, one obstacle).
    observer_obstacles: int = 1
    # The one thing the observer knows about the goal: it never puts an obstacle on the
    # goal cell (True, the committed set-up). False: a goal-blind observer, which may wall
    # the goal off.
    observer_avoids_goal: bool = True
    max_steps: int = 100
    # False: the step-count feature (index 12) reads -1 always, so the navigator cannot
    # tell how close the time limit is (the collapse study's "no-time" variant)
    observe_time: bool = True

    def __post_init__(self) -> None:
        ints = {"width": 2, "height": 2, "min_goal_distance": 1, "observer_warmup": 0}
        ints |= {"observer_window": 1, "max_steps": 1, "observer_obstacles": 1}
        for name, minimum in ints.items():
            object.__setattr__(self, name, _as_int(name, getattr(self, name), minimum))
        far = self.width + self.height - 2
        if self.min_goal_distance > far:
            raise InvalidParameterError(
                f"min_goal_distance={self.min_goal_distance} is unreachable: the farthest cell "
                f"of a {self.width}x{self.height} grid is {far} steps from the start"
            )
        for name in ("observe_time", "observer_avoids_goal"):
            object.__setattr__(self, name, _as_bool(name, getattr(self, name)))
        p = self.observer_p
        if isinstance(p, bool) or not isinstance(p, (int, float, np.number)):
            raise InvalidParameterError(f"observer_p must be a number, got {p!r}")
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise InvalidParameterError(f"observer_p must lie in [0, 1], got {p}")
        object.__setattr__(self, "observer_p", float(p))
        if self.observer_rule not in OBSERVER_RULES:
            raise InvalidParameterError(
                f"unknown observer_rule {self.observer_rule!r}; choose from {OBSERVER_RULES}"
            )

    @classmethod
    def from_kwargs(cls, params: dict[str, Any]) -> GridParams:
        """The params from keywords; an unknown keyword is an :class:`InvalidParameterError`."""
        try:
            return cls(**params)
        except TypeError as exc:
            raise InvalidParameterError(str(exc)) from exc


def in_bounds(cell: Cell, params: GridParams) -> bool:
    """Whether ``cell`` lies on the grid."""
    return 0 <= cell[0] < params.width and 0 <= cell[1] < params.height


def goal_candidates(params: GridParams) -> list[Cell]:
    """Cells at Manhattan distance >= ``min_goal_distance`` from the start, row-major."""
    return [
        (x, y)
        for y in range(params.height)
        for x in range(params.width)
        if x + y >= params.min_goal_distance
    ]


def goal_blind(observations: np.ndarray) -> np.ndarray:
    """The observations without :data:`GOAL_FEATURES`: what an observer that does not
    know the goal sees (position, blocked flags, crowding, time)."""
    obs = np.asarray(observations)
    if obs.shape[-1] != N_FEATURES:
        raise InvalidParameterError(
            f"expected grid-world observations of {N_FEATURES} features, got shape {obs.shape}"
        )
    keep = [i for i in range(N_FEATURES) if i not in GOAL_FEATURES]
    return obs[..., keep]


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
_BYTE_SUM, _U56 = np.uint64(0x0101010101010101), np.uint64(56)
_SS_INIT_A, _SS_MULT_A = 0x43B0D7E5, 0x931E8875
_SS_INIT_B, _SS_MULT_B = 0x8B51F9DD, 0x58F38DED
_SS_MIX_L, _SS_MIX_R = np.uint32(0xCA01F9DD), np.uint32(0x4973F715)
_U16 = np.uint32(16)


def _pcg_step(
    hi: np.ndarray, lo: np.ndarray, inc_hi: np.ndarray, inc_lo: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One PCG64 state step, ``state * MULT + inc`` mod 2**128, on (high, low) uint64 words
    (the high word of ``low * MULT_LO`` from 32-bit halves, as numpy has no 128-bit type)."""
    a0 = lo & _MASK32
    a1 = lo >> _U32
    u = a1 * _MULT_LO0
    u += (a0 * _MULT_LO0) >> _U32
    v = a0 * _MULT_LO1
    v += u & _MASK32
    new_hi = a1 * _MULT_LO1
    new_hi += u >> _U32
    new_hi += v >> _U32
    new_hi += hi * _MULT_LO
    new_hi += lo * _MULT_HI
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
    out |= x << ((_U64 - rot) & _U63)
    return out


def _seed_words(seeds: Sequence[int]) -> np.ndarray:
    """``SeedSequence(seed).generate_state(4, uint64)`` for each seed (k, 4), the hashing
    vectorised over the seeds below 2**128 (at most the pool's 4 words of entropy)."""
    k = len(seeds)
    if any(s >= 1 << 128 for s in seeds):
        rows = [np.random.SeedSequence(s).generate_state(4, np.uint64) for s in seeds]
        return np.array(rows, dtype=np.uint64).reshape(k, 4)
    entropy = np.zeros((k, 4), dtype=np.uint32)  # each seed's 32-bit words, low first
    if max(seeds, default=0) < 1 << 64:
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
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.hi = np.zeros(n, dtype=np.uint64)
        self.lo = np.zeros(n, dtype=np.uint64)
        self.inc_hi = np.zeros(n, dtype=np.uint64)
        self.inc_lo = np.ones(n, dtype=np.uint64)
        # next_uint32's buffer: the unused upper half of the last 64-bit word
        self.has_uint32 = np.zeros(n, dtype=bool)
        self.uinteger = np.zeros(n, dtype=np.uint64)

    def seed(self, rows: np.ndarray, seeds: Sequence[int]) -> None:
        """Reseed arenas ``rows`` as ``PCG64(seed)`` (seeds are ints >= 0, see gymnasium's
        ``np_random``)."""
        for s in seeds:
            if not (isinstance(s, int) and s >= 0):
                np_random(s)  # raises gymnasium's error for what it refuses as a seed
        self._set(rows, _seed_words([int(s) for s in seeds]))

    def _set(self, rows: np.ndarray, val: np.ndarray) -> None:
        """Seed arenas ``rows`` from their ``generate_state(4, uint64)`` words (k, 4)."""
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
        return (self.next64(rows) >> _U11).astype(np.float64) * (1.0 / 9007199254740992.0)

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
        out = np.zeros(len(rows), dtype=np.int64)
        if not len(rows):
            return out
        if highs.min() < 1 or highs.max() > 1 << 32:
            raise InvalidParameterError("ArenaStreams.integers needs 1 <= high <= 2**32")
        todo = np.flatnonzero(highs > 1)
        n = highs[todo].astype(np.uint64)
        threshold = (_TWO32 - n) % n  # (2**32 - n) % n: reject leftovers below it
        while len(todo):
            m = self._next32(rows[todo]) * n
            reject = (m & _MASK32) < threshold
            if not reject.any():
                out[todo] = m >> _U32
                break
            keep = ~reject
            out[todo[keep]] = m[keep] >> _U32
            todo, n, threshold = todo[reject], n[reject], threshold[reject]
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


class GridBatch:
    """N arenas' state: navigator and goal cells (N, 2) as (x, y), the blocked map
    (N, H + 2, W + 2: the grid inside a border of walls), steps (N,) and each arena's
    action history (N, max_steps)."""

    def __init__(self, n: int, params: GridParams) -> None:
        self.nav = np.tile(np.array(START, dtype=np.int64), (n, 1))
        self.goal = np.zeros((n, 2), dtype=np.int64)
        self.empty = np.ones((params.height + 2, params.width + 2), dtype=bool)
        self.empty[1:-1, 1:-1] = False  # an arena's blocked map without obstacles
        self.blocked = np.tile(self.empty, (n, 1, 1))
        self.steps = np.zeros(n, dtype=np.int64)
        self.history = np.zeros((n, params.max_steps), dtype=np.int8)

    @property
    def obstacles(self) -> np.ndarray:
        """The obstacles (N, H, W), a writable view of the blocked map's inside."""
        return self.blocked[:, 1:-1, 1:-1]

    @obstacles.setter
    def obstacles(self, value: np.ndarray) -> None:
        self.blocked[:, 1:-1, 1:-1] = value


def blocked_at(cells: np.ndarray, blocked: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Whether each cell (..., 2), on the grid or next to it, is a wall or holds an
    obstacle of arena ``rows`` (broadcast against the cells); ``blocked`` is a
    :class:`GridBatch` map."""
    return blocked[rows, cells[..., 1] + 1, cells[..., 0] + 1]


def batch_predict_action(history: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """The static observer's prediction per row: the most common of the last ``window``
    actions, ties to the most recently used (rows need ``lengths >= 1``)."""
    return _predict(history, np.arange(len(history)), lengths, window)


def _predict(history: np.ndarray, rows: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """:func:`batch_predict_action` for rows ``rows`` of ``history`` (no copy of them).

    Each action scores its count times 2**window plus 2**j for each position j it holds:
    counts decide, then the latest position (a higher power outweighs all lower ones),
    the same unique winner as count-then-most-recent. The scores are exact in float64
    up to a window of 47 (a longer one takes the one-hot form).
    """
    idx = lengths[:, None] - window + np.arange(window)[None, :]
    valid = idx >= 0
    acts = history[rows[:, None], np.maximum(idx, 0)].astype(np.int64)
    if window > 47:
        onehot = (acts[:, :, None] == np.arange(4)) & valid[:, :, None]  # (n, window, 4)
        counts = onehot.sum(axis=1)
        position = np.where(onehot, np.arange(window)[None, :, None], -1).max(axis=1)
        return np.argmax(counts * (window + 1) + position, axis=1)
    weights = np.where(valid, 2.0**window + 2.0 ** np.arange(window), 0.0)
    acts += np.arange(0, 4 * len(rows), 4)[:, None]  # each row's own 4 bins
    scores = np.bincount(acts.reshape(-1), weights.reshape(-1), minlength=4 * len(rows))
    return np.argmax(scores.reshape(len(rows), 4), axis=1)


def _pick(mask: np.ndarray, rows: np.ndarray, draws: Draws) -> tuple[np.ndarray, np.ndarray]:
    """A uniformly random True column per row of ``mask`` (k, m), drawn as
    ``cells[integers(len(cells))]`` over the row's True columns in order (no draw for a
    row with none); and whether the row had one."""
    running = np.cumsum(mask, axis=1, dtype=np.int32)  # True columns so far
    counts = running[:, -1]
    ok = counts > 0
    if ok.all():
        k = draws.integers(rows, counts)
    else:
        k = np.full(len(mask), -1, dtype=np.int64)  # a row with none gives column 0
        k[ok] = draws.integers(rows[ok], counts[ok])
    return np.argmax(running > k[:, None], axis=1), ok


def _block_cells(
    batch: GridBatch,
    rows: np.ndarray,
    at: np.ndarray,
    predicted: np.ndarray,
    params: GridParams,
    draws: Draws,
) -> np.ndarray:
    """The blocking cell for each arena's predicted move, as a flat index into
    ``batch.blocked`` (``at``: the navigators' flat cells): the cell it would enter when
    that is empty and not the avoided goal, else a random free neighbour (in action
    order); -1 where there is none."""
    t = _tables(params)
    blocked = batch.blocked.reshape(-1)
    target = t.moves.take(predicted)
    target += at
    good = ~blocked.take(target)
    goal = _flat_goals(batch, rows, t) if params.observer_avoids_goal else None
    if goal is not None:
        good &= target != goal
    bad = np.flatnonzero(~good)
    if len(bad):
        around = at[bad][:, None] + t.moves  # (k, 4): the 4 moves' cells
        free = ~blocked.take(around)
        if goal is not None:
            free &= around != goal[bad][:, None]
        col, ok = _pick(free, rows[bad], draws)
        target[bad] = np.where(ok, around[np.arange(len(bad)), col], -1)
    return target


def _random_cells(
    batch: GridBatch, rows: np.ndarray, at: np.ndarray, params: GridParams, draws: Draws
) -> np.ndarray:
    """A uniformly random free cell per arena, row-major among the cells without an
    obstacle, the navigator or the avoided goal, as a flat index into ``batch.blocked``
    (``at``: the navigators' flat cells); -1 where there is none."""
    t = _tables(params)
    k = len(rows)
    # The whole blocked map, walls included: walls are never free, and the inside cells
    # keep their row-major order, so the k-th free cell is the same.
    free = ~batch.blocked[rows].reshape(k * t.size)
    base = rows * t.size
    mine = np.arange(0, k * t.size, t.size)  # each row's start in ``free``
    free[at - base + mine] = False
    if params.observer_avoids_goal:
        free[_flat_goals(batch, rows, t) - base + mine] = False
    col, ok = _pick(free.reshape(k, t.size), rows, draws)
    return np.where(ok, col + base, -1)


#: A learning observer's model: predicted moves for (k, 13) observations.
Predictor = Callable[[np.ndarray], np.ndarray]


def _observer_cells(
    batch: GridBatch,
    rows: np.ndarray,
    at: np.ndarray,
    params: GridParams,
    draws: Draws,
    predictor: Predictor | None,
) -> np.ndarray:
    """Where the observer of each arena of ``rows`` puts its next obstacle, as a flat
    index into ``batch.blocked`` (-1: nowhere; ``at``: the navigators' flat cells).

    With a ``predictor`` (a fitted learning observer) every arena blocks the move it
    predicts from the current observation. Otherwise the static rule: a random free cell
    under the ``"random"`` rule or while the history is shorter than ``observer_warmup``,
    then the block of the most common recent move.
    """
    if predictor is not None:
        obs = batch_observation(batch, params, rows)
        predicted = np.asarray(predictor(obs), dtype=np.int64).reshape(len(rows))
        return _block_cells(batch, rows, at, predicted, params, draws)
    steps = batch.steps[rows]
    if params.observer_rule == "random":
        random_rule = np.ones(len(rows), dtype=bool)
    else:
        random_rule = steps < params.observer_warmup
    if random_rule.all():
        return _random_cells(batch, rows, at, params, draws)
    predictive = np.flatnonzero(~random_rule)
    if len(predictive) == len(rows):
        predicted = _predict(batch.history, rows, steps, params.observer_window)
        return _block_cells(batch, rows, at, predicted, params, draws)
    cells = np.empty(len(rows), dtype=np.int64)
    rand = np.flatnonzero(random_rule)
    cells[rand] = _random_cells(batch, rows[rand], at[rand], params, draws)
    r = rows[predictive]
    predicted = _predict(batch.history, r, steps[predictive], params.observer_window)
    cells[predictive] = _block_cells(batch, r, at[predictive], predicted, params, draws)
    return cells


class _Tables:
    """Per-params lookups for the array code: flat offsets into a blocked map and each
    observation feature tabulated over the small integer it depends on.

    Every feature is a function of one integer (a coordinate, an offset, a count, the
    step); its table holds that function evaluated by the same float64 expression as
    the rules state, rounded to float32, so a lookup gives the same bits as computing it.
    """

    def __init__(self, params: GridParams) -> None:
        w, h = params.width, params.height
        w1, h1 = w - 1, h - 1
        self.pitch = w + 2  # a blocked map's row length
        self.size = (h + 2) * (w + 2)  # one arena's blocked map
        self.origin = self.pitch + 1  # the flat index of cell (0, 0)
        flat = _NEIGHBOURS[:, 1] * self.pitch + _NEIGHBOURS[:, 0]
        self.moves = flat[:4].copy()  # up, down, left, right
        self.ring = flat[4:].copy()
        self.x = (2 * np.arange(w) / w1 - 1).astype(np.float32)
        self.y = (2 * np.arange(h) / h1 - 1).astype(np.float32)
        self.dx = (np.arange(-w1, w) / w1).astype(np.float32)  # index dx + w1
        self.dy = (np.arange(-h1, h) / h1).astype(np.float32)  # index dy + h1
        self.dist = (2 * np.arange(w1 + h1 + 1) / (w1 + h1) - 1).astype(np.float32)
        self.flag = (2.0 * np.array([False, True]) - 1).astype(np.float32)
        self.crowd = (2 * np.arange(9) / 8 - 1).astype(np.float32)
        m = params.max_steps
        self.time = (2 * np.arange(m + 1) / m - 1).astype(np.float32)
        if not params.observe_time:
            self.time[:] = -1.0


@functools.lru_cache(maxsize=64)
def _tables(params: GridParams) -> _Tables:
    return _Tables(params)


def _flat_cells(batch: GridBatch, rows: np.ndarray | None, tables: _Tables) -> np.ndarray:
    """The flat index into ``batch.blocked`` of each arena's navigator cell."""
    nav = batch.nav if rows is None else batch.nav[rows]
    arena = np.arange(len(nav)) if rows is None else rows
    flat = arena * tables.size
    flat += nav[:, 1] * tables.pitch
    flat += nav[:, 0]
    flat += tables.origin
    return flat


def _flat_goals(batch: GridBatch, rows: np.ndarray, tables: _Tables) -> np.ndarray:
    """The flat index into ``batch.blocked`` of the goal cell of arenas ``rows``."""
    goal = batch.goal[rows]
    flat = rows * tables.size
    flat += goal[:, 1] * tables.pitch
    flat += goal[:, 0]
    flat += tables.origin
    return flat


def batch_observation(
    batch: GridBatch, params: GridParams, rows: np.ndarray | None = None
) -> np.ndarray:
    """(N, 13) float32 features, each mapped linearly onto [-1, 1] (see the env's
    docstring); only arenas ``rows``, in that order, when given."""
    t = _tables(params)
    if rows is None:
        nav, goal, steps = batch.nav, batch.goal, batch.steps
    else:
        nav, goal, steps = batch.nav[rows], batch.goal[rows], batch.steps[rows]
    w1, h1 = params.width - 1, params.height - 1
    blocked = batch.blocked.reshape(-1)
    at = _flat_cells(batch, rows, t)[:, None]
    moves = blocked.take(at + t.moves).view(np.uint8)  # (n, 4): the 4 moves' cells
    # How many of the 8 around are blocked: the 8 one-byte flags as one word, whose
    # bytes a multiply by 0x0101010101010101 sums into its top byte.
    ring = blocked.take(at + t.ring).view(np.uint64)[:, 0]
    crowd = (ring * _BYTE_SUM) >> _U56
    dx, dy = goal[:, 0] - nav[:, 0], goal[:, 1] - nav[:, 1]
    obs = np.empty((len(steps), N_FEATURES), dtype=np.float32)
    obs[:, 0] = t.x.take(nav[:, 0])
    obs[:, 1] = t.y.take(nav[:, 1])
    obs[:, 2] = t.x.take(goal[:, 0])
    obs[:, 3] = t.y.take(goal[:, 1])
    obs[:, 4] = t.dx.take(dx + w1)
    obs[:, 5] = t.dy.take(dy + h1)
    obs[:, 6:10] = t.flag.take(moves)
    obs[:, 10] = t.crowd.take(crowd)
    obs[:, 11] = t.dist.take(np.abs(dx) + np.abs(dy))
    obs[:, 12] = t.time.take(np.minimum(steps, params.max_steps))
    return obs


def reset_arenas(batch: GridBatch, rows: np.ndarray, candidates: np.ndarray, draws: Draws) -> None:
    """Start new episodes in arenas ``rows``: navigator at the start, no obstacles, a goal
    drawn uniformly from ``candidates`` (:func:`goal_candidates` as an array)."""
    batch.nav[rows] = START
    highs = np.full(len(rows), len(candidates), dtype=np.int64)
    batch.goal[rows] = candidates[draws.integers(rows, highs)]
    batch.blocked[rows] = batch.empty
    batch.steps[rows] = 0


class GridStep(NamedTuple):
    """What one step of N arenas gave: R_task (0 while running), the end flags, and how
    many obstacle placements used the learning observer's model or fell back."""

    outcome: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    model_placements: np.ndarray
    fallback_placements: np.ndarray


def step_arenas(
    batch: GridBatch,
    actions: np.ndarray,
    params: GridParams,
    draws: Draws,
    predictor: Predictor | None = None,
    learning: bool = False,
) -> GridStep:
    """Advance every arena one step, in place: move (a wall or an obstacle leaves the
    navigator where it is); unless the goal was reached, with probability ``observer_p``
    the observer places ``observer_obstacles`` obstacles one after another; then the end
    conditions (goal: +1, walled in: -1, ``max_steps``: -1, truncated).

    ``learning``: the arenas have a learning observer, which places by ``predictor`` once
    it is fitted (not None) and by the static rule before (counted as fallbacks).
    """
    n = len(actions)
    t = _tables(params)
    batch.history[np.arange(n), batch.steps] = actions
    batch.steps += 1
    blocked = batch.blocked.reshape(-1)
    at = _flat_cells(batch, None, t)
    moved = t.moves.take(actions)
    moved += at
    stay = blocked.take(moved)  # a wall or an obstacle: the navigator stays
    step = _D.take(actions, axis=0)
    step[stay] = 0
    batch.nav = batch.nav + step
    at[~stay] = moved[~stay]  # the navigator's flat cell from here on
    reached = (batch.nav[:, 0] == batch.goal[:, 0]) & (batch.nav[:, 1] == batch.goal[:, 1])
    model = np.zeros(n, dtype=np.int64)
    fallback = np.zeros(n, dtype=np.int64)
    active = np.flatnonzero(~reached)
    placing = active[draws.uniform(active) < params.observer_p] if len(active) else active
    if len(placing):
        for _ in range(params.observer_obstacles):
            if learning:
                (model if predictor is not None else fallback)[placing] += 1
            cells = _observer_cells(batch, placing, at[placing], params, draws, predictor)
            blocked[cells[cells >= 0]] = True
    around = blocked.take(at[:, None] + t.moves)  # (n, 4) bool, contiguous
    walled = around.view(np.uint32)[:, 0] == 0x01010101  # all four blocked
    walled &= ~reached
    truncated = ~reached & ~walled & (batch.steps >= params.max_steps)
    outcome = np.where(reached, 1.0, np.where(walled | truncated, -1.0, 0.0))
    return GridStep(outcome, reached | walled, truncated, model, fallback)
