"""Unit tests of the `objectcentric_act` policy on synthetic doors (no simulator): shapes, gradients, masks,
the chunk queue and its frames, equivariance, the base-frame ablation, save/load, validation errors."""

import dataclasses
import json
import math

import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.processor import PolicyProcessorPipeline
from lerobot.processor.converters import policy_action_to_transition, transition_to_policy_action
from lerobot.utils.constants import ACTION, OBS_STATE
from safetensors.torch import load_file, save_file

import lerobot_objectcentric  # noqa: F401  (registers the policy and the processor steps)
from lerobot_objectcentric.augmentation import cut_door
from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD
from lerobot_objectcentric.contact.estimator import REFERENCE_MOMENTUM, ContactEvidence
from lerobot_objectcentric.contact.rules import contact_point_from_labels, contact_point_from_scores
from lerobot_objectcentric.geometry import (
    cloud_centers,
    cut_extents,
    door_rotations,
    height_factors,
    masked_extents,
    matrix_to_rot6d,
    normalize_cloud,
    rot6d_to_matrix,
)
from lerobot_objectcentric.policies.objectcentric_act import (
    ObjectCentricACTConfig,
    ObjectCentricACTPolicy,
    bfloat16,
    make_objectcentric_act_pre_post_processors,
)
from lerobot_objectcentric.policies.objectcentric_act import checkpoint_format as formats
from lerobot_objectcentric.policies.objectcentric_act import modeling_objectcentric_act as modeling
from lerobot_objectcentric.processors import DoorPoseProcessorStep, PointCloudProcessorStep

NUM_POINTS = 256
CHUNK = 8
HANDLE_GRASP = torch.tensor([0.08, 0.15, 0.0])  # grasp point in the door frame [m]


def rot_z(angle: float) -> torch.Tensor:
    c, s = math.cos(angle), math.sin(angle)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_config(**overrides) -> ObjectCentricACTConfig:
    """A tiny configuration (the CPU tests run in seconds)."""
    kwargs = {
        "device": "cpu",
        "chunk_size": CHUNK,
        "n_action_steps": CHUNK,
        "num_points": NUM_POINTS,
        "dim_model": 32,
        "n_heads": 4,
        "dim_feedforward": 64,
        "n_encoder_layers": 1,
        "n_vae_encoder_layers": 1,
        "latent_dim": 8,
        "pointnet_widths": (16, 32, 64, 128),
        "pointnet_head_widths": (64, 32, 16),
        "dp3_hidden": (16, 32, 64),
        "dp3_out_channels": 16,
        "input_features": {
            OBS_STATE: PolicyFeature(FeatureType.STATE, (10,)),
            OBS_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (NUM_POINTS, 3)),
            OBS_CONTACT_LABEL: PolicyFeature(FeatureType.STATE, (NUM_POINTS,)),
        },
        "output_features": {ACTION: PolicyFeature(FeatureType.ACTION, (10,))},
    }
    kwargs.update(overrides)
    return ObjectCentricACTConfig(**kwargs)


def make_policy(seed: int = 0, **overrides):
    torch.manual_seed(seed)
    config = make_config(**overrides)
    policy = ObjectCentricACTPolicy(config)
    preprocessor, postprocessor = make_objectcentric_act_pre_post_processors(config)
    return policy, preprocessor, postprocessor


def door_scene(generator: torch.Generator, yaw: float, position: torch.Tensor) -> dict[str, torch.Tensor]:
    """A door (panel + handle bar) facing the robot, with a gripper pose near the handle and a chunk moving
    towards the grasp point; base-frame cloud (N, 3), labels (N,), state (10,), actions (k, 10)."""
    num_handle = 48
    num_panel = NUM_POINTS - num_handle
    panel = (torch.rand(num_panel, 3, generator=generator) - 0.5) * torch.tensor([0.02, 0.455, 0.8])
    bar = torch.rand(num_handle, 1, generator=generator)
    handle = torch.cat([torch.full_like(bar, 0.08), 0.09 + 0.12 * bar, torch.zeros_like(bar)], dim=1)
    handle = handle + 0.01 * torch.randn(num_handle, 3, generator=generator)
    points_door = torch.cat([panel, handle])
    labels = ((points_door - HANDLE_GRASP).norm(dim=-1) <= 0.03).float()

    door_to_base = rot_z(math.pi + yaw)  # door X (out of the handle face) points back towards the robot
    points = points_door @ door_to_base.T + position
    grasp = door_to_base @ HANDLE_GRASP + position
    gripper = door_to_base @ rot_z(0.3)
    start = grasp + door_to_base @ torch.tensor([0.12, 0.0, 0.05])
    alphas = torch.linspace(0.0, 1.0, CHUNK)[:, None]
    positions = start + alphas * (grasp - start)
    rot6d = matrix_to_rot6d(gripper).expand(CHUNK, 6)
    widths = torch.full((CHUNK, 1), 0.085) * (1 - alphas)
    actions = torch.cat([positions, rot6d, widths], dim=1)
    state = torch.cat([start, matrix_to_rot6d(gripper), torch.tensor([0.085])])
    return {OBS_POINT_CLOUD: points, OBS_CONTACT_LABEL: labels, OBS_STATE: state, ACTION: actions}


def make_batch(batch_size: int = 4, seed: int = 0) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    scenes = [
        door_scene(
            generator, yaw=0.3 * (i - 1.5), position=torch.tensor([0.6 + 0.05 * i, 0.1 * i - 0.1, 0.5])
        )
        for i in range(batch_size)
    ]
    batch = {key: torch.stack([scene[key] for scene in scenes]) for key in scenes[0]}
    batch["action_is_pad"] = torch.zeros(batch_size, CHUNK, dtype=torch.bool)
    return batch


def observation(scene: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """An unbatched env observation (what `lerobot-eval` gets, before the pre-processor)."""
    return {key: value for key, value in scene.items() if key.startswith("observation.")}


def test_forward_backward_shapes_and_every_parameter_gets_a_gradient():
    policy, preprocessor, _ = make_policy()
    policy.train()
    loss, loss_dict = policy.forward(preprocessor(make_batch()))
    assert loss.ndim == 0 and torch.isfinite(loss)
    for key in (
        "position_mse",
        "rotation_mse",
        "width_mse",
        "kld_loss",
        "segmentation_nll",
        "contact_error_m",
    ):
        assert isinstance(loss_dict[key], float)
    loss.backward()
    # Data-parallel training fails on parameters unused in a forward pass.
    missing = [name for name, p in policy.named_parameters() if p.grad is None]
    assert missing == []
    assert all(torch.isfinite(p.grad).all() for p in policy.parameters())

    chunk = policy.predict_action_chunk(
        preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.zeros(3))))
    )
    assert chunk.shape == (1, CHUNK, 10)


@pytest.mark.parametrize("in_training", ["policy", "one submodule"])
def test_inference_puts_every_module_in_eval_mode(in_training):
    """Inference is in eval mode whatever lerobot-train left on (dropout off: the same chunk as in eval)."""
    policy, preprocessor, _ = make_policy(dropout=0.5)
    obs = preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.zeros(3))))
    policy.eval()
    expected = policy.predict_action_chunk(obs)
    policy.reset()  # the same contact tracking state for both chunks
    if in_training == "policy":
        policy.train()
    else:
        next(module for module in policy.modules() if isinstance(module, torch.nn.Dropout)).train()
    chunk = policy.predict_action_chunk(obs)
    assert not any(module.training for module in policy.modules())
    torch.testing.assert_close(chunk, expected, rtol=0, atol=0)


