"""Max-pooling over points of a per-point MLP, the symmetric function of PointNet and the DP3 encoder."""

import torch
from torch import Tensor, nn


def relu_mlp_max_pool(mlp: nn.Sequential, points: Tensor, keepdim: bool = False) -> Tensor:
    """`amax(mlp(points), dim=1)` for a per-point MLP that ends in a ReLU, computed as `relu(max(...))`.

    ReLU is monotonic, so max_i relu(x_i) = relu(max_i x_i) bit for bit, and the last ReLU runs on the pooled
    (B, C) feature instead of on every point's (B, N, C) one. When a gradient is needed, `max` with indices
    back-propagates into the one point that holds each channel's maximum (a scatter) where `amax` builds and
    sums a mask over all N points: the DP3 encoder's forward + backward is ~1.5x faster on a CPU (DP3's whole
    training update ~1.25x). Without one, `amax` is used: its forward is ~15x faster than `max` with indices.
    The gradient is `amax`'s exactly, except at points whose features are identical (a cloud padded with
    repeated points): `amax` splits the gradient among them and `max` gives it to one, which is the same
    gradient for the weights.

    Args:
        mlp: Per-point layers on (B, N, C_in), the last an `nn.ReLU`.
        points: (B, N, C_in) per-point inputs.
        keepdim: Keep the pooled dimension, (B, 1, C) instead of (B, C).
    """
    if not isinstance(mlp[-1], nn.ReLU):
        raise ValueError(f"relu_mlp_max_pool needs an MLP ending in nn.ReLU, got {type(mlp[-1]).__name__}.")
    features = points
    for layer in list(mlp)[:-1]:
        features = layer(features)
    if torch.is_grad_enabled() and features.requires_grad:
        pooled = features.max(dim=1, keepdim=keepdim).values
    else:
        pooled = torch.amax(features, dim=1, keepdim=keepdim)
    return torch.relu(pooled)
