"""Run settings from flags, a preset and a YAML file, in that order of precedence (trainer.run.config)."""
import argparse
import dataclasses
import json

import pytest

from trainer.rl.config import PPOConfig, PRESETS
from trainer.run.config import add_config_flags, config_from_args


def parse(*argv, preset=None):
    parser = argparse.ArgumentParser(prog="era train ppo")
    add_config_flags(parser, PPOConfig)
    return config_from_args(PPOConfig, parser.parse_args(list(argv)), preset)


def test_file_fills_what_the_flags_leave_out_and_typed_flags_win(tmp_path):
    run = tmp_path / "run.yaml"
    run.write_text("model: /ckpt/epl\nout: runs/a\nactor-lr: 3.0e-4\ncritic_lr: 2\nsubsets: [base, complex]\n"
                   "record: false\niterations: 7\n")
    cfg = parse("--config", str(run), "--iterations", "9", preset=PRESETS["embedded"])
    assert (cfg.model, cfg.out, cfg.iterations, cfg.record) == ("/ckpt/epl", "runs/a", 9, False)
    assert cfg.actor_lr == 3e-4                 # the file over the preset's 1e-4
    assert cfg.critic_lr == 2.0 and isinstance(cfg.critic_lr, float)
    assert cfg.subsets == ("base", "complex")
    assert cfg.gamma == PPOConfig.gamma        # neither file nor flag: the default


def test_a_runs_own_config_json_reads_back_as_its_config(tmp_path):
    # JSON writes 5e-05 with no dot, which YAML 1.1 would leave a string.
    cfg = PPOConfig(model="m", out="o", actor_lr=5e-5, entropy_coef=1e-3, subsets=("base", "spatial"))
    run = tmp_path / "ppo_config.json"
    run.write_text(json.dumps(dataclasses.asdict(cfg)))
    assert "5e-05" in run.read_text()
    assert parse("--config", str(run)) == cfg


def test_preset_applies_below_the_flags():
    cfg = parse("--model", "m", "--out", "o", "--critic-lr", "5e-3", preset=PRESETS["embedded"])
    assert (cfg.actor_lr, cfg.critic_lr) == (PRESETS["embedded"]["actor_lr"], 5e-3)


@pytest.mark.parametrize("text, message", [
    ("model: m\nout: o\nactor_lrr: 1e-4\n", "unknown key 'actor_lrr'"),
    ("model: m\nout: o\niterations: many\n", "'iterations' must be an integer, got 'many'"),
    ("model: m\nout: o\nactor_lr: small\n", "'actor_lr' must be a number, got 'small'"),
    ("model: m\nout: o\nrecord: 1\n", "'record' must be true or false, got 1"),
    ("model: m\nout: o\nsubsets: 3\n", "'subsets' must be a list, got 3"),
    ("- model\n", "expected a mapping"),
    ("model: [unclosed\n", "cannot read the config file"),
])
def test_a_bad_file_is_refused_naming_file_and_key(tmp_path, capsys, text, message):
    run = tmp_path / "bad.yaml"
    run.write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        parse("--config", str(run))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert str(run) in err and message in err


def test_required_settings_may_come_from_either_place(tmp_path, capsys):
    with pytest.raises(SystemExit):
        parse("--out", "o")
    assert "--model required" in capsys.readouterr().err
    run = tmp_path / "run.yaml"
    run.write_text("model: m\n")
    assert parse("--config", str(run), "--out", "o").model == "m"
