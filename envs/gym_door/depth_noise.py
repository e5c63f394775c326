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

import numba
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
        return _occluded(_float64(depth), intrinsics.fx * self.baseline)

    def edges(self, depth: np.ndarray) -> np.ndarray:
        """(H, W) bool: pixels with a 4-neighbour whose depth differs by more than `edge_jump` of theirs."""
        return _edges(_float64(depth), self.edge_jump)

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
        z = _float64(depth)
        return _incidence_cosine(z, intrinsics.fx, intrinsics.fy, *_ray_terms(intrinsics, z.shape))

    def hole_probability(self, depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(H, W) probability in [0, 1] that each pixel is a hole (all causes but noise; see `apply`)."""
        z = _float64(depth)
        return _hole_probability(
            z,
            intrinsics.fx,
            intrinsics.fy,
            *_ray_terms(intrinsics, z.shape),
            intrinsics.fx * self.baseline,
            self.edge_jump,
            min(1.0, self.edge_band_px * intrinsics.fx / self.native_focal_px),
            np.cos(np.deg2rad(self.grazing_start_deg)),
            self.grazing_start_deg,
            self.grazing_end_deg,
            self.min_depth,
            self.max_depth,
        )

    def apply(self, depth: np.ndarray, intrinsics: Intrinsics, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of the exact depth image (H, W) [m] along the optical axis: float32, holes are 0.

        Draws, in this order: one uniform per pixel (holes), one normal per pixel (depth error).
        """
        depth = _float64(depth)
        uniform = rng.random(depth.shape)
        probability = self.hole_probability(depth, intrinsics)
        normal = rng.standard_normal(depth.shape)
        return _noisy(
            depth,
            uniform,
            probability,
            normal,
            self.subpixel / (self.native_focal_px * self.baseline),
            self.depth_unit,
        )


def _float64(depth: np.ndarray) -> np.ndarray:
    """A depth image (H, W) as the compiled kernels take it: C-contiguous float64 (no copy if it is one)."""
    return np.ascontiguousarray(depth, dtype=np.float64)


# The per-pixel kernels (numba, compiled once per machine and cached on disk): the arithmetic of the numpy
# version it replaced, pixel by pixel, without its temporaries.


@numba.njit(cache=True)
def _occluded(depth, focal_baseline):
    """`StereoDepthNoise.occluded` of a float64 depth (H, W), f B [px m] given: pixel u (disparity
    d = f B / z) lands at u - d in the right image, and is occluded when a pixel right of it lands at or left
    of that (a running minimum along the row from the right) or left of the image (-0.5)."""
    height, width = depth.shape
    occluded = np.empty((height, width), dtype=np.bool_)
    for v in range(height):
        right_of = np.inf  # smallest right-image column of the pixels strictly right of u
        for u in range(width - 1, -1, -1):
            column = u - focal_baseline / max(depth[v, u], 1e-6)
            occluded[v, u] = right_of <= column or column < -0.5
            right_of = min(right_of, column)
    return occluded


@numba.njit(cache=True)
def _edges(depth, edge_jump):
    """`StereoDepthNoise.edges` of a float64 depth (H, W): both pixels of every 4-neighbour pair whose depths
    differ by more than `edge_jump` of the smaller."""
    height, width = depth.shape
    edge = np.zeros((height, width), dtype=np.bool_)
    for v in range(height):
        for u in range(width):
            z = depth[v, u]
            if v + 1 < height:
                below = depth[v + 1, u]
                if abs(below - z) > edge_jump * min(z, below):
                    edge[v, u] = edge[v + 1, u] = True
            if u + 1 < width:
                right = depth[v, u + 1]
                if abs(right - z) > edge_jump * min(z, right):
                    edge[v, u] = edge[v, u + 1] = True
    return edge


@numba.njit(cache=True)
def _one_sided(before, after):
    """The derivative from the differences to a pixel's two neighbours along an axis (z - z_prev, z_next - z):
    the smaller step, the backward one on a tie."""
    return after if abs(after) <= abs(before) else before


@numba.njit(cache=True)
def _incidence_cosine(z, fx, fy, a, b, ray_norm):
    """`StereoDepthNoise.incidence_cosine` of a float64 depth (H, W): a (W,), b (H, 1) and the rays' norm
    (H, W) from `_ray_terms`. One-sided differences (`_one_sided`); the image border uses its inner neighbour."""
    height, width = z.shape
    cosine = np.empty((height, width))
    focal2 = fx * fy
    for v in range(height):
        for u in range(width):
            if v == 0:
                z_v = z[1, u] - z[0, u]
            elif v == height - 1:
                z_v = z[v, u] - z[v - 1, u]
            else:
                z_v = _one_sided(z[v, u] - z[v - 1, u], z[v + 1, u] - z[v, u])
            if u == 0:
                z_u = z[v, 1] - z[v, 0]
            elif u == width - 1:
                z_u = z[v, u] - z[v, u - 1]
            else:
                z_u = _one_sided(z[v, u] - z[v, u - 1], z[v, u + 1] - z[v, u])
            scaled = z[v, u] / focal2
            # |normal|^2 = nx^2 + ny^2 + nz^2, nx = -z_u / fy and ny = -z_v / fx.
            nz = a[u] * z_u / fy + b[v, 0] * z_v / fx + scaled
            nx, ny = z_u / fy, z_v / fx
            normal = np.sqrt(nx * nx + ny * ny + nz * nz) * ray_norm[v, u]
            cosine[v, u] = min(max(abs(scaled) / max(normal, 1e-300), 0.0), 1.0)
    return cosine


@numba.njit(cache=True)
def _hole_probability(
    z,
    fx,
    fy,
    a,
    b,
    ray_norm,
    focal_baseline,
    edge_jump,
    edge_band,
    steep_below,
    start_deg,
    end_deg,
    low,
    high,
):
    """`StereoDepthNoise.hole_probability` of a float64 depth (H, W): 1 where occluded or out of
    [low, high]; else 1 - (1 - grazing) (1 - edge), grazing the incidence's ramp from `start_deg` to `end_deg`
    (where its cosine is below `steep_below`) and edge `edge_band` at a depth edge."""
    probability = _incidence_cosine(z, fx, fy, a, b, ray_norm)  # overwritten pixel by pixel
    edges = _edges(z, edge_jump)
    occluded = _occluded(z, focal_baseline)
    height, width = z.shape
    for v in range(height):
        for u in range(width):
            depth = z[v, u]
            if occluded[v, u] or depth < low or depth > high:
                probability[v, u] = 1.0
                continue
            cosine = probability[v, u]
            grazing = 0.0
            if cosine < steep_below:
                ramp = (np.rad2deg(np.arccos(cosine)) - start_deg) / (end_deg - start_deg)
                grazing = min(max(ramp, 0.0), 1.0)
            if cosine < steep_below or edges[v, u]:
                probability[v, u] = 1.0 - (1.0 - grazing) * (1.0 - (edge_band if edges[v, u] else 0.0))
            else:
                probability[v, u] = 0.0
    return probability


@numba.njit(cache=True)
def _noisy(depth, uniform, probability, normal, sigma_per_z2, unit):
    """`StereoDepthNoise.apply`'s image from its draws: z + sigma(z) * normal rounded to `unit`, 0 where
    uniform < probability or the noisy depth is not above 0; float32."""
    height, width = depth.shape
    noisy = np.empty((height, width), dtype=np.float32)
    for v in range(height):
        for u in range(width):
            z = depth[v, u]
            value = np.rint((z * z * sigma_per_z2 * normal[v, u] + z) / unit) * unit
            hole = uniform[v, u] < probability[v, u] or value <= 0.0
            noisy[v, u] = 0.0 if hole else value
    return noisy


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
