"""`hub.writer_patch`: LeRobot's writer skips its image-embedding map only where no column embeds files."""

import datasets
import numpy as np
from lerobot.datasets import dataset_writer
from lerobot.datasets.io_utils import embed_images
from PIL import Image

import lerobot_objectcentric  # noqa: F401  (installs the patch)
from lerobot_objectcentric.hub.writer_patch import embed_images_if_needed


def test_importing_the_plugin_installs_the_check_in_lerobots_writer():
    assert dataset_writer.embed_images is embed_images_if_needed


def test_an_episode_without_file_columns_is_written_as_lerobot_would():
    # The door datasets' kinds of columns: clouds, vectors, scalars.
    features = datasets.Features(
        {
            "observation.point_cloud": datasets.Array2D((4, 3), "float32"),
            "observation.state": datasets.Sequence(datasets.Value("float32"), length=2),
            "index": datasets.Value("int64"),
        }
    )
    rng = np.random.default_rng(0)
    rows = {
        "observation.point_cloud": rng.random((5, 4, 3), dtype=np.float32),
        "observation.state": rng.random((5, 2), dtype=np.float32),
        "index": np.arange(5),
    }
    episode = datasets.Dataset.from_dict(rows, features=features)
    assert embed_images_if_needed(episode) is episode  # no map
    assert embed_images(episode).data.table.equals(episode.data.table)  # what LeRobot's map gives


def test_an_image_column_is_still_embedded(tmp_path):
    path = tmp_path / "frame.png"
    Image.fromarray(np.full((4, 4, 3), 7, dtype=np.uint8)).save(path)
    episode = datasets.Dataset.from_dict(
        {"image": [str(path)], "index": [0]},
        features=datasets.Features({"image": datasets.Image(), "index": datasets.Value("int64")}),
    )
    embedded = embed_images_if_needed(episode)
    assert embedded.data.table.equals(embed_images(episode).data.table)
    assert embedded.data.table.column("image")[0]["bytes"].as_py() == path.read_bytes()
