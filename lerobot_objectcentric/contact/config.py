"""The contact-point estimator's settings, documented in one place (`ContactPointConfig`).

The policy's configuration keeps these as flat fields of the same names, so that `--policy.contact_prior_radius`,
the presets in `configs/` and the `config.json` of saved checkpoints keep their spellings; it validates them
through this class and takes its defaults from it.
"""

from dataclasses import dataclass, fields

from lerobot_objectcentric.contact.gripper import GripperBand, resolve_band

CONTACT_POINT_MODES = ("argmax", "topk_mean")
DOOR_AXES = "xyz"  # the door frame's axes: x out of the panel, y along its width, z up


@dataclass(frozen=True)
class ContactPointConfig:
    """How the contact point p* is taken from the PointNet's scores and votes (algorithm 3.2, line 6, and the
    additions to the paper that `ContactPointEstimator` applies, in this order: votes, panel standoff, prior,
    mode, extent bound, tracking).

    Args:
        contact_point_mode: How the scores give p*: "topk_mean" (default: contact-probability-weighted mean
            of the `contact_topk` most confident points) or "argmax" (the paper, algorithm 3.2 line 6: the
            most confident point). The frame in training is the mean of the labelled points (~3 cm around the
            grasp point); argmax lands anywhere in that region, the weighted mean near its centre: measured on
            held-out door episodes, 4.8 vs 2.0 cm mean error for the same checkpoint
            (`python -m lerobot_objectcentric.benchmark.contact_error`).
        contact_topk: Points averaged by "topk_mean" (>= 1; at most the policy's `num_points`).
        contact_prior_radius: Largest distance [m, at the training doors' size] of a candidate for p* from where
            p* lay in the door frame of the training clouds (`model.reference_contact_point`, a running mean
            over the training batches; an addition to the paper). Candidates farther away are left out, and
            with none within it p* is that place. Centred on its box (`cloud_center`), the labelled p* lies
            within 0.7-2.1 cm of that place on average in every view measured, while a PointNet seeing the
            handle bar end-on (a door turned -30 deg at y > 0) put p* 5-14 cm off on two of four training
            seeds. Made for `cloud_center="box"`: about the centroid, p* moves 8-12 cm with the view. > 0, or
            None = no prior (the paper).
        contact_prior_max_door_scale: The largest door, relative to the training doors, that the contact prior
            allows for when no candidate fits its first reading of the door's size (an addition to the paper).
            That reading (`geometry.height_factors`) takes the extent the image's edge cut least as whole; a low
            camera looking up can cut a door's bottom and its side at once, and then the door read 1.29x too
            small and the prior's place lay 11 cm above the handle. With no candidate near that place, the
            candidates of every size from this one up to the first reading's are kept, each with its own cut
            allowed for, before p* falls back to the place. >= 1, or None = the first reading only.
        contact_min_standoff: Least distance [m] a candidate for p* stands out of the panel's plane (the median
            of the door cloud along the door's normal; an addition to the paper). A handle stands out of its
            door: its labelled points 7.3-9.2 cm in the three random views measured. A PointNet seeing the
            door from a side no demonstration shows marked points of the panel itself (a random draw, n7: all
            19-22 confident points within 0.1 mm of the plane, the handle's 8.5-9.2 cm out of it, p* 23 cm
            off). Where no point stands that far out (the handle hidden), every point stays a candidate. > 0,
            or None = no such rule (the paper).
        vote_axes: Door-frame axes, as distinct letters of "xyz" ("x" out of the panel, "y" along its width,
            "z" up), along which p* takes the votes (with the policy's `contact_votes`); along the others it
            takes the confident points themselves. The arm hides part of the bar, which runs along y, so only
            the position along y is biased in the points' mean; across the bar the points on it are exact, and
            there the votes of a door seen from a new angle were 7 cm off ("xyz": 0/10 at x 0.65, y 0.3,
            yaw -30, where "y" and the points alone open 10/10).
        contact_extent_bound: Keep p*, along `vote_axes`, where the middle of the handle can lie given its
            confident points in this cloud (an addition to the paper): within half the training clouds'
            extent of those points (`model.reference_contact_extent`, a running mean) of both ends of them
            (`geometry.clamp_to_centre_bounds`). The votes are a learned guess, which a new view moved 3-5 cm
            along the bar while the bar itself was in view end to end; its seen ends are not a guess. Where
            the bar is seen whole this pins p* to its middle, where part of it is hidden it leaves the votes
            the room the hidden part allows.
        contact_tracking: Carry p* through occlusions of the handle at inference (`contact.tracking`, an
            addition to the paper): hold the estimate with the most confident points while the door is still,
            move it with the gripper once the gripper has closed on it. With the camera behind the arm (arc
            -30 deg) the arm hides the handle and per-step estimates drift off it.
        contact_confidence: Contact probability in (0, 1) a point needs to count as confident (the tracker's
            evidence, the extent bound's handle points).
        tracking_grasp_width: Gripper opening [m] (> 0) below which a gripper near p* holds the handle (the
            2F-85 on the door's 2.4 cm bar reads 1.4-1.9 cm). None (default) = the band of the gripper the data
            was recorded with (`contact.gripper`: the policy takes it from the dataset's `robot_type` at
            training; without one, the 2F-85's 0.03).
        tracking_attach_radius: Largest distance [m] (> 0) between the closing gripper and p* that counts as a
            grasp.
        tracking_empty_width: Gripper opening [m], in [0, tracking_grasp_width), below which the closed gripper
            holds nothing (the 2F-85 past the 1.4 cm handle posts; the Sawyer's claws, which stop 29.7 mm
            apart): p* is released, so a missed grasp does not drag p* along with the gripper. None (default)
            = the recording gripper's band, as `tracking_grasp_width` (the 2F-85's 0.005).
    """

    contact_point_mode: str = "topk_mean"
    contact_topk: int = 8
    contact_prior_radius: float | None = 0.08
    contact_prior_max_door_scale: float | None = 1.25
    contact_min_standoff: float | None = 0.03
    vote_axes: str = "y"
    contact_extent_bound: bool = True
    contact_tracking: bool = True
    contact_confidence: float = 0.5
    tracking_grasp_width: float | None = None
    tracking_attach_radius: float = 0.06
    tracking_empty_width: float | None = None

    def __post_init__(self):
        if self.contact_point_mode not in CONTACT_POINT_MODES:
            raise ValueError(
                f"`contact_point_mode` must be one of {CONTACT_POINT_MODES}, got {self.contact_point_mode!r}."
            )
        if not self.contact_topk >= 1:
            raise ValueError(f"`contact_topk` must be in [1, num_points], got {self.contact_topk}.")
        if self.contact_prior_radius is not None and not self.contact_prior_radius > 0:
            raise ValueError(
                f"`contact_prior_radius` must be > 0 [m] or None, got {self.contact_prior_radius}."
            )
        if self.contact_prior_max_door_scale is not None and not self.contact_prior_max_door_scale >= 1:
            raise ValueError(
                "`contact_prior_max_door_scale` must be >= 1 (a door at least the training doors' size) or None, "
                f"got {self.contact_prior_max_door_scale}."
            )
        if self.contact_min_standoff is not None and not self.contact_min_standoff > 0:
            raise ValueError(
                f"`contact_min_standoff` must be > 0 [m] or None, got {self.contact_min_standoff}."
            )
        if not set(self.vote_axes) <= set(DOOR_AXES) or len(set(self.vote_axes)) != len(self.vote_axes):
            raise ValueError(
                f"`vote_axes` must be distinct letters of {DOOR_AXES!r}, got {self.vote_axes!r}."
            )
        if not 0.0 < self.contact_confidence < 1.0:
            raise ValueError(f"`contact_confidence` must be in (0, 1), got {self.contact_confidence}.")
        if not self.tracking_attach_radius > 0.0:
            raise ValueError(f"`tracking_attach_radius` must be > 0 [m], got {self.tracking_attach_radius}.")
        if self.tracking_grasp_width is not None and not self.tracking_grasp_width > 0.0:
            raise ValueError(
                f"`tracking_grasp_width` must be > 0 [m] or None, got {self.tracking_grasp_width}."
            )
        if self.tracking_empty_width is not None and not self.tracking_empty_width >= 0.0:
            raise ValueError(
                f"`tracking_empty_width` must be >= 0 [m] or None, got {self.tracking_empty_width}."
            )
        if self.tracking_empty_width is not None and self.tracking_grasp_width is not None:
            self.tracking_band()  # checks the pair; with one unset, the policy checks it with the dataset's band

    def tracking_band(self, robot_type: str | None = None) -> GripperBand:
        """The tracker's band: the `tracking_*` widths that are set, the others from `robot_type`'s gripper."""
        return resolve_band(self.tracking_empty_width, self.tracking_grasp_width, robot_type)

    @classmethod
    def of(cls, config: object) -> "ContactPointConfig":
        """The settings of any config with these fields (the policy's, whose flat fields they are), checked."""
        return cls(**{f.name: getattr(config, f.name) for f in fields(cls)})
