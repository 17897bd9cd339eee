"""formats.rotations: the choice among a rotation's Euler triples, turns and quaternion
signs (continuity from frame to frame), and the least-squares rotation (Kabsch).

The properties that matter: every function returns the *same rotations* it was
given, each frame as near the one before (or the reference) as any choice can
be, and values that need no change come back bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from formats.rotations import (ORDERS, euler_to_matrix, euler_to_quat, kabsch, matrix_to_euler, nearest_euler,
                               nearest_turn, other_branch, quat_to_euler, quat_to_matrix, rigid_transform, unwrap_degrees,
                               unwrap_euler, unwrap_quat)

angle = st.floats(-1e4, 1e4, allow_nan=False)
triples = arrays(np.float64, st.tuples(st.integers(1, 40), st.just(3)), elements=angle)


def wrapped_walk(rng, frames, width=3, step=170.0):
    """A continuous walk of angles folded into [-180, 180): the jumps are the wrap-arounds."""
    return (np.cumsum(rng.uniform(-step, step, size=(frames, width)), axis=0) + 180.0) % 360.0 - 180.0


def whole_turns(a, b):
    """``a - b`` is a whole number of turns, element by element (to rounding)."""
    k = (a - b) / 360.0
    return np.allclose(k, np.round(k), atol=1e-9)


# --------------------------------------------------------------------------- branches and turns

@settings(max_examples=100, deadline=None)
@given(triples, st.sampled_from(ORDERS))
def test_the_other_branch_is_the_same_rotation_in_every_order(angles, order):
    np.testing.assert_allclose(euler_to_matrix(other_branch(angles), order), euler_to_matrix(angles, order),
                               atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(triples, triples)
def test_nearest_turn_moves_by_whole_turns_to_within_half_a_turn(angles, ref):
    n = min(len(angles), len(ref))
    a, r = angles[:n], ref[:n]
    got = nearest_turn(a, r)
    assert whole_turns(got, a)
    assert np.all(np.abs(got - r) <= 180.0 + 1e-9)


@settings(max_examples=100, deadline=None)
@given(triples, st.sampled_from(ORDERS), st.integers(0, 2**32 - 1))
def test_nearest_euler_is_the_rotation_nearest_the_reference(angles, order, seed):
    """Of the two branches and all turns, the triple nearest a reference a little off the rotation."""
    rng = np.random.default_rng(seed)
    q = euler_to_quat(angles, order) * rng.choice([-1.0, 1.0], size=(len(angles), 1))  # either sign
    ref = angles + rng.uniform(-20, 20, size=angles.shape)
    got = nearest_euler(q, order, ref)
    np.testing.assert_allclose(euler_to_matrix(got, order), euler_to_matrix(angles, order), atol=1e-9)
    principal = quat_to_euler(q, order)
    for candidate in (principal, other_branch(principal)):
        near = nearest_turn(candidate, ref)
        assert np.all(np.abs(got - ref).sum(-1) <= np.abs(near - ref).sum(-1) + 1e-6)


def test_nearest_euler_follows_the_input_through_gimbal_flips_and_wraps():
    """A middle angle past 90 and a first angle past 180: the input's own triple comes back."""
    truth = np.array([[200.0, 120.0, -30.0], [-190.0, 95.0, 400.0], [10.0, -100.0, 5.0]])
    got = nearest_euler(euler_to_quat(truth, "ZXY"), "ZXY", truth)
    np.testing.assert_allclose(got, truth, atol=1e-9)


# --------------------------------------------------------------------------- along the frames

def test_unwrap_degrees_matches_numpy_and_keeps_continuous_values_exact():
    rng = np.random.default_rng(5)
    wrapped = wrapped_walk(rng, 300)
    np.testing.assert_allclose(unwrap_degrees(wrapped), np.degrees(np.unwrap(np.radians(wrapped), axis=0)),
                               atol=1e-9)
    smooth = np.linspace(-100.0, 100.0, 50)[:, None] * [1.0, 0.3, -0.7]
    assert np.array_equal(unwrap_degrees(smooth), smooth)
    moved = unwrap_degrees(wrapped)
    k = (moved - wrapped) / 360.0
    assert np.array_equal(k, np.round(k))  # shifted by exact multiples of a turn


@settings(max_examples=100, deadline=None)
@given(triples, st.one_of(st.none(), arrays(np.float64, 3, elements=angle)))
def test_unwrap_degrees_moves_by_whole_turns_to_steps_of_at_most_half_a_turn(angles, prev):
    got = unwrap_degrees(angles, prev)
    assert whole_turns(got, angles)
    chain = got if prev is None else np.concatenate([prev[None], got])
    assert np.all(np.abs(np.diff(chain, axis=0)) <= 180.0 + 1e-6)
    if prev is None:
        assert np.array_equal(got[0], angles[0])