def test_votes_train_on_occluded_clouds_and_give_the_contact_point():
    """With the vote head and occlusion the loss reports the vote error, every parameter gets a gradient, and
    a few steps on one batch bring the votes of the points near p* onto it."""
    policy, preprocessor, _ = make_policy(
        contact_votes=True, occlusion_probability=0.5, optimizer_lr_segmentation=3e-3
    )
    batch = preprocessor(make_batch())
    policy.train()
    loss, loss_dict = policy.forward(batch)
    loss.backward()
    assert [name for name, p in policy.named_parameters() if p.grad is None] == []
    first = loss_dict["vote_error_m"]
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    for _ in range(60):
        optimizer.zero_grad()
        policy.forward(batch)[0].backward()
        optimizer.step()
    assert policy.forward(batch)[1]["vote_error_m"] < 0.5 * first


@pytest.mark.parametrize("overrides", [{}, {"contact_votes": False, "contact_point_mode": "argmax"}])
def test_logged_contact_error_is_that_of_the_inference_rule(overrides):
    """`contact_error_m` (training log, validation curves) measures the p* that inference uses: votes along
    `vote_axes`, `contact_point_mode`, `contact_prior_radius`; not a rule of its own."""
    policy, preprocessor, _ = make_policy(seed=5, **overrides)
    if policy.model.segmentation.vote is not None:
        torch.nn.init.normal_(policy.model.segmentation.vote.weight, std=0.5)  # votes far from the points
    batch = preprocessor(make_batch())
    policy.train()
    policy.forward(batch)  # sets the reference contact point: the prior applies as well
    policy.eval()
    logged = policy.forward(batch)[1]["contact_error_m"]
    labelled = contact_point_from_labels(batch[OBS_POINT_CLOUD], batch[OBS_CONTACT_LABEL])
    expected = (policy.predict_contact_point(batch) - labelled).norm(dim=-1).mean().item()
    assert logged == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("overrides", [{}, {"contact_votes": False}])
@pytest.mark.parametrize("mode", ["topk_mean", "argmax"])
def test_contact_candidates_give_the_inference_rules_p_star(overrides, mode):
    """`contact_candidates` gives the scores and points that inference takes p* from, before the extent bound:
    with the votes, the voted points, which then differ from the cloud; with the prior, the scores of the
    points near the training p*."""
    policy, preprocessor, _ = make_policy(
        seed=5, contact_point_mode=mode, contact_tracking=False, contact_extent_bound=False, **overrides
    )
    if policy.model.segmentation.vote is not None:
        torch.nn.init.normal_(policy.model.segmentation.vote.weight, std=0.5)
    batch = preprocessor(make_batch())
    policy.train()
    policy.forward(batch)  # sets the reference contact point: the prior applies as well
    scores, candidates = policy.contact_candidates(batch)
    assert scores.shape == (4, NUM_POINTS) and candidates.shape == (4, NUM_POINTS, 3)
    kept = scores.isfinite()  # the PointNet's scores, those the prior leaves out at -inf
    torch.testing.assert_close(scores[kept], policy.contact_scores(batch)[kept])
    assert kept.any(dim=1).all()
    p_star = contact_point_from_scores(candidates, scores, mode, policy.config.contact_topk)
    torch.testing.assert_close(p_star, policy.predict_contact_point(batch))
    moved = not torch.allclose(candidates, batch[OBS_POINT_CLOUD])
    assert moved == policy.config.contact_votes


def test_vote_axes_take_the_votes_only_along_those_door_axes():
    policy, preprocessor, _ = make_policy(seed=5, contact_votes=True, vote_axes="xyz")
    torch.nn.init.normal_(policy.model.segmentation.vote.weight, std=0.5)
    batch = preprocessor(make_batch())
    points = batch[OBS_POINT_CLOUD]
    rotation = policy.door_rotation(batch)
    normalized = normalize_cloud(points, rotation, policy.config.cloud_center)
    evidence = policy.contact_evidence(batch)
    torch.testing.assert_close(evidence.normalized, normalized)
    _, votes = policy.contact_estimator.candidates(evidence)
    policy.config.vote_axes = "y"
    _, mixed = policy.contact_estimator.candidates(evidence)

    def door(p: torch.Tensor) -> torch.Tensor:  # door-frame coordinates
        return p @ rotation.transpose(-1, -2)

    torch.testing.assert_close(door(mixed)[..., 1], door(votes)[..., 1], atol=1e-5, rtol=0)
    torch.testing.assert_close(door(mixed)[..., [0, 2]], door(points)[..., [0, 2]], atol=1e-5, rtol=0)
    assert (door(votes) - door(points)).abs()[..., [0, 2]].max() > 1e-2  # the votes did move x and z


@pytest.mark.parametrize(
    "augmentation",
    [{"door_cut_probability": 1.0}, {"occlusion_probability": 1.0}, {"sparse_cloud_probability": 1.0}],
)
def test_cloud_augmentations_are_training_only(augmentation):
    none = {"door_cut_probability": 0.0, "occlusion_probability": 0.0, "sparse_cloud_probability": 0.0}
    policy, preprocessor, _ = make_policy(**{**none, **augmentation})
    batch = preprocessor(make_batch())
    policy.eval()
    torch.manual_seed(0)
    first = policy.forward(batch)[1]["segmentation_nll"]
    torch.manual_seed(1)
    assert policy.forward(batch)[1]["segmentation_nll"] == first
    policy.train()
    torch.manual_seed(0)
    occluded = policy.forward(batch)[1]["segmentation_nll"]
    torch.manual_seed(1)
    assert policy.forward(batch)[1]["segmentation_nll"] != occluded


def test_door_cuts_shorten_the_door_and_keep_the_handle():
    """A cut removes at most `door_cut_max_fraction` of the door's width and height from one end of each, never
    a point within `vote_radius` of the labelled p* along both axes; the box centre moves, the handle stays."""
    policy, preprocessor, _ = make_policy(door_cut_max_fraction=0.9)  # deep enough to reach the handle
    batch = preprocessor(make_batch(batch_size=8))
    points, labels = batch[OBS_POINT_CLOUD], batch[OBS_CONTACT_LABEL]
    rotation = door_rotations(points)
    contact_point = contact_point_from_labels(points, labels)
    applied = torch.arange(8) < 6
    torch.manual_seed(0)
    config = policy.config
    cut, cut_labels = cut_door(
        points, labels, contact_point, rotation, applied, config.door_cut_max_fraction, config.vote_radius
    )

    def door(p: torch.Tensor) -> torch.Tensor:  # door-frame coordinates
        return p @ rotation.mT

    before, after = door(points), door(cut)
    extent = before.amax(dim=1) - before.amin(dim=1)
    removed = extent - (after.amax(dim=1) - after.amin(dim=1))
    assert (removed[:, 1:] <= 0.9 * extent[:, 1:] + 1e-6).all()
    assert (removed[:, 1:] > 0.01).any(dim=0).all()  # some cloud cut across its width, some across its height
    assert torch.equal(cut[~applied], points[~applied]) and torch.equal(
        cut_labels[~applied], labels[~applied]
    )
    near = ((before - door(contact_point[:, None])).abs()[..., 1:] < policy.config.vote_radius).all(dim=-1)
    for b in range(8):  # every point near the handle is still in the cloud, with its label
        kept = (points[b][near[b]][:, None] == cut[b][None]).all(dim=-1).any(dim=1)
        assert kept.all()
    assert torch.equal(cut_labels.amax(dim=1), labels.amax(dim=1))


def test_cvae_loss_sends_no_gradient_into_the_pointnet():
    policy, preprocessor, _ = make_policy(segmentation_loss_weight=0.0)
    policy.train()
    policy.forward(preprocessor(make_batch()))[0].backward()
    segmentation = [p.grad for n, p in policy.named_parameters() if n.startswith("model.segmentation.")]
    assert all(g is None or torch.count_nonzero(g) == 0 for g in segmentation)


def test_forward_does_not_mutate_the_batch():
    policy, preprocessor, _ = make_policy()
    batch = preprocessor(make_batch())
    before = {k: v.clone() for k, v in batch.items() if isinstance(v, torch.Tensor)}
    policy.forward(batch)
    policy.predict_action_chunk(batch)
    assert all(torch.equal(batch[k], v) for k, v in before.items())


