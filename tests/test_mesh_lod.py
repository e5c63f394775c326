"""Tests of the render-only level of detail: the physics is that of the unmodified arms, the clouds nearly."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest
from scipy.spatial import cKDTree

from gym_door import constants as c
from gym_door import mesh_lod, scene
from gym_door.env import DoorEnv
from gym_door.robots import ROBOTS, get_robot

ARMS = sorted(ROBOTS)
CAMERA_OVER_THE_ARM = (-0.4794, -0.083, 1.2)  # the default camera turned 30 deg about the door: arm in view


def _scene_model(robot: str, stand_ins: bool, monkeypatch: pytest.MonkeyPatch) -> mujoco.MjModel:
    if not stand_ins:
        monkeypatch.setattr(mesh_lod, "add_sensing_stand_ins", lambda spec: 0)
    model = scene.build_scene_model(robot=robot)
    monkeypatch.undo()
    return model


def _stand_ins(model: mujoco.MjModel) -> list[int]:
    meshes = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    return [g for g in meshes if model.mesh(model.geom_dataid[g]).name.endswith("_sensing")]


def _drawn_triangles(model: mujoco.MjModel, group: int) -> int:
    meshes = model.geom_dataid[(model.geom_group == group) & (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)]
    return int(model.mesh_facenum[meshes].sum())


@pytest.mark.parametrize("robot", ARMS)
def test_stand_ins_leave_masses_contacts_and_motion_unchanged(robot, monkeypatch):
    plain, lod = (_scene_model(robot, flag, monkeypatch) for flag in (False, True))
    for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(lod, name), err_msg=name)
    added = lod.ngeom - plain.ngeom
    assert added > 0
    # The originals the stand-ins replace still collide, but are not drawn.
    hidden = lod.geom_group == c.HIDDEN_GEOM_GROUP
    assert hidden.sum() == added and np.all(lod.geom_contype[hidden] | lod.geom_conaffinity[hidden])
    assert _drawn_triangles(lod, c.SENSING_GEOM_GROUP) < _drawn_triangles(plain, c.SENSING_GEOM_GROUP) / 3
    # The same servo commands give the same motion, bit for bit, with contacts (fingers closing).
    datas = [mujoco.MjData(m) for m in (plain, lod)]
    rng = np.random.default_rng(0)
    low, high = plain.actuator_ctrlrange.T
    for _ in range(5):
        ctrl = rng.uniform(low, high)
        for model, data in zip((plain, lod), datas, strict=True):
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=40)
    np.testing.assert_array_equal(datas[0].qpos, datas[1].qpos)
    # Each stand-in is drawn where its original is (up to the decimated mesh's shifted centroid).
    hidden_ids = np.flatnonzero(hidden)
    stand_in_ids = _stand_ins(lod)
    assert len(stand_in_ids) == len(hidden_ids)
    for original, stand_in in zip(hidden_ids, stand_in_ids, strict=True):
        assert lod.geom_bodyid[original] == lod.geom_bodyid[stand_in]
        np.testing.assert_allclose(datas[1].geom_xpos[stand_in], datas[1].geom_xpos[original], atol=2e-3)


def test_stand_ins_are_collision_free(monkeypatch):
    """No contact can touch a stand-in (their zero mass is checked through the body masses above)."""
    lod = _scene_model("panda", True, monkeypatch)
    stand_ins = _stand_ins(lod)
    assert len(stand_ins) == int((lod.geom_group == c.HIDDEN_GEOM_GROUP).sum())
    for g in stand_ins:
        assert lod.geom_contype[g] == 0 and lod.geom_conaffinity[g] == 0


@pytest.mark.parametrize("robot", ARMS)
def test_clouds_are_those_of_the_collision_meshes(robot, monkeypatch):
    """The door and scene clouds with and without stand-ins, at reset: the stand-ins change at most a few
    silhouette pixels of the 128 x 128 render, so nearly every point is where it was."""
    clouds = []
    for flag in (False, True):
        if not flag:
            monkeypatch.setattr(mesh_lod, "add_sensing_stand_ins", lambda spec: 0)
        env = DoorEnv(robot=robot, obs_type="clouds", camera_xyz=CAMERA_OVER_THE_ARM)
        monkeypatch.undo()
        obs, _ = env.reset(seed=3)
        clouds.append((obs["point_cloud"], obs["scene_point_cloud"]))
        env.close()
    (door_before, scene_before), (door_after, scene_after) = clouds
    assert np.mean(cKDTree(door_before).query(door_after)[0] < 1e-4) > 0.98  # measured: 100%
    distance = cKDTree(scene_before).query(scene_after)[0]
    assert np.mean(distance < 1e-4) > 0.9 and distance.mean() < 1e-3  # measured: >= 95%, <= 0.5 mm


def test_decimated_meshes_are_cached_on_disk(tmp_path, monkeypatch):
    import open3d as o3d

    monkeypatch.setenv("GYM_DOOR_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "sphere.ply"
    sphere = o3d.geometry.TriangleMesh.create_sphere(resolution=20)
    o3d.io.write_triangle_mesh(str(path), sphere)
    decimate = mesh_lod.decimated_mesh.__wrapped__  # past the in-process cache
    vertices, faces = decimate(path, 0.25)
    (stored,) = (tmp_path / "cache" / "lod").iterdir()
    assert len(faces) == len(sphere.triangles) // 4 and faces.max() < len(vertices)
    # A second process reads the file instead of decimating again.
    monkeypatch.setattr(mesh_lod, "_decimate", lambda *args: pytest.fail("decimated again"))
    for got, want in zip(decimate(path, 0.25), (vertices, faces), strict=True):
        np.testing.assert_array_equal(got, want)
    # Another fraction is another entry; a damaged entry is computed again and replaced.
    monkeypatch.undo()
    monkeypatch.setenv("GYM_DOOR_CACHE", str(tmp_path / "cache"))
    assert len(decimate(path, 0.5)[1]) > len(faces)
    stored.write_bytes(b"not an npz")
    np.testing.assert_array_equal(decimate(path, 0.25)[1], faces)
    with np.load(stored) as repaired:
        np.testing.assert_array_equal(repaired["faces"], faces)


def test_stand_in_fraction_is_validated():
    spec = get_robot("panda").load_spec()
    with pytest.raises(ValueError, match="fraction=0"):
        mesh_lod.add_sensing_stand_ins(spec, fraction=0.0)
