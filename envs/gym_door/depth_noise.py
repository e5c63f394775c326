"""The depth errors of a stereo RGB-D camera of the Intel RealSense D435 class, applied to a rendered depth image.

A rendered depth image is exact; a D435's is not. `StereoDepthNoise.apply` turns the first into a likeness of
the second, before deprojection, so every consumer of the depth (the door cloud, the scene cloud, the depth
image) sees the same errors. Per pixel of the image, all random draws from the caller's generator:

1. Occlusion holes. The D4xx computes depth in the left imager's view by matching the right imager's, a
   baseline B to its right (the image's +x). A pixel whose surface point the right imager cannot see has no
   match: the band left of every near object's edge, f B (1/z_near - 1/z_far) px wide, and the left border
   band f B / z px wide (the data sheet's "invalid depth band"). Computed exactly from the depth along each
   row: pixel u (disparity d = f B / z) is occluded when some pixel right of it lands at or left of u - d in
   the right image.
2. Edge holes. Matching fails where its window straddles a depth discontinuity (adjacent pixels differing by
   more than `edge_jump` of their depth): each pixel next to one is dropped with the probability that a
   band `edge_band_px` native pixels wide covers it (its width in this image's pixels, at most 1).
3. Grazing holes. A surface seen at incidence angle theta (normal vs. viewing ray, from the depth's own
   gradient) is dropped with a probability ramping linearly from 0 at `grazing_start_deg` to 1 at
   `grazing_end_deg`.
4. Range. Depth outside [`min_depth`, `max_depth`] (and the background) is a hole.
5. Depth error. z + N(0, sigma(z)^2) with the stereo error model of Intel's tuning guide,
   sigma(z) = z^2 * subpixel / (f * B), f the focal length at the camera's native resolution.
6. Quantisation to the depth unit (`depth_unit`), rounding.

Holes are 0, as the camera reports them. The noise is independent per pixel (the camera's is correlated over
its matching window; not modelled), and flying pixels (mixed depths at edges) are not modelled.

Numbers of the `REALSENSE_D435` preset and where they come from:

- Baseline B = 50 mm: Intel RealSense D400 Series Product Family Datasheet (doc. 337029), D435.
- Native resolution 848 x 480 (Intel's optimal depth resolution of the D435) and HFOV 90 deg (Intel white
  paper "Subpixel Linearity Improvement for Intel RealSense Depth Camera D400 Series"): f = 0.5 * 848 /
  tan(45 deg) = 424 px.
- Subpixel 0.08 px and sigma(z) = z^2 * subpixel / (f * B): Grunnet-Jepsen, Sweetser, Woodfill, "Tuning depth
  cameras for best performance" (Intel white paper, rev. 1.9/2.0), RMS error formula and its typical subpixel.
  sigma = 3.8 mm at 1 m, 8.5 mm at 1.5 m, 15 mm at 2 m (0.75%: inside the data sheet's RMS error spec of
  <= 2% at 2 m over 80% of the field of view).
- Depth unit 1 mm: the D400 default depth scale (0.001 m per unit, the uint16 z16 stream).
- Min-Z 0.195 m: the data sheet's minimum depth of the D435 at 848 x 480; max 10 m: its stated maximum range
  (varies with calibration, scene and lighting).
- Grazing 70 -> 85 deg, edge jump 5% and edge band 2 native px are this model's choices, not data-sheet
  numbers: the grazing ramp after Nguyen, Izadi, Lovell, "Modeling Kinect Sensor Noise for Improved 3D
  Reconstruction and Tracking" (3DIMPVT 2012), where depth errors grow sharply past about 70 deg.
"""

import functools
from dataclasses import dataclass

import numpy as np

from gym_door.sensing import Intrinsics