def test_padded_steps_do_not_change_the_loss():
    policy, preprocessor, _ = make_policy()
    batch = preprocessor(make_batch())
    batch["action_is_pad"][:, CHUNK // 2 :] = True
    torch.manual_seed(1)
    loss, _ = policy.forward(batch)
    changed = dict(batch)
    changed[ACTION] = batch[ACTION].clone()
    changed[ACTION][:, CHUNK // 2 :, :3] += 5.0
    changed[ACTION][:, CHUNK // 2 :, 9] = 1.0
    torch.manual_seed(1)
    loss_changed, _ = policy.forward(changed)
    assert torch.equal(loss, loss_changed)

    changed[ACTION][:, 0, :3] += 5.0  # a valid step does count
    torch.manual_seed(1)
    assert policy.forward(changed)[0] > loss


@pytest.mark.parametrize("n_action_steps", [1, 3, CHUNK])
def test_queue_predicts_once_every_n_action_steps(n_action_steps):
    policy, preprocessor, _ = make_policy(n_action_steps=n_action_steps)
    calls = []
    predict = policy.predict_action_chunk
    policy.predict_action_chunk = lambda batch: calls.append(1) or predict(batch)
    obs = preprocessor(
        observation(door_scene(torch.Generator().manual_seed(0), 0.0, torch.tensor([0.6, 0, 0.5])))
    )
    num_steps = 2 * CHUNK + 1
    for _ in range(num_steps):
        assert policy.select_action(obs).shape == (1, 10)
    assert len(calls) == math.ceil(num_steps / n_action_steps)
    policy.reset()
    policy.select_action(obs)
    assert len(calls) == math.ceil(num_steps / n_action_steps) + 1


def test_queued_actions_keep_the_frame_of_their_chunk():
    """The door turns while it opens: actions already queued must not follow later frames."""
    policy, preprocessor, _ = make_policy()
    generator = torch.Generator().manual_seed(0)
    first = preprocessor(observation(door_scene(generator, 0.0, torch.tensor([0.6, 0.0, 0.5]))))
    expected = policy.predict_action_chunk(first)[0]
    actions = [policy.select_action(first)[0]]
    for step in range(1, CHUNK):
        turned = preprocessor(observation(door_scene(generator, 0.1 * step, torch.tensor([0.6, 0.0, 0.5]))))
        assert not torch.allclose(policy.door_rotation(turned), policy.door_rotation(first))
        actions.append(policy.select_action(turned)[0])
    torch.testing.assert_close(torch.stack(actions), expected)


def test_queued_steps_fit_no_door_and_give_the_actions_of_the_old_pipeline(monkeypatch):
    """The door is fitted only when a chunk is predicted; the actions of every step, queued or not, are
    exactly those of the pre-processor that fitted it on every step (`objectcentric_door_pose`, as in
    checkpoints saved before), and those of the chunk predicted from the observation that started them."""
    generator = torch.Generator().manual_seed(0)
    # The door turns while it opens: every step sees a different cloud.
    scenes = [observation(door_scene(generator, 0.05 * i, torch.tensor([0.6, 0.0, 0.5]))) for i in range(20)]
    policy, preprocessor, _ = make_policy(n_action_steps=CHUNK)
    fits = []
    monkeypatch.setattr(modeling, "door_rotations", lambda points: fits.append(1) or door_rotations(points))
    actions = [policy.select_action(preprocessor(dict(scene))) for scene in scenes]
    assert len(fits) == math.ceil(len(scenes) / CHUNK)
    monkeypatch.undo()

    old_policy, _, _ = make_policy(n_action_steps=CHUNK)
    steps = list(preprocessor.steps)
    after = next(i for i, step in enumerate(steps) if isinstance(step, PointCloudProcessorStep)) + 1
    old_preprocessor = PolicyProcessorPipeline(
        steps=[*steps[:after], DoorPoseProcessorStep(), *steps[after:]]
    )
    for step, scene in enumerate(scenes):
        assert torch.equal(old_policy.select_action(old_preprocessor(dict(scene))), actions[step])
        start = step - step % CHUNK
        chunk = policy.predict_action_chunk(preprocessor(dict(scenes[start])))
        assert torch.equal(chunk[:, step - start], actions[step])


def test_bfloat16_inference_is_close_to_float32_and_follows_weight_updates():
    policy, preprocessor, _ = make_policy(contact_source="oracle")
    bfloat16, _, _ = make_policy(contact_source="oracle", inference_dtype="bfloat16")
    obs = preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.tensor([0.6, 0.0, 0.5]))))
    chunk = bfloat16.predict_action_chunk(obs)
    assert chunk.dtype == torch.float32
    torch.testing.assert_close(chunk, policy.predict_action_chunk(obs), atol=0.05, rtol=0)
    torch.testing.assert_close(bfloat16.contact_scores(obs), policy.contact_scores(obs), atol=0.05, rtol=0)
    assert bfloat16._bfloat16_weights() is bfloat16._bfloat16_weights()  # cast once
    with torch.no_grad():
        for p in (policy.model.action_head.bias, bfloat16.model.action_head.bias):
            p.add_(1.0)  # as an optimiser step does: the cached bfloat16 weights must follow
    torch.testing.assert_close(
        bfloat16.predict_action_chunk(obs), policy.predict_action_chunk(obs), atol=0.05, rtol=0
    )


@pytest.mark.parametrize("native", [True, False])
def test_emulated_bfloat16_gets_one_warning_naming_the_fix(monkeypatch, caplog, native):
    monkeypatch.setattr(bfloat16, "has_native_bfloat16", lambda device: native)
    policy, preprocessor, _ = make_policy(contact_source="oracle", inference_dtype="bfloat16")
    obs = preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.tensor([0.6, 0.0, 0.5]))))
    with caplog.at_level("WARNING"):
        policy.predict_action_chunk(obs)
        policy.predict_action_chunk(obs)
    warnings = [r.getMessage() for r in caplog.records if "bfloat16" in r.getMessage()]
    assert len(warnings) == (0 if native else 1)
    assert native or "--policy.inference_dtype=float32" in warnings[0]


@pytest.mark.parametrize(
    "overrides",
    [{}, {"contact_point_mode": "argmax"}, {"contact_source": "oracle"}, {"contact_votes": False}],
    ids=["votes_topk_mean", "votes_argmax", "oracle", "paper_pointnet"],
)
def test_predicted_chunk_moves_with_the_scene(overrides):
    """Equivariance (random weights): a rigid motion of the scene about the vertical moves the base-frame chunk
    by exactly that motion, through the real pre-processor (door pose from the cloud) and policy."""
    policy, preprocessor, postprocessor = make_policy(seed=3, **overrides)
    scene = observation(door_scene(torch.Generator().manual_seed(2), 0.2, torch.tensor([0.7, -0.1, 0.45])))
    motion, translation = rot_z(0.9), torch.tensor([-0.25, 0.4, 0.03])
    moved = dict(scene)
    moved[OBS_POINT_CLOUD] = scene[OBS_POINT_CLOUD] @ motion.T + translation
    state_rotation = motion @ rot6d_to_matrix(scene[OBS_STATE][3:9])
    moved[OBS_STATE] = torch.cat(
        [motion @ scene[OBS_STATE][:3] + translation, matrix_to_rot6d(state_rotation), scene[OBS_STATE][9:]]
    )
    chunk = postprocessor(policy.predict_action_chunk(preprocessor(scene)))[0]
    policy.reset()  # another episode: the moved scene must not inherit the first one's tracked p*
    moved_chunk = postprocessor(policy.predict_action_chunk(preprocessor(moved)))[0]

    torch.testing.assert_close(moved_chunk[:, :3], chunk[:, :3] @ motion.T + translation, atol=1e-4, rtol=0)
    torch.testing.assert_close(
        rot6d_to_matrix(moved_chunk[:, 3:9]), motion @ rot6d_to_matrix(chunk[:, 3:9]), atol=1e-4, rtol=0
    )
    torch.testing.assert_close(moved_chunk[:, 9], chunk[:, 9], atol=1e-5, rtol=0)


