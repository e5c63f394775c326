"""Robot self-filter: which points of a cloud lie on the arm, from its description and joint positions.

What robots do with their URDF (MoveIt's robot_self_filter, for instance), done on the MuJoCo description of
`gym_door.robots`: the arm's collision geoms (the ones the depth render draws, the 2F-85's links included) are
placed by forward kinematics (`mj_kinematics` on the arm-alone model) at the current joints, inflated by a
margin, and every point inside one is the robot's. Nothing comes from the renderer's segmentation, which a real
camera does not have.

- Meshes: the convex hull of the mesh (what MuJoCo collides with), as half-spaces n . x <= h. The hull's facets
  are merged by qhull (pre-merge 1 mm) to a few dozen planes, and each plane is then moved out to touch the
  mesh's farthest vertex, so the polytope contains the exact hull (<= ~3 mm looser) and the test stays cheap.
- Boxes, spheres, capsules and cylinders by their exact distance formulas.
- A point is the robot's when its distance outside a geom (for meshes: the largest plane violation) is at most
  `margin`. Each geom's inflated bounding sphere, then its inflated bounding box in its own frame, preselect
  the points it tests, vectorised over all (point, geom) pairs; the exact tests take one matrix product per
  mesh and one vectorised formula per primitive type.

The gripper's linkage (driver, coupler, spring link, follower on each side) follows its opening: the joint
positions are the arm's joints [rad] and the pad distance [m] (as `agent_pos[9]`), and a table of the linkage's
joints against the pad distance, made once per arm by closing the free gripper in simulation, fills in the
linkage. With an object between the pads the 2F-85 wraps it (its distal links turn further than free closing
at the same pad distance); the margin covers that difference at the door's handle (tested on episodes).
"""

import functools

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from gym_door import constants as c
from gym_door.privileged import gripper_width
from gym_door.robots import get_robot
from gym_door.sensing import in_box

DEFAULT_MARGIN = 0.02  # [m] about 3 sigma of the D435 model's depth error at the door (1.3 m)
HULL_MERGE = 0.001  # [m] qhull's facet pre-merge (C-) tolerance for the mesh hulls
GRIPPER_CLOSE_TIME = 1.5  # [s] the free gripper's closing ramp that tabulates the linkage
SENSED_GROUPS = (c.SCENE_GEOM_GROUP, c.SENSING_GEOM_GROUP)  # robot geoms that the clouds' depth render draws
_PRIMITIVES = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER)
_SUPPORTED = (*_PRIMITIVES, mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_MESH)


def validate_margin(margin: float) -> float:
    """Check the self-filter's margin [m]; a ValueError names the `self_filter_margin` knob."""
    if not (isinstance(margin, int | float) and np.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"self_filter_margin={margin!r} must be a finite length >= 0 [m].")
    return float(margin)


def hull_planes(vertices: np.ndarray, merge: float = HULL_MERGE) -> np.ndarray:
    """Half-spaces (F, 4) [n, -h] of a polytope containing the convex hull of `vertices` (V, 3): n . x - h <= 0.

    qhull's merged facets give the normals; each offset is the vertices' support along its normal, so every
    vertex (and so the hull) is inside.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    normals = np.unique(
        np.round(ConvexHull(vertices, qhull_options=f"Qt C-{merge}").equations[:, :3], 9), axis=0
    )
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    support = (vertices @ normals.T).max(axis=0)
    return np.concatenate([normals, -support[:, None]], axis=1)


@functools.cache
def gripper_linkage_table(robot: str) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The 2F-85's linkage joints against its pad distance, by closing the free gripper of `robot`'s model.

    Returns:
        widths (K,) increasing [m], joint positions (K, J) [rad] of the linkage at each width, their names.
    """
    arm = get_robot(robot)
    model = _arm_model(robot)
    data = mujoco.MjData(model)
    arm_qpos = np.array([model.joint(j).qposadr[0] for j in arm.joints])
    data.qpos[arm_qpos] = arm.home_qpos
    data.ctrl[[model.actuator(a).id for a in arm.actuators]] = arm.home_qpos
    mujoco.mj_forward(model, data)
    names = tuple(model.joint(j).name for j in range(model.njnt) if model.joint(j).name not in arm.joints)
    adr = np.array([model.joint(n).qposadr[0] for n in names])
    gripper = model.actuator(c.GRIPPER_ACTUATOR).id
    steps = round(GRIPPER_CLOSE_TIME / model.opt.timestep)
    widths, positions = [], []
    for k in range(steps + 1):
        data.ctrl[gripper] = c.GRIPPER_CTRL_MAX * k / steps
        mujoco.mj_step(model, data)
        widths.append(gripper_width(data))
        positions.append(data.qpos[adr].copy())
    widths, positions = np.array(widths), np.array(positions)
    order = np.argsort(widths, kind="stable")
    widths, first = np.unique(widths[order], return_index=True)  # closed pads repeat width 0
    return widths, positions[order][first], names


