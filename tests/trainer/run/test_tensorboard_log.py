"""TensorBoard events beside the CSV: read back with tensorboard's own reader, the same names and values."""
import csv
from pathlib import Path

import pytest

from era_ros.errors import InputError
from trainer.run.tensorboard_log import EVENTS_DIR, TensorBoardLog, parse_loggers


def read_scalars(out: Path) -> dict[str, list[tuple[int, float]]]:
    """{tag: [(step, value), ...]} of every event file under OUT/tensorboard, as TensorBoard shows them."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(Path(out) / EVENTS_DIR), size_guidance={"scalars": 0})
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


def test_the_csv_is_kept_and_unknown_loggers_are_named():
    assert parse_loggers("csv") == ("csv",)
    assert parse_loggers(" csv , tensorboard,csv") == ("csv", "tensorboard")
    with pytest.raises(InputError, match="keep it"):
        parse_loggers("tensorboard")
    with pytest.raises(InputError, match="unknown logger wandb"):
        parse_loggers("csv,wandb")


def test_numbers_become_scalars_and_the_rest_is_left_out(tmp_path):
    log = TensorBoardLog(tmp_path, "csv,tensorboard")
    log.write({"loss": 0.5, "samples": 8, "priors": "traj_aug", "stopped": True, "kl": float("nan")}, step=1)
    log.write({"loss": 0.25, "samples": 8}, step=2)
    log.close()
    scalars = read_scalars(tmp_path)
    assert sorted(scalars) == ["loss", "samples"]
    assert scalars["loss"] == [(1, 0.5), (2, 0.25)] and scalars["samples"] == [(1, 8.0), (2, 8.0)]


def test_csv_alone_writes_no_events(tmp_path):
    log = TensorBoardLog(tmp_path, "csv")
    log.write({"loss": 1.0}, step=1)
    log.close()
    assert not (tmp_path / EVENTS_DIR).exists()


def test_an_epl_run_writes_its_loss_csv_columns_as_events(tmp_path):
    from agent_node.tiny_model import init_tiny_model
    from tests.trainer.epl.test_sft import config, make_samples
    from trainer.epl.sample import TRAJ_AUG
    from trainer.epl.sft import train

    model = init_tiny_model(tmp_path / "xs", size="xs", image_size=112, seed=0)
    train(config(model, tmp_path / "run", curriculum="traj_aug", batch_size=2, micro_batch_size=2, max_steps=3,
                 save_interval=0, logger="csv,tensorboard"), {TRAJ_AUG: make_samples(TRAJ_AUG, 4, seed=1)})
    with open(tmp_path / "run" / "loss.csv") as f:
        rows = list(csv.DictReader(f))
    scalars = read_scalars(tmp_path / "run")
    assert {"loss", "lr", "grad_norm", "tokens"} <= set(scalars)
    assert [step for step, _ in scalars["loss"]] == [int(r["step"]) for r in rows] == [1, 2, 3]
    assert [v for _, v in scalars["loss"]] == pytest.approx([float(r["loss"]) for r in rows], rel=1e-6)