def test_base_frame_ablation_ignores_the_door_frame():
    policy, preprocessor, _ = make_policy(use_object_frame=False)
    batch = preprocessor(make_batch())
    torch.testing.assert_close(policy.door_rotation(batch), torch.eye(3).expand(4, 3, 3))
    loss, _ = policy.forward(batch)
    loss.backward()
    assert all(p.grad is not None for p in policy.parameters())


def test_temporal_ensembling_predicts_every_step():
    policy, preprocessor, _ = make_policy(n_action_steps=1, temporal_ensemble_coeff=0.01)
    obs = preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.tensor([0.6, 0.0, 0.5]))))
    first = policy.predict_action_chunk(obs)[0, 0]
    torch.testing.assert_close(policy.select_action(obs)[0], first)
    assert policy.select_action(obs).shape == (1, 10)


@pytest.mark.parametrize("tracking", [True, False])
def test_tracked_contact_point_survives_a_hidden_handle(tracking, monkeypatch):
    """With the handle hidden (no confident point) the tracker keeps the last good p*; without it, p* jumps
    to the best panel point. Scores are set by hand: random weights have no notion of a handle."""
    policy, preprocessor, _ = make_policy(seed=4, contact_tracking=tracking)
    scene = door_scene(torch.Generator().manual_seed(5), 0.1, torch.tensor([0.6, 0.0, 0.5]))
    obs = preprocessor(observation(scene))
    visible = torch.where(scene[OBS_CONTACT_LABEL] > 0, 0.0, -9.0)[None]  # log-probabilities
    hidden = torch.full_like(visible, -5.0)
    hidden[0, 0] = -2.0  # a panel point, at probability 0.14
    scores = iter([visible, hidden])
    monkeypatch.setattr(
        policy.contact_estimator, "candidates", lambda evidence: (next(scores), evidence.points)
    )
    seen = policy.predict_action_chunk(obs)
    after = policy.predict_action_chunk(obs)
    assert torch.equal(seen, after) == tracking
    assert (policy.tracked_contact_point is not None) == tracking
    policy.reset()
    assert policy.tracked_contact_point is None


def test_save_and_load_round_trip_gives_identical_outputs(tmp_path):
    policy, preprocessor, postprocessor = make_policy(contact_point_mode="topk_mean")
    policy.train()
    policy.forward(preprocessor(make_batch()))  # moves the batch-norm running statistics off their init
    policy.eval()
    policy.save_pretrained(tmp_path)
    preprocessor.save_pretrained(tmp_path)
    postprocessor.save_pretrained(tmp_path)

    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path)
    loaded_pre = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    loaded_post = PolicyProcessorPipeline.from_pretrained(
        tmp_path,
        config_filename="policy_postprocessor.json",
        to_transition=policy_action_to_transition,
        to_output=transition_to_policy_action,
    )
    assert loaded.config.contact_point_mode == "topk_mean"
    assert torch.isfinite(policy.model.reference_door_height)
    torch.testing.assert_close(loaded.model.reference_door_height, policy.model.reference_door_height)
    assert loaded.config.pointnet_widths == policy.config.pointnet_widths
    obs = observation(door_scene(torch.Generator().manual_seed(5), 0.1, torch.tensor([0.6, 0.1, 0.5])))
    expected = postprocessor(policy.predict_action_chunk(preprocessor(dict(obs))))
    torch.testing.assert_close(loaded_post(loaded.predict_action_chunk(loaded_pre(dict(obs)))), expected)


def unversioned(path) -> None:
    """Drop the checkpoint format from the config.json in `path`, as 0.1.0 saved it."""
    config = json.loads((path / "config.json").read_text())
    del config[formats.FORMAT_FIELD]
    (path / "config.json").write_text(json.dumps(config))


def save_and_load_without(policy: ObjectCentricACTPolicy, field: str, path) -> ObjectCentricACTPolicy:
    """Save `policy`, drop `field` from its config.json (a checkpoint saved before the field existed, and so
    before the checkpoint format), load."""
    policy.save_pretrained(path)
    unversioned(path)
    config = json.loads((path / "config.json").read_text())
    del config[field]
    (path / "config.json").write_text(json.dumps(config))
    return ObjectCentricACTPolicy.from_pretrained(path)


def test_checkpoint_saved_before_the_vote_head_loads_as_trained(tmp_path):
    """A config.json without `contact_votes` (saved before it existed) gets the new default, True; its weights
    have no vote head, so it loads with the paper's PointNet, not a randomly initialised vote head."""
    policy, _, _ = make_policy(contact_votes=False)
    loaded = save_and_load_without(policy, "contact_votes", tmp_path)
    assert not loaded.config.contact_votes and loaded.model.segmentation.vote is None
    batch = make_objectcentric_act_pre_post_processors(policy.config)[0](make_batch())
    torch.testing.assert_close(loaded.predict_contact_point(batch), policy.predict_contact_point(batch))
    with_votes, _, _ = make_policy()
    with_votes.save_pretrained(tmp_path / "votes")
    assert ObjectCentricACTPolicy.from_pretrained(tmp_path / "votes").model.segmentation.vote is not None


def test_reference_door_height_is_the_running_mean_of_training_batches():
    policy, preprocessor, _ = make_policy()
    assert policy.model.reference_door_height.isnan()  # unknown before training
    first, second = preprocessor(make_batch(seed=0)), preprocessor(make_batch(seed=1))

    assert policy.model.reference_door_width.isnan()

    def mean_extent(batch, axis):
        points = batch[OBS_POINT_CLOUD]
        normalized = normalize_cloud(points, door_rotations(points), "box")
        return (normalized[..., axis].amax(dim=1) - normalized[..., axis].amin(dim=1)).mean()

    policy.train()
    policy.forward(first)
    torch.testing.assert_close(policy.model.reference_door_height, mean_extent(first, 2))
    torch.testing.assert_close(policy.model.reference_door_width, mean_extent(first, 1))
    policy.forward(second)
    height, width = (
        mean_extent(first, axis).lerp(mean_extent(second, axis), REFERENCE_MOMENTUM) for axis in (2, 1)
    )
    torch.testing.assert_close(policy.model.reference_door_height, height)
    torch.testing.assert_close(policy.model.reference_door_width, width)
    scene = observation(door_scene(torch.Generator(), 0.0, torch.zeros(3)))
    policy.predict_action_chunk(preprocessor(scaled_door(scene, 2.0)))
    torch.testing.assert_close(policy.model.reference_door_height, height)  # inference leaves them alone
    torch.testing.assert_close(policy.model.reference_door_width, width)


def test_reference_contact_point_is_the_running_mean_of_training_batches():
    """Where the labelled p* lies in the door frame, at the training doors' height (the running mean)."""
    policy, preprocessor, _ = make_policy()
    assert policy.model.reference_contact_point.isnan().all()
    first, second = preprocessor(make_batch(seed=0)), preprocessor(make_batch(seed=1))

    def mean_place(batch, model):
        points = batch[OBS_POINT_CLOUD]
        rotation = door_rotations(points)
        labelled = contact_point_from_labels(points, batch[OBS_CONTACT_LABEL])
        aligned = ((labelled - cloud_centers(points, rotation, "box")).unsqueeze(1) @ rotation.mT).squeeze(1)
        normalized = normalize_cloud(points, rotation, "box")
        factors = height_factors(normalized, model.reference_door_height, model.reference_door_width)
        return (aligned * factors[:, None]).mean(dim=0)

    policy.train()
    policy.forward(first)
    expected = mean_place(first, policy.model)
    torch.testing.assert_close(policy.model.reference_contact_point, expected)
    policy.forward(second)
    expected = expected.lerp(mean_place(second, policy.model), REFERENCE_MOMENTUM)
    torch.testing.assert_close(policy.model.reference_contact_point, expected)
    # Along the panel, the synthetic grasp point (along X the box's middle lies between the panel and the bar).
    assert (expected[1:] - HANDLE_GRASP[1:]).norm() < 0.03


