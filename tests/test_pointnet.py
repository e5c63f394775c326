"""Tests of the PointNet contact segmentation network and its feature-transform regulariser."""

import pytest
import torch

from lerobot_objectcentric.models.pointnet import PointNetSegmentation, feature_transform_regularizer

SMALL = {"widths": (16, 32, 64, 128), "head_widths": (64, 32, 16)}


def make_net(**overrides) -> PointNetSegmentation:
    torch.manual_seed(0)
    net = PointNetSegmentation(**(SMALL | overrides))
    # Non-trivial T-Nets (they start at the identity).
    for tnet in (net.input_tnet, net.feature_tnet):
        torch.nn.init.normal_(tnet.output.weight, std=0.05)
    return net.eval()


def test_output_shapes_and_log_probabilities():
    net = make_net()
    log_probs, transform, votes = net(torch.randn(3, 200, 3))
    assert log_probs.shape == (3, 200, 2)
    assert transform.shape == (3, 16, 16)
    assert votes is None
    torch.testing.assert_close(log_probs.exp().sum(-1), torch.ones(3, 200))


def test_paper_widths_build():
    net = PointNetSegmentation()
    assert net.global_layers[-3].out_features == 2048
    assert net.head[0][0].in_features == 64 + 2048


def test_per_point_outputs_follow_a_permutation_of_the_points():
    net = make_net()
    points = torch.randn(2, 100, 3)
    order = torch.randperm(100)
    log_probs, _, _ = net(points)
    permuted, _, _ = net(points[:, order])
    torch.testing.assert_close(permuted, log_probs[:, order], atol=1e-5, rtol=1e-5)


def test_input_is_normalised_to_the_unit_sphere():
    """Translating and scaling a cloud does not change the segmentation."""
    net = make_net()
    points = torch.randn(2, 100, 3)
    log_probs, _, _ = net(points)
    moved, _, _ = net(3.7 * points + torch.tensor([1.0, -2.0, 0.5]))
    torch.testing.assert_close(moved, log_probs, atol=1e-4, rtol=1e-4)
    unit = PointNetSegmentation.normalize_to_unit_sphere(5 * points + 2)
    torch.testing.assert_close(unit.mean(dim=1), torch.zeros(2, 3), atol=1e-5, rtol=0)
    torch.testing.assert_close(unit.norm(dim=-1).amax(dim=1), torch.ones(2))


def test_without_input_transform():
    net = PointNetSegmentation(**SMALL, input_transform=False)
    assert net.input_tnet is None
    assert net(torch.randn(2, 50, 3))[0].shape == (2, 50, 2)


def test_scores_of_a_cloud_do_not_depend_on_the_rest_of_the_batch():
    net = make_net().train()
    clouds = torch.randn(3, 80, 3)
    torch.testing.assert_close(net(clouds)[0][:1], net(clouds[:1])[0], atol=1e-5, rtol=1e-5)


def test_transforms_start_at_the_identity():
    net = PointNetSegmentation(**SMALL).eval()
    _, transform, _ = net(torch.randn(2, 50, 3))
    torch.testing.assert_close(transform, torch.eye(16).expand(2, 16, 16))


def test_regularizer_is_zero_for_orthogonal_transforms_and_positive_otherwise():
    orthogonal = torch.linalg.qr(torch.randn(3, 8, 8))[0]
    assert feature_transform_regularizer(orthogonal) < 1e-10
    scaled = 2 * torch.eye(8).expand(3, 8, 8)
    # ||I - 4 I||_F^2 = 9 * 8
    torch.testing.assert_close(feature_transform_regularizer(scaled), torch.tensor(72.0))


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        PointNetSegmentation(**SMALL)(torch.randn(2, 50, 4))
    with pytest.raises(ValueError, match="widths"):
        PointNetSegmentation(widths=(16, 32))


def test_head_computes_the_global_term_once_as_the_concatenated_head_would():
    """The head's first layer is applied to [local, global] split in two (the global term once per cloud):
    the same function as the head on the N concatenated copies."""
    torch.manual_seed(0)
    net = PointNetSegmentation(widths=(16, 32, 64, 128), head_widths=(64, 32, 16))
    points = torch.randn(2, 100, 3)
    x = net.normalize_to_unit_sphere(points)
    x = torch.bmm(x, net.input_tnet(x))
    local = net.local_layer(x)
    local = torch.bmm(local, net.feature_tnet(local))
    global_feature = net.global_layers(local).amax(dim=1, keepdim=True)
    per_point = torch.cat([local, global_feature.expand(-1, points.shape[1], -1)], dim=-1)
    expected = torch.log_softmax(net.head(per_point), dim=-1)
    torch.testing.assert_close(net(points)[0], expected, atol=1e-5, rtol=0)


def test_votes_move_and_scale_with_the_cloud():
    """Votes are points of the input's frame: translating and scaling the cloud moves them the same way."""
    net = make_net(vote_head=True)
    torch.nn.init.normal_(net.vote.weight, std=0.5)
    points = torch.randn(2, 100, 3)
    log_probs, _, votes = net(points)
    assert votes.shape == (2, 100, 3)
    shift, scale = torch.tensor([1.0, -2.0, 0.5]), 3.7
    moved_log_probs, _, moved = net(scale * points + shift)
    torch.testing.assert_close(moved, scale * votes + shift, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(moved_log_probs, log_probs, atol=1e-4, rtol=1e-4)
    order = torch.randperm(100)
    torch.testing.assert_close(net(points[:, order])[2], votes[:, order], atol=1e-5, rtol=1e-5)
