import numpy as np
import pytest

from assets import CATEGORIES, load_prior
from assets.priors import barycenter, compute_prior


@pytest.mark.parametrize("category", CATEGORIES)
def test_shipped_prior_exists_in_the_unit_cube(category):
    prior = load_prior(category)
    assert prior.shape == (1024, 3) and prior.dtype == np.float32
    assert prior.min() >= 0 and prior.max() <= 1
    assert np.ptp(prior[:, 1]) > 0.3  # a real shape, not a blob at the centre


def test_mug_prior_has_its_handle_on_plus_x():
    prior = load_prior("mug")
    assert np.ptp(prior[:, 0]) > np.ptp(prior[:, 2]) + 0.05  # body + handle along x, body only along z


def test_barycenter_of_shifted_copies_is_their_mean():
    rng = np.random.default_rng(0)
    base = rng.random((64, 3))
    sets = [base + d for d in (0.0, 0.1, 0.2)]
    np.testing.assert_allclose(np.sort(barycenter(sets), 0), np.sort(base + 0.1, 0), atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("category", CATEGORIES)
def test_shipped_prior_matches_recomputation(category):
    np.testing.assert_allclose(compute_prior(category), load_prior(category), atol=1e-6)