def trained_prior_policy(radius: float | None = 0.08, **overrides):
    """A policy whose reference height and contact point are set (one training batch), in eval mode."""
    policy, preprocessor, _ = make_policy(seed=5, contact_prior_radius=radius, **overrides)
    batch = preprocessor(make_batch())
    policy.train()
    policy.forward(batch)
    policy.eval()
    return policy, batch


@pytest.mark.parametrize("radius", [0.08, None])
def test_contact_prior_leaves_out_confident_points_far_from_the_training_contact(radius):
    """The most confident point, the farthest from where p* lay in training, is p* without the prior; with
    it, p* is the most confident point within `contact_prior_radius` of that place (points on the panel
    included: `contact_min_standoff` off)."""
    policy, batch = trained_prior_policy(radius, contact_min_standoff=None)
    points = batch[OBS_POINT_CLOUD]
    rotation = policy.door_rotation(batch)
    normalized = policy._normalize(points, rotation)
    factors = height_factors(
        normalized, policy.model.reference_door_height, policy.model.reference_door_width
    )
    cut = cut_extents(
        normalized, factors, policy.model.reference_door_height, policy.model.reference_door_width
    )
    if radius is None:  # no reference kept: the batch's own labelled p*
        labelled = contact_point_from_labels(points, batch[OBS_CONTACT_LABEL])
        place = ((labelled - cloud_centers(points, rotation, "box")).unsqueeze(1) @ rotation.mT) * factors[
            :, None, None
        ]
    else:
        place = policy.model.reference_contact_point
    # Along each axis the place is known to within what the cloud lacks of a whole door (`cut_extents`).
    distance = ((normalized * factors[:, None, None] - place).abs() - cut[:, None]).clamp_min(0).norm(dim=-1)
    far = distance.argmax(dim=1)
    scores = torch.full(points.shape[:2], -5.0).scatter(1, far[:, None], -0.01)
    scores = scores - 0.1 * distance  # among the others, the nearest is the most confident
    gated, candidates = policy.contact_estimator.candidates(
        ContactEvidence(points, normalized, rotation, scores)
    )
    chosen = contact_point_from_scores(candidates, gated, "argmax", 1)
    expected = far if radius is None else scores.masked_fill(distance > radius, -torch.inf).argmax(dim=1)
    torch.testing.assert_close(chosen, points[torch.arange(4), expected])
    assert radius is None or (distance[torch.arange(4), expected] <= radius).all()


def test_contact_prior_gives_its_place_when_no_candidate_is_near_it():
    policy, batch = trained_prior_policy()
    policy.model.reference_contact_point.copy_(torch.tensor([1.0, 0.0, 0.0]))  # 1 m in front of every door
    points = batch[OBS_POINT_CLOUD]
    rotation = policy.door_rotation(batch)
    normalized = policy._normalize(points, rotation)
    evidence = ContactEvidence(points, normalized, rotation, torch.zeros(points.shape[:2]))
    scores, candidates = policy.contact_estimator.candidates(evidence)
    torch.testing.assert_close(candidates, candidates[:, :1].expand_as(candidates))  # one place per cloud
    place = (candidates[:, 0] - cloud_centers(points, rotation, "box")).unsqueeze(1) @ rotation.mT
    factors = height_factors(
        normalized, policy.model.reference_door_height, policy.model.reference_door_width
    )
    torch.testing.assert_close(
        place.squeeze(1) * factors[:, None], torch.tensor([[1.0, 0.0, 0.0]]).expand(4, 3)
    )
    assert torch.equal(
        scores.isfinite(), policy.contact_estimator.out_of_panel(normalized)
    )  # the prior leaves none out


def door_cut(top: float = 0.0, bottom: float = 0.0, hinge_side: float = 0.0) -> dict[str, torch.Tensor]:
    """A batch of one door with its panel's `top`, `bottom` and `hinge_side` [m] outside the image (a camera
    close to the door, or low and looking up): the points there dropped and the cloud refilled with repeats of
    the rest, as the env fills it."""
    scene = door_scene(torch.Generator().manual_seed(7), 0.0, torch.tensor([0.6, 0.0, 0.5]))
    points = scene[OBS_POINT_CLOUD]  # the door turned to face the robot: its hinge side at base y > 0
    seen = (
        (points[:, 2] <= 0.9 - top) & (points[:, 2] >= 0.1 + bottom) & (points[:, 1] <= 0.2275 - hinge_side)
    )
    keep = torch.nonzero(seen).squeeze(1)
    keep = keep[torch.arange(NUM_POINTS) % len(keep)]
    return {key: scene[key][keep][None] for key in (OBS_POINT_CLOUD, OBS_CONTACT_LABEL)}


def prior_error(policy: ObjectCentricACTPolicy, batch: dict[str, torch.Tensor]) -> float:
    """How far [m] p* lies from the labelled contact point when the PointNet marks the labelled points, with
    the contact prior applied."""
    points, labels = batch[OBS_POINT_CLOUD], batch[OBS_CONTACT_LABEL]
    rotation = door_rotations(points)
    normalized = policy._normalize(points, rotation)
    scores, candidates = policy.contact_estimator.candidates(
        ContactEvidence(points, normalized, rotation, labels - 5.0)
    )
    p_star = contact_point_from_scores(candidates, scores, "topk_mean", 8)
    return (p_star - contact_point_from_labels(points, labels)).norm().item()


@pytest.mark.parametrize("with_width", [True, False])
def test_contact_prior_keeps_the_handle_of_a_door_cut_at_the_image_edge(with_width):
    """Cut 0.2 m at the top, the cloud's box centre lies 0.1 m below the door's, and its height reads the door
    as 1.33x too small; sized by its width and with the cut allowed for, the handle stays a candidate. Sized
    by its height alone (a checkpoint saved before the reference width), the prior left the handle out."""
    policy, _ = trained_prior_policy()
    if not with_width:
        policy.model.reference_door_width = None
    error = prior_error(policy, door_cut(top=0.2))
    assert (error < 0.01) if with_width else (error > 0.05)


@pytest.mark.parametrize("max_door_scale", [1.25, None])
def test_contact_prior_keeps_the_handle_of_a_door_cut_along_both_axes(max_door_scale):
    """Cut 0.2 m at the bottom and 0.1 m on the hinge side (a low camera looking up), neither extent is whole
    and the door reads 1.29x too small: the prior's place lies 12 cm from the handle and leaves it out. Read at
    the other sizes the cuts allow, the handle is a candidate again; with the first reading only, p* is the
    place."""
    policy, _ = trained_prior_policy()
    policy.config.contact_prior_max_door_scale = max_door_scale
    error = prior_error(policy, door_cut(bottom=0.2, hinge_side=0.1))
    assert (error < 0.01) if max_door_scale else (error > 0.1)


