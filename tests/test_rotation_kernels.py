"""formats.rotation_kernels: the least-squares rotation of each frame by our own arithmetic
(Horn's quaternion, Jacobi), against formats.rotations.kabsch (LAPACK's SVD), its
plain-numpy reference; and formats.rotations.matmul against np.matmul.

The reference's last bits are LAPACK's, so the two are compared within a tolerance;
the kernel's own bits are compared bit for bit: compiled against interpreted, and one
frame fitted alone against the same frame fitted among others."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formats import rotation_kernels as rk
from formats.rotations import euler_to_matrix, kabsch, matmul
from tests.support.paths import ROOT


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(1, 40), st.integers(0, 2**32 - 1), st.floats(0.0, 0.3))
def test_the_kernel_fits_what_the_svd_fits(k, frames, seed, noise):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(k, 3))
    truth = euler_to_matrix(rng.uniform(-180, 180, size=(frames, 3)), "ZXY")
    b = np.einsum("fij,kj->fki", truth, a) + noise * rng.normal(size=(frames, k, 3))
    ref, sv = kabsch(a, b)
    got = rk.kabsch(a, b)
    well_posed = sv[:, 1] > 1e-3 * sv[:, 0]  # collinear vectors leave a turn undetermined
    np.testing.assert_allclose(got[well_posed], ref[well_posed], atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)
    np.testing.assert_allclose(matmul(got, np.swapaxes(got, -1, -2)), np.broadcast_to(np.eye(3), got.shape),
                               atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 5), st.integers(2, 60), st.integers(0, 2**32 - 1), st.data())
def test_a_frame_fitted_alone_has_the_bits_it_has_among_others(k, frames, seed, data):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(k, 3))
    b = rng.normal(size=(frames, k, 3))
    whole = rk.kabsch(a, b)
    cut = data.draw(st.integers(1, frames - 1))
    parts = np.concatenate([rk.kabsch(a, b[:cut]), rk.kabsch(a, b[cut:])])
    alone = np.concatenate([rk.kabsch(a, b[f:f + 1]) for f in range(frames)])
    assert np.array_equal(bits(parts), bits(whole))
    assert np.array_equal(bits(alone), bits(whole))


@pytest.mark.skipif(not hasattr(rk.kabsch_frames, "py_func"), reason="MOCAPCTL_NO_JIT=1: nothing compiled")
def test_the_compiled_kernel_gives_the_interpreted_bits():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(3, 3))
    b = rng.normal(size=(25, 3, 3))
    compiled, interpreted = np.empty((25, 3, 3)), np.empty((25, 3, 3))
    rk.kabsch_frames(a, b, compiled)
    rk.kabsch_frames.py_func(a, b, interpreted)
    assert np.array_equal(bits(compiled), bits(interpreted))


def test_the_kernel_recovers_a_known_rotation():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(4, 3))
    truth = euler_to_matrix(rng.uniform(-180, 180, size=(30, 3)), "ZXY")
    np.testing.assert_allclose(rk.kabsch(a, np.einsum("fij,kj->fki", truth, a)), truth, atol=1e-12)


def test_the_kernel_gives_a_proper_rotation_for_mirrored_data_and_the_identity_for_nothing():
    a = np.eye(3)
    r = rk.kabsch(a, (a * [-1.0, 1.0, 1.0])[None])
    np.testing.assert_allclose(np.linalg.det(r), 1.0)  # a turn of half a turn (two fit equally well)
    np.testing.assert_allclose(matmul(r[0], r[0].T), np.eye(3), atol=1e-12)
    assert np.array_equal(rk.kabsch(a[:2], np.zeros((2, 2, 3))), np.broadcast_to(np.eye(3), (2, 3, 3)))


def test_the_kernel_refuses_vectors_that_do_not_pair():
    with pytest.raises(ValueError, match="do not match"):
        rk.kabsch(np.zeros((2, 3)), np.zeros((4, 3, 3)))


def test_no_jit_runs_the_kernel_as_plain_python_with_the_same_bits(tmp_path):
    rng = np.random.default_rng(11)
    a, b = rng.normal(size=(3, 3)), rng.normal(size=(20, 3, 3))
    np.save(tmp_path / "a.npy", a)
    np.save(tmp_path / "b.npy", b)
    script = textwrap.dedent(f"""
        import numpy as np
        from formats import rotation_kernels as rk
        assert not hasattr(rk.kabsch_frames, "py_func"), "numba was used"
        a, b = np.load({str(tmp_path / "a.npy")!r}), np.load({str(tmp_path / "b.npy")!r})
        np.save({str(tmp_path / "r.npy")!r}, rk.kabsch(a, b))
    """)
    env = dict(os.environ, MOCAPCTL_NO_JIT="1", PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr.decode()
    assert np.array_equal(bits(np.load(tmp_path / "r.npy")), bits(rk.kabsch(a, b)))


# --------------------------------------------------------------------------- matmul

def test_matmul_is_np_matmul_to_rounding_and_each_products_bits_are_its_own():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(50, 3, 3)), rng.normal(size=(50, 3, 3))
    whole = matmul(a, b)
    np.testing.assert_allclose(whole, a @ b, rtol=1e-13, atol=1e-14)
    alone = np.concatenate([matmul(a[f:f + 1], b[f:f + 1]) for f in range(50)])
    assert np.array_equal(bits(alone), bits(whole))
    by_hand = a[:, :, 0, None] * b[:, None, 0, :] + a[:, :, 1, None] * b[:, None, 1, :]
    by_hand = by_hand + a[:, :, 2, None] * b[:, None, 2, :]
    assert np.array_equal(bits(whole), bits(by_hand))  # summed in index order, each op rounded once
    assert matmul(rng.normal(size=(4, 2, 3)), b[0]).shape == (4, 2, 3)  # (K, 3) vectors, broadcast
    with pytest.raises(ValueError, match="do not multiply"):
        matmul(a, np.zeros((2, 2)))
