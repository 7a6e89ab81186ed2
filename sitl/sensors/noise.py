"""The seeded error processes every sensor draws from: white noise, bias, seeds.

Error model of one measured vector (unit u, one value per component), after the
IMU model of Kalibr/Gazebo (Nikolic, "IMU Noise Model", ethz-asl/kalibr wiki; the
PX4 Gazebo-classic plugins use the same equations)::

    measured[k] = quantise(true[k] + bias + b[k] + sigma_d * n[k])
    b[k] = phi * b[k-1] + q * w[k],   b[-1] ~ N(0, turn_on_sigma^2)

- ``sigma_d`` the white noise of one sample [u]. From a noise density N
  [u/sqrt(Hz)] at sample period dt: sigma_d = N / sqrt(dt) (``white_sigma_from_density``).
- ``b`` the bias instability: a first-order Gauss-Markov process of random-walk
  density sigma_b [u/s/sqrt(Hz)] and correlation time tau [s], discretised exactly
  (Maybeck, "Stochastic Models, Estimation and Control" vol. 1, eq. 4-114):
  phi = exp(-dt/tau), q = sigma_b sqrt(tau/2 (1 - exp(-2 dt/tau))); tau = inf is
  the pure random walk q = sigma_b sqrt(dt). Its stationary std is sigma_b sqrt(tau/2).
- ``bias`` a constant offset [u] (hard iron, a calibration residual).

Streams: every process of every channel of every sensor draws from its own numpy
``Generator`` (PCG64) seeded by ``SeedSequence(seed, spawn_key=<the names>)``, so a
stream depends only on the run's seed and its own name: adding, removing or
reordering sensors, channels or chunk sizes changes no other stream. Normals are
drawn a chunk at a time (``CHUNK_SAMPLES``; n draws of size 1 and one of size n give
the same numbers), the chunk's errors computed in one compiled call and turned into
a Python list, so that one sample costs a list lookup and a few float additions.

The other shared parts of a sensor are beside this module: the latency line
(``delay``), the faults (``faults``) and the ``Sensor`` base with its schedule
(``sensor``).
"""

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitl.compile.jit import kernel

# Samples drawn per refill of a channel: 1 s of a 250 Hz IMU, 26 s of a 10 Hz GPS.
# A refill costs ~0.15 us per sample of 3 components (the normals and the Python list),
# whatever the size; streams do not depend on it.
CHUNK_SAMPLES = 256

Vector = tuple[float, ...]
_add = operator.add  # (map(_add, a, b): a vector sum without a Python loop)
Seed = int | np.random.SeedSequence  # a run's seed: an integer or numpy's SeedSequence


def stream_seed(seed: Seed, *names: str) -> np.random.SeedSequence:
    """The seed of the stream called ``names`` (e.g. "gps", "position", "white").

    Keyed by name, not by spawn order: SeedSequence(entropy, spawn_key=key + names),
    each name as the integer of its UTF-8 bytes (unique, stable across runs).
    """
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    key = tuple(int.from_bytes(name.encode(), "little") for name in names)
    return np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, *key))


def generator(seed: np.random.SeedSequence) -> np.random.Generator:
    """A PCG64 generator of ``seed``."""
    return np.random.Generator(np.random.PCG64(seed))


def white_sigma_from_density(noise_density: float, rate_hz: float) -> float:
    """Per-sample std [u] of white noise of density [u/sqrt(Hz)] sampled at rate_hz.

    sigma_d = N sqrt(rate) = N / sqrt(dt): the "integrating sampler" of Kalibr and
    of Gazebo's IMU plugin.
    """
    return noise_density * math.sqrt(rate_hz)


def random_walk_for_steady_state(sigma: float, correlation_time_s: float) -> float:
    """Random-walk density sigma_b [u/s/sqrt(Hz)] of a Gauss-Markov process of std sigma."""
    return sigma * math.sqrt(2.0 / correlation_time_s)


def gauss_markov_coefficients(
    random_walk: float, correlation_time_s: float, period_s: float
) -> tuple[float, float]:
    """(phi, q) of the exact discrete Gauss-Markov process (Maybeck eq. 4-114)."""
    if math.isinf(correlation_time_s):
        return 1.0, random_walk * math.sqrt(period_s)
    phi = math.exp(-period_s / correlation_time_s)
    q = random_walk * math.sqrt(
        -0.5 * correlation_time_s * math.expm1(-2.0 * period_s / correlation_time_s)
    )
    return phi, q