def test_contact_prior_reads_other_sizes_only_when_no_candidate_fits():
    """While the handle's points fit the size read, a confident point that only a door read 1.25x larger
    would bring near the prior's place stays left out."""
    policy, batch = trained_prior_policy()
    points, labels = batch[OBS_POINT_CLOUD], batch[OBS_CONTACT_LABEL]
    rotation = door_rotations(points)
    normalized = policy._normalize(points, rotation)
    factors = height_factors(
        normalized, policy.model.reference_door_height, policy.model.reference_door_width
    )
    near_prior = policy.contact_estimator.near_prior
    larger = near_prior(normalized, normalized, factors / 1.25) & ~near_prior(normalized, normalized, factors)
    assert larger.any(dim=1).all()
    spurious = larger.float().argmax(dim=1)
    scores = (labels - 5.0).scatter(1, spurious[:, None], 0.0)  # the most confident point
    gated, _ = policy.contact_estimator.candidates(ContactEvidence(points, normalized, rotation, scores))
    assert gated[torch.arange(len(spurious)), spurious].isneginf().all()
    assert gated[labels.bool()].isfinite().all()


@pytest.mark.parametrize("radius", [0.08, None])
def test_points_on_the_panel_are_no_candidates_while_the_handle_is_seen(radius):
    """Points on the panel's plane made the most confident are left out, with or without the prior, and p*
    stays on the handle; with no point standing out of the plane (the handle hidden), every point is one."""
    policy, batch = trained_prior_policy(radius)
    points, labels = batch[OBS_POINT_CLOUD], batch[OBS_CONTACT_LABEL]
    rotation = door_rotations(points)
    normalized = policy._normalize(points, rotation)
    depth = normalized[..., 0]
    on_panel = (depth - depth.median(dim=1, keepdim=True).values).abs() < policy.config.contact_min_standoff
    handle_grasp = contact_point_from_labels(points, labels)
    near = (points - handle_grasp[:, None]).norm(
        dim=-1
    ) < 0.1  # panel points behind the handle, within the prior
    panel = (on_panel & near).float().argmax(dim=1)
    assert on_panel[torch.arange(4), panel].all() and near[torch.arange(4), panel].all()
    scores = (labels - 5.0).scatter(1, panel[:, None], 0.0)
    gated, candidates = policy.contact_estimator.candidates(
        ContactEvidence(points, normalized, rotation, scores)
    )
    assert gated[on_panel].isneginf().all()
    p_star = contact_point_from_scores(candidates, gated, "topk_mean", 8)
    assert (p_star - handle_grasp).norm(dim=-1).max() < 0.01

    flat = normalized.clone()  # the handle hidden: every point on the panel's plane
    flat[..., 0] = depth.median(dim=1, keepdim=True).values
    assert policy.contact_estimator.out_of_panel(flat).all()


def test_checkpoint_saved_before_the_contact_prior_loads_without_it(tmp_path):
    policy, preprocessor, _ = make_policy(contact_prior_radius=None)
    loaded = save_and_load_without(policy, "contact_prior_radius", tmp_path)
    assert loaded.config.contact_prior_radius is None and loaded.model.reference_contact_point is None
    batch = preprocessor(make_batch())
    torch.testing.assert_close(loaded.predict_contact_point(batch), policy.predict_contact_point(batch))


def test_checkpoint_saved_before_the_reference_width_sizes_doors_by_height(tmp_path):
    policy, batch = trained_prior_policy()
    policy.save_pretrained(tmp_path)
    weights = load_file(tmp_path / "model.safetensors")
    del weights[formats.REFERENCE_WIDTH]
    save_file(weights, tmp_path / "model.safetensors")
    unversioned(tmp_path)  # saved before the reference existed: before the checkpoint format
    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path)
    assert loaded.model.reference_door_width is None
    policy.model.reference_door_width = None
    cut = door_cut(top=0.2)
    for sample in (batch, cut | {OBS_STATE: batch[OBS_STATE][:1]}):
        torch.testing.assert_close(loaded.predict_contact_point(sample), policy.predict_contact_point(sample))


def certain_handle(policy: ObjectCentricACTPolicy, monkeypatch, vote_shift: float = 0.0) -> None:
    """Replace the PointNet's scores by a certain handle: the points in front of the panel (door X > 0 in the
    normalised cloud) at probability 0.9, the rest at 0.01; the points move `vote_shift` [m] along the door's
    Y to their votes (a vote head thrown off along the bar)."""
    estimator = policy.contact_estimator
    original = estimator.candidates

    def candidates(evidence):
        scores = torch.where(evidence.normalized[..., 0] > 0, math.log(0.9), math.log(0.01))
        return original(dataclasses.replace(evidence, scores=scores))

    monkeypatch.setattr(estimator, "candidates", candidates)
    shift = torch.tensor([0.0, vote_shift, 0.0])
    monkeypatch.setattr(
        estimator, "voted_points", lambda evidence: evidence.points + (shift @ evidence.rotation).unsqueeze(1)
    )


def handle_extents(batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """Lowest and highest door-frame coordinates (B, 3) of each cloud's handle points (`certain_handle`)."""
    points = batch[OBS_POINT_CLOUD]
    rotation = door_rotations(points)
    handle = normalize_cloud(points, rotation, "box")[..., 0] > 0
    return masked_extents(points @ rotation.mT, handle)


def test_reference_contact_extent_is_the_running_mean_over_whole_training_clouds(monkeypatch):
    """Half the extent of the confident points along each door axis, averaged like the other references;
    clouds the augmentations changed (an occluded handle looks shorter) are left out."""
    policy, preprocessor, _ = make_policy(
        contact_prior_radius=None,
        door_cut_probability=0.0,
        occlusion_probability=0.0,
        sparse_cloud_probability=0.0,
    )
    certain_handle(policy, monkeypatch)
    first, second = preprocessor(make_batch(seed=0)), preprocessor(make_batch(seed=1))
    assert policy.model.reference_contact_extent.isnan().all()
    half = [(high - low).mean(dim=0) / 2 for low, high in (handle_extents(first), handle_extents(second))]
    policy.train()
    policy.forward(first)
    torch.testing.assert_close(policy.model.reference_contact_extent, half[0])
    policy.forward(second)
    expected = half[0].lerp(half[1], REFERENCE_MOMENTUM)
    torch.testing.assert_close(policy.model.reference_contact_extent, expected)
    assert 0.06 < expected[1] < 0.09  # along the 12 cm bar (its points scattered by 1 cm)

    occluded, preprocessor, _ = make_policy(contact_prior_radius=None, occlusion_probability=1.0)
    certain_handle(occluded, monkeypatch)
    occluded.train()
    occluded.forward(first)
    assert occluded.model.reference_contact_extent.isnan().all()


def test_contact_extent_bound_keeps_p_star_on_a_bar_seen_whole_when_the_votes_overshoot(monkeypatch):
    """Votes 5 cm along the bar (as a new view gave) move p* 5 cm along it. With the bar in view end to end,
    the bound puts p* back on the bar's middle: within what its points reach past the reference half extent;
    across the bar it changes nothing."""
    policy, batch = trained_prior_policy()
    certain_handle(policy, monkeypatch, vote_shift=0.05)
    low, high = handle_extents(batch)
    half, middle = (high - low) / 2, (high + low) / 2
    reference = half[:, 1].min()
    rotation = door_rotations(batch[OBS_POINT_CLOUD])

    def door_frame(point):
        return (point.unsqueeze(1) @ rotation.mT).squeeze(1)

    policy.model.reference_contact_extent.copy_(torch.tensor([0.01, reference, 0.01]))
    bounded = door_frame(policy.predict_contact_point(batch))
    policy.model.reference_contact_extent.fill_(float("nan"))  # no reference: the votes as they are
    voted = door_frame(policy.predict_contact_point(batch))
    assert ((voted[:, 1] - middle[:, 1]).abs() > 0.03).all()
    assert ((bounded[:, 1] - middle[:, 1]).abs() <= half[:, 1] - reference + 1e-6).all()
    torch.testing.assert_close(bounded[:, [0, 2]], voted[:, [0, 2]])


def test_checkpoint_saved_before_the_contact_extent_loads_without_the_bound(tmp_path, monkeypatch):
    policy, batch = trained_prior_policy()
    policy.model.reference_contact_extent.fill_(0.01)  # a bound that moves p*
    policy.save_pretrained(tmp_path)
    weights = load_file(tmp_path / "model.safetensors")
    del weights[formats.REFERENCE_EXTENT]
    save_file(weights, tmp_path / "model.safetensors")
    unversioned(tmp_path)  # saved before the reference existed: before the checkpoint format
    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path)
    for model in (policy, loaded):
        certain_handle(model, monkeypatch, vote_shift=0.05)
    assert not loaded.config.contact_extent_bound and loaded.model.reference_contact_extent is None
    bounded = policy.predict_contact_point(batch)
    policy.model.reference_contact_extent = None
    torch.testing.assert_close(loaded.predict_contact_point(batch), policy.predict_contact_point(batch))
    assert not torch.allclose(bounded, policy.predict_contact_point(batch))


