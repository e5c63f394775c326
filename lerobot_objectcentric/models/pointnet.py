"""PointNet contact segmentation (Qi et al. 2017, "PointNet", segmentation network; paper section 3.2).

The paper's trunk widths are 64 -> 128 -> 512 -> 2048 (Qi et al. use 64 -> 128 -> 1024); the segmentation
head concatenates each point's 64-D feature (after the feature transform) with the max-pooled global feature
and classifies every point as non-contact (class 0) or contact (class 1).

An optional vote head (an addition to the paper, `vote_head=True`) regresses from each point's head feature the
offset to the contact point, as VoteNet's points vote for object centres (Qi et al. 2019): points at the visible
end of a half-hidden handle bar still point at its middle, where their own mean does not.

Two departures from Qi et al., neither changing what the network can represent:
- Qi et al.'s shared 1x1 1-D convolutions are written as `nn.Linear` on (B, N, C) tensors (the same map);
  on the CPU this is ~3x faster than PyTorch's convolution kernels.
- LayerNorm instead of BatchNorm (as the DP3 encoder does): a cloud's scores do not depend on the other clouds
  of its batch, so there is no train/eval gap, no per-GPU statistics under data-parallel training, and the
  paper's batch size of 4 does not make the statistics noisy; it is also ~2x faster here.
"""

from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from lerobot_objectcentric.models.pooling import relu_mlp_max_pool


def _shared_mlp(widths: tuple[int, ...]) -> nn.Sequential:
    """Per-point (or per-sample) `Linear -> LayerNorm -> ReLU` layers through `widths`."""
    layers: list[nn.Module] = []
    for in_features, out_features in pairwise(widths):
        layers += [nn.Linear(in_features, out_features), nn.LayerNorm(out_features), nn.ReLU()]
    return nn.Sequential(*layers)


class PointNetTNet(nn.Module):
    """Predicts a (k, k) transform of per-point features ("T-Net"), initialised at the identity.

    Args:
        k: Feature size per point (3 for the input transform, 64 for the feature transform).
        point_widths: Widths of the per-point layers before max-pooling.
        fc_widths: Widths of the fully connected layers after max-pooling.
    """

    def __init__(self, k: int, point_widths: tuple[int, ...], fc_widths: tuple[int, ...]):
        super().__init__()
        self.k = k
        self.point_layers = _shared_mlp((k, *point_widths))
        self.fc_layers = _shared_mlp((point_widths[-1], *fc_widths))
        self.output = nn.Linear(fc_widths[-1], k * k)
        # Start at the identity transform: zero weights, and the identity is added in `forward`.
        nn.init.zeros_(self.output.weight)
        nn.init.zeros_(self.output.bias)

    def forward(self, x: Tensor) -> Tensor:
        """Args: x: (B, N, k) per-point features. Returns: (B, k, k) transforms."""
        pooled = relu_mlp_max_pool(self.point_layers, x)  # (B, C)
        delta = self.output(self.fc_layers(pooled)).view(-1, self.k, self.k)
        return delta + torch.eye(self.k, device=x.device, dtype=x.dtype)


