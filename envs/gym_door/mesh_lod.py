"""Render-only level of detail: decimated copies of an arm's visual meshes and sensing stand-ins.

The Menagerie arms are drawn with ~200k triangles, which is most of a colour render on the CPU's software
rasteriser (llvmpipe). At the camera's 128-384 px a tenth of the triangles looks the same, so every mesh
that a visual geom (contype = conaffinity = 0) draws is replaced by a quadric-decimated copy
(Open3D). The physics is untouched: collision meshes keep their detail, and so do visual geoms of bodies
whose inertia MuJoCo computes from their geoms (a few gripper bodies). A mesh shared by a decimated and
a kept geom gets a separate decimated twin.

The depth + segmentation pass draws the collision geoms (`SENSING_GEOM_GROUP`), and two of the 2F-85's
collision meshes alone hold 56k of the Panda's 72k collision triangles (85% of that pass). The physics collides with their
convex hulls, not their triangles, but a mesh cannot be decimated for drawing only, so each dense
collision geom gets a massless, collision-free stand-in in `SENSING_GEOM_GROUP` drawing a decimated copy,
and the original moves to `HIDDEN_GEOM_GROUP`, which no pass draws.
"""

import functools
import hashlib
import importlib.metadata
import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from gym_door import constants as c

# Triangles kept per visual mesh, as a fraction (never fewer than MIN_FACES).
DEFAULT_FRACTION = 0.1
MIN_FACES = 64
# Collision meshes with more triangles than this get a decimated stand-in for the sensing pass.
SENSING_MAX_FACES = 1000


