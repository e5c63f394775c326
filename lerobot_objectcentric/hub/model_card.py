"""Model cards of the plugin's policies: policy type, the paper, the training dataset, evaluated success rates.

Two ways a card gets written:

- `ObjectCentricModelCardMixin`, first among a policy's base classes: `lerobot-train ... --policy.push_to_hub=true`
  (LeRobot's `PreTrainedPolicy.push_model_to_hub`) then pushes this card instead of LeRobot's generic one.
- After a benchmark has evaluated a checkpoint, `write_model_card` (re)writes the `README.md` next to its
  weights, and `push_model_card` does the same on the Hub, both with the success rates.

Evaluation results (`eval_results.json`, saved next to the card) map a `gym_door` variation (door placement;
1 = the training placement) to the success rate in percent, `lerobot-eval`'s `pc_success`, e.g.
``{"1": 100.0, "3": 92.5}``. `eval_results_from_eval_infos` builds it from `lerobot-eval`'s `eval_info.json`
files.

Cards are not sent to `RepoCard.validate()`: it posts to a hard-coded huggingface.co URL whatever
`HF_ENDPOINT` says, so it fails against a private Hub or offline; `ModelCardData` writes the metadata.
"""

import json
from collections.abc import Mapping
from pathlib import Path

from huggingface_hub import CommitOperationAdd, EvalResult, HfApi, ModelCard, ModelCardData, hf_hub_download
from huggingface_hub.constants import CONFIG_NAME
from lerobot.configs.train import TRAIN_CONFIG_NAME

EVAL_RESULTS_NAME = "eval_results.json"
README_NAME = "README.md"
ENV_ID = "gym_door/OpenDoor-v0"
PAPER_TITLE = "Decoupling Vision and Motion: Object-Centric Representations for Door Opening"
# The paper's source (`paper/object-centric-door-opening.md`) gives neither authors nor a venue.
PAPER_BIBTEX = f"""@misc{{objectcentric_door_opening,
    title = {{{PAPER_TITLE}}}
}}"""
LEROBOT_BIBTEX = """@misc{cadene2024lerobot,
    author = {Cadene, Remi and Alibert, Simon and Soare, Alexander and Gallouedec, Quentin and Zouitine, Adil and Palma, Steven and Kooijmans, Pepijn and Aractingi, Michel and Shukor, Mustafa and Aubakirova, Dana and Russi, Martino and Capuano, Francesco and Pascal, Caroline and Choghari, Jade and Moss, Jess and Wolf, Thomas},
    title = {LeRobot: State-of-the-art Machine Learning for Real-World Robotics in Pytorch},
    howpublished = "\\url{https://github.com/huggingface/lerobot}",
    year = {2024}
}"""
POLICY_DESCRIPTIONS = {
    "objectcentric_act": (
        "Object-centric ACT, the method of *{paper}*: a PointNet segments the door's point cloud to find the "
        "contact point, the door's oriented bounding box gives its frame, and an ACT-style CVAE predicts "
        "chunks of end-effector poses in that contact frame, so the policy transfers to door placements and "
        "camera views it was not trained on."
    ),
    "dp3": (
        "The 3D Diffusion Policy (DP3, Ze et al. 2024) baseline of *{paper}*: LeRobot's Diffusion Policy "
        "conditioned on a DP3 point-cloud encoder and the end-effector state, acting in the robot's base frame."
    ),
}

