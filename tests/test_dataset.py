"""``planexec dataset``: a Minari dataset of eval's episodes, masks and infos recorded,
the same for the same seed."""

from __future__ import annotations

import numpy as np
import pytest

from planexec_env.cli import main
from training.dataset import default_dataset_id, episode_keys
from training.evaluate import EpisodeRunner, EvalConfig, episode_seed

minari = pytest.importorskip("minari")
pytest.importorskip("jax", reason="Minari's dataset creation needs minari[create]")

DATASET = "planexec/delivery-paper/ro-v0"
TASKS = ["delivery_00", "delivery_01"]  # the paper suite's first two: --episodes 2


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """``planexec dataset --policy ro --suite paper --episodes 2 --out DIR``, twice (the
    second under another id), and the folder."""
    out = tmp_path_factory.mktemp("datasets")
    args = ["dataset", "--policy", "ro", "--suite", "paper", "--episodes", "2", "--out",
            str(out), "--no-progress"]
    assert main(args) == 0
    assert main(args + ["--dataset-id", "planexec/delivery-paper/ro-again-v0"]) == 0
    return out


def _load(out, monkeypatch, dataset_id=DATASET):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(out))
    return minari.load_dataset(dataset_id)


def test_the_dataset_holds_evals_episodes_with_masks_and_infos(written, monkeypatch):
    dataset = _load(written, monkeypatch)
    assert dataset.total_episodes == 2
    metadata = list(dataset.storage.get_episode_metadata(range(2)))
    assert [m["options"]["task"] for m in metadata] == TASKS
    assert [m["seed"] for m in metadata] == [episode_seed(0, t, 0) for t in TASKS]
    runner = EpisodeRunner(EvalConfig(policies=("ro",), runs=1, tasks=tuple(TASKS)))
    for episode, task in zip(dataset.iterate_episodes(), TASKS):
        steps = len(episode.actions)
        mask = episode.observations["action_mask"]
        assert mask.shape == (steps + 1, dataset.action_space.n)
        assert mask[np.arange(steps), episode.actions].all(), "RO took a masked action"
        assert not episode.infos["invalid_action"].any()
        np.testing.assert_array_equal(episode.infos["action_mask"], mask)
        assert episode.terminations[-1] or episode.truncations[-1]
        assert np.isfinite(episode.rewards).all()
        # the episode eval plays for the same key (task, ro, run 0)
        row = runner.run((task, "ro", 0))
        assert row["steps"] == steps
        assert row["success"] == int(episode.infos["success"][-1])
        assert row["replans"] == int(episode.infos["replans"][-1])
    env = dataset.recover_environment()
    assert env.spec.id == "planexec/Delivery-v0" and env.spec.kwargs["task"] == TASKS
    assert dataset.storage.metadata["algorithm_name"] == "ro"


def test_the_same_seed_writes_the_same_dataset(written, monkeypatch):
    first = list(_load(written, monkeypatch).iterate_episodes())
    again = list(_load(written, monkeypatch, "planexec/delivery-paper/ro-again-v0")
                 .iterate_episodes())
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        for key in a.observations:
            np.testing.assert_array_equal(a.observations[key], b.observations[key])
        np.testing.assert_array_equal(a.infos["clock"], b.infos["clock"])


def test_an_existing_id_and_a_multi_agent_model_are_refused(written, capsys):
    args = ["dataset", "--episodes", "1", "--out", str(written), "--no-progress"]
    assert main(args) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(args + ["--policy", "learned", "--dataset-id", "tests/learned-v0"]) == 2
    assert "multi-agent" in capsys.readouterr().err
    assert main(args + ["--dataset-id", "not an id"]) == 2
    assert "Malformed dataset ID" in capsys.readouterr().err


def test_default_ids_and_episode_order():
    assert default_dataset_id("ro") == DATASET
    assert default_dataset_id("learned:runs/my model", "hard", "train") == \
        "planexec/delivery-hard-train/learned-runs-my-model-v0"
    config = EvalConfig(policies=("ro",), tasks=("delivery_00", "delivery_01", "delivery_02"))
    assert episode_keys(config, 4) == [("delivery_00", "ro", 0), ("delivery_01", "ro", 0),
                                       ("delivery_02", "ro", 0), ("delivery_00", "ro", 1)]
