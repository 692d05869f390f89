"""core/model_check.py: Gamma(Gamma^-1(g)) against the wish g, seeded."""

import numpy as np
import pytest
from unopush.core.dataset import PushDataset
from unopush.core.gp import PushModels
from unopush.core.model_check import WRONG_DIRECTION_DEG, inverse_consistency
from unopush.core.synthetic import analytic_push_dataset


def _box_like(n: int, rng: np.random.Generator, push_m: float = 0.004) -> PushDataset:
    """A box's response: the object moves along the body axis nearest to the push direction (the
    normal of the face pushed), whatever the push direction."""
    ds = PushDataset()
    for _ in range(n):
        u = np.array([rng.uniform(0, 2 * np.pi), rng.uniform(-0.2, 0.2)])
        d = -np.array([np.cos(u.sum()), np.sin(u.sum())])
        axis = int(np.argmax(np.abs(d)))
        g = np.zeros(3)
        g[axis] = push_m * np.sign(d[axis])
        ds.append(u, g + rng.normal(0, 1e-4, 3))
    return ds


def _fit(ds: PushDataset) -> PushModels:
    return PushModels().fit(ds, rng=np.random.default_rng(0))  # with the hyper-parameter search, as learned


@pytest.fixture(scope="module")
def smooth():
    return _fit(analytic_push_dataset(10, np.random.default_rng(1)))


def test_a_model_of_an_object_that_moves_as_pushed_is_consistent(smooth):
    check = inverse_consistency(smooth)
    assert check.directions == 16 and check.step_m > 0
    assert check.median_deg < 20.0 and check.wrong == 0
    assert check.max_deg >= check.median_deg


def test_a_box_learned_from_ten_random_pushes_misses_wishes_between_its_faces(smooth):
    box = inverse_consistency(_fit(_box_like(10, np.random.default_rng(1))))
    assert box.median_deg > inverse_consistency(smooth).median_deg + 10.0
    assert box.wrong >= 3 and box.max_deg > WRONG_DIRECTION_DEG


def test_the_step_and_the_directions_are_the_callers(smooth):
    models = smooth
    check = inverse_consistency(models, step_m=0.003, directions=8)
    assert (check.directions, check.step_m) == (8, 0.003)
    assert check.to_dict()["wrong"] == check.wrong
    with pytest.raises(ValueError):
        inverse_consistency(models, directions=0)
