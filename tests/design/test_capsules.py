"""Capsules hold the collision shapes: their distance never exceeds the shapes'."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot.design.capsules import capsule_axes, segment_distance
from modrobot.design.constraints import _coal_shape, _distance, _transform


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _random_pair(
    rng: np.random.Generator, kinds: tuple[str, str], spread: float
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], float]:
    """Two shapes of ``kinds`` of random sizes and poses: their capsules' half axes and
    radii, their centres, and coal's signed distance of the shapes."""
    import coal

    dims, rots, centres = [], [], []
    for kind in kinds:
        d = rng.uniform(0.01, 0.4, 3)
        dims.append(d if kind == "box" else np.array([d[0] / 2, d[1], 0.0]))
        rots.append(_random_rotation(rng))
        centres.append(rng.normal(size=3) * spread)
    half, radius = capsule_axes(kinds, np.array(dims), np.array(rots))
    shapes = [
        _coal_shape(k, d[: {"box": 3, "cylinder": 2}.get(k, 1)])
        for k, d in zip(kinds, dims, strict=True)
    ]
    true = _distance(
        shapes[0],
        _transform(rots[0], centres[0]),
        shapes[1],
        _transform(rots[1], centres[1]),
        coal.DistanceRequest(),
        coal.DistanceResult(),
    )
    return half, radius, centres, true


def test_segment_distance_is_the_closest_approach_of_two_segments() -> None:
    """Against dense sampling of both segments (points, parallel and crossing ones
    among them), the distance is never larger, and within the sampling's resolution."""
    rng = np.random.default_rng(1)
    s = np.linspace(0.0, 1.0, 401)
    for trial in range(120):
        c1, c2 = rng.normal(size=(2, 3))
        h1, h2 = rng.normal(size=(2, 3)) * rng.choice([0.0, 0.3, 1.0], 2)[:, None]
        if trial % 5 == 0:
            h2 = h1 * rng.uniform(-2.0, 2.0)  # parallel
        d = float(segment_distance(c1, h1, c2, h2))
        p = c1 - h1 + 2.0 * h1 * s[:, None]
        q = c2 - h2 + 2.0 * h2 * s[:, None]
        sampled = float(np.min(np.linalg.norm(p[:, None] - q[None], axis=2)))
        assert d <= sampled + 1e-10
        assert sampled - d <= 2.0 * (np.linalg.norm(h1) + np.linalg.norm(h2)) / 400 + 1e-12


@pytest.mark.parametrize("kinds", [("box", "box"), ("cylinder", "box"), ("sphere", "cylinder")])
def test_capsules_are_never_farther_apart_than_their_shapes(kinds: tuple[str, str]) -> None:
    """For random sizes and poses, the capsules' distance is at most coal's distance of
    the shapes (so a pair ruled out by its capsules cannot be in contact); and it is
    tight for spheres."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        half, radius, centres, true = _random_pair(rng, kinds, 0.3)
        bound = float(segment_distance(centres[0], half[0], centres[1], half[1]))
        bound -= radius[0] + radius[1]
        if true >= 0:  # coal's depth of a penetration is not a distance
            assert bound <= true + 1e-9


def test_a_reused_coal_result_does_not_carry_a_contact_over() -> None:
    """After a pair in contact, a pair far apart is measured as far apart (coal keeps
    the smallest distance a result has held: it is cleared before each pair)."""
    import coal

    req, res = coal.DistanceRequest(), coal.DistanceResult()
    a, b = _coal_shape("cylinder", (0.04, 0.06)), _coal_shape("cylinder", (0.03, 0.04))
    eye = np.eye(3)
    at = _transform(eye, np.zeros(3))
    assert _distance(a, at, b, _transform(eye, np.array([0, 0, 0.01])), req, res) < 0
    far = _distance(a, at, b, _transform(eye, np.array([1.0, 0, 0])), req, res)
    assert far == pytest.approx(1.0 - 0.04 - 0.03, abs=1e-6)


def _lower_bound(axes: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """The broad phase's lower bound of two shapes' signed distance
    (:func:`~modrobot.design._collision_kernel.near`'s): the capsules' signed distance
    (``bound``), except when their segments meet (``axes``: their distance): ``-inf``."""
    return np.where(axes > 1e-9, bound, -np.inf)


@pytest.mark.parametrize("kinds", [("box", "box"), ("cylinder", "box"), ("sphere", "cylinder")])
def test_the_lower_bound_holds_in_contact_too(kinds: tuple[str, str]) -> None:
    """Shapes in contact (coal's signed distance negative): the capsules' signed
    distance is at most the shapes' unless their segments meet (then no bound)."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(300):
        half, radius, centres, true = _random_pair(rng, kinds, 0.15)
        axes = segment_distance(centres[0], half[0], centres[1], half[1])
        low = float(_lower_bound(np.array([axes]), np.array([axes - radius[0] - radius[1]]))[0])
        assert low <= true + 1e-9
        checked += true < 0 and np.isfinite(low)
    assert checked > 50


def test_capsules_of_several_candidates_at_once_are_each_ones_own() -> None:
    """Shapes of candidates stacked (leading axis): each candidate's capsules are those
    computed for it alone, to the bit."""
    rng = np.random.default_rng(6)
    kinds = ("box", "cylinder", "sphere", "box")
    dims = rng.uniform(0.01, 0.4, (5, 4, 3))
    rots = np.array([[_random_rotation(rng) for _ in kinds] for _ in range(5)])
    half, radius = capsule_axes(kinds, dims, rots)
    for c in range(5):
        h, r = capsule_axes(kinds, dims[c], rots[c])
        assert np.array_equal(half[c], h) and np.array_equal(radius[c], r)


def test_the_compiled_segment_distance_is_numpys_to_rounding() -> None:
    """The compiled broad phase's segment distance is :func:`segment_distance`'s to
    1e-12 m (the order of its sums may differ): points, parallel, crossing and skew
    segments among them."""
    from modrobot.design import _collision_kernel

    rng = np.random.default_rng(7)
    c1, c2 = rng.normal(size=(2, 600, 3))
    h1 = rng.normal(size=(600, 3)) * rng.choice([0.0, 0.3, 1.0], 600)[:, None]
    h2 = rng.normal(size=(600, 3)) * rng.choice([0.0, 0.3, 1.0], 600)[:, None]
    h2[::5] = h1[::5] * rng.uniform(-2.0, 2.0, (120, 1))  # parallel
    c2[::7] = c1[::7] + np.cross(h1[::7], h2[::7]) * 1e-3  # all but crossing
    got = _collision_kernel.segment_distances(c1, h1, c2, h2)
    assert np.abs(got - segment_distance(c1, h1, c2, h2)).max() <= 1e-12
