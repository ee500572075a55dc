"""render() to numpy arrays and one physical trial()."""

import math

import numpy as np
import pytest

import graspbed


def test_render_gives_arrays_of_the_documented_shapes_and_types(mug):
    view = graspbed.render(mug, width=160, height=120, points=512, seed=3)
    assert view["depth"].shape == (120, 160) and view["depth"].dtype == np.float32
    assert view["segmentation"].shape == (120, 160) and view["segmentation"].dtype == np.int32
    for key, cols in [("points", 3), ("normals", 3), ("labels", 18)]:
        assert view[key].shape == (512, cols) and view[key].dtype == np.float32, key
    assert view["K"].shape == (3, 3) and view["camera_pose"].shape == (4, 4)
    # Segmentation ids: -1 nothing, 0 the table, 1 the object; depth only where a ray hit.
    seg, depth = view["segmentation"], view["depth"]
    assert set(np.unique(seg)) <= {-1, 0, 1} and (seg == 1).sum() > 100
    assert np.all((depth > 0) == (seg >= 0))
    # The intrinsics follow the field of view: fy = (h / 2) / tan(fov / 2).
    fy = 60 / math.tan(math.radians(45) / 2)
    assert view["K"][1, 1] == pytest.approx(fy, rel=1e-4)
    # Unit normals, points on the mug (within its bounding box, standing on the table).
    assert np.allclose(np.linalg.norm(view["normals"], axis=1), 1.0, atol=1e-3)
    assert view["points"][:, 2].min() > -1e-3
    # The mug's labels (grasp, contain, wrap_grasp, pourable): scores in [0, 1], seen points
    # in some region, and nothing in a label the mug lacks (cut is channel 16).
    labels = view["labels"]
    assert labels.min() >= 0 and labels.max() <= 1
    assert (labels >= 0.5).any(axis=1).sum() > 100 and labels[:, 16].max() == 0
    # Deterministic for a seed, and the camera pose's translation is the eye.
    again = graspbed.render(mug, width=160, height=120, points=512, seed=3)
    assert np.array_equal(again["points"], view["points"])
    eye = graspbed.render(mug, eye=[0.4, 0.0, 0.3], width=64, height=48, points=64)
    assert np.allclose(eye["camera_pose"][:3, 3], [0.4, 0.0, 0.3], atol=1e-5)


def test_render_takes_a_path_and_noise_and_reports_bad_input(mug):
    noisy = graspbed.render("objects/mug_000", width=80, height=60, noise="kinect", points=128)
    clean = graspbed.render(mug, width=80, height=60, points=128)
    assert not np.array_equal(noisy["depth"], clean["depth"])
    with pytest.raises(graspbed.ArgumentError, match="noise `sparkly`"):
        graspbed.render(mug, noise="sparkly")
    with pytest.raises(graspbed.AssetError, match="no/such/mesh.obj"):
        graspbed.render("no/such/mesh.obj")
    # Looking away from the mug: a RenderError saying so, not an empty cloud.
    with pytest.raises(graspbed.RenderError, match="not in view"):
        graspbed.render(mug, eye=[0.5, 0, 0.1], target=[2.0, 0, 0.1], width=32, height=24)


def test_a_grasp_of_the_mug_rim_from_above_holds(hand, mug):
    out = graspbed.trial(hand, mug, [0.0, 0.0, 0.05], [math.pi, 0, 0])
    assert out["success"] is True and out["cause"] is None
    assert out["lift_m"] > 0.05 and out["slip_m"] < 0.01
    assert len(out["contacts"]) > 0 and out["steps"] > 0
    # A grasp far above the mug closes on air.
    miss = graspbed.trial(hand, mug, [0.0, 0.0, 0.4], [math.pi, 0, 0])
    assert miss["success"] is False and miss["cause"] is not None
    with pytest.raises(graspbed.ArgumentError, match="width"):
        graspbed.trial(hand, mug, [0, 0, 0.05], width=-1.0)


def test_assets_carry_their_metadata(hand, mug):
    assert mug.name == "mug_000" and mug.category == "mug"
    assert "grasp" in mug.labels and mug.mass > 0 and mug.triangles > 0
    lo, hi = mug.aabb
    assert all(h > l for l, h in zip(lo, hi))
    assert hand.name == "franka_like" and 0.05 < hand.max_opening < 0.2
    with pytest.raises(graspbed.AssetError):
        graspbed.load_gripper("objects/mug_000")
