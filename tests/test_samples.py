"""The sample data: data/make_samples.py reproduces the committed files byte for byte, and the
sample walk (and synth:walk, which it is) faces, steps and travels towards +Z with its left at +X,
as a Y-up right-handed figure (a BVH figure) does."""

import runpy

import numpy as np
import pytest

from tests.support.gait import Walk, fk_positions
from tests.support.paths import DATA, ROOT

X, Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def test_the_generator_reproduces_the_committed_samples():
    render = runpy.run_path(str(DATA / "make_samples.py"))["render"]
    for name, data in render().items():
        assert (DATA / name).read_bytes() == data, f"data/{name} is stale: run python data/make_samples.py"


# ------------------------------------------------------------------ the walk faces and goes +Z

WALKS = ["data/walk.bvh", "synth:walk?frames=180"]  # the sample is synth:walk, written down


@pytest.fixture(scope="module", params=WALKS)
def walk(request):
    source = str(ROOT / request.param) if request.param.startswith("data/") else request.param
    return Walk(*fk_positions(source))


def test_the_walks_left_side_is_plus_x_so_it_faces_plus_z(walk):
    assert walk.left() @ X > 0.99
    assert walk.facing_by_hips() @ Z > 0.99  # Y up, left at +X: a right-handed figure faces +Z


@pytest.mark.parametrize("side", ["Left", "Right"])
def test_the_walks_toes_point_plus_z_the_way_its_hips_face(walk, side):
    assert walk.toes(side) @ Z > 0.95
    assert walk.toes(side) @ walk.facing_by_hips() > 0.95


def test_the_walk_travels_plus_z_the_way_it_faces(walk):
    travel = walk.travel()
    assert travel[2] > 100  # 3 s at about 50 in/s
    assert travel @ walk.facing_by_hips() > 0.99 * np.linalg.norm(travel)


@pytest.mark.parametrize("side", ["Left", "Right"])
def test_the_walks_knees_bend_forward_never_back(walk, side):
    lead = walk.knee_lead(side)
    assert lead.min() > 0 and lead.max() > 4  # a knee ahead of the hip-ankle line, up to inches in swing


def test_the_walks_stance_foot_moves_back_under_the_hips_as_the_hips_go_forward(walk):
    """Not a moonwalk: the foot on the ground goes backwards relative to the root, about as
    fast as the root goes forward, so in the world it stays nearly put."""
    moved, root = walk.stance_slip()
    assert (root > 0).all()
    assert (moved < 0).mean() > 0.95
    assert abs((moved + root).mean()) < 0.25 * root.mean()


def test_the_sample_aoas_markers_are_the_sample_bvhs_forward_kinematics():
    """walk.aoa is written with 3 decimals: within half a unit of the last one (and a hair
    for the float arithmetic) of ``mocapctl fk`` of walk.bvh."""
    from formats import aoa

    names, fk = fk_positions(str(DATA / "walk.bvh"))
    markers = aoa.read(DATA / "walk.aoa").positions
    assert markers.shape == fk.shape == (180, 23, 3)
    assert np.abs(markers - fk).max() <= 0.0005 + 1e-9
