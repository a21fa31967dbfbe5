"""Walker throughput in walker-ticks per second, per core (the paper's Case 2).

One walker-tick is one walker advanced by one ``dt``: the closed-form LIP
step, the sensor chain (white noise → low-pass) and, once per step, the
policy's touchdown update. The setting is Case 2: true and model COM height
1.2 m, step time 0.5 s, dt = 1 ms, target 0.5 m/s, 110 dB sensor noise and
a 6.2 ms low-pass, with the :class:`OnlineEstimationPolicy`.

Three numbers come out:

* the batched :class:`SagittalWalker` at N = 1, 100 and 10 000 walkers;
* a plain scalar loop of the same walker (Python floats, :mod:`random` and
  :mod:`math`; the LIP policy of eqs. (2) and (9) at touchdown), written
  below for comparison only;
* their ratio, vectorised at N = 10 000 over the scalar loop.

numpy runs single-threaded here (the BLAS thread counts are pinned to 1
before numpy is imported), so the figures are per core. This is a
measurement, not a test: it prints numbers and never fails on timing.

Usage::

    python benchmarks/bench_walker.py [--quick] [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import math  # noqa: E402
import random  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _cli import run  # noqa: E402
from footplace.control import LipPolicy, OnlineEstimationPolicy  # noqa: E402
from footplace.models import GRAVITY, gait_rms, time_constant  # noqa: E402
from footplace.sensing import SensorChain, noise_std_for_snr  # noqa: E402
from footplace.sim import SagittalWalker  # noqa: E402

COM_HEIGHT = 1.2  # true and model COM height [m]
STEP_TIME = 0.5  # [s]
DT = 0.001  # [s]
TARGET_VELOCITY = 0.5  # [m/s]
SNR_DB = 110.0  # [dB]
LOWPASS_TIME_CONSTANT = 0.0062  # [s]

# (walkers, steps per run, timed runs); one untimed warm-up run precedes them
SIZES = ((1, 40, 5), (100, 40, 5), (10_000, 10, 3))
QUICK_SIZES = ((1, 10, 3), (100, 10, 3), (10_000, 2, 2))
SCALAR = (4, 40, 5)  # walkers run one after the other, steps, timed runs
QUICK_SCALAR = (2, 10, 3)


def case2_noise_std():
    """σ of [position [m], velocity [m/s]] for 110 dB against the Case 2 gait."""
    return noise_std_for_snr(SNR_DB, gait_rms(TARGET_VELOCITY, STEP_TIME, time_constant(COM_HEIGHT)))


def make_case2(n, policy_class=OnlineEstimationPolicy, noise_std=None):
    """A Case 2 walker batch of ``n`` (seeds 0..n−1) and its policy."""
    noise_std = case2_noise_std() if noise_std is None else noise_std
    sensor = SensorChain.from_parameters(
        n, DT, seeds=range(n), noise_std=noise_std, lowpass_time_constant=LOWPASS_TIME_CONSTANT
    )
    walker = SagittalWalker(COM_HEIGHT, STEP_TIME, DT, n=n, sensor=sensor)
    return walker, policy_class(com_height=COM_HEIGHT, step_time=STEP_TIME, n=n)


def time_vectorised(n, steps, runs, policy_class=OnlineEstimationPolicy, noise_std=None):
    """Walker-ticks/s of ``SagittalWalker.run`` (median, min, max over ``runs``)."""
    walker, policy = make_case2(n, policy_class, noise_std)
    policy.reset()
    walker.run(policy, steps, TARGET_VELOCITY)  # warm-up: buffers, caches
    seconds = []
    for _ in range(runs):
        policy.reset()
        start = time.perf_counter()
        log = walker.run(policy, steps, TARGET_VELOCITY)
        seconds.append(time.perf_counter() - start)
    if log.fallen.any():
        raise RuntimeError("a Case 2 walker fell: the benchmark is not measuring a walk")
    return _rates(n * steps * walker.ticks_per_step, seconds)


def scalar_walk(
    seed,
    steps,
    *,
    com_height=COM_HEIGHT,
    model_com_height=COM_HEIGHT,
    step_time=STEP_TIME,
    dt=DT,
    target_velocity=TARGET_VELOCITY,
    noise_std=(0.0, 0.0),
    lowpass_time_constant=LOWPASS_TIME_CONSTANT,
    reach=1.0,
    gravity=GRAVITY,
):
    """One walker of the batched simulator, written as a plain scalar loop.

    Per tick: the closed-form LIP step [x, ẋ] ← Φ(dt) [x, ẋ] (eqs. (1)-(2)),
    Gaussian noise on the world COM position and the velocity, and the
    first-order low-pass y ← y + a (u − y), a = 1 − exp(−dt/τ). At touchdown:
    the LIP policy p = β1 (α1 x̃_0 + α2 x̃̇_0) + β2 ẋ_d (eqs. (2), (9)) from the
    measured state at the start of the step, the foot placed at p from the
    measured COM, and the reach check.

    Returns:
        the true end-of-step velocities [m/s], one per step walked.
    """
    gauss = random.Random(seed).gauss
    sigma_x, sigma_v = (float(s) for s in noise_std)
    t_c = math.sqrt(com_height / gravity)
    tau = dt / t_c
    a, b, c = math.cosh(tau), t_c * math.sinh(tau), math.sinh(tau) / t_c  # Φ(dt)
    model_t_c = math.sqrt(model_com_height / gravity)
    tau_s = step_time / model_t_c
    alpha1, alpha2 = math.sinh(tau_s) / model_t_c, math.cosh(tau_s)  # eq. (13), α0
    beta1, beta2 = model_t_c / math.tanh(tau_s), -model_t_c / math.sinh(tau_s)  # eq. (20), β0
    gain = -math.expm1(-dt / lowpass_time_constant) if lowpass_time_constant > 0 else 1.0
    ticks = round(step_time / dt)

    x, v, stance = 0.0, 0.0, 0.0  # COM rel. stance [m], velocity [m/s], foothold [m]
    y_x, y_v = stance + x, v  # the filter settled at the true state
    velocity_final = []
    for _ in range(steps):
        placement = beta1 * (alpha1 * (y_x - stance) + alpha2 * y_v) + beta2 * target_velocity
        for _ in range(ticks):
            x, v = a * x + b * v, c * x + a * v
            y_x += gain * (stance + x + gauss(0.0, sigma_x) - y_x)
            y_v += gain * (v + gauss(0.0, sigma_v) - y_v)
        velocity_final.append(v)
        new_stance = y_x + placement  # the foot lands at p from the measured COM
        realized = new_stance - (stance + x)
        if abs(x) > reach or abs(realized) > reach:
            break
        x, stance = -realized, new_stance
    return velocity_final


def time_scalar(walkers, steps, runs):
    """Walker-ticks/s of :func:`scalar_walk`, walkers one after the other."""
    noise_std = case2_noise_std()
    ticks = round(STEP_TIME / DT)
    seconds = []
    for _ in range(runs):
        start = time.perf_counter()
        for seed in range(walkers):
            scalar_walk(seed, steps, noise_std=noise_std)
        seconds.append(time.perf_counter() - start)
    return _rates(walkers * steps * ticks, seconds)


def scalar_matches_vectorised(steps=20):
    """Largest |Δẋ_f| [m/s] between the scalar loop and SagittalWalker (noise off, LIP policy).

    The scalar loop is only a fair yardstick if it computes the same walk;
    without noise both are deterministic and must agree to rounding.
    """
    walker, policy = make_case2(1, LipPolicy, noise_std=(0.0, 0.0))
    log = walker.run(policy, steps, TARGET_VELOCITY).axis(0)  # the sagittal view, (steps, n)
    scalar = np.array(scalar_walk(0, steps))
    return float(np.max(np.abs(scalar - log.velocity_final[:, 0])))


def noise_costs(samples=1_000_000, runs=5):
    """ns per Gaussian draw: a walker's numpy generator (as WhiteNoise draws) and ``random.gauss``.

    The floor of the vectorised walker is two of the first per walker-tick;
    the scalar loop pays two of the second per tick.
    """
    generator = np.random.Generator(np.random.SFC64(0))
    out = np.empty(samples, np.float32)
    numpy_ns = min(_timed(lambda: generator.standard_normal(out=out, dtype=np.float32)) for _ in range(runs))
    count = samples // 10
    gauss = random.Random(0).gauss
    python_ns = min(_timed(lambda: [gauss(0.0, 1.0) for _ in range(count)]) for _ in range(runs))
    return {"numpy_sfc64_float32_ns": numpy_ns / samples * 1e9, "random_gauss_ns": python_ns / count * 1e9}


def _timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _rates(walker_ticks, seconds):
    return {
        "walker_ticks": walker_ticks,
        "seconds_median": statistics.median(seconds),
        "rate_median": walker_ticks / statistics.median(seconds),
        "rate_min": walker_ticks / max(seconds),
        "rate_max": walker_ticks / min(seconds),
    }


def measure(quick=False):
    """All the walker numbers, as a dict."""
    results = {"vectorised": {}, "check_max_abs_velocity_difference": scalar_matches_vectorised()}
    for n, steps, runs in QUICK_SIZES if quick else SIZES:
        results["vectorised"][n] = time_vectorised(n, steps, runs)
    results["scalar"] = time_scalar(*(QUICK_SCALAR if quick else SCALAR))
    results["noise_costs"] = noise_costs(100_000 if quick else 1_000_000)
    largest = max(results["vectorised"])
    n, steps, runs = (QUICK_SIZES if quick else SIZES)[-1]
    results["noise_off"] = {n: time_vectorised(n, steps, runs, noise_std=(0.0, 0.0))}
    results["ratio"] = results["vectorised"][largest]["rate_median"] / results["scalar"]["rate_median"]
    results["ratio_n"] = largest
    return results


def report(results):
    lines = [
        "Walker throughput, Case 2 (110 dB, τ = 6.2 ms, OnlineEstimationPolicy), one core",
        f"{'':24s}{'walker-ticks/s':>16s}{'(min .. max)':>26s}",
    ]
    for n, r in results["vectorised"].items():
        lines.append(
            f"{'SagittalWalker N=' + str(n):24s}{r['rate_median']:16.3e}"
            f"{r['rate_min']:14.3e} .. {r['rate_max']:.3e}"
        )
    for n, r in results["noise_off"].items():
        lines.append(
            f"{'  same, noise off N=' + str(n):24s}{r['rate_median']:16.3e}"
            f"{r['rate_min']:14.3e} .. {r['rate_max']:.3e}"
        )
    r = results["scalar"]
    lines.append(
        f"{'scalar Python loop':24s}{r['rate_median']:16.3e}{r['rate_min']:14.3e} .. {r['rate_max']:.3e}"
    )
    lines.append(f"ratio vectorised N={results['ratio_n']} / scalar: {results['ratio']:.1f}x")
    costs = results["noise_costs"]
    lines.append(
        f"one Gaussian draw: {costs['numpy_sfc64_float32_ns']:.1f} ns (a walker's SFC64 generator), "
        f"{costs['random_gauss_ns']:.0f} ns (random.gauss); two per walker-tick"
    )
    lines.append(
        "scalar loop vs SagittalWalker, noise off, LIP policy: "
        f"max |Δẋ_f| = {results['check_max_abs_velocity_difference']:.1e} m/s"
    )
    return "\n".join(lines)


if __name__ == "__main__":
    run(__doc__, measure, report, quick_help="fewer steps and runs (a smoke run)")