@dataclass(frozen=True)
class StereoDepthNoise:
    """Parameters of the stereo depth error model (see the module docstring; lengths in [m]).

    Attributes:
        baseline: distance between the two imagers [m].
        native_focal_px: focal length [px] at the camera's native depth resolution (sets the error, the
            hole bands scale with the image's own intrinsics).
        subpixel: RMS disparity error [px].
        depth_unit: quantisation step [m].
        min_depth, max_depth: measurable range [m].
        grazing_start_deg, grazing_end_deg: incidence angles where grazing holes start and are certain.
        edge_jump: relative depth step between adjacent pixels that counts as a discontinuity.
        edge_band_px: width [native px] of the failed-match band on each side of a discontinuity.
    """

    baseline: float
    native_focal_px: float
    subpixel: float
    depth_unit: float
    min_depth: float
    max_depth: float
    grazing_start_deg: float
    grazing_end_deg: float
    edge_jump: float
    edge_band_px: float

    def sigma(self, depth: np.ndarray) -> np.ndarray:
        """RMS depth error [m] at `depth` [m]: z^2 * subpixel / (f * B)."""
        return np.square(depth) * (self.subpixel / (self.native_focal_px * self.baseline))

    def occluded(self, depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(H, W) bool: pixels the right imager cannot see (the occlusion and left-border bands)."""
        disparity = intrinsics.fx * self.baseline / np.maximum(depth, 1e-6)
        right_column = np.arange(depth.shape[1]) - disparity  # where each pixel lands in the right image
        # Smallest right-image column of the pixels strictly right of each pixel, along its row (a running
        # minimum from the right, written straight into place).
        right_of = np.empty_like(right_column)
        right_of[:, -1] = np.inf
        np.minimum.accumulate(right_column[:, :0:-1], axis=1, out=right_of[:, -2::-1])
        return (right_of <= right_column) | (right_column < -0.5)

    def edges(self, depth: np.ndarray) -> np.ndarray:
        """(H, W) bool: pixels with a 4-neighbour whose depth differs by more than `edge_jump` of theirs."""
        depth = np.asarray(depth)
        return self._edges(depth, [np.diff(depth, axis=axis) for axis in (0, 1)])

    def _edges(self, depth: np.ndarray, steps: list[np.ndarray]) -> np.ndarray:
        """`edges` from the depth's differences between neighbours (`np.diff` along axes 0 and 1)."""
        edge = np.zeros(depth.shape, dtype=bool)
        for axis, step in enumerate(steps):
            before = [slice(None)] * 2
            after = [slice(None)] * 2
            before[axis], after[axis] = slice(None, -1), slice(1, None)
            first, second = depth[tuple(before)], depth[tuple(after)]  # views, no copies
            jump = np.abs(step) > self.edge_jump * np.minimum(first, second)
            edge[tuple(before)] |= jump
            edge[tuple(after)] |= jump
        return edge

    def incidence_deg(self, depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(H, W) angle [deg] between the surface normal (from the depth's gradient) and the viewing ray."""
        return np.rad2deg(np.arccos(self.incidence_cosine(depth, intrinsics)))

    def incidence_cosine(self, depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(H, W) cosine in [0, 1] of `incidence_deg`.

        With P = z (a, b, 1), a = (u - cx) / fx, b = (v - cy) / fy, the normal dP/du x dP/dv is z times
        (-z_u / fy, -z_v / fx, a z_u / fy + b z_v / fx + z / (fx fy)) and its dot product with the ray
        (a, b, 1) is z^2 / (fx fy): per-pixel arithmetic, no 3-D arrays. The gradient is one-sided, towards
        the neighbour nearer in depth, so a pixel at a depth edge gets the normal of its own surface, not a
        grazing one across the step."""
        z = np.asarray(depth, dtype=np.float64)
        return self._incidence_cosine(z, intrinsics, [np.diff(z, axis=axis) for axis in (0, 1)])

    def _incidence_cosine(self, z: np.ndarray, intrinsics: Intrinsics, steps: list[np.ndarray]) -> np.ndarray:
        """`incidence_cosine` of the float64 depth z from its differences (`np.diff` along axes 0 and 1), in
        place where it can be (the same arithmetic, fewer temporaries)."""
        fx, fy = intrinsics.fx, intrinsics.fy
        a, b, ray_norm = _ray_terms(intrinsics, z.shape)
        z_v, z_u = _one_sided_gradient(steps[0], axis=0), _one_sided_gradient(steps[1], axis=1)
        scaled = z / (fx * fy)
        # |normal|^2 = nx^2 + ny^2 + nz^2, nx = -z_u / fy and ny = -z_v / fx (their squares drop the signs).
        nz = a * z_u
        nz /= fy
        term = b * z_v
        term /= fx
        nz += term
        nz += scaled
        np.divide(z_u, fy, out=z_u)
        norm = np.square(z_u, out=z_u)
        np.divide(z_v, fx, out=z_v)
        norm += np.square(z_v, out=z_v)
        norm += np.square(nz, out=nz)
        normal = np.sqrt(norm, out=norm)
        normal *= ray_norm
        cosine = np.abs(scaled, out=scaled)
        cosine /= np.maximum(normal, 1e-300, out=normal)
        return np.clip(cosine, 0.0, 1.0, out=cosine)

    def hole_probability(self, depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(H, W) probability in [0, 1] that each pixel is a hole (all causes but noise; see `apply`)."""
        depth = np.asarray(depth)
        z = depth.astype(np.float64, copy=False)
        # The differences between neighbours, shared by the edges (of a float64 depth) and the incidence.
        steps = [np.diff(z, axis=axis) for axis in (0, 1)]
        edges = self._edges(depth, steps) if depth.dtype == np.float64 else self.edges(depth)
        # The angle (an arccos) only where the ramp can be above 0: the pixels seen at more than its start.
        cosine = self._incidence_cosine(z, intrinsics, steps)
        steep = cosine < np.cos(np.deg2rad(self.grazing_start_deg))
        ramp = (np.rad2deg(np.arccos(cosine[steep])) - self.grazing_start_deg) / (
            self.grazing_end_deg - self.grazing_start_deg
        )
        grazing = np.zeros(cosine.shape)
        grazing[steep] = np.clip(ramp, 0.0, 1.0)
        edge_band = min(1.0, self.edge_band_px * intrinsics.fx / self.native_focal_px)
        # 1 - (1 - grazing) (1 - edge) on the pixels with either; exactly 0 on the others.
        either = steep | edges
        edge = np.where(edges[either], edge_band, 0.0)
        probability = np.zeros(cosine.shape)
        probability[either] = 1.0 - (1.0 - grazing[either]) * (1.0 - edge)
        certain = self.occluded(depth, intrinsics) | (depth < self.min_depth) | (depth > self.max_depth)
        probability[certain] = 1.0
        return probability

    def apply(self, depth: np.ndarray, intrinsics: Intrinsics, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of the exact depth image (H, W) [m] along the optical axis: float32, holes are 0.

        Draws, in this order: one uniform per pixel (holes), one normal per pixel (depth error).
        """
        depth = np.asarray(depth, dtype=np.float64)
        hole = rng.random(depth.shape) < self.hole_probability(depth, intrinsics)
        noisy = self.sigma(depth)
        noisy *= rng.standard_normal(depth.shape)
        noisy += depth
        noisy /= self.depth_unit
        np.rint(noisy, out=noisy)
        noisy *= self.depth_unit
        hole |= noisy <= 0.0
        noisy[hole] = 0.0
        return noisy.astype(np.float32)


@functools.lru_cache(maxsize=8)
def _ray_terms(intrinsics: Intrinsics, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel constants of `incidence_cosine` for an image of `shape`: a (W,), b (H, 1) and the rays' norm
    sqrt(a^2 + b^2 + 1) (H, W), made once per camera (read-only)."""
    a = (np.arange(shape[1]) - intrinsics.cx) / intrinsics.fx
    b = ((np.arange(shape[0]) - intrinsics.cy) / intrinsics.fy)[:, None]
    ray_norm = np.sqrt(a * a + b * b + 1.0)
    for array in (a, b, ray_norm):
        array.flags.writeable = False
    return a, b, ray_norm


def _one_sided_gradient(step: np.ndarray, axis: int) -> np.ndarray:
    """Derivative of an image (H, W) along `axis` (0 rows, 1 columns), from its differences `step` along it
    (`np.diff`), by the one-sided difference whose step is smaller (the image border uses its inner
    neighbour); a new array."""
    shape = list(step.shape)
    shape[axis] += 1
    gradient = np.empty(shape)
    out, diff = np.moveaxis(gradient, axis, 0), np.moveaxis(step, axis, 0)  # views along the axis
    out[0], out[-1] = diff[0], diff[-1]
    np.copyto(out[1:-1], diff[:-1])  # backward, then forward where its step is no larger
    magnitude = np.abs(diff)
    np.copyto(out[1:-1], diff[1:], where=magnitude[1:] <= magnitude[:-1])
    return gradient


REALSENSE_D435 = StereoDepthNoise(
    baseline=0.050,
    native_focal_px=0.5 * 848 / np.tan(np.deg2rad(90.0) / 2),
    subpixel=0.08,
    depth_unit=0.001,
    min_depth=0.195,
    max_depth=10.0,
    grazing_start_deg=70.0,
    grazing_end_deg=85.0,
    edge_jump=0.05,
    edge_band_px=2.0,
)

# The `depth_noise` knob's values.
DEPTH_NOISE_MODELS: dict[str, StereoDepthNoise | None] = {"none": None, "realsense_d435": REALSENSE_D435}


def get_depth_noise(name: str) -> StereoDepthNoise | None:
    """The noise model of `depth_noise=name` (None: exact depth); a ValueError naming the choices."""
    if name not in DEPTH_NOISE_MODELS:
        raise ValueError(f"depth_noise={name!r} is unknown; choose one of {sorted(DEPTH_NOISE_MODELS)}.")
    return DEPTH_NOISE_MODELS[name]
