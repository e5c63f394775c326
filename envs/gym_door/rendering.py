"""Offscreen rendering of one camera: RGB, and depth + segmentation in one pass.

`mujoco.Renderer` renders depth and segmentation in two passes; both come out of one segmentation pass (the
colour buffer holds geom ids, the depth buffer the depth), which halves the cost of the point clouds on a CPU
(llvmpipe). `SegmentationRenderer` does that for any camera and what each pass draws; `CameraRenderer` is the
door world's fixed camera (MetaWorld's free cloud camera is `lerobot_objectcentric.metaworld.camera`). The
door's sensing pass draws only the collision geoms (group 3 for the robot, with decimated stand-ins for its
dense meshes, see `mesh_lod`; group 0 for the door and frame, group 1 for the floor). The floor costs 0.2-1 ms
of that pass's 2-3 ms here, and only the depth image shows it: every camera is above it
(`variations.CAMERA_XYZ_RANGE`) and the clouds crop it away (`sensing.SCENE_BOX_LOW`), so a pass made only for
the clouds leaves it out and gives the same clouds. The clouds made from the depth alone (`depth_and_drawn`)
get the floor's depth, the same in every frame of a fixed camera, from a floor-only pass made once per camera
pose.
"""

import atexit
import os
import weakref

import mujoco
import numpy as np

from gym_door import constants as c

RGB_GEOM_GROUPS = (c.SCENE_GEOM_GROUP, c.FLOOR_GEOM_GROUP, c.VISUAL_GEOM_GROUP)
SENSING_GEOM_GROUPS = (c.SCENE_GEOM_GROUP, c.FLOOR_GEOM_GROUP, c.SENSING_GEOM_GROUP)
CLOUD_GEOM_GROUPS = (c.SCENE_GEOM_GROUP, c.SENSING_GEOM_GROUP)
FLOOR_GEOM_GROUPS = (c.FLOOR_GEOM_GROUP,)

# llvmpipe's rasteriser threads (one per core by default) cost more in hand-offs than they save on these
# small images: rendering in the calling thread makes the sensing pass ~1.5x and a 128 px colour image
# ~1.4x faster on 2 cores, with the same pixels. Read when the first GL display is initialised.
RASTERISER_THREADS = "0"

_gl_contexts_made = 0  # in this process; see `made_gl_context`


def made_gl_context() -> bool:
    """Whether this process has made a GL context (freed or not).

    EGL's state and the software rasteriser's (llvmpipe) threads do not survive a `fork`, so a process that
    made one must not fork workers that render.
    """
    return _gl_contexts_made > 0


def _option(groups: tuple[int, ...]) -> mujoco.MjvOption:
    option = mujoco.MjvOption()
    option.geomgroup[:] = [int(i in groups) for i in range(len(option.geomgroup))]
    option.sitegroup[:] = 0
    return option