CARD_TEMPLATE = """---
{{ card_data }}
---

# {{ model_type }}

{{ description }}

This policy was trained with [LeRobot](https://github.com/huggingface/lerobot) and its plugin
`lerobot_policy_objectcentric`, which registers the `{{ model_type }}` policy type and the `door` environment:
install the plugin next to LeRobot to load it.

## Model Details

- **Policy type:** `{{ model_type }}`
- **Paper:** *{{ paper_title }}*
- **Training dataset:** [{{ dataset_repo_id }}](https://huggingface.co/datasets/{{ dataset_repo_id }})
- **License:** {{ license }}
{% if training %}- **Training:** {{ training.steps }} steps, batch size {{ training.batch_size }}, seed {{ training.seed }}
{% endif %}{% if features %}
## Inputs & Outputs

| Feature | Type | Shape |
| --- | --- | --- |
{% for name, kind, shape in features %}| `{{ name }}` | {{ kind }} | `{{ shape }}` |
{% endfor %}{% endif %}
## How to Get Started with the Model

Evaluate it in the simulated door world (`--env.variation` picks the door placement, 1 = training placement):

```bash
lerobot-eval --policy.path={{ policy_repo_id }} --env.type=door --env.variation=1 --eval.n_episodes=40
```

## Evaluation

{% if eval_results %}Success rate (door opened to >= 25 degrees within the episode) in `{{ env_id }}`:

| Variation | Success rate |
| --- | --- |
{% for variation, pc_success in eval_results %}| {{ variation }}{% if variation == 1 %} (training placement){% endif %} | {{ "%.1f" | format(pc_success) }}% |
{% endfor %}{% else %}_No evaluation results have been provided for this policy yet._
{% endif %}
## Citation

```bibtex
{{ paper_bibtex }}

{{ lerobot_bibtex }}
```
"""


def validate_eval_results(eval_results: Mapping[str | int, float]) -> dict[int, float]:
    """Check ``{variation: pc_success}`` and return it with int keys, sorted by variation.

    Raises:
        ValueError: If a variation is not an integer >= 1 or a success rate is outside [0, 100].
    """
    checked = {}
    for key, value in eval_results.items():
        try:
            variation = int(key)
        except (TypeError, ValueError):
            variation = 0
        if variation < 1 or str(variation) != str(key).strip():
            raise ValueError(f"eval_results: variation {key!r} must be an integer >= 1")
        if not isinstance(value, int | float) or not 0.0 <= float(value) <= 100.0:
            raise ValueError(f"eval_results[{key!r}] = {value!r}: pc_success must be a number in [0, 100]")
        checked[variation] = float(value)
    return dict(sorted(checked.items()))


def eval_results_from_eval_infos(eval_info_paths: Mapping[int, str | Path]) -> dict[int, float]:
    """``{variation: overall.pc_success}`` from one `lerobot-eval` ``eval_info.json`` per variation."""
    return validate_eval_results(
        {v: json.loads(Path(p).read_text())["overall"]["pc_success"] for v, p in eval_info_paths.items()}
    )


def build_model_card(
    model_type: str,
    dataset_repo_id: str,
    *,
    policy_repo_id: str | None = None,
    license: str | None = None,
    tags: list[str] | None = None,
    features: Mapping[str, tuple[str, tuple[int, ...]]] | None = None,
    training: Mapping[str, object] | None = None,
    eval_results: Mapping[str | int, float] | None = None,
) -> ModelCard:
    """The card of a policy checkpoint.

    Args:
        model_type: Policy type (`config.type`), e.g. "objectcentric_act".
        dataset_repo_id: Hub id of the training dataset, `user/name`.
        policy_repo_id: Hub id of the policy, for the usage command; None = a placeholder.
        license: Licence id for the metadata; None = "apache-2.0" (LeRobot's default).
        tags: Extra Hub tags.
        features: Input and output features, name -> (type, shape), e.g. ("STATE", (10,)).
        training: `steps`, `batch_size` and `seed` of the training run, if known.
        eval_results: ``{variation: pc_success}`` (see the module docstring); None = not evaluated.

    Returns:
        The card; `ModelCard.save(path)` writes it.
    """
    results = validate_eval_results(eval_results or {})
    license = license or "apache-2.0"
    card_data = ModelCardData(
        license=license,
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted({*(tags or []), "robotics", "lerobot", model_type, "object-centric", "door-opening"}),
        model_name=model_type,
        datasets=[dataset_repo_id],
        eval_results=[
            EvalResult(
                task_type="robotics",
                dataset_type=ENV_ID,
                dataset_name=f"{ENV_ID}, variation {variation}",
                dataset_config=f"variation_{variation}",
                metric_type="pc_success",
                metric_name="Success rate (%)",
                metric_value=pc_success,
            )
            for variation, pc_success in results.items()
        ]
        or None,
    )
    description = POLICY_DESCRIPTIONS.get(
        model_type, f"A `{model_type}` policy for door opening, from the project of *{{paper}}*."
    ).format(paper=PAPER_TITLE)
    return ModelCard.from_template(
        card_data,
        template_str=CARD_TEMPLATE,
        model_type=model_type,
        description=description,
        paper_title=PAPER_TITLE,
        paper_bibtex=PAPER_BIBTEX,
        lerobot_bibtex=LEROBOT_BIBTEX,
        dataset_repo_id=dataset_repo_id,
        policy_repo_id=policy_repo_id or "<hf_user>/<policy_repo_id>",
        license=license,
        training=dict(training) if training else None,
        features=[(name, kind, tuple(shape)) for name, (kind, shape) in (features or {}).items()],
        env_id=ENV_ID,
        eval_results=list(results.items()),
    )


