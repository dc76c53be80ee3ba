"""AnyGrasp adapter against a FAKE of the SDK's documented API (the real SDK is licensed and absent here)."""

import sys
import types

import numpy as np
import pytest
from compass_grasp.anygrasp_backend import AnyGraspBackend, AnyGraspConfig, AnyGraspUnavailable
from compass_grasp.planner import GraspConfig, make_backend, plan_grasps
from compass_grasp.synthetic import SyntheticScene, make_cylinder, make_table
from unit.grasp import fake_gsnet


def axes(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    return np.stack([x, y, np.cross(x, y)], axis=1)


@pytest.fixture
def fake_sdk(monkeypatch, tmp_path):
    """Install the fake as the importable `gsnet` module and give it a checkpoint file."""
    module = types.ModuleType("gsnet")
    module.AnyGrasp = fake_gsnet.FakeAnyGrasp
    monkeypatch.setitem(sys.modules, "gsnet", module)
    monkeypatch.setattr(fake_gsnet.FakeAnyGrasp, "calls", [])
    checkpoint = tmp_path / "checkpoint_detection.tar"
    checkpoint.write_bytes(b"fake weights")
    return module, str(checkpoint)


@pytest.fixture
def scene():
    cyl = make_cylinder(1024, xy=(0.0, 0.0), radius=0.03, height=0.11, seed=1)
    return SyntheticScene([cyl], make_table([cyl], extent=0.4, seed=2))


def planned_grasps():
    """Three SDK answers: a good top-down grasp on the cylinder, one in empty space, one through the table."""
    down = axes([0, 0, -1], [1, 0, 0])
    return fake_gsnet.FakeGraspGroup(
        translations=[[0, 0, 0.09], [0.3, 0.3, 0.05], [0, 0, 0.02]],
        rotation_matrices=[down, down, down],
        widths=[0.075, 0.075, 0.075],
        heights=[0.02, 0.02, 0.02],
        depths=[0.02, 0.02, 0.04],
        scores=[0.8, 0.95, 1.3],
        object_ids=[-1, -1, -1],
    )


def test_missing_sdk_and_checkpoint_say_how_to_get_them(monkeypatch, tmp_path):
    """No checkpoint or no gsnet module: AnyGraspUnavailable naming the path and the licence route."""
    with pytest.raises(AnyGraspUnavailable, match="checkpoint not found at .*nothing.tar.*licensed"):
        AnyGraspBackend(AnyGraspConfig(checkpoint_path=str(tmp_path / "nothing.tar")))
    ckpt = tmp_path / "c.tar"
    ckpt.write_bytes(b"x")
    monkeypatch.setitem(sys.modules, "gsnet", None)  # makes `import gsnet` raise ImportError
    with pytest.raises(AnyGraspUnavailable, match="cannot import the AnyGrasp module 'gsnet'"):
        make_backend(GraspConfig(backend="anygrasp", anygrasp=AnyGraspConfig(checkpoint_path=str(ckpt))))


def test_default_backend_never_touches_the_sdk(monkeypatch):
    """The default config builds the antipodal sampler even when gsnet cannot be imported."""
    monkeypatch.setitem(sys.modules, "gsnet", None)
    assert type(make_backend(GraspConfig())).__name__ == "AntipodalBackend"


def test_adapter_calls_the_documented_api_and_keeps_valid_target_grasps(fake_sdk, scene):
    """Float32 points and [0, 1] colours in, lims around the target; off-target and colliding grasps dropped."""
    _, ckpt = fake_sdk
    fake_gsnet.FakeAnyGrasp.next_grasps = planned_grasps()
    config = GraspConfig(backend="anygrasp", anygrasp=AnyGraspConfig(checkpoint_path=ckpt, workspace_margin=0.05))
    backend = make_backend(config)
    assert isinstance(backend, AnyGraspBackend) and backend._detector.loaded
    colors = np.full((len(scene.points), 3), 200, dtype=np.uint8)
    d = plan_grasps(
        scene.points,
        np.ones(len(scene.points)),
        scene.instance,
        0,
        scene.scene_points,
        config,
        backend=backend,
        colors=colors,
    )
    assert d.status == "ok", d.reason
    call = fake_gsnet.FakeAnyGrasp.calls[-1]
    n_scene = len(scene.points) + len(scene.table_points)
    assert call["points"].shape == (n_scene, 3) and call["points"].dtype == np.float32
    np.testing.assert_allclose(call["colors"][: len(scene.points)], 200 / 255, rtol=1e-6)
    lo, hi = scene.points.min(axis=0) - 0.05, scene.points.max(axis=0) + 0.05
    np.testing.assert_allclose(call["lims"], [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]], atol=1e-6)
    assert call["collision_detection"] is True
    # only the top-down grasp on the cylinder survives; its SDK score 0.8 is the confidence
    assert len(d.grasps) == 1
    np.testing.assert_allclose(d.grasps.translations[0], [0, 0, 0.09], atol=1e-6)
    assert d.grasps.grasp_scores[0] == pytest.approx(0.8)
    assert d.grasps.affordances[0] == pytest.approx(1.0)
    assert d.grasps.object_ids[0] == 0
    assert d.stats["sdk_grasps"] == 3 and d.stats["on_target"] == 2 and d.stats["collision_free"] == 1


def test_steering_mask_only_when_the_sdk_takes_it(fake_sdk, scene):
    """The affordance mask goes to a get_grasp keyword only if the installed SDK has it."""
    module, ckpt = fake_sdk
    fake_gsnet.FakeAnyGrasp.next_grasps = planned_grasps()
    cfg = AnyGraspConfig(checkpoint_path=ckpt, steering_argument="region_mask")
    aff = np.where(scene.points[:, 2] > 0.05, 1.0, 0.0)
    d = plan_grasps(
        scene.points, aff, scene.instance, 0, scene.scene_points, GraspConfig(backend="anygrasp", anygrasp=cfg)
    )
    assert d.stats["steered"] is False and "region_mask" not in fake_gsnet.FakeAnyGrasp.calls[-1]
    module.AnyGrasp = fake_gsnet.FakeAnyGraspWithMask
    d = plan_grasps(
        scene.points, aff, scene.instance, 0, scene.scene_points, GraspConfig(backend="anygrasp", anygrasp=cfg)
    )
    mask = fake_gsnet.FakeAnyGrasp.calls[-1]["region_mask"]
    assert d.stats["steered"] is True
    np.testing.assert_array_equal(mask[: len(scene.points)], aff > 0.5)
    assert not mask[len(scene.points) :].any()


def test_empty_sdk_answer_is_no_grasp(fake_sdk, scene):
    """The SDK finding nothing gives no_grasp, not a crash."""
    _, ckpt = fake_sdk
    fake_gsnet.FakeAnyGrasp.next_grasps = fake_gsnet.FakeGraspGroup(
        np.zeros((0, 3)), np.zeros((0, 3, 3)), [], [], [], [], []
    )
    d = plan_grasps(
        scene.points,
        np.ones(len(scene.points)),
        scene.instance,
        0,
        scene.scene_points,
        GraspConfig(backend="anygrasp", anygrasp=AnyGraspConfig(checkpoint_path=ckpt)),
    )
    assert d.status == "no_grasp" and "none of 0 candidates" in d.reason
