import numpy as np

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
