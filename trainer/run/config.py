"""A training run's settings: every field of its config dataclass is a flag, and `--config FILE` reads
the same fields from YAML, so a run can be written down, shared and repeated.

Precedence, lowest first: the dataclass default, the `--preset` (a model family's values), the config
file, the flags typed on the command line. Keys may be spelled with underscores or dashes. An unknown key
or a value of the wrong type is refused with the file and the key named, before anything runs.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import yaml

from era_ros.errors import InputError

REQUIRED = ("model", "out")


def comma_tuple(item_type):
    """A flag whose value is a comma-separated list ("base,complex", "2,1")."""
    def parse(text: str) -> tuple:
        return tuple(item_type(x.strip()) for x in text.split(",") if x.strip())

    parse.__name__ = f"comma-separated {item_type.__name__}s"
    return parse


def add_config_flags(p: argparse.ArgumentParser, config, skip: tuple[str, ...] = (),
                     required: tuple[str, ...] = REQUIRED) -> None:
    """One flag per field (``--micro-batch-size``, ``--no-freeze-vision``) plus ``--config FILE``. The
    flags default to "not given" so that a config file can fill what the command line leaves out; the
    ``required`` ones must be given, and say no default."""
    p.add_argument("--config", metavar="FILE", help="YAML file of settings (any of the flags below, as "
                   "field: value); flags given on the command line win")
    p.set_defaults(config_parser=p, config_required=required)   # for config_from_args
    for f in dataclasses.fields(config):
        if f.name in skip:
            continue
        kwargs = {"default": argparse.SUPPRESS, "dest": f.name,
                  "help": f"{f.metadata['help']}" + ("" if f.name in required else f" (default: {_show(f.default)})")}
        if isinstance(f.default, bool):
            kwargs["action"] = argparse.BooleanOptionalAction
        elif isinstance(f.default, tuple):
            kwargs["type"] = comma_tuple(type(f.default[0]) if f.default else int)
        else:
            kwargs["type"] = type(f.default)
        p.add_argument("--" + f.name.replace("_", "-"), **kwargs)


def _show(value) -> str:
    return ",".join(map(str, value)) if isinstance(value, tuple) else str(value)


def read_config_file(path: str | Path, config) -> dict:
    """The settings of a YAML file, checked against the fields of ``config``."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"{path}: cannot read the config file: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of setting: value, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(config)}
    values = {}
    for key, value in data.items():
        name = str(key).replace("-", "_")
        if name not in fields:
            raise InputError(f"{path}: unknown key {key!r}; the settings are: {', '.join(fields)}")
        values[name] = _checked(path, key, value, fields[name].default)
    return values


def _checked(path: Path, key: str, value, default):
    """The value in the field's own type, or a ValueError naming the file and key."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, tuple):
        if isinstance(value, str):
            value = tuple(x.strip() for x in value.split(",") if x.strip())
        ok = isinstance(value, (list, tuple))
        if ok:
            item = type(default[0]) if default else int
            try:
                value = tuple(item(v) for v in value)
            except (TypeError, ValueError):
                ok = False
    elif isinstance(default, float):
        if isinstance(value, str):
            # YAML 1.1 reads an exponent without a dot ("1e-6", JSON's "5e-05") as a string.
            value = _float_or_text(value)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    else:
        ok = isinstance(value, type(default)) and not (isinstance(value, bool) and not isinstance(default, bool))
    if not ok:
        raise InputError(f"{path}: {key!r} must be {_kind(default)}, got {value!r}")
    return value


def _float_or_text(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def _kind(default) -> str:
    if isinstance(default, tuple):
        return "a list"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(type(default),
                                                                                              type(default).__name__)


def config_from_args(config, args: argparse.Namespace, preset: dict | None = None):
    """The config a command runs with: defaults, then the preset, the file, and the typed flags. A bad
    file or a missing required setting ends the command with a usage error (exit code 2)."""
    parser = args.config_parser
    values = {f.name: f.default for f in dataclasses.fields(config)}
    values.update(preset or {})
    if getattr(args, "config", None):
        try:
            values.update(read_config_file(args.config, config))
        except ValueError as exc:
            parser.error(str(exc))
    values.update({name: getattr(args, name) for name in values if hasattr(args, name)})
    missing = [name for name in args.config_required if name in values and not values[name]]
    if missing:
        parser.error(", ".join(f"--{m}" for m in missing) + " required (a flag or a key of --config)")
    return config(**values)