def cache_dir() -> Path:
    """Where decimated meshes are kept between processes: `$GYM_DOOR_CACHE`, else `$XDG_CACHE_HOME/gym_door`
    (default `~/.cache/gym_door`)."""
    if "GYM_DOOR_CACHE" in os.environ:
        return Path(os.environ["GYM_DOOR_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gym_door"


@functools.cache
def decimated_mesh(path: Path, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of the mesh file at `path` with `fraction` of its triangles.

    Decimating an arm's meshes takes 2-3 s, paid by every process that builds an env (each of
    `lerobot-eval`'s parallel envs, each recorder worker), so the result is kept in memory and on disk
    (`cache_dir()`), keyed by the file's path, size and modification time, the fraction and Open3D's
    version. A cache that cannot be read or written is skipped.
    """
    stat = path.stat()
    key = f"{path.resolve()}|{stat.st_size}|{stat.st_mtime_ns}|{fraction}|{importlib.metadata.version('open3d')}"
    cached = cache_dir() / "lod" / f"{hashlib.sha1(key.encode()).hexdigest()}.npz"
    try:
        with np.load(cached) as stored:
            return stored["vertices"], stored["faces"]
    except (OSError, KeyError, ValueError):
        pass
    vertices, faces = _decimate(path, fraction)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        # Written under a unique name, then renamed: parallel workers never read a partial file.
        with tempfile.NamedTemporaryFile(dir=cached.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, vertices=vertices, faces=faces)
        os.replace(tmp.name, cached)
    except OSError:
        pass
    return vertices, faces


def _decimate(path: Path, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    import open3d as o3d  # ~1 s to import, needed only when the cache misses

    mesh = o3d.io.read_triangle_mesh(str(path))
    mesh.remove_duplicated_vertices()
    target = max(int(len(mesh.triangles) * fraction), MIN_FACES)
    if target < len(mesh.triangles):
        mesh = mesh.simplify_quadric_decimation(target)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.triangles, dtype=np.int32)


def _mesh_name(mesh: mujoco.MjsMesh) -> str:
    # MuJoCo names an unnamed mesh after its file's stem when it compiles.
    return mesh.name or Path(mesh.file).stem


def _is_visual(geom: mujoco.MjsGeom) -> bool:
    return geom.contype == 0 and geom.conaffinity == 0


def decimate_visual_meshes(spec: mujoco.MjSpec, fraction: float = DEFAULT_FRACTION) -> int:
    """Point every visual mesh geom of `spec` at a decimated copy of its mesh, in place.

    Call it on a spec loaded from a file, before attaching it to another (mesh files are found relative
    to the spec's own model file and `meshdir`).

    Args:
        spec: an arm's MjSpec.
        fraction: triangles kept per mesh, in (0, 1].

    Returns:
        The number of meshes decimated.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction={fraction} must be in (0, 1].")
    assets_dir = Path(spec.modelfiledir) / spec.meshdir
    # Geoms that only draw: visual, in a body with its own inertia (so no geom's mass counts).
    mesh_geoms = [
        (geom, body.explicitinertial and _is_visual(geom))
        for body in spec.bodies
        for geom in body.geoms
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH
    ]
    visual = {g.meshname for g, draws_only in mesh_geoms if draws_only}
    collision = {g.meshname for g, draws_only in mesh_geoms if not draws_only}
    decimated = 0
    for mesh in list(spec.meshes):
        name = _mesh_name(mesh)
        path = (assets_dir / mesh.file).resolve()
        # A mesh of a sub-model attached before this call has its file elsewhere: it keeps its detail.
        if name not in visual or not mesh.file or not path.is_file():
            continue
        vertices, faces = decimated_mesh(path, fraction)
        if name in collision:
            twin = spec.add_mesh(name=f"{name}_lod", scale=mesh.scale, inertia=mesh.inertia)
            for geom, draws_only in mesh_geoms:
                if geom.meshname == name and draws_only:
                    geom.meshname = twin.name
            mesh = twin
        else:
            mesh.name, mesh.file = name, ""
        mesh.uservert = vertices.ravel().tolist()
        mesh.userface = faces.ravel().tolist()
        decimated += 1
    return decimated


def add_sensing_stand_ins(
    spec: mujoco.MjSpec, fraction: float = DEFAULT_FRACTION, max_faces: int = SENSING_MAX_FACES
) -> int:
    """Draw every collision mesh of `spec` with more than `max_faces` triangles through a decimated stand-in.

    The stand-in is a geom of the same body, pose and mesh scale with `fraction` of the triangles, no
    contacts and no mass (so masses, inertias and contacts are those of the unmodified spec); the
    original goes to `HIDDEN_GEOM_GROUP`. Call it on a spec loaded from a file, before attaching it.

    Returns:
        The number of geoms given a stand-in.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction={fraction} must be in (0, 1].")
    assets_dir = Path(spec.modelfiledir) / spec.meshdir
    meshes = {_mesh_name(mesh): mesh for mesh in spec.meshes}
    stand_ins: dict[str, mujoco.MjsMesh] = {}
    replaced = 0
    for body in spec.bodies:
        for geom in list(body.geoms):
            mesh = meshes.get(geom.meshname)
            if geom.type != mujoco.mjtGeom.mjGEOM_MESH or _is_visual(geom) or mesh is None or not mesh.file:
                continue
            path = (assets_dir / mesh.file).resolve()
            if not path.is_file() or len(decimated_mesh(path, 1.0)[1]) <= max_faces:
                continue
            if geom.meshname not in stand_ins:
                vertices, faces = decimated_mesh(path, fraction)
                twin = spec.add_mesh(name=f"{geom.meshname}_sensing", scale=mesh.scale, inertia=mesh.inertia)
                twin.uservert, twin.userface = vertices.ravel().tolist(), faces.ravel().tolist()
                stand_ins[geom.meshname] = twin
            stand_in = body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=stand_ins[geom.meshname].name,
                pos=geom.pos,
                quat=geom.quat,
                contype=0,
                conaffinity=0,
                mass=0.0,
                group=c.SENSING_GEOM_GROUP,
            )
            stand_in.alt = geom.alt  # an orientation given as Euler angles, axis-angle, ...
            geom.group = c.HIDDEN_GEOM_GROUP
            replaced += 1
    return replaced