def scaled_door(scene: dict[str, torch.Tensor], scale: float) -> dict[str, torch.Tensor]:
    """The scene's door `scale` times larger about its labelled contact point (which stays where it is)."""
    points, labels = scene[OBS_POINT_CLOUD], scene[OBS_CONTACT_LABEL]
    contact = contact_point_from_labels(points[None], labels[None])
    return scene | {OBS_POINT_CLOUD: contact + scale * (points - contact)}


def frame_held_policy(monkeypatch, **overrides):
    """An oracle-contact policy after one training step (its reference height set), a door scene, and the
    door frame fitted on that scene, held for every later batch: variants of the scene's cloud then reach
    the encoders with the same contact point, frame and state."""
    policy, preprocessor, _ = make_policy(contact_source="oracle", **overrides)
    policy.train()
    policy.forward(preprocessor(make_batch()))
    scene = observation(door_scene(torch.Generator().manual_seed(3), 0.2, torch.tensor([0.6, 0.1, 0.5])))
    rotation = policy.door_rotation(preprocessor(dict(scene)))
    monkeypatch.setattr(policy, "door_rotation", lambda batch: rotation)
    return policy, preprocessor, scene, rotation


@pytest.mark.parametrize("scale_invariant", [True, False])
def test_a_larger_door_gives_the_same_chunk(scale_invariant, monkeypatch):
    """With `scale_invariant_cloud` the encoder sees a door 1.3x the training doors' size as one of their
    size, so with the same contact point, door frame and state the chunk is the same; without it, it is not.
    (The door-frame fit, tested on its own, turns by 0.6 deg on this thick synthetic panel scaled up, so R
    is held at the fit of the original door.)"""
    policy, preprocessor, scene, _ = frame_held_policy(monkeypatch, scale_invariant_cloud=scale_invariant)
    chunk, larger = (policy.predict_action_chunk(preprocessor(scaled_door(scene, s))) for s in (1.0, 1.3))
    if scale_invariant:
        torch.testing.assert_close(larger, chunk, atol=1e-5, rtol=0)
    else:
        assert (larger - chunk).abs().max() > 1e-3


def test_checkpoint_saved_before_the_reference_height_loads_with_its_cloud_in_metres(tmp_path):
    policy, preprocessor, _ = make_policy(scale_invariant_cloud=False)
    loaded = save_and_load_without(policy, "scale_invariant_cloud", tmp_path)
    assert not loaded.config.scale_invariant_cloud and loaded.model.reference_door_height is None
    scene = observation(door_scene(torch.Generator(), 0.1, torch.tensor([0.6, 0.1, 0.5])))
    batch = preprocessor(scaled_door(scene, 1.2))
    torch.testing.assert_close(loaded.predict_action_chunk(batch), policy.predict_action_chunk(batch))


def test_checkpoint_saved_before_cloud_center_loads_with_the_centroid(tmp_path):
    policy, preprocessor, _ = make_policy(cloud_center="centroid")
    loaded = save_and_load_without(policy, "cloud_center", tmp_path)
    assert loaded.config.cloud_center == "centroid"
    batch = preprocessor(make_batch())
    torch.testing.assert_close(loaded.predict_action_chunk(batch), policy.predict_action_chunk(batch))
    boxed, _, _ = make_policy()
    boxed.save_pretrained(tmp_path / "box")
    assert ObjectCentricACTPolicy.from_pretrained(tmp_path / "box").config.cloud_center == "box"


def denser(scene: dict[str, torch.Tensor], rotation: torch.Tensor, on_top: bool, copies: int = 64) -> dict:
    """The scene's door with `copies` of its unlabelled points replaced by copies of the highest (`on_top`)
    or lowest others: one surface, its points denser on top or at the bottom (as two cameras see it)."""
    points, labels = scene[OBS_POINT_CLOUD].clone(), scene[OBS_CONTACT_LABEL]
    height = (points @ rotation[0].T)[:, 2]
    free = torch.nonzero(labels == 0).squeeze(1)
    kept, replaced = free[:-copies], free[-copies:]
    points[replaced] = points[kept[height[kept].argsort(descending=on_top)[:copies]]]
    return scene | {OBS_POINT_CLOUD: points}


@pytest.mark.parametrize("center", ["box", "centroid"])
def test_the_chunk_does_not_follow_where_the_pixels_fall_on_the_door(center, monkeypatch):
    """Centred on its box, the door cloud the encoder sees does not change when more of its points fall on
    one part of the door (the encoders max-pool over points, so copies add nothing): the same chunk for the
    same contact point, frame and state. Centred on its centroid, the chunk changes."""
    policy, preprocessor, scene, rotation = frame_held_policy(monkeypatch, cloud_center=center)
    top, bottom = (
        policy.predict_action_chunk(preprocessor(denser(scene, rotation, t))) for t in (True, False)
    )
    if center == "box":
        torch.testing.assert_close(top, bottom, atol=1e-5, rtol=0)
    else:
        assert (top - bottom).abs().max() > 1e-3


def test_contact_points_from_labels_and_scores():
    points = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [5.0, 5.0, 5.0]]])
    labels = torch.tensor([[0.0, 1.0, 1.0, 0.0]])
    torch.testing.assert_close(contact_point_from_labels(points, labels), torch.tensor([[0.5, 1.0, 0.0]]))
    scores = torch.log(torch.tensor([[0.1, 0.6, 0.3, 0.0001]]))
    torch.testing.assert_close(contact_point_from_scores(points, scores, "argmax", 1), points[:, 1])
    topk = contact_point_from_scores(points, scores, "topk_mean", 2)
    torch.testing.assert_close(topk, torch.tensor([[(0.6 * 1.0) / 0.9, (0.3 * 2.0) / 0.9, 0.0]]))


def test_config_defaults_are_the_papers():
    config = ObjectCentricACTConfig(device="cpu")
    assert (config.chunk_size, config.n_action_steps, config.dim_model, config.n_heads) == (100, 100, 512, 8)
    assert (config.n_encoder_layers, config.n_decoder_layers, config.latent_dim) == (4, 1, 32)
    assert config.pointnet_widths == (64, 128, 512, 2048) and config.dp3_out_channels == 64
    assert (config.kl_weight, config.feature_transform_reg_weight, config.optimizer_lr) == (10.0, 0.001, 1e-5)
    assert config.action_delta_indices == list(range(100))
    assert config.observation_delta_indices is None and config.reward_delta_indices is None
    assert config.type == "objectcentric_act"


def test_scheduler_preset_is_constant_by_default_and_cosine_when_asked():
    assert make_config().get_scheduler_preset() is None
    policy = ObjectCentricACTPolicy(
        make_config(
            scheduler_decay_steps=10, scheduler_warmup_steps=2, optimizer_lr=1e-3, scheduler_decay_lr=1e-5
        )
    )
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-3)
    scheduler = policy.config.get_scheduler_preset().build(optimizer, num_training_steps=10)
    rates = []
    for _ in range(12):
        rates.append([group["lr"] for group in optimizer.param_groups])
        optimizer.step()
        scheduler.step()
    # Warm-up to about the peak, then a decay to the floor; both groups (CVAE, PointNet) scale together.
    assert rates[0][0] < rates[1][0] and 0.9e-3 < max(r[0] for r in rates) <= 1e-3
    assert rates[11][0] == pytest.approx(1e-5)
    for cvae, pointnet in rates:
        assert pointnet / cvae == pytest.approx(policy.config.optimizer_lr_segmentation / 1e-3)