@kernel
def gauss_markov_path(start: np.ndarray, phi: float, increments: np.ndarray) -> np.ndarray:
    """b[k] = phi b[k-1] + increments[k], b[-1] = start; shape of increments (n, dim)."""
    n, dim = increments.shape
    path = np.empty((n, dim))
    for j in range(dim):
        b = start[j]
        for k in range(n):
            b = phi * b + increments[k, j]
            path[k, j] = b
    return path


@kernel
def error_chunk(
    start: np.ndarray,
    phi: float,
    walk_normals: np.ndarray,
    walk_q: np.ndarray,
    constant_bias: np.ndarray,
    white_normals: np.ndarray,
    white_sigma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(bias, white, bias + white, last b) of one chunk, normals of shape (n, dim).

    b[k] = phi b[k-1] + walk_normals[k] walk_q (b[-1] = start), bias = b + constant_bias,
    white = white_normals white_sigma: element by element the numpy expressions
    ``gauss_markov_path(start, phi, walk_normals * walk_q) + constant_bias`` and
    ``white_normals * white_sigma``, to the bit, in one call.
    """
    n, dim = white_normals.shape
    bias = np.empty((n, dim))
    white = np.empty((n, dim))
    total = np.empty((n, dim))
    end = np.empty(dim)
    for j in range(dim):
        b = start[j]
        q = walk_q[j]
        c = constant_bias[j]
        s = white_sigma[j]
        for k in range(n):
            b = phi * b + walk_normals[k, j] * q
            w = white_normals[k, j] * s
            bias[k, j] = b + c
            white[k, j] = w
            total[k, j] = (b + c) + w
        end[j] = b
    return bias, white, total, end


@dataclass(frozen=True)
class NoiseSpec:
    """Error model of one measured vector, in the measurement's unit u.

    Each field is one value for every component or a tuple of one per component.
    """

    white_sigma: float | Vector = 0.0  # per-sample white noise std [u]
    bias: float | Vector = 0.0  # constant offset [u]
    turn_on_sigma: float | Vector = 0.0  # std of the bias process at switch-on [u]
    random_walk: float | Vector = 0.0  # bias random-walk density sigma_b [u/s/sqrt(Hz)]
    correlation_time_s: float = math.inf  # tau of the bias process [s]; inf: random walk
    quantum: float = 0.0  # output resolution [u]; 0: none

    def __post_init__(self) -> None:
        """Refuse negative deviations, resolutions and correlation times."""
        for name in ("white_sigma", "turn_on_sigma", "random_walk"):
            if np.min(np.asarray(getattr(self, name), dtype=float)) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.correlation_time_s > 0.0:
            raise ValueError(f"correlation_time_s must be > 0, got {self.correlation_time_s!r}")
        if self.quantum < 0.0:
            raise ValueError(f"quantum must be >= 0, got {self.quantum!r}")


def _components(value: float | Sequence[float], dim: int) -> np.ndarray:
    """A value, or a sequence of one per component, as an array of dim floats."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.ndim != 1 or array.size not in (1, dim):
        raise ValueError(f"expected a number or {dim} numbers, got {value!r}")
    return np.full(dim, float(array[0])) if array.size == 1 else array


class NoiseChannel:
    """The seeded error of one dim-component measurement sampled every period_s.

    ``measure(true)`` adds the next error sample to a true vector (``add1`` and
    ``add3``: the same without faults, faster). Samples are consumed one per call,
    whatever the caller's clock: the bias process advances by one nominal period per
    sample.
    """

    def __init__(
        self,
        spec: NoiseSpec,
        dim: int,
        period_s: float,
        seed: np.random.SeedSequence,
        *,
        scale: float = 1.0,
        chunk: int = CHUNK_SAMPLES,
    ) -> None:
        """Channel of ``spec`` with every deviation multiplied by ``scale`` (0: exact)."""
        if scale < 0.0:
            raise ValueError(f"scale must be >= 0, got {scale!r}")
        self.spec = spec
        self.dim = dim
        self.period_s = period_s
        self.white_sigma = _components(spec.white_sigma, dim) * scale
        self.constant_bias = _components(spec.bias, dim)
        random_walk = _components(spec.random_walk, dim) * scale
        # (phi, q) of a unit density, scaled per component
        self.phi, q = gauss_markov_coefficients(1.0, spec.correlation_time_s, period_s)
        self.walk_q = random_walk * q
        self.quantum = spec.quantum
        self._chunk = chunk
        self._white_rng = generator(stream_seed(seed, "white"))
        self._walk_rng = generator(stream_seed(seed, "walk"))
        turn_on = _components(spec.turn_on_sigma, dim) * scale
        initial = generator(stream_seed(seed, "turn-on")).standard_normal(dim)
        self.initial_bias = turn_on * initial  # the bias process at switch-on [u]
        self._state = self.initial_bias.copy()
        self._has_white = bool(np.any(self.white_sigma > 0.0))
        self._has_walk = bool(np.any(self.walk_q > 0.0))
        self._quantised = self.quantum > 0.0
        self._zeros = np.zeros(dim)
        # the chunk's bias + white noise, one list of dim floats per sample (dim > 1)
        # or one float per sample (dim == 1); its bias and white noise as arrays
        self._total: list[Any] = []
        self._white = np.zeros((0, dim))
        self._bias = np.zeros((0, dim))
        self._k = 0  # samples of the chunk taken

    @property
    def bias_state(self) -> np.ndarray:
        """Constant bias plus bias process at the last sample taken [u]."""
        if self._k == 0:
            initial: np.ndarray = self.constant_bias + self._state
            return initial
        last: np.ndarray = self._bias[self._k - 1].copy()
        return last

    @property
    def stationary_bias_sigma(self) -> np.ndarray:
        """Std of the bias process in the long run [u] (inf for a random walk)."""
        if self.phi == 1.0:
            return np.where(self.walk_q > 0.0, math.inf, 0.0)
        sigma: np.ndarray = self.walk_q / math.sqrt(1.0 - self.phi * self.phi)
        return sigma

    def _refill(self) -> None:
        """Draw the next chunk of white noise and bias process."""
        n, dim = self._chunk, self.dim
        # a process without noise multiplies zeros by zeros, as it added zeros before
        if self._has_white:
            white_normals, white_sigma = self._white_rng.standard_normal((n, dim)), self.white_sigma
        else:
            white_normals, white_sigma = np.zeros((n, dim)), self._zeros
        if self._has_walk:
            walk_normals, walk_q = self._walk_rng.standard_normal((n, dim)), self.walk_q
        else:
            walk_normals, walk_q = np.zeros((n, dim)), self._zeros
        self._bias, self._white, total, self._state = error_chunk(
            self._state,
            self.phi,
            walk_normals,
            walk_q,
            self.constant_bias,
            white_normals,
            white_sigma,
        )
        self._total = total.ravel().tolist() if dim == 1 else total.tolist()
        self._k = 0

    def add1(self, true: float) -> float:
        """``measure((true,))[0]`` of a one-component channel [u]."""
        if self._quantised:
            return self.measure((true,))[0]
        k = self._k
        try:
            error = self._total[k]
        except IndexError:
            self._refill()
            k = 0
            error = self._total[0]
        self._k = k + 1
        return true + error  # type: ignore[no-any-return]

    def add3(self, true: Sequence[float]) -> tuple[float, float, float]:
        """``measure(true)`` of a three-component channel [u]."""
        if self._quantised:
            x, y, z = self.measure(true)
            return x, y, z
        k = self._k
        try:
            ex, ey, ez = self._total[k]
        except IndexError:
            self._refill()
            k = 0
            ex, ey, ez = self._total[0]
        self._k = k + 1
        x, y, z = true
        return x + ex, y + ey, z + ez

    def measure(
        self,
        true: Sequence[float],
        noise_scale: float = 1.0,
        extra_bias: Sequence[float] | None = None,
    ) -> Vector:
        """``true`` [u] plus the next error sample; white noise times noise_scale."""
        k = self._k
        if k >= len(self._total):
            self._refill()
            k = 0
        self._k = k + 1
        error = [self._total[k]] if self.dim == 1 else self._total[k]
        if noise_scale == 1.0 and extra_bias is None and self.quantum <= 0.0:
            return tuple(map(_add, true, error))  # the common case: the sum only
        if noise_scale != 1.0:
            more = noise_scale - 1.0
            white = self._white[k].tolist()
            error = [e + more * w for e, w in zip(error, white, strict=True)]
        if extra_bias is not None:
            error = [e + b for e, b in zip(error, extra_bias, strict=True)]
        values = [x + e for x, e in zip(true, error, strict=True)]
        if self.quantum > 0.0:
            quantum = self.quantum
            values = [math.floor(v / quantum + 0.5) * quantum for v in values]
        return tuple(values)