class SegmentationRenderer:
    """One camera of `model` rendered offscreen: colour, and depth + geom ids from one segmentation pass.

    What is drawn is given per pass as an `MjvOption`; subclasses say which (`CameraRenderer`, the door's
    fixed camera, and MetaWorld's free cloud camera).
    """

    def __init__(self, model: mujoco.MjModel, camera: mujoco.MjvCamera, max_height: int, max_width: int):
        global _gl_contexts_made
        self._model = model
        os.environ.setdefault("LP_NUM_THREADS", RASTERISER_THREADS)  # a user's own setting wins
        self._gl = mujoco.GLContext(max_width, max_height)
        _gl_contexts_made += 1
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=1000)
        self._camera = camera
        self._segid_lookups: dict[object, np.ndarray] = {}  # by pass (`_segid_lookup`)
        # Free the context before MuJoCo's own exit hook terminates the EGL display (registered when the
        # first context was made, so this later hook runs first); otherwise garbage collection at exit
        # prints EGL errors. A weak reference keeps the hook from holding the renderer alive.
        this = weakref.ref(self)
        self._exit_hook = lambda: (renderer := this()) is not None and renderer.close()
        atexit.register(self._exit_hook)

    def close(self) -> None:
        """Free the GL resources (safe to call twice)."""
        if self._context is not None:
            atexit.unregister(self._exit_hook)
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._context = None

    def _rgb(self, data: mujoco.MjData, height: int, width: int, option: mujoco.MjvOption) -> np.ndarray:
        """Colour image, uint8 (height, width, 3), row 0 at the top."""
        self._update(data, option)
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(rect, self._scene, self._context)
        out = np.empty((height, width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(out, None, rect, self._context)
        return np.flipud(out).copy()

    def _depth_and_geoms(
        self, data: mujoco.MjData, height: int, width: int, option: mujoco.MjvOption, key: object
    ) -> tuple[np.ndarray, np.ndarray]:
        """Metric depth float32 (height, width) [m] (the far plane where nothing is drawn) and the geom id
        int32 (height, width) at each pixel (-1: background, or not a geom), row 0 at the top, of one pass
        (`key` names the pass for `_segid_lookup`)."""
        colour = np.empty((height, width, 3), dtype=np.uint8)
        zbuffer = self._zbuffer(data, height, width, option, colour)
        return np.flipud(self._linear_depth(zbuffer)), np.flipud(
            self._geom_ids(colour, self._segid_lookup(key))
        )

    def _update(self, data: mujoco.MjData, option: mujoco.MjvOption) -> None:
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self._model, data, option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )

    def _zbuffer(
        self,
        data: mujoco.MjData,
        height: int,
        width: int,
        option: mujoco.MjvOption,
        colour: np.ndarray | None = None,
    ) -> np.ndarray:
        """The segmentation pass's depth buffer (height, width), row 0 at the bottom; its id colours are read
        into `colour` (height, width, 3) uint8 when given."""
        self._update(data, option)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(rect, self._scene, self._context)
        zbuffer = np.empty((height, width), dtype=np.float32)
        mujoco.mjr_readPixels(colour, zbuffer, rect, self._context)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        return zbuffer

    def _linear_depth(self, zbuffer: np.ndarray) -> np.ndarray:
        # Undo MuJoCo's reversed-Z OpenGL projection, as `mujoco.Renderer` does.
        extent = self._model.stat.extent
        znear = np.float32(self._model.vis.map.znear * extent)
        zfar = np.float32(self._model.vis.map.zfar * extent)
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        return (d_coef / (zbuffer.astype(np.float64) + c_coef)).astype(np.float32)

    def _segid_lookup(self, key: object) -> np.ndarray:
        """Scene-geom index + 1 -> model geom id (-1: background or not a geom) for the scene just updated.

        `mjv_updateScene` adds the geoms of the enabled groups in model order, whatever the state, so the
        table is made once per pass (walking the scene's geoms in Python costs 0.2 ms a frame); a
        different geom count (a changed model) makes it again.
        """
        lookup = self._segid_lookups.get(key)
        if lookup is None or len(lookup) != self._scene.ngeom + 1:
            lookup = np.full(self._scene.ngeom + 1, -1, dtype=np.int32)
            for geom in self._scene.geoms[: self._scene.ngeom]:
                if geom.segid >= 0 and geom.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                    lookup[geom.segid + 1] = geom.objid
            self._segid_lookups[key] = lookup
        return lookup

    @staticmethod
    def _geom_ids(colour: np.ndarray, lookup: np.ndarray) -> np.ndarray:
        # Colour = scene-geom index + 1 (0 = background); map it to the model geom id.
        segid = colour[..., 0].astype(np.int32) | (colour[..., 1].astype(np.int32) << 8)
        segid |= colour[..., 2].astype(np.int32) << 16
        return lookup[np.clip(segid, 0, len(lookup) - 1)]


class CameraRenderer(SegmentationRenderer):
    """Renders one fixed camera of `model` at the given image sizes (each at most the offscreen buffer)."""

    def __init__(self, model: mujoco.MjModel, camera: str, max_height: int, max_width: int):
        fixed = mujoco.MjvCamera()
        fixed.type = mujoco.mjtCamera.mjCAMERA_FIXED
        fixed.fixedcamid = model.camera(camera).id
        super().__init__(model, fixed, max_height, max_width)
        self._rgb_option = _option(RGB_GEOM_GROUPS)
        self._sensing_option = _option(SENSING_GEOM_GROUPS)
        self._cloud_option = _option(CLOUD_GEOM_GROUPS)
        self._floor_option = _option(FLOOR_GEOM_GROUPS)
        self._floor_geoms = np.flatnonzero(model.geom_group == c.FLOOR_GEOM_GROUP)
        self._floor_zbuffers: dict[tuple[int, int], tuple[bytes, np.ndarray]] = {}  # by (height, width)

    def rgb(self, data: mujoco.MjData, height: int, width: int) -> np.ndarray:
        """Colour image of the visual meshes, uint8 (height, width, 3), row 0 at the top."""
        return self._rgb(data, height, width, self._rgb_option)

    def depth_and_geoms(
        self, data: mujoco.MjData, height: int, width: int, floor: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Metric depth along the optical axis and the geom id seen at each pixel.

        Args:
            floor: Draw the floor. Without it, its pixels are background, which the clouds do not see.

        Returns:
            depth: float32 (height, width) [m] (the far plane where nothing is drawn).
            geom_ids: int32 (height, width), -1 for the background.
        """
        option = self._sensing_option if floor else self._cloud_option
        return self._depth_and_geoms(data, height, width, option, key=floor)

    def depth_and_drawn(
        self, data: mujoco.MjData, height: int, width: int, floor: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`depth_and_geoms`'s depth, bit for bit, for the clouds made from the depth alone (no geom ids).

        The floor is not drawn in this pass: the floor-only pass's depth (`_floor_zbuffer`) is merged in, each
        pixel keeping the nearer value as the depth test does, which is the pass with the floor (~1 ms less on
        llvmpipe at 128 px: the floor is half the image, and no colour read or id lookup).

        Returns:
            depth: float32 (height, width) [m] (the far plane where nothing is drawn).
            drawn: bool (height, width), the pixels where a geom is drawn (geom id >= 0).
            floor_seen: bool (height, width), the drawn pixels that show the floor (no other geom nearer).
        """
        zbuffer = self._zbuffer(data, height, width, self._cloud_option)
        if floor:
            floor_z = self._floor_zbuffer(data, height, width)
            floor_seen = floor_z > zbuffer  # reversed Z (mjDEPTH_ZEROFAR): nearer is larger, nothing is 0
            zbuffer = np.maximum(zbuffer, floor_z)
        else:
            floor_seen = np.zeros(zbuffer.shape, dtype=bool)
        return np.flipud(self._linear_depth(zbuffer)), np.flipud(zbuffer != 0), np.flipud(floor_seen)

    def _floor_zbuffer(self, data: mujoco.MjData, height: int, width: int) -> np.ndarray:
        """Depth buffer of the floor alone, rendered again only when the camera or the floor has moved."""
        camera = self._camera.fixedcamid
        pose = b"".join(
            array.tobytes()
            for array in (
                data.cam_xpos[camera],
                data.cam_xmat[camera],
                data.geom_xpos[self._floor_geoms],
                data.geom_xmat[self._floor_geoms],
            )
        )
        cached = self._floor_zbuffers.get((height, width))
        if cached is None or cached[0] != pose:
            cached = (pose, self._zbuffer(data, height, width, self._floor_option))
            cached[1].flags.writeable = False
            self._floor_zbuffers[(height, width)] = cached
        return cached[1]