@pytest.mark.parametrize("seed", range(5))
def test_unwrap_degrees_is_nearest_turn_frame_after_frame(seed):
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-1000, 1000, size=(200, 3))
    prev = rng.uniform(-1000, 1000, size=3)
    ref, chained = prev, []
    for row in angles:
        ref = nearest_turn(row, ref)
        chained.append(ref)
    np.testing.assert_allclose(unwrap_degrees(angles, prev), np.array(chained), rtol=0, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 60), st.data())
def test_unwrap_degrees_in_pieces_equals_the_whole(seed, frames, data):
    """What the streaming filters rely on: the last output frame carries the state."""
    x = wrapped_walk(np.random.default_rng(seed), frames, width=2)
    cut = data.draw(st.integers(1, frames - 1))
    first = unwrap_degrees(x[:cut])
    second = unwrap_degrees(x[cut:], first[-1])
    assert np.array_equal(np.concatenate([first, second]), unwrap_degrees(x))


def test_a_missing_angle_is_no_step_and_does_not_spread():
    x = np.array([170.0, -175.0, np.nan, -160.0, 178.0])
    got = unwrap_degrees(x)
    assert np.isnan(got[2])
    np.testing.assert_array_equal(got[[0, 1, 3, 4]], [170.0, 185.0, 200.0, 178.0])
    assert np.isfinite(unwrap_degrees(np.array([10.0, 20.0]), np.nan)).all()


def test_unwrap_degrees_of_one_frame_or_none():
    assert np.array_equal(unwrap_degrees(np.array([[400.0, 1.0]])), [[400.0, 1.0]])
    np.testing.assert_array_equal(unwrap_degrees(np.array([[400.0, 1.0]]), np.array([0.0, 361.0])), [[40.0, 361.0]])
    assert unwrap_degrees(np.zeros((0, 3)), np.zeros(3)).shape == (0, 3)


def test_unwrap_euler_follows_the_motion_through_a_middle_angle_of_90_degrees():
    """A joint whose middle angle goes 60 -> 120 degrees: matrix_to_euler folds it back at 90
    (jumping the other two by 180); the continuous angles keep going."""
    b = np.linspace(60.0, 120.0, 61)
    truth = np.stack([np.full_like(b, 10.0), b, np.full_like(b, -20.0)], axis=-1)
    raw = matrix_to_euler(euler_to_matrix(truth, "ZXY"), "ZXY")
    assert np.abs(np.diff(raw, axis=0)).max() > 150  # the fold
    smooth = unwrap_euler(raw)
    off_lock = b != 90.0  # at exactly 90 only a - c is defined: the frame may split them otherwise
    np.testing.assert_allclose(smooth[off_lock], truth[off_lock], atol=1e-6)
    np.testing.assert_allclose(euler_to_matrix(smooth, "ZXY"), euler_to_matrix(truth, "ZXY"), atol=1e-12)


def test_unwrap_euler_leaves_a_smooth_primary_branch_bit_for_bit():
    angles = np.stack([np.linspace(-170, 170, 40), np.linspace(-80, 80, 40), np.linspace(0, 50, 40)], -1)
    assert np.array_equal(unwrap_euler(angles), angles)


def test_unwrap_euler_is_the_greedy_nearest_branch_frame_by_frame():
    """The vectorised choice equals the obvious loop on wild input (every kind of step occurs)."""
    rng = np.random.default_rng(7)
    raw = rng.uniform(-180, 180, size=(400, 3))
    raw[:, 1] = rng.uniform(-90, 90, size=400)
    alt = other_branch(raw)

    def dist(x, y):
        d = x - y
        return np.abs(d - 360.0 * np.round(d / 360.0)).sum()

    chosen, on_second = [raw[0]], False
    for f in range(1, len(raw)):
        first, second = dist(chosen[-1], raw[f]), dist(chosen[-1], alt[f])
        on_second = second <= first if on_second else second < first  # stay on a tie
        chosen.append(alt[f] if on_second else raw[f])
    expected = unwrap_degrees(np.array(chosen))
    np.testing.assert_allclose(unwrap_euler(raw), expected, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 50), st.sampled_from(ORDERS))
def test_unwrap_euler_keeps_the_rotations_and_steps_no_more_than_the_principal_angles(seed, frames, order):
    rng = np.random.default_rng(seed)
    raw = matrix_to_euler(euler_to_matrix(rng.uniform(-180, 180, size=(frames, 3)), order), order)
    got = unwrap_euler(raw)
    np.testing.assert_allclose(euler_to_matrix(got, order), euler_to_matrix(raw, order), atol=1e-9)
    assert np.all(np.abs(np.diff(got, axis=0)) <= 180.0 + 1e-9)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.booleans())
