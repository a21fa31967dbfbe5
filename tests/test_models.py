"""Tier 1-2 tests of the LIP model maps (footplace.models, paper eqs. (1)-(10), (12), (19))."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footplace import models
from footplace.models import (
    GRAVITY,
    end_velocity,
    gait_rms,
    nominal_alpha,
    nominal_beta,
    periodic_gait,
    placement_error,
    placement_for_velocity,
    predicted_velocity_error,
    propagate,
    relative_placement_for_velocity,
    time_constant,
    transition_matrix,
)

STEP_TIME = 0.5  # T_step of the paper [s]


def four_digits(values):
    """Each value rounded to 4 significant digits (as printed in the paper / notes)."""
    return [float(f"{v:.4g}") for v in np.ravel(values)]


# -- nominal coefficients α0, β0 (eqs. (12), (19)) --------------------------------------


@pytest.mark.parametrize(
    ("com_height", "alpha0", "beta0"),
    [
        (1.2, [5.629, 2.208, 0.0], [0.3923, -0.1776, 0.0]),
        (1.32, [4.978, 2.082, 0.0], [0.4182, -0.2009, 0.0]),  # Case 3: 10 % vertical offset
    ],
)
def test_nominal_coefficients_match_paper_to_four_digits(com_height, alpha0, beta0):
    assert GRAVITY == 9.81
    assert four_digits(nominal_alpha(com_height, STEP_TIME)) == alpha0
    assert four_digits(nominal_beta(com_height, STEP_TIME)) == beta0


def rk4_end_velocity(com_rel_stance, velocity, duration, t_c, steps=2000):
    """ẋ(duration) of the LIP ODE ẍ = x / T_c² by classical RK4 (no closed form involved)."""
    h = duration / steps
    state = np.array([com_rel_stance, velocity], dtype=float)

    def f(s):
        return np.array([s[1], s[0] / t_c**2])

    for _ in range(steps):
        k1 = f(state)
        k2 = f(state + h / 2 * k1)
        k3 = f(state + h / 2 * k2)
        k4 = f(state + h * k3)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state[1]


@pytest.mark.parametrize("com_height", [1.2, 1.32])
def test_nominal_coefficients_match_the_integrated_lip_ode(com_height):
    """α0 = ∂ẋ_f/∂(x_0, ẋ_0) of the integrated ODE; β0 inverts it for x_0 = −p (eqs. (12), (19)).

    RK4 with 2000 steps agrees with the closed forms to 6e-15 (relative); 5e-14 allowed.
    """
    t_c = np.sqrt(com_height / 9.81)
    np.testing.assert_allclose(time_constant(com_height), t_c, rtol=1e-15)
    a_x = rk4_end_velocity(1.0, 0.0, STEP_TIME, t_c)  # ẋ_f per metre of x_0
    a_v = rk4_end_velocity(0.0, 1.0, STEP_TIME, t_c)  # ẋ_f per m/s of ẋ_0
    np.testing.assert_allclose(nominal_alpha(com_height, STEP_TIME), [a_x, a_v, 0.0], rtol=5e-14, atol=0)
    # ẋ_d = a_x·(−p) + a_v·ẋ_0  ⇒  p = (a_v/a_x)·ẋ_0 − (1/a_x)·ẋ_d
    np.testing.assert_allclose(
        nominal_beta(com_height, STEP_TIME), [a_v / a_x, -1 / a_x, 0.0], rtol=5e-14, atol=0
    )


def test_nominal_coefficients_use_gravity_argument():
    # z / g enters only through T_c: doubling both leaves α0, β0 unchanged.
    np.testing.assert_allclose(
        nominal_alpha(2.4, STEP_TIME, gravity=2 * 9.81), nominal_alpha(1.2, STEP_TIME), rtol=1e-14
    )
    assert not np.allclose(nominal_alpha(1.2, STEP_TIME, gravity=9.0), nominal_alpha(1.2, STEP_TIME))


def test_nominal_coefficients_broadcast_over_batch_axes():
    heights = np.array([[1.0], [1.1], [1.2], [1.32]])  # (4, 1)
    step_times = np.array([0.4, 0.5, 0.6])  # (3,)
    alpha = nominal_alpha(heights, step_times)
    beta = nominal_beta(heights, step_times)
    assert alpha.shape == (4, 3, 3)
    assert beta.shape == (4, 3, 3)
    for i in range(4):
        for j in range(3):
            np.testing.assert_array_equal(alpha[i, j], nominal_alpha(heights[i, 0], step_times[j]))
            np.testing.assert_array_equal(beta[i, j], nominal_beta(heights[i, 0], step_times[j]))


def test_scalar_inputs_give_batch_shape_empty():
    assert nominal_alpha(1.2, 0.5).shape == (3,)
    assert np.shape(time_constant(1.2)) == ()
    x, v = propagate(0.1, 0.2, 0.5, time_constant(1.2))
    assert np.shape(x) == () and np.shape(v) == ()


# -- propagation, eqs. (1)-(2) -----------------------------------------------------------


def rk4_lip(x0, v0, duration, t_c, ticks=5000):
    """Independent RK4 integration of ẍ = x / T_c² (x relative to the stance foot)."""
    h = duration / ticks
    x, v = np.array(x0, dtype=float), np.array(v0, dtype=float)
    w2 = 1.0 / t_c**2

    def f(x, v):
        return v, w2 * x

    for _ in range(ticks):
        k1x, k1v = f(x, v)
        k2x, k2v = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = f(x + h * k3x, v + h * k3v)
        x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return x, v


def test_propagate_matches_numerical_integration(rng):
    t_c = time_constant(np.array([1.0, 1.2, 1.32, 0.9, 1.5]))
    x0 = rng.uniform(-0.3, 0.3, 5)
    v0 = rng.uniform(-1.0, 1.0, 5)
    for duration in (0.05, 0.5, 0.8):
        x_ref, v_ref = rk4_lip(x0, v0, duration, t_c)
        x, v = propagate(x0, v0, duration, t_c)
        np.testing.assert_allclose(x, x_ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(v, v_ref, rtol=1e-10, atol=1e-12)


def test_propagate_is_a_semigroup_and_zero_duration_is_identity(rng):
    t_c = time_constant(1.2)
    x0, v0 = rng.normal(size=4), rng.normal(size=4)
    x1, v1 = propagate(*propagate(x0, v0, 0.2, t_c), 0.3, t_c)
    x2, v2 = propagate(x0, v0, 0.5, t_c)
    np.testing.assert_allclose(x1, x2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(v1, v2, rtol=1e-12, atol=1e-14)
    x3, v3 = propagate(x0, v0, 0.0, t_c)
    np.testing.assert_array_equal(x3, x0)
    np.testing.assert_array_equal(v3, v0)


def test_transition_matrix_applies_propagate(rng):
    t_c = time_constant(np.array([1.1, 1.2, 1.3]))  # (3,)
    durations = np.array([[0.1], [0.5]])  # (2, 1)
    phi = transition_matrix(durations, t_c)
    assert phi.shape == (2, 3, 2, 2)
    x0, v0 = rng.normal(size=3), rng.normal(size=3)
    xf, vf = propagate(x0, v0, durations, t_c)
    state = phi @ np.stack(np.broadcast_arrays(x0, v0), axis=-1)[None, ..., None]
    np.testing.assert_allclose(state[..., 0, 0], xf, rtol=1e-14)
    np.testing.assert_allclose(state[..., 1, 0], vf, rtol=1e-14)
    # det Φ = cosh² − sinh² = 1 (the LIP flow preserves phase-space area)
    np.testing.assert_allclose(np.linalg.det(phi), 1.0, rtol=1e-12)


def test_end_velocity_is_alpha0_map(rng):
    # eq. (12)-(13) without errors: ẋ_f = α1 x_0 + α2 ẋ_0 with x_0 = −p (α3 = 0)
    x0, v0 = rng.normal(size=6), rng.normal(size=6)
    alpha0 = nominal_alpha(1.2, STEP_TIME)
    np.testing.assert_allclose(
        end_velocity(x0, v0, STEP_TIME, time_constant(1.2)),
        alpha0[0] * x0 + alpha0[1] * v0 + alpha0[2],
        rtol=1e-13,
        atol=1e-15,
    )


# -- placement, eqs. (7), (9), (19) ------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    velocity=st.floats(-3.0, 3.0),
    target=st.floats(-3.0, 3.0),
    com_height=st.floats(0.3, 2.0),
    step_time=st.floats(0.2, 1.0),
)
def test_relative_placement_then_propagate_reaches_target(velocity, target, com_height, step_time):
    t_c = time_constant(com_height)
    p = relative_placement_for_velocity(velocity, target, step_time, t_c)
    # the new stance foot is p ahead of the COM, so COM relative to stance is −p
    _, v_end = propagate(-p, velocity, step_time, t_c)
    assert v_end == pytest.approx(target, abs=1e-12)


def test_placement_for_velocity_is_com_plus_relative_placement(rng):
    t_c = time_constant(rng.uniform(0.8, 1.5, 7))
    x0 = rng.normal(size=7)
    v0, vd = rng.normal(size=7), rng.normal(size=7)
    relative = relative_placement_for_velocity(v0, vd, STEP_TIME, t_c)
    np.testing.assert_allclose(placement_for_velocity(x0, v0, vd, STEP_TIME, t_c), x0 + relative, rtol=1e-15)
    # eq. (7) term by term: x0 + T_c ẋ0 coth τ − T_c ẋd csch τ
    tau = STEP_TIME / t_c
    np.testing.assert_allclose(
        placement_for_velocity(x0, v0, vd, STEP_TIME, t_c),
        x0 + t_c * v0 / np.tanh(tau) - t_c * vd / np.sinh(tau),
        rtol=1e-13,
        atol=1e-15,
    )


def test_relative_placement_is_beta0_map(rng):
    # eq. (19) without errors: p = β1 ẋ_0 + β2 ẋ_d
    v0, vd = rng.normal(size=5), rng.normal(size=5)
    beta0 = nominal_beta(1.2, STEP_TIME)
    np.testing.assert_allclose(
        relative_placement_for_velocity(v0, vd, STEP_TIME, time_constant(1.2)),
        beta0[0] * v0 + beta0[1] * vd,
        rtol=1e-13,
        atol=1e-15,
    )


@pytest.mark.parametrize("velocity", [0.0, 0.5, -0.3, 1.7])
@pytest.mark.parametrize("com_height", [0.8, 1.2, 1.32])
def test_periodic_gait_is_a_fixed_point(velocity, com_height):
    t_c = time_constant(com_height)
    x0, v0 = periodic_gait(velocity, STEP_TIME, t_c)
    assert v0 == velocity
    xf, vf = propagate(x0, v0, STEP_TIME, t_c)
    np.testing.assert_allclose(vf, velocity, rtol=1e-14, atol=1e-14)  # measured 7.6e-16 rel (was rtol=1e-7)
    np.testing.assert_allclose(xf, -x0, rtol=1e-14, atol=1e-14)  # symmetric arc
    p = relative_placement_for_velocity(vf, velocity, STEP_TIME, t_c)
    np.testing.assert_allclose(-p, x0, rtol=1e-14, atol=1e-14)  # next step starts where this one did
    np.testing.assert_allclose(p, t_c * velocity * np.tanh(STEP_TIME / t_c / 2), rtol=1e-14, atol=1e-14)


# -- error propagation, eqs. (6) and (10) -------------------------------------------------


def test_predicted_velocity_error_is_difference_of_predictions(rng):
    t_c = time_constant(rng.uniform(0.9, 1.4, 8))
    x0, v0 = rng.normal(size=8), rng.normal(size=8)
    e_x, e_v = rng.normal(scale=0.05, size=8), rng.normal(scale=0.1, size=8)
    for look_ahead in (0.0, 0.2, 0.5):
        with_error = propagate(x0 + e_x, v0 + e_v, look_ahead, t_c)[1]
        without = propagate(x0, v0, look_ahead, t_c)[1]
        np.testing.assert_allclose(
            predicted_velocity_error(e_x, e_v, look_ahead, t_c), with_error - without, rtol=1e-9, atol=1e-13
        )


def test_placement_error_is_difference_of_placements(rng):
    t_c = time_constant(rng.uniform(0.9, 1.4, 8))
    x0, v0, vd = rng.normal(size=8), rng.normal(size=8), rng.normal(size=8)
    e_x, e_v = rng.normal(scale=0.05, size=8), rng.normal(scale=0.1, size=8)
    look_ahead = 0.3
    v_hat_err = propagate(x0 + e_x, v0 + e_v, look_ahead, t_c)[1]  # eq. (5)
    v_hat = propagate(x0, v0, look_ahead, t_c)[1]
    p_err = relative_placement_for_velocity(v_hat_err, vd, STEP_TIME, t_c)  # eqs. (8)-(9)
    p = relative_placement_for_velocity(v_hat, vd, STEP_TIME, t_c)
    got = placement_error(e_x, e_v, look_ahead, STEP_TIME, t_c)
    np.testing.assert_allclose(got, p_err - p, rtol=1e-9, atol=1e-13)
    # the expanded form of eq. (10)
    tau_s, tau_la = STEP_TIME / t_c, look_ahead / t_c
    expanded = np.sinh(tau_la) / np.tanh(tau_s) * e_x + t_c * np.cosh(tau_la) / np.tanh(tau_s) * e_v
    np.testing.assert_allclose(got, expanded, rtol=1e-12, atol=1e-15)


def test_error_maps_are_linear(rng):
    t_c = time_constant(1.2)
    e1, e2 = rng.normal(size=(2, 2))

    def f(e):
        return placement_error(e[0], e[1], 0.25, STEP_TIME, t_c)

    np.testing.assert_allclose(f(2.0 * e1 - 3.0 * e2), 2.0 * f(e1) - 3.0 * f(e2), rtol=1e-12)
    assert placement_error(0.0, 0.0, 0.25, STEP_TIME, t_c) == 0.0


# -- RMS of the periodic gait (SNR reference) ---------------------------------------------


def test_gait_rms_matches_dense_average_and_closed_form():
    com_height, velocity = 1.2, 0.5
    t_c = time_constant(com_height)
    rms_x, rms_v = gait_rms(velocity, STEP_TIME, t_c)
    # direct dense average over the step (a million samples of the closed-form arc)
    x0, v0 = periodic_gait(velocity, STEP_TIME, t_c)
    t = np.linspace(0.0, STEP_TIME, 1_000_001)
    s = t / t_c
    x = x0 * np.cosh(s) + v0 * t_c * np.sinh(s)
    v = x0 * np.sinh(s) / t_c + v0 * np.cosh(s)
    np.testing.assert_allclose(rms_x, np.sqrt(np.trapezoid(x**2, t) / STEP_TIME), rtol=1e-6)
    np.testing.assert_allclose(rms_v, np.sqrt(np.trapezoid(v**2, t) / STEP_TIME), rtol=1e-6)
    # closed form: x(t) = T_c ẋ sinh((t − T/2)/T_c) / cosh(τ/2)
    tau = STEP_TIME / t_c
    exact_x = t_c * velocity / np.cosh(tau / 2) * np.sqrt((np.sinh(tau) - tau) / (2 * tau))
    exact_v = velocity / np.cosh(tau / 2) * np.sqrt((np.sinh(tau) + tau) / (2 * tau))
    np.testing.assert_allclose(rms_x, exact_x, rtol=1e-6)
    np.testing.assert_allclose(rms_v, exact_v, rtol=1e-6)


def test_gait_rms_broadcasts():
    velocities = np.array([0.2, 0.5, 1.0])
    t_c = time_constant(np.array([[1.0], [1.2]]))  # (2, 1)
    rms_x, rms_v = gait_rms(velocities, STEP_TIME, t_c)
    assert rms_x.shape == rms_v.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            x, v = gait_rms(velocities[j], STEP_TIME, t_c[i, 0])
            np.testing.assert_allclose(rms_x[i, j], x, rtol=1e-13)
            np.testing.assert_allclose(rms_v[i, j], v, rtol=1e-13)
    # RMS scales linearly with the gait velocity
    np.testing.assert_allclose(rms_v[:, 2], 5 * rms_v[:, 0], rtol=1e-12)


def test_the_package_exports_exactly_the_public_names_of_its_modules():
    """``footplace.models.__all__`` is the union of its modules' ``__all__``, each listing every public
    function or constant the module defines, and ``import *`` gives exactly those objects."""
    import inspect

    from footplace.models import lip, lowpass

    exported = set()
    for module in (lip, lowpass):
        defined = {
            name
            for name, value in vars(module).items()
            if not name.startswith("_")
            and (name.isupper() or (inspect.isfunction(value) and value.__module__ == module.__name__))
        }
        assert set(module.__all__) == defined, module.__name__
        exported |= defined
    assert sorted(models.__all__) == sorted(exported) and len(set(models.__all__)) == len(models.__all__)
    namespace = {}
    exec("from footplace.models import *", namespace)
    assert {k: v for k, v in namespace.items() if k != "__builtins__"} == {
        name: getattr(lip if name in lip.__all__ else lowpass, name) for name in exported
    }


def test_lowpass_gain_is_the_exact_sampled_first_order_response():
    from footplace.models import lowpass_gain

    np.testing.assert_allclose(
        lowpass_gain([0.0, 0.01, 0.0062], 0.001), [1.0, 1 - np.exp(-0.1), 1 - np.exp(-1 / 6.2)]
    )
