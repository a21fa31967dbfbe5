"""Stages of the sensor chain between the true state and the policy.

Every stage works on a signal array of shape ``(channels, n)`` — one column
per walker — at the sensor sample rate, keeps its own memory, and has
``reset(signal) -> output``, which puts that memory in steady state at
``signal`` and returns the steady output, and
``process(signal) -> signal``. The returned array belongs to the stage and is
overwritten by its next call.
"""

from __future__ import annotations

from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from footplace._validate import finite, non_negative, positive_int, positive_number
from footplace.errors import ConfigError
from footplace.models import lowpass_gain

__all__ = ["Stage", "WhiteNoise", "LowPass", "TransportDelay", "Bias"]


def empty_aligned(shape: int | tuple[int, ...], dtype: DTypeLike = float) -> NDArray[Any]:
    """An uninitialised float array starting on a 64-byte (cache-line) boundary.

    Vectorised numpy loops run markedly faster when their output starts on a
    cache line. Long rows (last axis ≥ 1024) are padded to whole cache lines
    so that every row starts on one; the result is then a non-contiguous view.
    Short rows are left contiguous: there numpy's per-call overhead dominates,
    and a contiguous array is the cheaper one to loop over. For the stages'
    and the walker's per-tick buffers.
    """
    shape = tuple(int(d) for d in np.atleast_1d(shape))
    dtype = np.dtype(dtype)
    if not shape:
        return np.empty((), dtype)
    per_line = 64 // dtype.itemsize  # elements per cache line
    width = -(-shape[-1] // per_line) * per_line if shape[-1] >= 1024 else shape[-1]
    rows = int(np.prod(shape[:-1], dtype=np.int64))
    raw = np.empty(rows * width + per_line, dtype)
    start = (-raw.ctypes.data % 64) // dtype.itemsize
    return raw[start : start + rows * width].reshape(*shape[:-1], width)[..., : shape[-1]]


class Stage:
    """Base of the stages: identity with no memory."""

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        """Put the stage's memory in steady state at ``signal`` ``(channels, n)``.

        Returns:
            the stage's steady output for that input.
        """
        return signal

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        """One sensor sample in, one out."""
        return signal

    def touchdown(self, stance_foot: ArrayLike) -> None:
        """The support exchanged: the new stance foot ``(n, d)`` world [m] (most stages ignore it)."""


class WhiteNoise(Stage):
    """Additive zero-mean Gaussian white noise, seeded per walker.

    Each walker draws from its own ``numpy.random.Generator(SFC64(seed))``,
    so its noise does not depend on which other walkers share the batch.
    SFC64 is one of numpy's own BitGenerators, of good statistical quality
    (it passes PractRand and BigCrush) and markedly faster than the default
    PCG64 at the normal draws that dominate this stage's cost.

    Samples are drawn ``block`` at a time per walker (a walker's stream is
    the same whatever the block size): sample k of channel c is entry
    ``k · channels + c`` of the walker's float32 ``standard_normal`` stream,
    z, and the stage adds σ · z to the float64 signal, in float64, with σ of
    that channel and walker. Drawing z in float32 rounds it by ~6e-8
    relative, which is statistically irrelevant; σ and the product are
    float64. Large batches keep z in float32 between refill and use, which
    halves the memory traffic of the sample buffer; small ones keep σ · z in
    float64, which saves a numpy call per sample. Both give the same values.

    Args:
        std: standard deviation per channel and walker, broadcasting to
            ``(channels, n)`` [signal units].
        seeds: one integer seed per walker, ``(n,)``.
        block: samples drawn per refill.
    """

    _TILE = 64
    """Walkers drawn and transposed together in a refill.

    A generator writes one walker's block contiguously, ``(block, channels)``,
    while a tick reads one sample of every walker, ``(channels, n)``; the
    transposition between the two is done a tile of walkers at a time so
    that it happens in cache.
    """

    _FLOAT32_BUFFER = 1024
    """Walkers from which the buffer holds z in float32 and σ is applied per sample."""

    _rng_seeds: list[int]
    _drawn: bool

    def __init__(self, std: ArrayLike, seeds: ArrayLike, block: int = 512) -> None:
        # exact Python ints: a numpy array of mixed 64-bit seeds would round them
        self.seeds = [int(seeds)] if np.ndim(seeds) == 0 else [int(s) for s in seeds]
        self.std = non_negative("sensor.noise_std", std)
        self.block = positive_int("block", block)
        self._buffer: NDArray[Any] | None = None
        self._rngs: list[np.random.Generator] | None = None
        self.reset(None)

    @overload
    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]: ...
    @overload
    def reset(self, signal: None) -> None: ...
    def reset(self, signal: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
        # Seeding a generator costs far more than restoring its state, so the
        # generators are built once per seed list and rewound on later resets.
        seeds = [int(s) for s in self.seeds]
        if self._rngs is None or seeds != self._rng_seeds:
            self._rng_seeds = seeds
            self._rngs = [np.random.Generator(np.random.SFC64(s)) for s in seeds]
            self._normals = [rng.standard_normal for rng in self._rngs]
            self._initial_states = [rng.bit_generator.state for rng in self._rngs]
        elif self._drawn:
            for rng, state in zip(self._rngs, self._initial_states, strict=True):
                rng.bit_generator.state = state
        self._drawn = False
        self._cursor = self.block
        return signal

    def _refill(self, channels):
        n = len(self._rngs)
        try:
            self._std = np.broadcast_to(self.std, (channels, n))
        except ValueError:
            raise ConfigError(
                "sensor.noise_std", self.std.tolist(), f"must broadcast to ({channels}, {n})"
            ) from None
        if self._buffer is None or self._buffer.shape != (self.block, channels, n):
            self._scaled = n < self._FLOAT32_BUFFER  # buffer: σ · z in float64, else z in float32
            dtype = np.float64 if self._scaled else np.float32
            self._buffer = empty_aligned((self.block, channels, n), dtype)  # (block, channels, n)
            self._out = empty_aligned((channels, n))
            self._draws = np.empty((min(self._TILE, n), self.block, channels), np.float32)  # one tile
        draws, tile, normals, f32 = self._draws, len(self._draws), self._normals, np.float32
        self._drawn = True
        for first in range(0, n, tile):
            walkers = slice(first, min(first + tile, n))
            for row, normal in zip(draws, normals[walkers], strict=False):  # last tile: fewer
                normal(out=row, dtype=f32)  # this walker's next (block, channels) samples
            z = draws[: walkers.stop - first].transpose(1, 2, 0)
            if self._scaled:
                np.multiply(z, self._std[:, walkers], out=self._buffer[:, :, walkers])
            else:
                self._buffer[:, :, walkers] = z
        self._cursor = 0

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._cursor >= self.block:
            self._refill(signal.shape[0])
        if self._scaled:
            np.add(signal, self._buffer[self._cursor], out=self._out)
        else:
            np.multiply(self._buffer[self._cursor], self._std, out=self._out)  # σ · z, in float64
            self._out += signal
        self._cursor += 1
        return self._out


class LowPass(Stage):
    """First-order low-pass filter, the paper's "filtering delay".

    y_k = y_{k−1} + a (u_k − y_{k−1}),  a = 1 − exp(−T_s / τ),

    the exact sampled response of τ ẏ = u − y to a held input
    (:func:`footplace.models.lowpass_gain`). Its lag at low frequency is
    ≈ τ: a ramp of slope r comes out r·T_s/(e^{T_s/τ} − 1) ≈ r(τ − T_s/2)
    late. τ = 0 passes the signal through.

    Args:
        time_constant: τ [s], scalar or per walker ``(n,)``.
        sample_time: T_s [s].
    """

    def __init__(self, time_constant: ArrayLike, sample_time: float) -> None:
        tau = non_negative("sensor.lowpass_time_constant", time_constant)
        ts = positive_number("sensor.sample_time", sample_time)
        self.gain = lowpass_gain(tau, ts)
        self._y: NDArray[np.float64] | None = None

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        signal = np.asarray(signal, dtype=float)
        self._y = empty_aligned(signal.shape)
        self._y[...] = signal
        self._tmp = empty_aligned(signal.shape)
        return self._y.copy()

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        np.subtract(signal, self._y, out=self._tmp)
        self._tmp *= self.gain
        self._y += self._tmp
        return self._y


class TransportDelay(Stage):
    """Pure transport delay of a whole number of samples.

    Args:
        delay: delay [s], scalar or per walker ``(n,)``; rounded to samples.
        sample_time: T_s [s].
    """

    def __init__(self, delay: ArrayLike, sample_time: float) -> None:
        delay = non_negative("sensor.transport_delay", delay)
        ts = positive_number("sensor.sample_time", sample_time)
        self.samples = np.rint(delay / ts).astype(np.int64)
        self._length = int(self.samples.max()) + 1
        self._ring: NDArray[np.float64] | None = None

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        signal = np.asarray(signal, dtype=float)
        self._ring = np.repeat(signal[None], self._length, axis=0)  # (L, channels, n)
        self._head = 0
        n = signal.shape[-1]
        self._cols = np.arange(n)
        self._lag = np.broadcast_to(self.samples, (n,))
        self._uniform = bool(np.all(self._lag == self._lag[0]))
        return signal

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        self._head = (self._head + 1) % self._length
        self._ring[self._head] = signal
        if self._uniform:
            return self._ring[(self._head - int(self._lag[0])) % self._length]
        rows = (self._head - self._lag) % self._length
        return self._ring[rows, :, self._cols].T


class Bias(Stage):
    """Constant offset added to each channel, e.g. a COM reading offset.

    Args:
        offset: per channel and walker, broadcasting to ``(channels, n)``.
    """

    def __init__(self, offset: ArrayLike) -> None:
        self.offset = finite("sensor.bias", offset)
        self._out: NDArray[np.float64] | None = None

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        return signal + self.offset

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._out is None or self._out.shape != signal.shape:
            self._out = np.empty(signal.shape)
        np.add(signal, self.offset, out=self._out)
        return self._out