@functools.cache
def _arm_model(robot: str) -> mujoco.MjModel:
    from gym_door.scene import load_robot_spec  # scene imports the mesh tools; only the model is needed here

    return load_robot_spec(robot).compile()


class SelfFilter:
    """The points of a cloud that lie on `robot` (within `margin` [m]) at the joint positions given to `place`.

    Args:
        robot: a key of `gym_door.robots.ROBOTS` ("panda", "ur5e").
        margin: inflation of every collision geom [m], >= 0.
    """

    def __init__(self, robot: str, margin: float = DEFAULT_MARGIN):
        self.arm, self.margin = get_robot(robot), validate_margin(margin)
        self.model = _arm_model(robot)
        self.data = mujoco.MjData(self.model)
        self._arm_qpos = np.array([self.model.joint(j).qposadr[0] for j in self.arm.joints])
        self._widths, self._linkage, names = gripper_linkage_table(robot)
        self._linkage_qpos = np.array([self.model.joint(n).qposadr[0] for n in names])
        geoms = [g for g in range(self.model.ngeom) if self.model.geom_group[g] in SENSED_GROUPS]
        for g in geoms:
            if self.model.geom_type[g] not in _SUPPORTED:
                name = self.model.geom(g).name or f"#{g}"
                raise NotImplementedError(f"geom {name} of robot={robot!r}: type {self.model.geom_type[g]}.")
        self.geoms = np.array(geoms)
        self._types = self.model.geom_type[self.geoms]
        self._size = self.model.geom_size[self.geoms]
        self._radius = self.model.geom_rbound[self.geoms] + self.margin
        # (G, 2, 3): low and high corners of each geom's bounding box in its frame, inflated by the margin.
        aabb = self.model.geom_aabb[self.geoms]
        self._box = np.stack(
            [aabb[:, :3] - aabb[:, 3:] - self.margin, aabb[:, :3] + aabb[:, 3:] + self.margin], 1
        )
        # Half-spaces of each mesh geom's hull, by index into `geoms`: normals (3, F) and offsets (F,).
        self._planes = {
            i: self._mesh_planes(g)
            for i, g in enumerate(geoms)
            if self._types[i] == mujoco.mjtGeom.mjGEOM_MESH
        }
        # The exact tests: one matrix product per mesh (its own planes), one vectorised formula per primitive
        # type over all its geoms' pairs at once (`_distance_outside`).
        self._meshes = [i for i in range(len(geoms)) if self._types[i] == mujoco.mjtGeom.mjGEOM_MESH]
        self._primitive_kinds = sorted({int(t) for t in self._types} - {int(mujoco.mjtGeom.mjGEOM_MESH)})
        # The bounding boxes' corners as rows (3, G), for the per-pair test on contiguous rows (`contains`).
        self._box_low_rows, self._box_high_rows = (np.ascontiguousarray(self._box[:, k].T) for k in (0, 1))
        self._set_pose(np.zeros((len(geoms), 3)), np.tile(np.eye(3), (len(geoms), 1, 1)))

    @property
    def num_joints(self) -> int:
        """Length of `place`'s joint positions: the arm's joints and the gripper's pad distance."""
        return len(self.arm.joints) + 1

    def _mesh_planes(self, geom: int) -> tuple[np.ndarray, np.ndarray]:
        mesh = self.model.geom_dataid[geom]
        start, count = self.model.mesh_vertadr[mesh], self.model.mesh_vertnum[mesh]
        planes = hull_planes(self.model.mesh_vert[start : start + count])
        return np.ascontiguousarray(planes[:, :3].T), planes[:, 3].copy()

    def place(self, joint_positions: np.ndarray) -> None:
        """Put the geoms where the arm is: `joint_positions` (num_joints,) = arm joints [rad], pad distance [m]."""
        q = np.asarray(joint_positions, dtype=np.float64).reshape(-1)
        if q.shape != (self.num_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"joint_positions must be {self.num_joints} finite values ({self.arm.name}: "
                f"{len(self.arm.joints)} joints [rad] and the gripper's pad distance [m]), got {q.tolist()}."
            )
        self.data.qpos[self._arm_qpos] = q[:-1]
        width = np.clip(q[-1], self._widths[0], self._widths[-1])
        for column, adr in enumerate(self._linkage_qpos):
            self.data.qpos[adr] = np.interp(width, self._widths, self._linkage[:, column])
        mujoco.mj_kinematics(self.model, self.data)
        self._set_pose(self.data.geom_xpos[self.geoms], self.data.geom_xmat[self.geoms].reshape(-1, 3, 3))

    def _set_pose(self, pos: np.ndarray, rot: np.ndarray) -> None:
        """The geoms' positions (G, 3) and rotations (G, 3, 3), copied, and as rows: positions (3, G) and the
        rotations' entries (9, G) row by row (`contains` gathers them per pair)."""
        self._pos, self._rot = pos.copy(), rot.copy()
        self._pos_rows = np.ascontiguousarray(self._pos.T)
        self._rot_rows = np.ascontiguousarray(self._rot.reshape(-1, 9).T)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which points (N, 3) [m, base frame] are within `margin` of the placed arm's geoms."""
        points = np.asarray(points, dtype=np.float64)
        inside = np.zeros(len(points), dtype=bool)
        # Preselect: the points in the box around all inflated bounding spheres, then the (geom, point) pairs
        # within the geom's sphere (|p - c|^2 expanded, so all the distances are one matrix product).
        low = (self._pos - self._radius[:, None]).min(axis=0)
        high = (self._pos + self._radius[:, None]).max(axis=0)
        candidates = np.flatnonzero(in_box(points, low, high))
        near = points[candidates]
        squared = _norm2(near)[:, None] - 2.0 * near @ self._pos.T + _norm2(self._pos)[None]
        # The pairs sorted by geom: the nonzero entries of the transposed test, made contiguous first (half the
        # cost of `np.nonzero` on the transposed view).
        geom, point = np.divmod(
            np.flatnonzero(np.ascontiguousarray((squared <= np.square(self._radius)[None]).T)), len(near)
        )
        # Every pair's point in its geom's frame at once (R^T (p - c), written out: einsum is slower here), one
        # coordinate per contiguous row, then the geom's inflated bounding box in its frame: a tighter cut than the
        # sphere, before the planes.
        offset = np.ascontiguousarray(near.T)[:, point]  # (3, pairs)
        offset -= self._pos_rows[:, geom]
        rot = self._rot_rows[:, geom]  # (9, pairs): each pair's R row by row
        local = np.empty_like(offset)
        for axis in range(3):
            np.multiply(offset[0], rot[axis], out=local[axis])
            local[axis] += offset[1] * rot[3 + axis]
            local[axis] += offset[2] * rot[6 + axis]
        within = (local >= self._box_low_rows[:, geom]) & (local <= self._box_high_rows[:, geom])
        keep = np.flatnonzero(within[0] & within[1] & within[2])
        geom, point, local = geom[keep], point[keep], np.ascontiguousarray(local[:, keep].T)
        outside = np.empty(len(geom))
        bounds = np.searchsorted(geom, np.arange(len(self.geoms) + 1)).tolist()
        # Meshes: the largest plane violation (at most the distance); each geom's pairs are one run of the pairs.
        # The maximum over the planes as rows (a contiguous (F, n) copy): faster than along the last axis.
        for g in self._meshes:
            if bounds[g] < bounds[g + 1]:
                run = slice(bounds[g], bounds[g + 1])
                normals, offsets = self._planes[g]  # (3, F) and (F,)
                outside[run] = np.ascontiguousarray((local[run] @ normals + offsets).T).max(axis=0)
        kinds = self._types[geom]
        for kind in self._primitive_kinds:
            pairs = np.flatnonzero(kinds == kind)
            if len(pairs):
                outside[pairs] = _distance_outside(kind, local[pairs], self._size[geom[pairs]])
        inside[candidates[point[outside <= self.margin]]] = True
        return inside


def _distance_outside(kind: int, local: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Distance [m] of points (n, 3) in their primitive geom's frame outside it (<= 0 inside), each point with
    its geom's MuJoCo size (n, 3); all the geoms of type `kind` (box, sphere, capsule, cylinder) at once."""
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.sqrt(_norm2(np.maximum(np.abs(local) - size, 0.0)))
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.sqrt(_norm2(local)) - size[:, 0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axial = np.clip(local[:, 2], -size[:, 1], size[:, 1])
        return np.hypot(np.hypot(local[:, 0], local[:, 1]), local[:, 2] - axial) - size[:, 0]
    radial = np.hypot(local[:, 0], local[:, 1]) - size[:, 0]  # cylinder
    axial = np.abs(local[:, 2]) - size[:, 1]
    return np.where((radial > 0) & (axial > 0), np.hypot(radial, axial), np.maximum(radial, axial))


def _norm2(vectors: np.ndarray) -> np.ndarray:
    """Squared norms (n,) of vectors (n, 3) (a reduction over the last axis is slow in numpy)."""
    return np.einsum("ij,ij->i", vectors, vectors)
