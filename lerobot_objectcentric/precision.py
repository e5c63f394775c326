"""Which devices run bfloat16 in hardware: reduced precision is a speed-up only where they do."""

import torch


def has_native_bfloat16(device: torch.device) -> bool:
    """Whether `device` multiplies bfloat16 matrices in hardware (a CPU: AMX or AVX-512 BF16, via oneDNN).

    Elsewhere PyTorch emulates it: on an AVX2 CPU a bfloat16 matrix product ran over 100x slower than in float32.
    """
    if device.type == "cpu":
        return torch.ops.mkldnn._is_mkldnn_bf16_supported()
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return True