class PointNetSegmentation(nn.Module):
    """Per-point two-class segmentation of a point cloud (contact / non-contact).

    The input is centred on its centroid and scaled into the unit sphere here (section 3.2), so callers can pass
    metric clouds.

    Args:
        widths: Trunk widths; the first is the per-point local feature (feature-transformed, `widths[0]` x
            `widths[0]`), the last the max-pooled global feature. Paper: (64, 128, 512, 2048).
        head_widths: Widths of the segmentation head before the 2-class output. Qi et al.: (512, 256, 128).
        input_transform: Whether to apply a learned 3x3 input transform (Qi et al.'s input T-Net).
        num_classes: Output classes per point (2: non-contact = 0, contact = 1).
        vote_head: Also regress each point's vote for the contact point (`forward`'s third output).
    """

    def __init__(
        self,
        widths: tuple[int, ...] = (64, 128, 512, 2048),
        head_widths: tuple[int, ...] = (512, 256, 128),
        input_transform: bool = True,
        num_classes: int = 2,
        vote_head: bool = False,
    ):
        super().__init__()
        if len(widths) < 3 or min(widths) < 1 or not head_widths or min(head_widths) < 1:
            raise ValueError(
                f"PointNetSegmentation needs >= 3 positive `widths` and positive `head_widths`, "
                f"got widths={widths}, head_widths={head_widths}."
            )
        local = widths[0]
        # T-Nets are sized from the trunk (Qi et al.: per-point 64-128-1024, fc 512-256) so one `widths` tuple
        # scales the whole network down for the CPU preset.
        tnet_points, tnet_fcs = (widths[0], widths[1], widths[-2]), (widths[-2] // 2, widths[1])
        self.input_tnet = PointNetTNet(3, tnet_points, tnet_fcs) if input_transform else None
        self.local_layer = _shared_mlp((3, local))
        self.feature_tnet = PointNetTNet(local, tnet_points, tnet_fcs)
        self.global_layers = _shared_mlp(widths)
        self.head = nn.Sequential(
            _shared_mlp((local + widths[-1], *head_widths)), nn.Linear(head_widths[-1], num_classes)
        )
        self.vote = nn.Linear(head_widths[-1], 3) if vote_head else None

    @staticmethod
    def normalize_to_unit_sphere(points: Tensor) -> Tensor:
        """Centre (B, N, 3) clouds on their centroid and scale the farthest point to radius 1."""
        return PointNetSegmentation._unit_sphere(points)[0]

    @staticmethod
    def _unit_sphere(points: Tensor) -> tuple[Tensor, Tensor]:
        centred = points - points.mean(dim=1, keepdim=True)
        radius = centred.norm(dim=-1).amax(dim=1).clamp_min(1e-6)[:, None, None]  # (B, 1, 1)
        return centred / radius, radius

    def forward(self, points: Tensor) -> tuple[Tensor, Tensor, Tensor | None]:
        """Segment a batch of clouds.

        Args:
            points: (B, N, 3) point coordinates [m] (any frame; normalised to the unit sphere here).

        Returns:
            log_probs: (B, N, num_classes) per-point log-softmax scores; class 1 = contact.
            feature_transform: (B, widths[0], widths[0]) the learned feature transform A, for the
                regulariser `feature_transform_regularizer(A)`.
            votes: (B, N, 3) each point's vote for the contact point, in the frame and units of `points`
                (the point plus its predicted offset, scaled back from the unit sphere); None without a vote
                head.
        """
        if points.ndim != 3 or points.shape[-1] != 3:
            raise ValueError(
                f"PointNetSegmentation expects points of shape (B, N, 3), got {tuple(points.shape)}."
            )
        x, radius = self._unit_sphere(points)  # (B, N, 3), (B, 1, 1)
        if self.input_tnet is not None:
            x = torch.bmm(x, self.input_tnet(x))
        local = self.local_layer(x)  # (B, N, C0)
        feature_transform = self.feature_tnet(local)  # (B, C0, C0)
        local = torch.bmm(local, feature_transform)
        global_feature = relu_mlp_max_pool(self.global_layers, local, keepdim=True)  # (B, 1, C_last)
        # The head's first layer on [local, global] is W_local local + W_global global + b: the global term is
        # the same for every point, so it is computed once per cloud instead of on N concatenated copies
        # (with the paper's widths that was 40% of the network's multiply-adds).
        mlp, output = self.head
        first = mlp[0]
        local_width = local.shape[-1]
        hidden = F.linear(local, first.weight[:, :local_width]) + F.linear(
            global_feature, first.weight[:, local_width:], first.bias
        )  # (B, N, head_widths[0])
        features = mlp[1:](hidden)  # (B, N, head_widths[-1])
        log_probs = F.log_softmax(output(features), dim=-1)  # (B, N, num_classes)
        votes = None if self.vote is None else points + radius * self.vote(features)
        return log_probs, feature_transform, votes


def feature_transform_regularizer(transform: Tensor) -> Tensor:
    """Orthogonality penalty ||I - A A^T||_F^2 of the feature transform (section 3.2), averaged over the batch.

    Args:
        transform: (B, k, k) feature transforms A.

    Returns:
        Scalar tensor.
    """
    identity = torch.eye(transform.shape[-1], device=transform.device, dtype=transform.dtype)
    residual = identity - torch.bmm(transform, transform.transpose(1, 2))
    return residual.pow(2).sum(dim=(1, 2)).mean()
