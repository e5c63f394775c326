"""The door panel's face in a cloud (numpy and numba): its normal on the floor plane, and the points behind it.

The policy's door frame (`lerobot_objectcentric.geometry.door_rotation_from_points`) and the env's `crop` sensing
both fit the face this way, so they cannot disagree about where the panel is.
"""

from collections.abc import Callable

import numba
import numpy as np

# Width [m] of the slab the panel-face fit keeps: above depth noise, below a handle's 8-10 cm protrusion.
FACE_SLAB_WIDTH = 0.01
MAX_REFINEMENTS = 10
# [deg] `points_behind_face` stops refining once an iteration turns the face's direction by less than this. With
# D435 noise the 1 cm slab is thinner than the noise's spread on the panel, and the fit creeps 0.1-0.4 deg an
# iteration through all `MAX_REFINEMENTS` (1.4 ms a step), each closing only ~20% of what is left; stopped here
# (mostly after one) the face's direction is 0.9 deg off the panel's (median of expert frames; 2.5 at most)
# instead of 0.12, which moves the face by at most 1.2 cm at the edge of the widest panel (27 cm from its
# middle), well inside the cut's 4 cm. Exact depth converges in 3-5 iterations either way. The policy's door
# frame (`panel_normal`) refines to the end.
FACE_CUT_TOLERANCE_DEG = 0.5
# `points_behind_face` refines the face on every this-many-th point, as the search does (`FACE_SEARCH_STRIDE`):
# 0.15-0.2 ms less a step, the same accuracy on expert frames (median 0.07 deg off the panel with exact depth,
# 0.9 with noise); the face's median and the cut take every point.
FACE_CUT_FIT_STRIDE = 4
# Shortest tail [m] beyond the panel face that counts as the handle: longer than a panel is thick (1-4 cm,
# which a seen free edge adds behind the face), shorter than a bar sticks out (8-10 cm). With no tail this
# long the handle is out of view and cannot sign the normal.
MIN_HANDLE_TAIL = 0.05
# The search for the largest face (`face_normal`): directions 2.5 deg apart, on a quarter of the points. A face
# at most 1.25 deg off its nearest direction spans 1.2 cm across it at the widest panel (0.55 m), so nearly all of
# it counts in one slab; at 5 deg apart a face up to 2.5 deg off counted only half, and the door frame beside a
# panel opened 8-18 deg (frame posts plus the panel's hinge end in one slab) could win the search.
FACE_DIRECTIONS = 72
FACE_SEARCH_STRIDE = 4
_SEARCH_ANGLES = np.linspace(0.0, np.pi, FACE_DIRECTIONS, endpoint=False)
_SEARCH_DIRECTIONS = np.column_stack([np.cos(_SEARCH_ANGLES), np.sin(_SEARCH_ANGLES)])
_SEARCH_NORMALS = [np.array([-d[1], d[0]]) for d in _SEARCH_DIRECTIONS]  # across each direction
_SEARCH_NORMAL_ROWS = np.array(_SEARCH_NORMALS)  # (FACE_DIRECTIONS, 2), as `_slab_count_bounds` takes them
# Bins per slab width of the histograms that bound each direction's densest-slab count (`_slab_count_bounds`):
# finer bins bound tighter, so fewer directions are sorted and counted exactly.
_BOUND_BINS = 8
_MAX_BOUND_BINS = 1 << 20  # bins of one histogram at most (8 MB; 1.3 km of values)


