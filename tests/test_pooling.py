"""Tests of the max-pooling of a per-point ReLU MLP (PointNet's and the DP3 encoder's symmetric function)."""

import copy

import pytest
import torch
from torch import nn

from lerobot_objectcentric.models.pooling import relu_mlp_max_pool


def make_mlp() -> nn.Sequential:
    torch.manual_seed(0)
    return nn.Sequential(
        nn.Linear(3, 16), nn.LayerNorm(16), nn.ReLU(), nn.Linear(16, 32), nn.LayerNorm(32), nn.ReLU()
    )


def weight_gradients(
    pool, mlp: nn.Sequential, points: torch.Tensor
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    mlp = copy.deepcopy(mlp)
    pooled = pool(mlp, points)
    (pooled * torch.linspace(-1, 1, pooled.shape[-1])).sum().backward()
    return pooled.detach(), [p.grad for p in mlp.parameters()]


def amax_pool(mlp: nn.Sequential, points: torch.Tensor) -> torch.Tensor:
    return torch.amax(mlp(points), dim=1)


@pytest.mark.parametrize("keepdim", [False, True])
@pytest.mark.parametrize("grad", [True, False])
def test_values_are_the_max_of_the_mlp_bit_for_bit(keepdim, grad):
    """With a gradient (training) and without one (inference), which pool by different kernels."""
    mlp, points = make_mlp(), torch.randn(4, 300, 3)
    with torch.set_grad_enabled(grad):
        pooled = relu_mlp_max_pool(mlp, points, keepdim=keepdim)
    assert pooled.shape == ((4, 1, 32) if keepdim else (4, 32))
    assert pooled.requires_grad == grad
    assert torch.equal(pooled, torch.amax(mlp(points), dim=1, keepdim=keepdim))


def test_weight_gradients_are_those_of_amax():
    mlp, points = make_mlp(), torch.randn(4, 300, 3)
    pooled, gradients = weight_gradients(relu_mlp_max_pool, mlp, points)
    expected_pooled, expected = weight_gradients(amax_pool, mlp, points)
    assert torch.equal(pooled, expected_pooled)
    for gradient, expected_gradient in zip(gradients, expected, strict=True):
        torch.testing.assert_close(gradient, expected_gradient, rtol=1e-6, atol=1e-7)


def test_repeated_points_get_the_weight_gradients_of_amax():
    """A cloud padded with copies of its points (ties in every channel): `amax` splits the gradient among the
    copies, `max` gives it to one; the weights see the same sum."""
    mlp, points = make_mlp(), torch.randn(2, 50, 3)
    padded = torch.cat([points, points[:, :20], points[:, :5]], dim=1)
    _, gradients = weight_gradients(relu_mlp_max_pool, mlp, padded)
    _, expected = weight_gradients(amax_pool, mlp, padded)
    for gradient, expected_gradient in zip(gradients, expected, strict=True):
        torch.testing.assert_close(gradient, expected_gradient, rtol=1e-5, atol=1e-6)


def test_pooling_ignores_the_point_order():
    mlp, points = make_mlp(), torch.randn(3, 100, 3)
    assert torch.equal(relu_mlp_max_pool(mlp, points), relu_mlp_max_pool(mlp, points[:, torch.randperm(100)]))


def test_mlp_not_ending_in_relu_is_rejected():
    with pytest.raises(ValueError, match=r"ending in nn\.ReLU, got LayerNorm"):
        relu_mlp_max_pool(nn.Sequential(nn.Linear(3, 8), nn.LayerNorm(8)), torch.randn(1, 10, 3))