def test_unwrap_quat_puts_each_quaternion_in_the_hemisphere_of_the_one_before(seed, frames, with_prev):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(frames, 2, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    prev = rng.normal(size=(2, 4)) if with_prev else None
    got = unwrap_quat(q, prev)
    np.testing.assert_allclose(np.abs(got), np.abs(q))  # only signs change
    np.testing.assert_allclose(quat_to_matrix(got), quat_to_matrix(q), atol=1e-12)
    chain = got if prev is None else np.concatenate([prev[None], got])
    assert np.all(np.sum(chain[1:] * chain[:-1], axis=-1) >= 0)
    if frames > 1:  # in pieces, as the smooth filter feeds it
        assert np.array_equal(np.concatenate([got[:1], unwrap_quat(q[1:], got[0])]), got)


# --------------------------------------------------------------------------- Kabsch

def test_kabsch_recovers_a_known_rotation_exactly():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(4, 3))
    truth = euler_to_matrix(rng.uniform(-180, 180, size=(30, 3)), "ZXY")
    b = np.einsum("fij,kj->fki", truth, a)
    r, sv = kabsch(a, b)
    np.testing.assert_allclose(r, truth, atol=1e-12)
    assert sv.shape == (30, 3) and np.all(sv[:, 1] > 0.1)


def test_kabsch_of_one_frame_is_the_batched_fit_of_that_frame():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 3))
    b = rng.normal(size=(7, 5, 3))
    batched, sv = kabsch(a, b)
    for f in range(7):
        one, one_sv = kabsch(a, b[f])
        assert one.shape == (3, 3)
        np.testing.assert_allclose(one, batched[f], atol=1e-12)
        np.testing.assert_allclose(one_sv, sv[f], atol=1e-12)


def test_kabsch_gives_a_proper_rotation_even_for_mirrored_data():
    """A reflection fits mirrored points best; Kabsch must still return det +1."""
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    b = (a * [-1.0, 1.0, 1.0])[None]  # mirrored in x
    r, _ = kabsch(a, b)
    np.testing.assert_allclose(np.linalg.det(r), 1.0)
    np.testing.assert_allclose(r[0] @ r[0].T, np.eye(3), atol=1e-12)


def test_kabsch_of_nothing_observed_is_the_identity():
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    r, sv = kabsch(a, np.zeros((2, 2, 3)))
    np.testing.assert_array_equal(r, np.broadcast_to(np.eye(3), (2, 3, 3)))
    assert np.all(sv == 0)


def test_kabsch_is_the_least_squares_fit_for_two_noisy_children():
    """Two bones at 90 degrees observed 10 degrees further apart: the fit splits the difference."""
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    t = np.radians(5.0)
    b = np.array([[[np.cos(t), -np.sin(t), 0.0], [-np.sin(t), np.cos(t), 0.0]]])
    np.testing.assert_allclose(kabsch(a, b)[0][0], np.eye(3), atol=1e-12)


def test_kabsch_says_when_collinear_vectors_leave_a_turn_undetermined():
    a = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    _, sv = kabsch(a, a @ euler_to_matrix([30.0, 40.0, 50.0], "XYZ").T)
    assert sv[1] < 1e-9 * sv[0]


def test_rigid_transform_recovers_a_rotation_and_translation():
    rng = np.random.default_rng(5)
    src = rng.normal(size=(6, 3))
    q = rng.normal(size=4)
    r = quat_to_matrix(q)
    got_r, got_t, sv = rigid_transform(src, src @ r.T + [1.0, 2.0, 3.0])
    assert np.allclose(got_r, r) and np.allclose(got_t, [1.0, 2.0, 3.0])
    assert sv[1] > 1e-3 * sv[0]


@pytest.mark.parametrize("order", ORDERS)
def test_rigid_transform_takes_the_points_onto_their_image(order):
    rng = np.random.default_rng(ORDERS.index(order))
    src = rng.normal(scale=50.0, size=(4, 3))
    r = euler_to_matrix(rng.uniform(-180, 180, size=3), order)
    dst = src @ r.T + rng.normal(scale=100.0, size=3)
    got_r, got_t, _ = rigid_transform(src, dst)
    np.testing.assert_allclose(src @ got_r.T + got_t, dst, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_unwrap_euler_in_blocks_with_a_carry_is_the_whole_track_bit_for_bit(seed, step):
    """Branch and turns carried from block to block (convert --rotation-order, IK in chunks);
    signed zeros included, since writers print -0."""
    rng = np.random.default_rng(seed)
    raw = rng.uniform(-180, 180, size=(120, 3))
    raw[:, 1] = rng.uniform(-90, 90, size=120)
    raw[rng.random(120) < 0.5] *= 0.02  # small steps too, so some blocks need no second branch
    raw[rng.random((120, 3)) < 0.1] = -0.0
    raw[rng.random((120, 3)) < 0.05] = -180.0  # steps of exactly half a turn: ties in the rounding
    raw[rng.random((120, 3)) < 0.05] = 90.0
    whole = unwrap_euler(raw)
    carry: dict = {}
    got = np.concatenate([unwrap_euler(raw[a:a + step], carry) for a in range(0, len(raw), step)])
    assert np.array_equal(got.view(np.int64), whole.view(np.int64))


def test_unwrap_degrees_returns_an_unshifted_negative_zero_as_it_is():
    x = np.array([1e-3, -0.0, 5.0])  # a step down: round(-1e-3 / 360) is -0.0, the turns sum to -0.0
    assert np.signbit(unwrap_degrees(x)[1])
    assert np.signbit(unwrap_degrees(x[1:], np.array(1e-3))[0])