def model_card_from_configs(
    config: Mapping, train_config: Mapping, eval_results: Mapping[str | int, float] | None = None
) -> ModelCard:
    """The card from a checkpoint's saved ``config.json`` and ``train_config.json`` (as dicts)."""
    features = {
        name: (feature["type"], tuple(feature["shape"]))
        for group in ("input_features", "output_features")
        for name, feature in (config.get(group) or {}).items()
    }
    return build_model_card(
        config["type"],
        train_config["dataset"]["repo_id"],
        policy_repo_id=config.get("repo_id"),
        license=config.get("license"),
        tags=config.get("tags"),
        features=features,
        training={key: train_config.get(key) for key in ("steps", "batch_size", "seed")},
        eval_results=eval_results,
    )


def write_model_card(pretrained_dir: str | Path, eval_results: Mapping[str | int, float]) -> Path:
    """(Re)write ``README.md`` and ``eval_results.json`` in a saved checkpoint folder.

    Args:
        pretrained_dir: A `pretrained_model` folder, with ``config.json`` and ``train_config.json``.
        eval_results: ``{variation: pc_success}``.

    Returns:
        The path of the card.
    """
    folder = Path(pretrained_dir)
    configs = [json.loads((folder / name).read_text()) for name in (CONFIG_NAME, TRAIN_CONFIG_NAME)]
    card = model_card_from_configs(*configs, eval_results=eval_results)
    results = validate_eval_results(eval_results)
    (folder / EVAL_RESULTS_NAME).write_text(json.dumps({str(k): v for k, v in results.items()}, indent=2))
    card.save(folder / README_NAME)
    return folder / README_NAME


def push_model_card(
    repo_id: str, eval_results: Mapping[str | int, float], revision: str | None = None
) -> str:
    """Update a pushed checkpoint's card and ``eval_results.json`` on the Hub, in one commit.

    The card is rebuilt from the repo's own ``config.json`` and ``train_config.json``.

    Returns:
        The URL of the commit.
    """
    configs = [
        json.loads(Path(hf_hub_download(repo_id, name, revision=revision)).read_text())
        for name in (CONFIG_NAME, TRAIN_CONFIG_NAME)
    ]
    card = model_card_from_configs(*configs, eval_results=eval_results)
    results = {str(k): v for k, v in validate_eval_results(eval_results).items()}
    commit = HfApi().create_commit(
        repo_id,
        operations=[
            CommitOperationAdd(README_NAME, str(card).encode()),
            CommitOperationAdd(EVAL_RESULTS_NAME, json.dumps(results, indent=2).encode()),
        ],
        commit_message="Add evaluation results to the model card",
        revision=revision,
    )
    return commit.commit_url


class ObjectCentricModelCardMixin:
    """Makes `PreTrainedPolicy.push_model_to_hub` push the plugin's card (put it before `PreTrainedPolicy`).

    The card pushed by `lerobot-train` has no evaluation results: add them with `push_model_card`.
    """

    def generate_model_card(
        self,
        dataset_repo_id: str,
        model_type: str,
        license: str | None,
        tags: list[str] | None,
        cfg=None,
        dataset_meta=None,
    ) -> ModelCard:
        """Same signature as `PreTrainedPolicy.generate_model_card` (`cfg`: the `TrainPipelineConfig`)."""
        config = self.config
        features = {
            name: (feature.type.value, tuple(feature.shape))
            for name, feature in {**(config.input_features or {}), **(config.output_features or {})}.items()
        }
        training = (
            None if cfg is None else {"steps": cfg.steps, "batch_size": cfg.batch_size, "seed": cfg.seed}
        )
        return build_model_card(
            model_type,
            dataset_repo_id,
            policy_repo_id=config.repo_id,
            license=license,
            tags=tags,
            features=features,
            training=training,
        )
