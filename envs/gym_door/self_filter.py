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
  the points it tests; a compiled loop (numba) over the points and geoms stops at the first geom that claims a
  point (a fifth of the cost of the vectorised numpy it replaced, whose many small calls dominated).

The gripper's linkage (driver, coupler, spring link, follower on each side) follows its opening: the joint
positions are the arm's joints [rad] and the pad distance [m] (as `agent_pos[9]`), and a table of the linkage's
joints against the pad distance, made once per arm by closing the free gripper in simulation, fills in the
linkage. With an object between the pads the 2F-85 wraps it (its distal links turn further than free closing
at the same pad distance); the margin covers that difference at the door's handle (tested on episodes).
"""

import functools

import mujoco
import numba
import numpy as np
from scipy.spatial import ConvexHull

from gym_door import constants as c
from gym_door.privileged import gripper_width
from gym_door.robots import get_robot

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
        self._kinds = self._types.astype(np.int64)  # as the compiled test takes them (`_contains`)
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
        # All the meshes' planes as rows [n, -h] (P, 4), geom i's from row `_plane_start[i]` to `[i + 1]`
        # (none for a primitive), for the compiled test (`_contains`).
        counts = [len(self._planes[i][1]) if i in self._planes else 0 for i in range(len(geoms))]
        self._plane_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._plane_rows = np.concatenate(
            [np.zeros((0, 4))]
            + [np.column_stack([self._planes[i][0].T, self._planes[i][1]]) for i in sorted(self._planes)]
        )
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
        """The geoms' positions (G, 3) and rotations (G, 3, 3), copied."""
        self._pos, self._rot = pos.copy(), rot.copy()

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which points (N, 3) [m, base frame] are within `margin` of the placed arm's geoms."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        # The box around all inflated bounding spheres preselects the points (`_contains`).
        low = (self._pos - self._radius[:, None]).min(axis=0)
        high = (self._pos + self._radius[:, None]).max(axis=0)
        return _contains(
            points,
            low,
            high,
            self._pos,
            np.square(self._radius),
            self._rot.reshape(-1, 9),
            self._box,
            self._kinds,
            self._size,
            self._plane_start,
            self._plane_rows,
            self.margin,
        )


# The geom types as plain ints (compile-time constants of the kernels).
_BOX, _SPHERE, _CAPSULE, _MESH = (
    int(t)
    for t in (
        mujoco.mjtGeom.mjGEOM_BOX,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        mujoco.mjtGeom.mjGEOM_MESH,
    )
)


@numba.njit(cache=True)
def _contains(points, low, high, pos, radius2, rot, box, kinds, size, plane_start, planes, margin):
    """`SelfFilter.contains`, compiled: point by point, the geoms whose inflated bounding sphere, then inflated
    bounding box (in the geom's frame, p_local = R^T (p - c)) hold it, until one is at most `margin` outside
    (`_distance_outside`; meshes: the largest violation of their planes, rows [n, -h] from `plane_start`)."""
    inside = np.zeros(len(points), dtype=np.bool_)
    for i in range(len(points)):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        if x < low[0] or x > high[0] or y < low[1] or y > high[1] or z < low[2] or z > high[2]:
            continue
        for g in range(len(pos)):
            dx, dy, dz = x - pos[g, 0], y - pos[g, 1], z - pos[g, 2]
            if dx * dx + dy * dy + dz * dz > radius2[g]:
                continue
            r = rot[g]
            lx = dx * r[0] + dy * r[3] + dz * r[6]
            ly = dx * r[1] + dy * r[4] + dz * r[7]
            lz = dx * r[2] + dy * r[5] + dz * r[8]
            b = box[g]
            if lx < b[0, 0] or ly < b[0, 1] or lz < b[0, 2] or lx > b[1, 0] or ly > b[1, 1] or lz > b[1, 2]:
                continue
            if kinds[g] == _MESH:
                outside = -np.inf
                for f in range(plane_start[g], plane_start[g + 1]):
                    n = planes[f]
                    outside = max(outside, lx * n[0] + ly * n[1] + lz * n[2] + n[3])
            else:
                outside = _distance_outside(kinds[g], lx, ly, lz, size[g, 0], size[g, 1], size[g, 2])
            if outside <= margin:
                inside[i] = True
                break
    return inside


@numba.njit(cache=True)
def _distance_outside(kind, x, y, z, sx, sy, sz):
    """Distance [m] of a point (x, y, z) in its primitive geom's frame outside it (<= 0 inside), the geom of
    type `kind` (box, sphere, capsule, cylinder) with MuJoCo size (sx, sy, sz)."""
    if kind == _BOX:
        qx, qy, qz = max(abs(x) - sx, 0.0), max(abs(y) - sy, 0.0), max(abs(z) - sz, 0.0)
        return np.sqrt(qx * qx + qy * qy + qz * qz)
    if kind == _SPHERE:
        return np.sqrt(x * x + y * y + z * z) - sx
    if kind == _CAPSULE:
        axial = min(max(z, -sy), sy)
        return np.hypot(np.hypot(x, y), z - axial) - sx
    radial = np.hypot(x, y) - sx  # cylinder
    axial = abs(z) - sy
    return np.hypot(radial, axial) if radial > 0 and axial > 0 else max(radial, axial)
