"""GP model factory, failure rule, refit schedule and candidate generation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optim.bo.loop import BOSettings, CandidateGenerator, build_model, training_data
from rover_terrain_env.validation import ParameterError

#: small optimizer settings that keep each suggestion well under a second in tests
CHEAP = dict(num_restarts=2, raw_samples=32, mc_samples=32, maxiter=30)


def _quadratic(X: np.ndarray, center: float = 0.3) -> np.ndarray:
    return np.sum((X - center) ** 2, axis=1)


def test_model_is_a_scaled_matern_52_ard_gp_with_transforms():
    import torch
    from botorch.models.transforms import Normalize, Standardize
    from gpytorch.kernels import MaternKernel, ScaleKernel

    X = torch.rand(12, 3, dtype=torch.float64)
    model = build_model(X, X.sum(-1, keepdim=True))
    assert isinstance(model.covar_module, ScaleKernel)
    base = model.covar_module.base_kernel
    assert isinstance(base, MaternKernel)
    assert base.nu == 2.5
    assert base.lengthscale.shape == (1, 3)
    assert isinstance(model.input_transform, Normalize)
    assert isinstance(model.outcome_transform, Standardize)


def test_failure_rule_worst_imputes_the_worst_success_and_exclude_drops():
    X = np.arange(8.0).reshape(4, 2) / 10
    J = np.array([1.0, math.nan, 3.0, math.nan])
    Xw, Jw, cw = training_data(X, J, "worst")
    assert Xw.shape == (4, 2) and not cw.any()
    np.testing.assert_array_equal(Jw, [1.0, 3.0, 3.0, 3.0])
    for rule in ("exclude", "feasibility"):
        Xe, Je, _ = training_data(X, J, rule)
        np.testing.assert_array_equal(Xe, X[[0, 2]])
        np.testing.assert_array_equal(Je, [1.0, 3.0])
    # a censored bound is kept as such and never taken for the worst score
    Jc, censored = np.array([1.0, math.nan, 3.0, 9.0]), np.array([False, False, False, True])
    _, Jw, cw = training_data(X, Jc, "worst", censored)
    np.testing.assert_array_equal(Jw, [1.0, 3.0, 3.0, 9.0])
    np.testing.assert_array_equal(cw, censored)
    with pytest.raises(ParameterError, match="failure_rule"):
        BOSettings(failure_rule="penalty")


def test_refit_schedule_follows_growth_and_interval():
    """Refit when data grew by 10 % or by 100 observations, whichever comes first."""
    generator = CandidateGenerator(2, BOSettings())
    assert generator.needs_refit(10)  # never fitted
    for n_fit, first_refit in ((5, 6), (50, 55), (500, 550), (3000, 3100)):
        generator._n_fit, generator._hyper = n_fit, {}
        assert not generator.needs_refit(first_refit - 1)
        assert generator.needs_refit(first_refit)
    full = CandidateGenerator(2, BOSettings.full_refit())
    full._n_fit, full._hyper = 100, {}
    assert full.needs_refit(100)


def test_fast_path_reuses_hyperparameters_between_refits():
    rng = np.random.default_rng(0)
    X = rng.random((40, 2))
    generator = CandidateGenerator(2, BOSettings(**CHEAP), seed=1)
    first = generator.suggest(X, _quadratic(X))
    assert first.refit
    lengthscale = generator._hyper["covar_module.base_kernel.raw_lengthscale"].clone()
    X2 = np.vstack([X, first.points])
    second = generator.suggest(X2, _quadratic(X2))
    assert not second.refit
    assert second.n_train == 41
    assert np.array_equal(generator._hyper["covar_module.base_kernel.raw_lengthscale"], lengthscale)


def test_suggestions_are_in_the_cube_improve_and_avoid_pending_points():
    """On a 2-D bowl sampled at 30 random points, the next candidate should beat the median
    sample by far (EI concentrates near the minimum at 0.3, 0.3), and a q = 2 batch with a
    pending point must not repeat it."""
    rng = np.random.default_rng(2)
    X = rng.random((30, 2))
    J = _quadratic(X)
    generator = CandidateGenerator(2, BOSettings(**CHEAP), seed=0)
    pending = np.array([[0.3, 0.3]])
    result = generator.suggest(X, J, pending=pending, q=2)
    assert result.points.shape == (2, 2)
    assert np.all((result.points >= 0) & (result.points <= 1))
    assert np.min(_quadratic(result.points)) < np.median(J) / 4
    distances = np.linalg.norm(result.points - pending, axis=1)
    assert np.all(distances > 1e-3)
    assert result.fit_s >= 0 and result.acq_s > 0


def test_full_refit_path_also_works_and_refits_every_call():
    rng = np.random.default_rng(3)
    X = rng.random((20, 2))
    generator = CandidateGenerator(2, BOSettings.full_refit(**CHEAP), seed=0)
    assert generator.suggest(X, _quadratic(X)).refit
    assert generator.suggest(X, _quadratic(X)).refit


def test_too_few_usable_observations_is_an_error():
    generator = CandidateGenerator(2, BOSettings(**CHEAP))
    with pytest.raises(ValueError, match="at least 2 scored"):
        generator.suggest(np.zeros((2, 2)), np.array([1.0, math.nan]), q=1)


def _sobol(n: int, d: int, seed: int = 0) -> np.ndarray:
    from scipy.stats import qmc

    return qmc.Sobol(d, scramble=True, seed=seed).random_base2(math.ceil(math.log2(n)))[:n]


def _fails(X: np.ndarray) -> np.ndarray:
    """The failing region of the tests below: x0 < 0.4 (the objective's minimum is inside)."""
    return X[:, 0] < 0.4


def _objective_with_failures(X: np.ndarray) -> np.ndarray:
    return np.where(_fails(X), math.nan, _quadratic(X, center=0.2))


def test_the_feasibility_model_learns_where_designs_fail():
    from optim.bo.loop import feasibility_probability

    X = _sobol(32, 2)
    generator = CandidateGenerator(2, BOSettings(**CHEAP), seed=0)
    generator.suggest(X, _objective_with_failures(X))
    probability = feasibility_probability(generator.feasibility, [[0.1, 0.5], [0.85, 0.5]])
    assert probability[0] < 0.2 and probability[1] > 0.8
    none_failed = _quadratic(X)
    generator.suggest(X, none_failed)
    assert generator.feasibility is None  # nothing to model without a failure


def _short_loop(rule: str, iterations: int = 12) -> tuple[int, float]:
    """Failures among ``iterations`` BO candidates after 20 Sobol points, and the best J."""
    X = _sobol(20, 2, seed=1)
    J = _objective_with_failures(X)
    generator = CandidateGenerator(2, BOSettings(failure_rule=rule, **CHEAP), seed=1)
    failures = 0
    for _ in range(iterations):
        x = generator.suggest(X, J).points
        failures += int(_fails(x).sum())
        X, J = np.vstack([X, x]), np.concatenate([J, _objective_with_failures(x)])
    return failures, float(np.nanmin(J))


def test_feasibility_weighting_finds_the_feasible_optimum_at_fewer_failures():
    """J's minimum (0.2, 0.2) lies where designs fail (x0 < 0.4); the best feasible J is 0.04
    at (0.4, 0.2). Dropping failures ("exclude") lets the GP extrapolate into the failing
    region: every candidate fails. Imputing the worst J ("worst") never fails but stops short
    of the boundary. The feasibility-weighted acquisition fails less than "exclude" and gets
    closest to the feasible optimum (docs/optimization.md §2 has the figures)."""
    excluded, excluded_best = _short_loop("exclude")
    worst_failures, worst_best = _short_loop("worst")
    weighted, weighted_best = _short_loop("feasibility")
    assert excluded >= 10 and worst_failures == 0
    assert weighted <= excluded - 4
    assert weighted_best < 0.045 < worst_best and weighted_best < excluded_best


def test_censored_mean_is_the_truncated_normal_mean():
    from optim.bo.loop import censored_mean

    values = censored_mean(
        np.array([0.0, 0.0, 5.0]), np.array([1.0, 1.0, 1.0]), np.array([0.0, 3.0, -5.0])
    )
    assert values[0] == pytest.approx(math.sqrt(2.0 / math.pi), rel=1e-9)  # phi(0) / (1/2)
    assert 3.0 < values[1] < 3.0 + 1.0 / 3.0 + 1e-3  # just above a bound 3 sigma out
    assert values[2] == pytest.approx(5.0, abs=1e-9)  # a bound far below: the mean


def test_censored_observations_push_candidates_away_from_their_region():
    """Points near J's minimum that were pruned with a high bound make the GP believe the
    region is bad: the next candidate moves away from it."""
    X = _sobol(24, 2)
    J = _quadratic(X)
    near = np.linalg.norm(X - 0.3, axis=1) < 0.2
    assert near.sum() >= 2
    plain = CandidateGenerator(2, BOSettings(**CHEAP), seed=0).suggest(X, J).points
    bounds = np.where(near, 2.0 * J.max(), J)
    pruned = CandidateGenerator(2, BOSettings(**CHEAP), seed=0).suggest(X, bounds, censored=near)
    assert np.linalg.norm(plain[0] - 0.3) < 0.2
    assert np.linalg.norm(pruned.points[0] - 0.3) > np.linalg.norm(plain[0] - 0.3) + 0.1


def test_censored_rows_count_in_the_refit_schedule():
    """Hyperparameters are fitted on the uncensored rows, but the schedule counts every
    observation: one more trial after a fit must not trigger another."""
    X = _sobol(32, 2)
    J = _quadratic(X)
    censored = np.zeros(32, bool)
    censored[:10] = True
    generator = CandidateGenerator(2, BOSettings(**CHEAP), seed=0)
    assert generator.suggest(X[:31], J[:31], censored=censored[:31]).refit
    assert not generator.suggest(X, J, censored=censored).refit
