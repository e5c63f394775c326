"""Lower bound on objectcentric_act's float32 chunk time on this CPU, next to the measured time (one thread).

    python benchmarks/bench_inference_floor.py             # the paper preset (the policy's defaults)
    python benchmarks/bench_inference_floor.py --threads 2

The networks' multiply-adds per chunk are counted with forward hooks (every `nn.Linear` and every attention
block's projections), then priced at the fastest float32 matrix product this machine runs (a 1024 x 512 x
2048 one, the PointNet's widest layer). The transformer encoder works on 3 tokens, so it is not bound by
arithmetic but by reading its weights once per chunk: it is priced at the machine's read bandwidth (a sum
over 256 MB). Norms, softmax, the door frame and every other elementwise step are priced at zero, so no
float32 implementation of the same networks can predict a chunk faster than the printed floor.
"""

import argparse
import statistics
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import nn

from lerobot_objectcentric.constants import OBS_POINT_CLOUD
from lerobot_objectcentric.policies.objectcentric_act import ObjectCentricACTConfig, ObjectCentricACTPolicy


def median_ms(fn: Callable[[], object], repeats: int = 20, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def count_macs(model: nn.Module, run: Callable[[], object]) -> dict[str, int]:
    """Multiply-adds per top-level submodule of `model` during `run()`."""
    macs: dict[str, int] = {}

    def linear_hook(name: str):
        def hook(module: nn.Linear, inputs: tuple, _output) -> None:
            rows = inputs[0].numel() // inputs[0].shape[-1]
            macs[name] = macs.get(name, 0) + rows * module.in_features * module.out_features

        return hook

    def attention_hook(name: str):
        def hook(module: nn.MultiheadAttention, args: tuple, kwargs: dict, _output) -> None:
            query = args[0] if len(args) > 0 else kwargs["query"]
            key = args[1] if len(args) > 1 else kwargs["key"]
            d = module.embed_dim
            # q and output projections on the queries, k and v on the keys (calls bypass `out_proj`'s hooks).
            rows_q, rows_k = query.numel() // d, key.numel() // d
            macs[name] = macs.get(name, 0) + (2 * rows_q + 2 * rows_k) * d * d

        return hook

    handles = []
    for name, module in model.named_modules():
        top = name.split(".")[0]
        if isinstance(module, nn.MultiheadAttention):
            handles.append(module.register_forward_hook(attention_hook(top), with_kwargs=True))
        elif isinstance(module, nn.Linear) and not name.endswith("out_proj"):
            handles.append(module.register_forward_hook(linear_hook(top)))
    with torch.inference_mode():
        run()
    for handle in handles:
        handle.remove()
    return macs


def gemm_gflops() -> float:
    a, w, b = torch.randn(1024, 512), torch.randn(2048, 512), torch.randn(2048)
    return 2 * 1024 * 512 * 2048 / median_ms(lambda: F.linear(a, w, b)) / 1e6


def read_gb_per_s() -> float:
    data = torch.randn(64 * 2**20)  # 256 MB, far beyond any cache
    return data.numel() * 4 / median_ms(data.sum, repeats=10) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--num_points", type=int, default=1024)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    n = args.num_points
    config = ObjectCentricACTConfig(
        device="cpu",
        num_points=n,
        input_features={
            OBS_STATE: PolicyFeature(FeatureType.STATE, (10,)),
            OBS_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (n, 3)),
        },
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (10,))},
    )
    policy = ObjectCentricACTPolicy(config).eval()
    # A flat 0.5 x 0.8 m door panel 0.6 m in front of the robot; the state an end-effector pose (rot6d).
    cloud = torch.rand(1, n, 3) * torch.tensor([0.02, 0.5, 0.8]) + torch.tensor([0.6, -0.25, 0.0])
    state = torch.tensor([[0.3, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.04]])
    batch = {OBS_POINT_CLOUD: cloud, OBS_STATE: state}

    def chunk() -> None:
        policy.reset()
        with torch.inference_mode():
            policy.predict_action_chunk(batch)

    macs = count_macs(policy.model, chunk)
    encoder_bytes = sum(p.numel() * p.element_size() for p in policy.model.encoder.parameters())
    gflops, bandwidth = gemm_gflops(), read_gb_per_s()
    compute_ms = 2 * sum(v for k, v in macs.items() if k != "encoder") / gflops / 1e6
    encoder_ms = encoder_bytes / bandwidth / 1e6
    measured = median_ms(chunk)
    print(f"threads {args.threads}, {n} points, paper preset (float32)")
    for name, count in sorted(macs.items(), key=lambda item: -item[1]):
        print(f"  {name:<34} {count / 1e6:8.1f} M multiply-adds")
    print(f"  transformer encoder weights        {encoder_bytes / 1e6:8.1f} MB read per chunk")
    print(f"fastest float32 matrix product: {gflops:.0f} GFLOP/s; read bandwidth: {bandwidth:.1f} GB/s")
    print(f"floor: {compute_ms:.1f} ms of arithmetic + {encoder_ms:.1f} ms reading the encoder = "
          f"{compute_ms + encoder_ms:.1f} ms per chunk; measured (`predict_action_chunk`): {measured:.1f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
