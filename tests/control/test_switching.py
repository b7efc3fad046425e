"""Algorithm 4's switching rule, the half-space switcher and the carrot reference."""

import numpy as np

from safe_deepc_gym.control.switching import SetSwitcher, carrot_reference, next_active_set
from safe_deepc_gym.geometry import Polytope


def boxes():
    return [Polytope.from_bounds([0, 0], [2, 1]), Polytope.from_bounds([1.5, 0], [3, 1]),
            Polytope.from_bounds([2.8, 0.4], [3, 0.6])]


def test_rule_first_step_takes_the_highest_containing_set():
    assert next_active_set(None, [True, True, False]) == (1, False, False)
    assert next_active_set(None, [False, False, False]) == (0, False, True)


def test_rule_advances_through_intersections_and_never_back_while_inside():
    assert next_active_set(0, [True, True, True]) == (2, True, False)
    assert next_active_set(1, [True, True, False]) == (1, False, False)
    # left the current set: the highest set containing y_t, even a lower one
    assert next_active_set(2, [True, False, False]) == (0, True, False)
    # in no set: keep the index, flag outside
    assert next_active_set(1, [False, False, False]) == (1, False, True)


def test_switcher_matches_the_rule_on_its_membership_tests():
    sets = [(p.A, p.b) for p in boxes()]
    sw = SetSwitcher(sets, 1e-9)
    rng = np.random.default_rng(0)
    prev = None
    for p in rng.uniform([-0.5, -0.5], [3.5, 1.5], (200, 2)):
        mask = [bool(np.all(A @ p <= b + 1e-9)) for A, b in sets]
        assert sw.inside_all(p).tolist() == mask
        assert [sw.contains(j, p) for j in range(3)] == mask
        expected = next_active_set(prev, mask)
        assert sw.update(p) == expected[1:]
        assert sw.active == expected[0]
        prev = expected[0]
    sw.reset()
    assert sw.active is None and sw.n_sets == 3


def test_carrot_reference():
    yr = np.array([3.0, 0.0])
    np.testing.assert_array_equal(carrot_reference(yr, [0.0, 0.0], None), yr)
    np.testing.assert_allclose(carrot_reference(yr, [0.0, 0.0], 1.0), [1.0, 0.0])
    np.testing.assert_array_equal(carrot_reference(yr, [2.5, 0.0], 1.0), yr)


def test_default_tolerance_keeps_an_output_on_a_facet_inside():
    # Workspace2D random_10 (data seed 2): the QP put the output on a facet of the active set,
    # 8e-10 outside after rounding; with a 1e-9 tolerance the switcher fell back to the set
    # before and the robot went back and forth between two sets until the time limit
    from safe_deepc_gym.control.config import TrackerConfig

    sets = [(p.A, p.b) for p in boxes()]
    sw = SetSwitcher(sets, TrackerConfig(T_ini=2, N=2).set_tol)
    sw.update(np.array([1.8, 0.5]))  # in sets 0 and 1: set 1 is active
    assert sw.active == 1
    on_facet = np.array([1.5 - 5e-7, 0.5])  # just past set 1's facet x = 1.5, as solved
    assert sw.update(on_facet) == (False, False) and sw.active == 1
    assert not SetSwitcher(sets, 1e-9).contains(1, on_facet)


def test_contains_active_is_contains_on_facets_and_far_points():
    # the active set's test answered from update's product agrees with contains bit for bit:
    # random sets and points, points on a facet (+ set_tol) moved by a few ulps, huge points
    rng = np.random.default_rng(3)
    derived = 0
    for _ in range(60):
        n = int(rng.choice([2, 3]))
        sets = [(rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-2, 2),
                 np.abs(rng.normal(size=m)) + 0.1) for m in rng.integers(1, 8, size=4)]
        tol = float(rng.choice([0.0, 1e-9, 1e-6]))
        sw = SetSwitcher(sets, tol)
        for step in range(60):
            F, h = sets[int(rng.integers(len(sets)))]
            i, x0 = int(rng.integers(F.shape[0])), rng.normal(size=n)
            p = x0 + (h[i] + tol * (step % 2) - F[i] @ x0) / (F[i] @ F[i]) * F[i]
            for _ in range(int(rng.integers(0, 4))):
                p = np.nextafter(p, rng.choice([-np.inf, np.inf]))
            p = p * 1e200 if step % 29 == 0 else (rng.normal(size=n) if step % 3 else p)
            mask = sw.inside_all(p).tolist()  # the stacked product's tests (update's)
            expected = next_active_set(sw.active, mask)
            assert sw.update(p) == expected[1:] and sw.active == expected[0]
            assert sw.contains_active(p) == sw.contains(sw.active, p)
            derived += sw._passed is not None
    assert derived > 500  # most steps need no second product
    sw = SetSwitcher([(np.zeros((0, 2)), np.zeros(0)), (np.eye(2), np.ones(2))], 1e-9)
    assert sw.update(np.array([2.0, 0.0])) == (False, False) and sw.active == 0
    assert sw.contains_active(np.array([2.0, 0.0]))


def test_carrot_point_is_the_array_formula_entry_by_entry():
    # carrot_reference (Python floats) = p + (lookahead / n) (y_r - p) of arrays, same bits;
    # the distance is the BLAS's dot (its rounding of a short sum is the platform's)
    from safe_deepc_gym.control.stall import distance
    from safe_deepc_gym.control.switching import carrot_point

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.choice([2, 3]))
        yr, p = rng.normal(size=n) * 3.0, rng.normal(size=n)
        la = float(rng.uniform(0.1, 4.0))
        d = yr - p
        dist = distance(p, yr)
        assert dist == np.sqrt(d.dot(d))
        assert np.isclose(dist, np.linalg.norm(d), rtol=1e-15, atol=0.0)
        expect = yr if dist <= la else p + (la / dist) * d
        assert np.array_equal(carrot_reference(yr, p, la), expect)
        assert carrot_point(yr.tolist(), p.tolist(), la, dist) == expect.tolist()


def test_python_verdicts_agree_with_the_stacked_product_near_facets():
    # update's Python-float tests (small sets) are certain only beyond the margin: on points a
    # few ulps from a facet it falls back to the product and the verdicts stay the product's
    sets = [(p.A, p.b) for p in boxes()]
    sw = SetSwitcher(sets, 0.0)
    rng = np.random.default_rng(7)
    sw.update(np.array([1.0, 0.5]))
    for _ in range(400):
        x = 1.5 if rng.random() < 0.5 else 2.0  # facets of sets 0 and 1
        p = np.array([x, rng.uniform(0.1, 0.9)])
        for _ in range(int(rng.integers(0, 3))):
            p = np.nextafter(p, rng.choice([-np.inf, np.inf]))
        prev = sw.active
        expected = next_active_set(prev, sw.inside_all(p).tolist())
        assert sw.update(p) == expected[1:] and sw.active == expected[0]
        assert sw.contains_active(p) == sw.contains(sw.active, p)
        if not sw.contains(sw.active, p):
            sw.update(np.array([1.0, 0.5]))
