"""`lerobot_objectcentric.hub.model_card`: the card's content, the eval-results format, writing and pushing it."""

import json
import subprocess
import sys
from types import SimpleNamespace

import pytest
from huggingface_hub import ModelCard
from lerobot.configs import FeatureType, PolicyFeature

from lerobot_objectcentric.hub.model_card import (
    EVAL_RESULTS_NAME,
    PAPER_TITLE,
    ObjectCentricModelCardMixin,
    build_model_card,
    eval_results_from_eval_infos,
    validate_eval_results,
    write_model_card,
)

CONFIG = {
    "type": "objectcentric_act",
    "repo_id": "user/oc",
    "license": None,
    "tags": ["door"],
    "input_features": {"observation.point_cloud": {"type": "STATE", "shape": [1024, 3]}},
    "output_features": {"action": {"type": "ACTION", "shape": [10]}},
}
TRAIN_CONFIG = {"dataset": {"repo_id": "user/door_v1"}, "steps": 2, "batch_size": 2, "seed": 1000}


def test_card_names_the_policy_type_cites_the_paper_and_links_the_dataset():
    card = str(build_model_card("dp3", "user/door_v1", policy_repo_id="user/dp3"))
    assert "- **Policy type:** `dp3`" in card
    assert PAPER_TITLE in card and "@misc{objectcentric_door_opening" in card and "cadene2024lerobot" in card
    assert "[user/door_v1](https://huggingface.co/datasets/user/door_v1)" in card
    assert "lerobot-eval --policy.path=user/dp3 --env.type=door" in card
    assert "No evaluation results" in card


def test_card_states_success_rates_per_variation_in_text_and_metadata():
    card = build_model_card("objectcentric_act", "user/door_v1", eval_results={"3": 92.5, 1: 100})
    text = str(card)
    assert "| 1 (training placement) | 100.0% |\n| 3 | 92.5% |" in text
    assert "No evaluation results" not in text
    parsed = ModelCard(text).data.eval_results  # the Hub's model-index, read back
    assert [(r.dataset_config, r.metric_type, r.metric_value) for r in parsed] == [
        ("variation_1", "pc_success", 100.0),
        ("variation_3", "pc_success", 92.5),
    ]


@pytest.mark.parametrize(
    ("results", "match"),
    [
        ({"front": 50.0}, "variation 'front' must be an integer >= 1"),
        ({0: 50.0}, "variation 0 must be an integer >= 1"),
        ({"2": 101.0}, r"eval_results\['2'\] = 101.0: pc_success must be a number in \[0, 100\]"),
        ({"2": "high"}, "pc_success must be a number"),
    ],
)
def test_invalid_eval_results_are_refused_naming_the_entry(results, match):
    with pytest.raises(ValueError, match=match):
        validate_eval_results(results)


def test_eval_results_from_lerobot_eval_infos(tmp_path):
    for variation, rate in ((1, 100.0), (2, 75.0)):
        (tmp_path / f"{variation}.json").write_text(json.dumps({"overall": {"pc_success": rate}}))
    paths = {v: tmp_path / f"{v}.json" for v in (2, 1)}
    assert eval_results_from_eval_infos(paths) == {1: 100.0, 2: 75.0}


def test_write_model_card_rewrites_the_card_next_to_the_weights(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps(CONFIG))
    (tmp_path / "train_config.json").write_text(json.dumps(TRAIN_CONFIG))
    path = write_model_card(tmp_path, {"1": 97.5})
    card = ModelCard.load(path)
    assert "| 1 (training placement) | 97.5% |" in card.text
    assert "- **Training:** 2 steps, batch size 2, seed 1000" in card.text
    assert "| `observation.point_cloud` | STATE | `(1024, 3)` |" in card.text
    assert set(card.data.tags) >= {"door", "objectcentric_act", "lerobot", "robotics"}
    assert json.loads((tmp_path / EVAL_RESULTS_NAME).read_text()) == {"1": 97.5}


def test_mixin_replaces_lerobots_card_with_the_same_signature():
    policy = SimpleNamespace(
        config=SimpleNamespace(
            repo_id="user/oc",
            input_features={"observation.state": PolicyFeature(FeatureType.STATE, (10,))},
            output_features={"action": PolicyFeature(FeatureType.ACTION, (10,))},
        )
    )
    cfg = SimpleNamespace(steps=5, batch_size=4, seed=1)
    card = ObjectCentricModelCardMixin.generate_model_card(
        policy, "user/door_v1", "objectcentric_act", None, None, cfg=cfg, dataset_meta=None
    )
    assert "| `observation.state` | STATE | `(10,)` |" in card.text
    assert "- **Training:** 5 steps, batch size 4, seed 1" in card.text
    assert card.data.license == "apache-2.0" and card.data.datasets == ["user/door_v1"]


PUSH_CARD = """
import json, sys
from huggingface_hub import HfApi, hf_hub_download
from lerobot_objectcentric.hub.model_card import push_model_card
args = json.loads(sys.argv[1])
api = HfApi()
api.create_repo("user/oc")
api.upload_folder(repo_id="user/oc", folder_path=args["folder"])
push_model_card("user/oc", {"1": 100.0, "4": 80.0})
card = open(hf_hub_download("user/oc", "README.md")).read()
results = json.load(open(hf_hub_download("user/oc", "eval_results.json")))
print(json.dumps({"card": card, "results": results, "commits": len(api.list_repo_commits("user/oc"))}))
"""


def test_push_model_card_adds_the_success_rates_on_the_hub(hub_server, tmp_path):
    folder = tmp_path / "checkpoint"
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps(CONFIG))
    (folder / "train_config.json").write_text(json.dumps(TRAIN_CONFIG))
    (folder / "README.md").write_text("LeRobot's generic card")
    result = subprocess.run(
        [sys.executable, "-c", PUSH_CARD, json.dumps({"folder": str(folder)})],
        env=hub_server.client_env(tmp_path / "client"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    pushed = json.loads(result.stdout.strip().splitlines()[-1])
    assert "| 4 | 80.0% |" in pushed["card"] and PAPER_TITLE in pushed["card"]
    assert pushed["results"] == {"1": 100.0, "4": 80.0}
    assert pushed["commits"] == 3  # initial, upload, one commit for the card and the results
