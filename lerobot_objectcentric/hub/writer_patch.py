"""Skip LeRobot's per-row `embed_images` pass on episodes that have nothing to embed (applied on import).

LeRobot 0.6.1's writer runs `embed_images` on every saved episode: a per-row `datasets.map` of
`embed_table_storage`, which changes only the columns whose feature embeds files (`Image`, `Audio`, ...:
`datasets.features.features.require_storage_embed`). The door datasets keep their images in videos, so no
column qualifies, yet the map converts every row with its clouds: about 0.4 CPU-s of the 3-5 it takes to
write a 180-frame episode (2-core AMD EPYC, `benchmarks/bench_writer_patch.py`). Datasets with such a column
are embedded as before.
"""

import datasets
from datasets.features.features import require_storage_embed
from lerobot.datasets import dataset_writer
from lerobot.datasets.io_utils import embed_images


def embed_images_if_needed(dataset: datasets.Dataset) -> datasets.Dataset:
    """`embed_images(dataset)`, or `dataset` itself when none of its features embeds files."""
    if any(require_storage_embed(feature) for feature in dataset.features.values()):
        return embed_images(dataset)
    return dataset


def apply() -> None:
    """Install the check in LeRobot's writer (idempotent). Tested against LeRobot 0.6.1."""
    dataset_writer.embed_images = embed_images_if_needed
