"""Column-wise delta queries for `LeRobotDataset` (a data-loading fix applied when the plugin is imported).

LeRobot 0.6.1 answers a delta query (`action` over a chunk of 100 frames, two observation steps, ...) with
`hf_dataset[key][indices]`. Since `datasets` 4.4 that call converts *every* column of the queried rows when
a dataset has a custom transform, and LeRobot always sets one (`hf_transform_to_torch`). On the door
datasets each row carries three (1024, 3) clouds and a (1024,) label, so one chunk-100 sample converted
~400 nested arrays: 3.8 s per sample for `act` / `objectcentric_act` instead of ~0.08 s (measured on a
2-core CPU). Upstream reports: huggingface/lerobot#2895 and #4392; this is the approach of the fix merged
upstream after the 0.6.1 release (huggingface/lerobot#4314), so it can go once the pin moves past it.

The replacement queries a cached `select_columns([key])` view of the same dataset: a zero-copy schema
projection that keeps the (column-wise) transform, so the returned tensors are identical.
"""

import torch
from lerobot.datasets.dataset_reader import DatasetReader


def _query_hf_dataset_by_column(self: DatasetReader, query_indices: dict[str, list[int]]) -> dict:
    """`DatasetReader._query_hf_dataset`, reading only the queried column of each delta key."""
    views = self.__dict__.setdefault("_objectcentric_column_views", {})
    result: dict = {}
    for key, q_idx in query_indices.items():
        if key in self._meta.video_keys:
            continue
        relative_indices = (
            q_idx
            if self._absolute_to_relative_idx is None
            else [self._absolute_to_relative_idx[idx] for idx in q_idx]
        )
        source, view = views.get(key, (None, None))
        if source is not self.hf_dataset:  # first query, or the dataset was reloaded
            view = self.hf_dataset.select_columns([key])
            views[key] = (self.hf_dataset, view)
        result[key] = torch.stack(view[relative_indices][key])
    return result


def apply() -> None:
    """Install the column-wise query (idempotent). Tested against LeRobot 0.6.1 (`pyproject.toml` pins < 0.7)."""
    DatasetReader._query_hf_dataset = _query_hf_dataset_by_column