def towards_handle(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """`normal` signed to point from the bulk of the points (the panel) to their far tail (the handle).

    With no tail of `MIN_HANDLE_TAIL` on either side (the arm hides the handle), it points towards the
    robot's base at the origin instead: the face that carries the handle is the one the robot opens.
    """
    projection = points @ normal
    median = np.median(projection)
    ahead, behind = projection.max() - median, median - projection.min()
    if max(ahead, behind) < MIN_HANDLE_TAIL:
        return normal if points.mean(axis=0) @ normal <= 0.0 else -normal
    return normal if ahead >= behind else -normal


def densest_slab(footprint: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Sorted indices of the footprint's points (N, 2) in the densest slab `FACE_SLAB_WIDTH` wide across
    `normal` (2,)."""
    across = footprint @ normal
    ordered = np.sort(across)
    low = ordered[_densest_start(ordered)]
    # The slab is every point from its first value on: a value sorted before it is smaller (`_densest_start`).
    return np.flatnonzero((across >= low) & (across <= low + FACE_SLAB_WIDTH))


@numba.njit(cache=True)
def _densest_window(ordered):
    """(start, count) of the densest window `FACE_SLAB_WIDTH` wide in the sorted values (N,) (N >= 1): the
    window [v, v + FACE_SLAB_WIDTH] from each value v holds the values up to the first one above its end, found
    by a pointer that only moves on (the ends grow with v); the first of the windows that hold the most, which
    starts at the first of its equal values, as the window from an equal value later on holds fewer."""
    start, best, end = 0, 0, 0
    for i in range(len(ordered)):
        limit = ordered[i] + FACE_SLAB_WIDTH
        end = max(end, i)
        while end < len(ordered) and ordered[end] <= limit:
            end += 1
        if end - i > best:
            start, best = i, end - i
    return start, best


def _densest_start(ordered: np.ndarray) -> int:
    """Index of the first value of the densest window in the sorted values (N,) (`_densest_window`)."""
    return int(_densest_window(ordered)[0])


@numba.njit(cache=True)
def _densest_row(ordered):
    """Index of the first row of sorted values (R, N) whose densest window `FACE_SLAB_WIDTH` wide holds the
    most of them (`_densest_window`)."""
    row, best = 0, -1
    for r in range(len(ordered)):
        count = _densest_window(ordered[r])[1]
        if count > best:
            row, best = r, count
    return row


def _densest_direction(sample: np.ndarray) -> int:
    """Index of the first of `FACE_DIRECTIONS` whose densest slab across it holds the most of the points
    `sample` (N, 2): `_densest_row` of all directions' projections, counted only for the directions whose
    bound on the count (`_slab_count_bounds`) reaches the largest sure count of any: the others hold fewer.
    The projections counted are numpy's (`sample @ normal`), as when every direction was counted."""
    fewest, most = _slab_count_bounds(
        np.ascontiguousarray(sample, dtype=np.float64), _SEARCH_NORMAL_ROWS, _BOUND_BINS
    )
    rows = np.flatnonzero(most >= fewest.max())
    if len(rows) == 1:
        return int(rows[0])
    # One sort for the rows left (the slabs' sizes need the sorted values only, not their order).
    return int(rows[_densest_row(np.sort(np.stack([sample @ _SEARCH_NORMALS[row] for row in rows]), axis=1))])


@numba.njit(cache=True)
def _slab_count_bounds(sample, normals, bins):
    """Bounds (R,), (R,) int64 on the densest slab count of each direction (R rows of `normals` (R, 2)), the
    count of the points `sample` (N, 2) in the densest window `FACE_SLAB_WIDTH` wide of their projections.

    The projections are binned `bins` to the width. `bins` - 1 consecutive bins span less than the width (by a
    bin, far more than the rounding of a bin's index and of the projection here against numpy's), so their
    largest sum is a count that some window holds (the sure count); a window (with its rounding) touches at
    most `bins` + 2 consecutive bins, so their largest sum is at least its count (the bound). With a value not
    finite, or spread over more than `_MAX_BOUND_BINS` bins, the bounds are 0 and N: every direction is counted.
    """
    rows, count = len(normals), len(sample)
    per_metre = bins / FACE_SLAB_WIDTH
    fewest = np.zeros(rows, dtype=np.int64)
    most = np.full(rows, count, dtype=np.int64)
    for i in range(count):
        if not (np.isfinite(sample[i, 0]) and np.isfinite(sample[i, 1])):
            return fewest, most
    if count == 0:
        return fewest, most
    across = np.empty(count)
    for r in range(rows):
        nx, ny = normals[r, 0], normals[r, 1]
        low, high = np.inf, -np.inf
        for i in range(count):
            value = sample[i, 0] * nx + sample[i, 1] * ny
            across[i] = value
            low, high = min(low, value), max(high, value)
        if (high - low) * per_metre >= _MAX_BOUND_BINS:
            return np.zeros(rows, dtype=np.int64), np.full(rows, count, dtype=np.int64)
        size = int((high - low) * per_metre) + 1
        histogram = np.zeros(size + bins + 2, dtype=np.int64)
        for i in range(count):
            histogram[int((across[i] - low) * per_metre)] += 1
        # Running sums of the bins from each one on: `bins` - 1 of them (sure), `bins` + 2 (bound).
        sure, bound = 0, 0
        for b in range(bins + 2):
            bound += histogram[b]
            if b < bins - 1:
                sure += histogram[b]
        fewest[r], most[r] = sure, bound
        for b in range(size):
            sure += histogram[b + bins - 1] - histogram[b]
            bound += histogram[b + bins + 2] - histogram[b]
            fewest[r], most[r] = max(fewest[r], sure), max(most[r], bound)
    return fewest, most


def _unsigned(_points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return normal


def refine_face(
    footprint: np.ndarray,
    direction: np.ndarray,
    sign: Callable[[np.ndarray, np.ndarray], np.ndarray] = towards_handle,
    tolerance_deg: float | None = None,
) -> np.ndarray:
    """The face's direction (2,) along the floor, refined from `direction`: fit the densest slab across it
    again until the slab stops changing (or, with `tolerance_deg`, the direction turns by less than that),
    at most `MAX_REFINEMENTS` times, so the slab converges onto the face. `sign` orients each normal before
    its slab is taken (the slab's tie-breaking follows it)."""
    previous = None
    settled = None if tolerance_deg is None else np.cos(np.deg2rad(tolerance_deg))
    for _ in range(MAX_REFINEMENTS):
        members = densest_slab(footprint, sign(footprint, np.array([-direction[1], direction[0]])))
        if len(members) < 3 or (previous is not None and np.array_equal(members, previous)):
            break
        slab = footprint[members]
        refined = np.linalg.svd(slab - slab.mean(axis=0), full_matrices=False)[2][0]
        turned_little = settled is not None and abs(refined @ direction) >= settled
        direction, previous = refined, members
        if turned_little:
            break
    return direction


def panel_normal(footprint: np.ndarray) -> np.ndarray:
    """Unit normal (2,) of the door panel in the floor plane, pointing to the handle side (`towards_handle`).

    Start from the principal axis of the footprint (N, 2) and refine it on the densest slab (`refine_face`):
    the handle and any partially seen edge or back face stop pulling the fit.
    """
    direction = np.linalg.svd(footprint - footprint.mean(axis=0), full_matrices=False)[2][0]
    direction = refine_face(footprint, direction)
    return towards_handle(footprint, np.array([-direction[1], direction[0]]))


def face_normal(footprint: np.ndarray, tolerance_deg: float | None = None, fit_stride: int = 1) -> np.ndarray:
    """Unit normal (2,) of the largest face in the floor plane, unsigned, robust to a second face beside it.

    The principal axis that `panel_normal` starts from lies between two faces of similar extent (an opened
    panel and the door frame it swung out of), and the slab refinement can settle there. Here the start is the
    direction, of `FACE_DIRECTIONS` evenly spaced, whose densest slab holds the most points (a Hough transform
    of the footprint's lines, on every `FACE_SEARCH_STRIDE`-th point), then refined as `panel_normal` does
    (`refine_face`, to `tolerance_deg`, on every `fit_stride`-th point).
    """
    sample = footprint[::FACE_SEARCH_STRIDE]
    start = _SEARCH_DIRECTIONS[_densest_direction(sample)]
    direction = refine_face(footprint[::fit_stride], start, sign=_unsigned, tolerance_deg=tolerance_deg)
    return np.array([-direction[1], direction[0]])


def points_behind_face(points: np.ndarray, camera_position: np.ndarray, depth: float) -> np.ndarray:
    """Which points (N, 3) [m] lie more than `depth` [m] behind the panel's face as the camera sees it: (N,) bool.

    A camera only sees faces turned towards it, so the face's normal is signed towards the camera, and needs
    no handle. The face is the median of the points along the normal (most points lie on the panel). Behind an
    opened panel the static door frame (its posts and header) swings out of the panel's plane; left in the cloud
    it moves the cloud's box by up to half the panel's width and outreaches the handle in front, so that the
    policy's door frame (`towards_handle`) flips. A panel is at most 2.4 cm thick in the door world's range and
    a handle stands in front of it, so neither is cut at the default depth (`sensing.BEHIND_FACE_DEPTH`). The
    face's direction is refined to `FACE_CUT_TOLERANCE_DEG` on every `FACE_CUT_FIT_STRIDE`-th point. Fewer than
    3 points (no face to fit): none.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 3:
        return np.zeros(len(points), dtype=bool)
    normal = face_normal(points[:, :2], FACE_CUT_TOLERANCE_DEG, FACE_CUT_FIT_STRIDE)
    across = points[:, :2] @ normal
    face = np.median(across)
    if np.asarray(camera_position, dtype=np.float64)[:2] @ normal < face:
        across, face = -across, -face  # signed towards the camera
    return across < face - depth
