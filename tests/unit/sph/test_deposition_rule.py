import numpy as np
import pytest

from worker.sph.deposition import deposition_rule_mask, release_rule_mask
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, KIND_WALL


def test_all_three_conditions_are_needed():
    # particle 0 meets all three; 1: C too low; 2: too far; 3: too fast; 4: already a wall;
    # 5: exactly at C_cr (strict inequality); 6: exactly at V_cr
    kind = np.array([0, 0, 0, 0, 1, 0, 0], np.int8)
    C = np.array([1.0, 0.4, 1.0, 1.0, 1.0, 0.5, 1.0])
    vx = np.array([1e-5, 1e-5, 1e-5, 3e-4, 0.0, 1e-5, 2e-4])
    vy = np.zeros(7)
    dmin = np.array([0.5, 0.5, 1.5, 0.5, 0.5, 0.5, 0.5])
    m = deposition_rule_mask(kind, vx, vy, C, dmin, C_cr=0.5, V_cr=2e-4, capture=1.0)
    assert m.tolist() == [True, False, False, False, False, False, False]


def test_speed_uses_both_components():
    kind = np.zeros(1, np.int8)
    m = deposition_rule_mask(kind, np.array([1.5e-4]), np.array([1.5e-4]), np.ones(1),
                             np.zeros(1), 0.5, 2e-4, 1.0)
    assert not m[0]


def test_release_rule():
    kind = np.array([KIND_DEPOSIT, KIND_DEPOSIT, KIND_DEPOSIT, KIND_WALL, KIND_FLUID], np.int8)
    share = np.array([0.5, 0.1, 0.5, 0.5, 0.5])
    vbx = np.array([5e-4, 5e-4, 1e-4, 5e-4, 5e-4])
    m = release_rule_mask(kind, share, vbx, np.zeros(5), exposure=0.25, V_release=4e-4)
    assert m.tolist() == [True, False, False, False, False]


def test_hysteresis_in_the_rules():
    # deposits 0, 1 would be released by speed; 1 is younger than the minimum age
    kind = np.array([KIND_DEPOSIT, KIND_DEPOSIT], np.int8)
    m = release_rule_mask(kind, np.full(2, 0.5), np.full(2, 5e-4), np.zeros(2), 0.25, 4e-4,
                          changed_at=np.array([0, 95]), step=100, min_age_steps=10)
    assert m.tolist() == [True, False]
    # fluid 0 never released, 1 released long ago, 2 released 3 steps ago: all meet the rule
    kind = np.zeros(3, np.int8)
    m = deposition_rule_mask(kind, np.full(3, 1e-5), np.zeros(3), np.ones(3), np.zeros(3),
                             0.5, 2e-4, 1.0, changed_at=np.array([-1, 10, 97]), step=100,
                             recapture_steps=10)
    assert m.tolist() == [True, True, False]


def test_new_deposit_velocity_ramps_linearly_to_rest():
    from worker.sph.deposition import relax_new_deposits

    n_relax = 10
    kind = np.array([KIND_DEPOSIT, KIND_DEPOSIT, KIND_FLUID], np.int8)
    vx = np.array([1.0, 2.0, 3.0])
    vy = np.array([-1.0, 0.0, 3.0])
    changed = np.array([0, -5, -1], np.int64)   # captured at step 0; the second long ago
    for step in range(1, n_relax + 2):
        relax_new_deposits(kind, vx, vy, changed, step, n_relax)
        expected = max(0.0, 1.0 - step / n_relax)
        assert vx[0] == pytest.approx(expected) and vy[0] == pytest.approx(-expected)
    assert vx[1] == 0.0 and vx[2] == 3.0          # an old deposit at rest; fluid untouched


def test_attachment_kinetics_capture_at_the_given_rate():
    """With p = 0.1 per call, a tenth of the qualifying particles is captured per call (the
    hash draws are uniform), and the same particles for the same step (deterministic)."""
    from worker.sph.deposition import deposition_candidates

    n = 20_000
    kind = np.zeros(n, np.int8)
    v = np.zeros(n)
    C = np.ones(n)
    dmin = np.zeros(n)
    changed = np.full(n, -1, np.int64)
    flag = np.zeros(n, np.bool_)
    deposition_candidates(kind, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 7, 0, flag, 0.1)
    assert flag.mean() == pytest.approx(0.1, abs=0.01)       # 3 sigma = 0.0064
    again = np.zeros(n, np.bool_)
    deposition_candidates(kind, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 7, 0, again, 0.1)
    np.testing.assert_array_equal(again, flag)
    other = np.zeros(n, np.bool_)
    deposition_candidates(kind, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 8, 0, other, 0.1)
    assert (other & flag).mean() == pytest.approx(0.01, abs=0.004)   # independent steps
