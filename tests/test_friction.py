"""The friction-pyramid builder (controllers/friction.py) against Coulomb's law, sampled."""
import numpy as np
import pytest

from p2us_pin.controllers.friction import cone_ratio, friction_pyramid


def test_planar_pyramid_is_coulombs_law_exactly():
    rng = np.random.default_rng(0)
    mu = np.array([0.3, 0.8])
    C = friction_pyramid(mu, 2, n=2)
    assert C.shape == (4, 4)
    for _ in range(2000):
        f = rng.uniform(-10, 10, 4)
        inside = all(abs(f[2 * i]) <= mu[i] * f[2 * i + 1] for i in range(2))
        assert bool(np.all(C @ f >= 0)) == inside
    # both rows together imply a non-negative normal force
    assert not np.all(C[:2] @ np.array([0.0, -1.0, 0, 0])[:4] >= 0)


def test_3d_pyramid_contains_the_cone_and_stays_within_sqrt2():
    rng = np.random.default_rng(1)
    mu = 0.5
    C = friction_pyramid(mu, [3])
    assert C.shape == (4, 3)
    for _ in range(2000):
        f = rng.uniform(-5, 5, 3)
        ft, fn = np.hypot(f[0], f[1]), f[2]
        if ft <= mu * fn:                      # inside the circular cone -> inside the pyramid
            assert np.all(C @ f >= -1e-12)
        if np.all(C @ f >= 0):                 # inside the pyramid -> inside the cone of sqrt(2) mu
            assert ft <= np.sqrt(2) * mu * fn + 1e-12
    np.testing.assert_allclose(cone_ratio(np.array([0.3, 0.4, 1.0, 0.0, 0.0, 0.0]), 3), [0.5, 0.0])


def test_mixed_contacts_and_bad_input():
    C = friction_pyramid([0.2, 0.4], [2, 3])
    assert C.shape == (2 + 4, 5)
    np.testing.assert_allclose(C[:2, :2], [[-1, 0.2], [1, 0.2]])
    assert np.all(C[2:, :2] == 0) and np.all(C[:2, 2:] == 0)
    for bad in (dict(mu=-0.1, dims=2, n=1), dict(mu=np.nan, dims=2, n=1), dict(mu=0.5, dims=[4])):
        with pytest.raises(ValueError):
            friction_pyramid(**bad)
