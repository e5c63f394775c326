"""The DP3 point-cloud encoder (Ze et al. 2024, "3D Diffusion Policy", section 3.1 and its
`PointNetEncoderXYZ`): a per-point MLP with interleaved LayerNorm, max-pooling over points and a projection
head giving a compact (64-D by default) scene feature.
"""

from torch import Tensor, nn

from lerobot_objectcentric.models.pooling import relu_mlp_max_pool


class DP3Encoder(nn.Module):
    """Order-invariant encoder of an xyz point cloud into one feature vector.

    Each point goes through `Linear -> LayerNorm -> ReLU` blocks (3 -> 64 -> 128 -> 256 by default), the
    features are max-pooled over points (so the output does not depend on the point order), then projected
    by `Linear -> LayerNorm` to `out_channels`.

    Args:
        in_channels: Channels per point (3 for xyz).
        out_channels: Size of the output feature (DP3 uses 64).
        hidden: Widths of the per-point MLP layers.
    """

    def __init__(
        self, in_channels: int = 3, out_channels: int = 64, hidden: tuple[int, ...] = (64, 128, 256)
    ):
        super().__init__()
        if in_channels < 1 or out_channels < 1 or not hidden or min(hidden) < 1:
            raise ValueError(
                f"DP3Encoder needs positive sizes, got in_channels={in_channels}, "
                f"out_channels={out_channels}, hidden={hidden}."
            )
        self.in_channels = in_channels
        self.out_channels = out_channels
        layers: list[nn.Module] = []
        width = in_channels
        for next_width in hidden:
            layers += [nn.Linear(width, next_width), nn.LayerNorm(next_width), nn.ReLU()]
            width = next_width
        self.point_mlp = nn.Sequential(*layers)
        self.projection = nn.Sequential(nn.Linear(width, out_channels), nn.LayerNorm(out_channels))

    def forward(self, points: Tensor) -> Tensor:
        """Encode a batch of point clouds.

        Args:
            points: (B, N, in_channels) point coordinates [m].

        Returns:
            (B, out_channels) features.
        """
        if points.ndim != 3 or points.shape[-1] != self.in_channels:
            raise ValueError(
                f"DP3Encoder expects points of shape (B, N, {self.in_channels}), got {tuple(points.shape)}."
            )
        pooled = relu_mlp_max_pool(self.point_mlp, points)  # (B, hidden[-1])
        return self.projection(pooled)
