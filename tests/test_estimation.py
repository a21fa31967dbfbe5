"""Tier 1-2 tests of the Tikhonov estimator (eqs. (15)-(17), (22)) and the FIFO windows."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footplace.errors import ConfigError
from footplace.estimation import (
    FifoWindow,
    ScaledFifoWindow,
    WindowedTikhonov,
    column_scales,
    step_weights,
    tikhonov_solve,
)
from footplace.estimation.window import ROWWISE_SIZE
from footplace.models import nominal_alpha, nominal_beta

PAPER_REG = np.array([0.1, 0.1, 0.001])  # diag(Q1) = diag(Q2)


def objective(theta, features, targets, prior, row_weights, reg):
    """Eq. (15): ‖Xθ − y‖²_P + ‖θ − θ0‖²_Q with diagonal P and Q."""
    residual = features @ theta - targets
    return np.sum(row_weights * residual**2) + np.sum(reg * (theta - prior) ** 2)


def augmented_lstsq(features, targets, prior, row_weights, reg):
    """Independent minimiser of (15): ordinary least squares on the stacked system

    [√P X; √Q] θ ≈ [√P y; √Q θ0]   (solved by SVD, never forming the normal equations).
    """
    sp, sq = np.sqrt(row_weights), np.sqrt(reg)
    a = np.vstack([sp[:, None] * features, np.diag(sq)])
    b = np.concatenate([sp * targets, sq * prior])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def newton_minimiser(features, targets, prior, row_weights, reg, iterations=3):
    """A second independent minimiser: Newton steps on (15) from θ0 with a numerical Hessian."""
    n = prior.size
    theta = prior.copy()
    h = 1e-4
    for _ in range(iterations):

        def grad(t):
            return 2 * features.T @ (row_weights * (features @ t - targets)) + 2 * reg * (t - prior)

        hess = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            hess[:, j] = (grad(theta + e) - grad(theta - e)) / (2 * h)
        theta = theta - np.linalg.solve(hess, grad(theta))
    return theta


def random_problem(rng, k=6, n=3):
    """A well-conditioned random problem: every entry of X has magnitude in [0.5, 2]."""
    features = rng.uniform(0.5, 2.0, (k, n)) * rng.choice([-1.0, 1.0], (k, n))
    features[:, -1] = 1.0  # the constant column of eqs. (14), (21)
    targets = rng.normal(size=k)
    prior = rng.normal(size=n)
    row_weights = rng.uniform(0.1, 1.0, k)
    reg = rng.uniform(0.01, 1.0, n)
    return features, targets, prior, row_weights, reg


# -- step_weights, eq. (17) ---------------------------------------------------------------


def test_step_weights_are_gain_times_index():
    np.testing.assert_allclose(step_weights(6), [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], rtol=1e-15)
    np.testing.assert_allclose(step_weights(2, 0.1), [0.1, 0.2], rtol=1e-15)
    np.testing.assert_allclose(step_weights(4, 2.5), 2.5 * np.arange(1, 5), rtol=1e-15)
    assert step_weights(1, 0.0).tolist() == [0.0]


@pytest.mark.parametrize(
    ("args", "field"), [((0,), "k"), ((2.5,), "k"), ((3, -0.1), "gain"), ((3, np.nan), "gain")]
)
def test_step_weights_validation(args, field):
    with pytest.raises(ConfigError) as info:
        step_weights(*args)
    assert info.value.field == field


# -- tikhonov_solve against independent minimisers ----------------------------------------


@pytest.mark.parametrize("k", [1, 2, 3, 6, 12])
def test_closed_form_matches_independent_minimisers(rng, k):
    for _ in range(20):
        problem = random_problem(rng, k=k)
        theta = tikhonov_solve(*problem)
        np.testing.assert_allclose(
            theta, augmented_lstsq(*problem), rtol=1e-9, atol=3e-11
        )  # measured 1.3e-10 rel, 2.9e-12 abs
        np.testing.assert_allclose(theta, newton_minimiser(*problem), rtol=1e-9, atol=3e-11)
        # eq. (16) written out literally
        features, targets, prior, row_weights, reg = problem
        xtp = features.T * row_weights
        literal = prior + np.linalg.solve(xtp @ features + np.diag(reg), xtp @ (targets - features @ prior))
        np.testing.assert_allclose(theta, literal, rtol=1e-9, atol=1e-12)


def test_closed_form_is_the_minimum_of_the_objective(rng):
    problem = random_problem(rng, k=5)
    theta = tikhonov_solve(*problem)
    best = objective(theta, *problem)
    for _ in range(200):
        trial = theta + rng.normal(scale=1e-3, size=3)
        assert objective(trial, *problem) > best


def test_huge_reg_gives_prior(rng):
    features, targets, prior, row_weights, _ = random_problem(rng)
    theta = tikhonov_solve(features, targets, prior, row_weights, np.full(3, 1e12))
    np.testing.assert_allclose(theta, prior, rtol=0, atol=5e-11)  # measured 4.8e-12


def test_zero_reg_full_rank_gives_weighted_least_squares(rng):
    for k in (3, 6, 10):
        features, targets, prior, row_weights, _ = random_problem(rng, k=k)
        sp = np.sqrt(row_weights)
        wls = np.linalg.lstsq(sp[:, None] * features, sp * targets, rcond=None)[0]
        theta = tikhonov_solve(features, targets, prior, row_weights, np.zeros(3))
        np.testing.assert_allclose(theta, wls, rtol=1e-7, atol=1e-9)


def test_zero_weights_give_prior_exactly(rng):
    features, targets, prior, _, reg = random_problem(rng)
    np.testing.assert_array_equal(tikhonov_solve(features, targets, prior, np.zeros(6), reg), prior)


def test_recovers_known_coefficients_noise_free(rng):
    k = 20
    truth = nominal_alpha(1.2, 0.5) + np.array([0.3, -0.1, 0.05])
    features = np.column_stack([rng.uniform(-0.2, 0.0, k), rng.uniform(0.3, 0.7, k), np.ones(k)])
    targets = features @ truth
    prior = nominal_alpha(1.2, 0.5)
    theta = tikhonov_solve(features, targets, prior, step_weights(k), np.full(3, 1e-10))
    np.testing.assert_allclose(theta, truth, rtol=1e-8, atol=3e-9)  # measured 1.4e-9 rel, 4.5e-10 abs


def test_recovers_known_coefficients_lightly_noisy(rng):
    k = 200
    truth = nominal_beta(1.2, 0.5) + np.array([0.02, 0.01, 0.003])
    features = np.column_stack([rng.uniform(0.3, 0.7, k), rng.uniform(0.3, 0.7, k), np.ones(k)])
    targets = features @ truth + rng.normal(scale=1e-4, size=k)
    theta = tikhonov_solve(features, targets, nominal_beta(1.2, 0.5), step_weights(k), np.full(3, 1e-8))
    np.testing.assert_allclose(theta, truth, atol=5e-4)
    # with noise the estimate is the weighted least-squares fit, not the truth: check that too
    np.testing.assert_allclose(
        theta,
        augmented_lstsq(features, targets, nominal_beta(1.2, 0.5), step_weights(k), np.full(3, 1e-8)),
        rtol=2e-10,  # measured 2.6e-11 rel, 1.2e-13 abs
        atol=1e-12,
    )


def test_paper_weights_on_steady_gait_move_only_the_offset():
    # identical rows (steady gait), a constant bias b in the data: with Q = diag(0.1, 0.1, 0.001)
    # the cheapest way to fit is α3, which takes almost all of b.
    alpha0 = nominal_alpha(1.2, 0.5)
    row = np.array([-0.107, 0.5, 1.0])
    features = np.tile(row, (2, 1))
    bias = 0.02
    targets = features @ alpha0 + bias
    theta = tikhonov_solve(features, targets, alpha0, step_weights(2), PAPER_REG)
    np.testing.assert_allclose(
        theta,
        augmented_lstsq(features, targets, alpha0, step_weights(2), PAPER_REG),
        rtol=5e-12,
        atol=1e-13,  # measured 5.4e-13 rel
    )
    assert theta[2] == pytest.approx(bias, rel=0.01)
    np.testing.assert_allclose(theta[:2], alpha0[:2], atol=1e-3)


@pytest.mark.parametrize("column_scale", [1e-6, 1e-7])
def test_small_magnitude_column_does_not_bias_other_coefficients(column_scale):
    # rows [x̃0, ẋ̃0, 1] of a walker that starts almost exactly above its stance foot
    features = np.array([[column_scale, 0.5, 1.0], [2 * column_scale, 0.6, 1.0]])
    targets = np.array([1.2, 1.5])
    prior, row_weights = nominal_alpha(1.2, 0.5), step_weights(2)
    expected = augmented_lstsq(features, targets, prior, row_weights, PAPER_REG)
    # expected ≈ [5.629, 2.21406, 0.14488]; the solver returns α3 ≈ 0.0652 at 1e-7
    theta = tikhonov_solve(features, targets, prior, row_weights, PAPER_REG)
    np.testing.assert_allclose(theta, expected, rtol=5e-12, atol=1e-12)  # measured 5.1e-13 rel, 7.4e-14 abs


# -- batching ------------------------------------------------------------------------------


def test_batch_equals_loop_of_single_solves(rng):
    batch, k = (2, 4), 6
    features = rng.normal(size=(*batch, k, 3))
    features[..., -1] = 1.0
    targets = rng.normal(size=(*batch, k))
    prior = rng.normal(size=(*batch, 3))
    row_weights = rng.uniform(0.1, 1.0, (*batch, k))
    reg = rng.uniform(0.01, 1.0, (*batch, 3))
    theta = tikhonov_solve(features, targets, prior, row_weights, reg)
    assert theta.shape == (*batch, 3)
    for index in np.ndindex(*batch):
        single = tikhonov_solve(features[index], targets[index], prior[index], row_weights[index], reg[index])
        np.testing.assert_allclose(theta[index], single, rtol=1e-12, atol=1e-14)


def test_batch_with_shared_prior_weights_and_reg(rng):
    features = rng.normal(size=(5, 4, 3))
    targets = rng.normal(size=(5, 4))
    prior, row_weights, reg = rng.normal(size=3), step_weights(4), PAPER_REG
    theta = tikhonov_solve(features, targets, prior, row_weights, reg)
    assert theta.shape == (5, 3)
    for i in range(5):
        np.testing.assert_allclose(
            theta[i], tikhonov_solve(features[i], targets[i], prior, row_weights, reg), rtol=1e-12, atol=1e-14
        )


# -- properties on arbitrary finite inputs (hypothesis) -------------------------------------


@st.composite
def hard_problems(draw):
    """Finite problems spanning 1e-150..1e150, with identical rows, zero columns and zero weights."""
    k = draw(st.integers(1, 7))
    n = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)

    def magnitude():
        return 10.0 ** draw(st.integers(-150, 150))

    features = rng.normal(size=(k, n)) * np.array([magnitude() for _ in range(n)])
    if draw(st.booleans()):
        features[:] = features[0]  # identical rows (a steady gait)
    for j in range(n):
        if draw(st.integers(0, 4)) == 0:
            features[:, j] = 0.0  # a column of zeros
    targets = rng.normal(size=k) * magnitude()
    prior = rng.normal(size=n) * magnitude()
    weight_kind = draw(st.sampled_from(["zero", "some_zero", "random"]))
    row_weights = rng.uniform(0.0, 1.0, k) * magnitude()
    if weight_kind == "zero":
        row_weights[:] = 0.0
    elif weight_kind == "some_zero":
        row_weights[rng.uniform(size=k) < 0.5] = 0.0
    reg = rng.uniform(0.0, 1.0, n) * magnitude()
    if draw(st.booleans()):
        reg[:] = 0.0
    return features, targets, prior, row_weights, reg


@settings(max_examples=100, deadline=None)
@given(hard_problems())
def test_property_finite_and_shaped_on_hard_inputs(problem):
    features, targets, prior, row_weights, reg = problem
    with np.errstate(all="ignore"):
        theta = tikhonov_solve(features, targets, prior, row_weights, reg)
    assert theta.shape == prior.shape
    assert np.all(np.isfinite(theta))  # (the solver falls back to θ0 where it is not)
    if not np.any(row_weights):
        np.testing.assert_array_equal(theta, prior)
    # a minimiser of (15) is never worse than the prior; checked where the objective is a finite
    # float (31 of the 100 examples; measured max J(θ)/J(θ0) = 1 exactly, at θ = θ0)
    with np.errstate(all="ignore"):
        at_theta, at_prior = objective(theta, *problem), objective(prior, *problem)
    if np.isfinite(at_theta) and np.isfinite(at_prior) and at_prior > 0:
        assert at_theta <= at_prior * (1 + 1e-12), (at_theta, at_prior)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    column_exponents=st.lists(st.integers(-100, 100), min_size=3, max_size=3),
    target_exponent=st.integers(-100, 100),
)
def test_property_solution_is_equivariant_under_extreme_scaling(seed, column_exponents, target_exponent):
    # X' = X D, Q' = D Q D, y' = c y, θ0' = c D⁻¹ θ0  ⇒  θ' = c D⁻¹ θ  (exactly, in real arithmetic)
    rng = np.random.default_rng(seed)
    features, targets, prior, row_weights, reg = random_problem(rng, k=5)
    d = 10.0 ** np.array(column_exponents, dtype=float)
    c = 10.0 ** float(target_exponent)
    theta = tikhonov_solve(features, targets, prior, row_weights, reg)
    scaled = tikhonov_solve(features * d, c * targets, c * prior / d, row_weights, reg * d**2)
    assert np.all(np.isfinite(scaled))
    np.testing.assert_allclose(scaled * d / c, theta, rtol=1e-8, atol=1e-12 * np.max(np.abs(theta)))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 8))
def test_property_gradient_vanishes_at_solution(seed, k):
    rng = np.random.default_rng(seed)
    features, targets, prior, row_weights, reg = random_problem(rng, k=k)
    theta = tikhonov_solve(features, targets, prior, row_weights, reg)
    grad = 2 * features.T @ (row_weights * (features @ theta - targets)) + 2 * reg * (theta - prior)
    # scale of the gradient's terms; the solver's relative ridge (1e-13 of the trace) biases it slightly
    scale = np.abs(features).T @ (row_weights * (np.abs(features) @ np.abs(theta) + np.abs(targets)))
    scale += reg * (np.abs(theta) + np.abs(prior))
    assert np.all(np.abs(grad) <= 1e-8 * scale)


# -- FifoWindow ----------------------------------------------------------------------------


def test_fifo_window_order_and_count():
    window = FifoWindow((), k=3, n_features=2)
    np.testing.assert_array_equal(window.features, np.zeros((3, 2)))
    assert window.count == 0
    for i in range(1, 6):
        window.push_inplace([i, 10 * i], 100 * i)
        assert window.count == min(i, 3)
        newest = np.arange(max(1, i - 2), i + 1)  # the last ≤ 3 rows, newest last
        np.testing.assert_array_equal(window.features[3 - len(newest) :, 0], newest)
        np.testing.assert_array_equal(window.features[3 - len(newest) :, 1], 10 * newest)
        np.testing.assert_array_equal(window.targets[3 - len(newest) :], 100 * newest)
        np.testing.assert_array_equal(window.features[: 3 - len(newest)], 0.0)  # unfilled rows stay zero
    window.reset()
    assert window.count == 0
    assert not window.features.any() and not window.targets.any()


def test_fifo_window_mask_leaves_masked_windows_unchanged(rng):
    window = FifoWindow((4,), k=3, n_features=2)
    for _ in range(2):
        window.push_inplace(rng.normal(size=(4, 2)), rng.normal(size=4))
    before = (window.features.copy(), window.targets.copy(), window.count.copy())
    mask = np.array([True, False, True, False])
    row, target = rng.normal(size=(4, 2)), rng.normal(size=4)
    window.push_inplace(row, target, mask)
    for i in range(4):
        if mask[i]:
            np.testing.assert_array_equal(window.features[i, :-1], before[0][i, 1:])
            np.testing.assert_array_equal(window.features[i, -1], row[i])
            assert window.targets[i, -1] == target[i]
            assert window.count[i] == before[2][i] + 1
        else:
            np.testing.assert_array_equal(window.features[i], before[0][i])
            np.testing.assert_array_equal(window.targets[i], before[1][i])
            assert window.count[i] == before[2][i]


def test_fifo_window_mask_all_true_equals_no_mask(rng):
    a, b = FifoWindow((3,), 4, 3), FifoWindow((3,), 4, 3)
    for _ in range(6):
        row, target = rng.normal(size=(3, 3)), rng.normal(size=3)
        a.push_inplace(row, target)
        b.push_inplace(row, target, np.ones(3, bool))
    np.testing.assert_array_equal(a.features, b.features)
    np.testing.assert_array_equal(a.targets, b.targets)
    np.testing.assert_array_equal(a.count, b.count)


@pytest.mark.parametrize(("kwargs", "field"), [({"k": 0}, "k"), ({"n_features": 0}, "n_features")])
def test_fifo_window_validation(kwargs, field):
    args = {"batch_shape": (), "k": 3, "n_features": 3} | kwargs
    with pytest.raises(ConfigError) as info:
        FifoWindow(**args)
    assert info.value.field == field


# -- WindowedTikhonov ----------------------------------------------------------------------


def test_windowed_tikhonov_stays_at_prior_until_min_rows(rng):
    prior = np.tile(nominal_alpha(1.2, 0.5), (2, 1))  # (2, 3)
    est = WindowedTikhonov(prior, step_weights(4), PAPER_REG, min_rows=3)
    for step in range(1, 6):
        rows = rng.normal(size=(2, 3))
        est.update_inplace(rows, rng.normal(size=2))
        if step < 3:
            assert not est.ready.any()
            np.testing.assert_array_equal(est.theta, prior)
        else:
            assert est.ready.all()
            assert not np.allclose(est.theta, prior)
            expected = tikhonov_solve(
                est.window.features, est.window.targets, prior, step_weights(4), PAPER_REG
            )
            np.testing.assert_allclose(est.theta, expected, rtol=1e-14)
    est.reset()
    np.testing.assert_array_equal(est.theta, prior)
    assert not est.window.count.any()


def test_windowed_tikhonov_default_min_rows_is_full_window(rng):
    est = WindowedTikhonov(np.zeros(3), step_weights(3), PAPER_REG)
    for _ in range(2):
        est.update_inplace(rng.normal(size=3), 1.0)
        np.testing.assert_array_equal(est.theta, np.zeros(3))
    est.update_inplace(rng.normal(size=3), 1.0)
    assert est.theta.any()


def test_windowed_tikhonov_mask_keeps_masked_estimates(rng):
    est = WindowedTikhonov(np.zeros((3, 3)), step_weights(2), PAPER_REG, min_rows=1)
    est.update_inplace(rng.normal(size=(3, 3)), np.ones(3))
    theta_before = est.theta.copy()
    mask = np.array([False, True, False])
    est.update_inplace(rng.normal(size=(3, 3)), np.ones(3), mask)
    np.testing.assert_array_equal(est.theta[~mask], theta_before[~mask])
    assert not np.array_equal(est.theta[1], theta_before[1])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"row_weights": [-0.1, 0.2]}, "row_weights"),
        ({"row_weights": [np.nan, 0.2]}, "row_weights"),
        ({"reg": [0.1, -0.1, 0.0]}, "reg"),
        ({"reg": [0.1, 0.1]}, "reg"),
        ({"min_rows": 0}, "min_rows"),
        ({"min_rows": 3}, "min_rows"),
    ],
)
def test_windowed_tikhonov_validation(kwargs, field):
    args = {"prior": np.zeros(3), "row_weights": [0.1, 0.2], "reg": PAPER_REG} | kwargs
    with pytest.raises(ConfigError) as info:
        WindowedTikhonov(**args)
    assert info.value.field == field


# -- the column scales, a window's slack and reset, the large-batch window ------------------------


def test_column_scales_are_the_column_maxima_and_one_for_an_all_zero_column():
    features = np.array([[[0.0, -3.0, 2e-200], [0.0, 1.0, -5e-200]]])  # (1, 2, 3): column 0 all zero
    np.testing.assert_array_equal(column_scales(features), [[1.0, 3.0, 5e-200]])


@pytest.mark.parametrize("slack", [-1, True, 1.5, "2"])
def test_fifo_window_slack_must_be_a_non_negative_integer(slack):
    with pytest.raises(ConfigError) as info:
        FifoWindow((2,), 3, 3, slack=slack)
    assert info.value.field == "slack"
    assert info.value.value is slack


@pytest.mark.parametrize("slack", [0, 2])
def test_a_reset_window_fills_like_a_new_one(rng, slack):
    """After reset a window (k = 4, with and without slack) takes rows exactly as a fresh one."""
    used, fresh = FifoWindow((3,), 4, 2, slack=slack), FifoWindow((3,), 4, 2, slack=slack)
    for _ in range(5):
        used.push_inplace(rng.normal(size=(3, 2)), rng.normal(size=3))
    used.reset()
    for _ in range(7):
        row, target = rng.normal(size=(3, 2)), rng.normal(size=3)
        used.push_inplace(row, target)
        fresh.push_inplace(row, target)
        np.testing.assert_array_equal(used.features, fresh.features)
        np.testing.assert_array_equal(used.targets, fresh.targets)
        np.testing.assert_array_equal(used.count, fresh.count)


def test_a_scaled_window_rescales_a_window_whose_every_column_changed(rng):
    """No constant column: a push that changes every column scale of some windows (and none of
    the others) leaves X_s = X S⁻¹ exactly, through maxima arriving and leaving, masks and reset."""
    window = ScaledFifoWindow((6,), 3, 2, slack=2)
    for step in range(20):
        row = rng.normal(size=(6, 2))
        row[step % 6] *= 50.0  # one window's every column gets a new maximum, which leaves 3 pushes later
        mask = None if step % 4 else np.arange(6) % 2 == 0
        window.push_inplace(row, rng.normal(size=6), mask)
        scale = column_scales(window.features)
        np.testing.assert_array_equal(window.column_max, np.max(np.abs(window.features), axis=-2))
        np.testing.assert_array_equal(window.column_scale, scale)
        np.testing.assert_array_equal(window.scaled, window.features / scale[..., None, :])
    window.reset()
    assert not window.scaled.any() and not window.column_max.any() and (window.column_scale == 1).all()


@pytest.mark.parametrize(("batch", "rowwise"), [(5461, False), (5462, True)])  # k·n = 12: 65532, 65544
def test_only_a_batch_of_more_than_rowwise_size_entries_keeps_a_scaled_window(batch, rowwise):
    estimator = WindowedTikhonov(np.zeros((batch, 3)), step_weights(4), PAPER_REG)
    assert isinstance(estimator.window, ScaledFifoWindow) is rowwise


def test_rowwise_size_boundary_is_inclusive():
    batch = ROWWISE_SIZE // 16  # k = n = 4: exactly ROWWISE_SIZE entries, not more
    estimator = WindowedTikhonov(np.zeros((batch, 4)), step_weights(4), np.full(4, 0.1))
    assert type(estimator.window) is FifoWindow


@pytest.mark.parametrize("per_walker", [False, True])
def test_a_large_batch_solved_in_parts_takes_each_parts_own_weights(rng, per_walker):
    """Batch (1200, 1): weights and reg of shape (1, 1, ·) (shared) or (1200, 1, ·) (per walker)
    over 2 parts give, push by push, the numbers of one tikhonov_solve of the whole batch."""
    batch, k, n = 1200, 40, 3
    lead = batch if per_walker else 1
    prior = rng.normal(size=(batch, 1, n))
    weights = rng.uniform(0.1, 1.0, (lead, 1, k))
    reg = rng.uniform(1e-3, 0.1, (lead, 1, n))
    estimator = WindowedTikhonov(prior, weights, reg, min_rows=1)
    assert isinstance(estimator.window, ScaledFifoWindow) and len(estimator._parts) == 2
    for _ in range(3):
        row = rng.normal(size=(batch, 1, n))
        estimator.update_inplace(row, rng.normal(size=(batch, 1)))
        window = estimator.window
        expected = tikhonov_solve(window.features, window.targets, prior, weights, reg)
        np.testing.assert_array_equal(estimator.theta, expected)


def test_a_scaled_window_rescales_when_most_windows_get_new_maxima(rng):
    """15 of 16 windows get a new maximum in every column at every push (a gait speeding up), one
    stays slow: X_s = X S⁻¹ exactly, in the windows whose scales all changed and in the one."""
    window = ScaledFifoWindow((16,), 3, 2, slack=2)
    for step in range(12):
        row = 2.0**step * rng.uniform(1.0, 1.5, (16, 2)) * rng.choice([-1.0, 1.0], (16, 2))
        row[0] = rng.uniform(0.1, 0.2, 2)
        window.push_inplace(row, rng.normal(size=16))
        scale = column_scales(window.features)
        np.testing.assert_array_equal(window.column_scale, scale)
        np.testing.assert_array_equal(window.scaled, window.features / scale[..., None, :])