def test_missing_point_cloud_is_a_clear_error():
    features = make_config().input_features
    del features[OBS_POINT_CLOUD]
    with pytest.raises(ValueError, match=r"observation\.point_cloud"):
        ObjectCentricACTPolicy(make_config(input_features=features))


def test_missing_state_is_a_clear_error():
    features = make_config().input_features
    del features[OBS_STATE]
    with pytest.raises(ValueError, match=r"observation\.state"):
        ObjectCentricACTPolicy(make_config(input_features=features))


def test_wrong_action_dimension_is_a_clear_error():
    config = make_config(output_features={ACTION: PolicyFeature(FeatureType.ACTION, (7,))})
    with pytest.raises(ValueError, match=r"'action' must have shape \(10,\).*got \(7,\)"):
        ObjectCentricACTPolicy(config)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"contact_source": "gt"}, "contact_source"),
        ({"contact_point_mode": "mean"}, "contact_point_mode"),
        ({"contact_confidence": 1.0}, "contact_confidence"),
        ({"tracking_grasp_width": 0.0}, "tracking_grasp_width"),
        ({"tracking_attach_radius": -0.1}, "tracking_attach_radius"),
        (
            {"tracking_empty_width": 0.03, "tracking_grasp_width": 0.03},
            r"tracking_empty_width. must be in \[0, tracking_grasp_width\)",
        ),
        ({"tracking_empty_width": -0.01}, "tracking_empty_width"),
        ({"n_action_steps": CHUNK + 1}, "n_action_steps"),
        ({"door_cut_probability": -0.5}, "door_cut_probability"),
        ({"door_cut_max_fraction": 1.0}, "door_cut_max_fraction"),
        ({"occlusion_probability": 1.5}, "occlusion_probability"),
        ({"occlusion_radius": (0.08, 0.03)}, "occlusion_radius"),
        ({"sparse_cloud_probability": -0.1}, "sparse_cloud_probability"),
        ({"sparse_cloud_min_fraction": 0.0}, "sparse_cloud_min_fraction"),
        ({"vote_radius": -0.1}, "vote_radius"),
        ({"contact_prior_max_door_scale": 0.9}, "contact_prior_max_door_scale"),
        ({"contact_min_standoff": 0.0}, "contact_min_standoff"),
        ({"vote_axes": "yy"}, "vote_axes"),
        ({"vote_axes": "w"}, "vote_axes"),
        ({"crop_box": [[0.0, 0.0, 0.0]]}, "crop_box"),
        ({"scheduler_decay_steps": 10, "scheduler_warmup_steps": 10}, "scheduler_warmup_steps"),
    ],
)
def test_bad_config_values_are_rejected(overrides, match):
    with pytest.raises(ValueError, match=match):
        make_config(**overrides)


def test_nan_points_are_rejected_by_the_preprocessor():
    _, preprocessor, _ = make_policy()
    obs = observation(door_scene(torch.Generator(), 0.0, torch.tensor([0.6, 0.0, 0.5])))
    obs[OBS_POINT_CLOUD][3, 1] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        preprocessor(obs)


def test_missing_labels_are_a_clear_error():
    policy, preprocessor, _ = make_policy(contact_source="oracle")
    obs = preprocessor(observation(door_scene(torch.Generator(), 0.0, torch.tensor([0.6, 0.0, 0.5]))))
    without_labels = {k: v for k, v in obs.items() if k != OBS_CONTACT_LABEL}
    with pytest.raises(ValueError, match=r"observation\.contact_label"):
        policy.predict_action_chunk(without_labels)


def test_checkpoints_save_the_current_format_and_load_strictly(tmp_path):
    """A new checkpoint names the current format and must hold every buffer its config implies; one without
    a reference its config implies is refused, naming the key, instead of loading a NaN reference."""
    policy, batch = trained_prior_policy()
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved[formats.FORMAT_FIELD] == formats.CHECKPOINT_FORMAT
    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path)
    assert loaded.config.checkpoint_format == formats.CHECKPOINT_FORMAT
    torch.testing.assert_close(loaded.predict_contact_point(batch), policy.predict_contact_point(batch))
    weights = load_file(tmp_path / "model.safetensors")
    del weights[formats.REFERENCE_CONTACT]
    save_file(weights, tmp_path / "model.safetensors")
    with pytest.raises(ValueError, match=formats.REFERENCE_CONTACT):
        ObjectCentricACTPolicy.from_pretrained(tmp_path)


def test_an_unversioned_checkpoint_stays_unversioned_when_saved_again(tmp_path):
    """What a 0.1.0 checkpoint lacks (here the reference door width) no setting says, so saved again it keeps
    format 0, and loads again as it did."""
    policy, batch = trained_prior_policy()
    policy.save_pretrained(tmp_path / "old")
    weights = load_file(tmp_path / "old" / "model.safetensors")
    del weights[formats.REFERENCE_WIDTH]
    save_file(weights, tmp_path / "old" / "model.safetensors")
    unversioned(tmp_path / "old")
    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path / "old")
    assert loaded.config.checkpoint_format == 0 and loaded.model.reference_door_width is None
    loaded.save_pretrained(tmp_path / "again")
    assert json.loads((tmp_path / "again" / "config.json").read_text())[formats.FORMAT_FIELD] == 0
    again = ObjectCentricACTPolicy.from_pretrained(tmp_path / "again")
    assert again.model.reference_door_width is None
    torch.testing.assert_close(again.predict_contact_point(batch), loaded.predict_contact_point(batch))


@pytest.mark.parametrize(
    ("drop", "expected"),
    [
        ("cloud_center", {"cloud_center": "centroid"}),
        (formats.VOTE_WEIGHT, {"contact_votes": False}),
        (formats.REFERENCE_HEIGHT, {"scale_invariant_cloud": False}),
        (formats.REFERENCE_CONTACT, {"contact_prior_radius": None}),
        (formats.REFERENCE_EXTENT, {"contact_extent_bound": False}),
        (formats.REFERENCE_WIDTH, {}),
        (None, {}),
    ],
)
def test_upgrade_reads_an_unversioned_checkpoint_feature_by_feature(drop, expected):
    """Format 0: each field the config lacks and each weight missing turns off the feature it belongs to (and
    nothing else); the current format needs nothing, whatever its files hold."""
    config = make_config()
    keys = {formats.VOTE_WEIGHT, formats.REFERENCE_HEIGHT, formats.REFERENCE_WIDTH, formats.REFERENCE_CONTACT}
    keys |= {formats.REFERENCE_EXTENT}
    saved = {"cloud_center": "box"}
    saved.pop(drop, None)
    found = formats.upgrade(saved, keys - {drop}, config)
    assert found.format == 0
    assert {field: value for field, (value, _) in found.settings.items()} == expected
    assert found.without_width == (drop == formats.REFERENCE_WIDTH)
    current = formats.upgrade({formats.FORMAT_FIELD: formats.CHECKPOINT_FORMAT}, set(), config)
    assert current.settings == {} and not current.without_width


@pytest.mark.parametrize("version", [formats.CHECKPOINT_FORMAT + 1, -1, "1"])
def test_a_checkpoint_format_this_code_does_not_read_is_refused(version):
    with pytest.raises(ValueError, match="checkpoint_format"):
        formats.upgrade({formats.FORMAT_FIELD: version}, set(), make_config())
    if isinstance(version, int):
        with pytest.raises(ValueError, match="checkpoint_format"):
            make_config(checkpoint_format=version)
