"""What makes our console scripts behave like `ros2 run` executables.

ros2cli and launch are not available as wheels, so every node's `main(args=None)` goes through `run_node`:
rclpy parses `--ros-args` (``-p name:=value``, ``--params-file``, ``-r __ns:=/env0``, ...), a bare
``--params-file FILE`` before ``--ros-args`` is accepted too, SIGINT and SIGTERM end the process quietly
with exit code 0, and each node's parameters come from a config dataclass so that every parameter is
declared with its help string as description.
"""
from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import signal
import sys
import typing
from collections.abc import Callable
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

SIGNAL_POLL_S = 0.1  # the longest an idle node takes to notice SIGINT/SIGTERM
_PROJECT = tuple(str(Path(__file__).resolve().parents[2] / package) + os.sep
                 for package in ("era_ros", "agent_node", "sim_node", "trainer", "arm_bridge"))
_RCLPY = f"{os.sep}rclpy{os.sep}"


def interruptible(frame) -> bool:
    """Whether a KeyboardInterrupt may be raised where the main thread is: in the project's code or a
    library it called (a model load, a generation), yes; in rclpy's own code, no. An interrupt inside
    rclpy can leave one of its objects half-built (a Task without ``_exception``, whose ``__del__`` then
    prints a traceback at exit); there the spin loop sees the stop within SIGNAL_POLL_S instead."""
    while frame is not None:
        path = frame.f_code.co_filename
        if _RCLPY in path:
            return False
        if path.startswith(_PROJECT):
            return True
        frame = frame.f_back
    return True


def split_args(argv: list[str], prog: str, description: str) -> list[str]:
    """Handle the non-ROS flags (--help, a bare --params-file) and return the argv rclpy should see."""
    if "--ros-args" in argv:
        cut = argv.index("--ros-args")
        ours, ros = argv[:cut], argv[cut:]
    else:
        ours, ros = argv, []
    parser = argparse.ArgumentParser(prog=prog, description=description, epilog=(
        "ROS arguments follow --ros-args, e.g. --ros-args -p image_size:=224 -r __ns:=/env0 "
        "--params-file params.yaml (the file's ros__parameters section)."))
    parser.add_argument("--params-file", action="append", default=[],
                        help="YAML file with a <node name>: ros__parameters: section (repeatable)")
    opts = parser.parse_args(ours)
    extra = [a for f in opts.params_file for a in ("--params-file", f)]
    if extra:
        ros = (ros or ["--ros-args"]) + extra
    return [prog] + ros


def declare_config(node: Node, config_cls):
    """Declare one ROS parameter per field of a config dataclass and return the filled-in config.

    A field that is itself a dataclass (a core's config nested in a node's) becomes dotted parameters,
    ``sampling.temperature``, so each setting keeps the one default its core gives it. A field whose type
    admits None takes ``none`` (any case) for None. The field's metadata["help"] becomes the parameter
    description (shown by `ros2 param describe`).
    """
    values: dict[str, object] = {}
    config = _declare_fields(node, config_cls(), "", values)
    node.get_logger().info("parameters: " + ", ".join(f"{k}={v!r}" for k, v in values.items()))
    return config


def _declare_fields(node: Node, defaults, prefix: str, declared: dict):
    hints = typing.get_type_hints(type(defaults))
    values = {}
    for f in dataclasses.fields(defaults):
        default, name = getattr(defaults, f.name), prefix + f.name
        if dataclasses.is_dataclass(default):
            values[f.name] = _declare_fields(node, default, name + ".", declared)
            continue
        optional = type(None) in typing.get_args(hints[f.name])
        descriptor = ParameterDescriptor(description=f.metadata.get("help", ""), dynamic_typing=optional)
        value = node.declare_parameter(name, default, descriptor).value
        if optional and (value is None or (isinstance(value, str) and value.lower() == "none")):
            value = None
        elif isinstance(default, float) and isinstance(value, int):
            value = float(value)
        elif isinstance(default, (list, tuple)):
            value = type(default)(value)
        values[f.name] = declared[name] = value
    return dataclasses.replace(defaults, **values)


def check_overrides(node: Node, argv: list[str]) -> None:
    """A parameter given to the node (params file or -p) that it does not declare is a typo that rclpy
    would ignore in silence; refuse it. rclpy keeps the overrides only in a private attribute."""
    unknown = sorted(name for name in node._parameter_overrides if not node.has_parameter(name))
    if unknown:
        raise ValueError(f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} for node "
                         f"'{node.get_name()}'{given_in(argv)}; the node logs every parameter it declares at start-up")


def given_in(argv: list[str]) -> str:
    files = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]
    return f" (given in {', '.join(files)} or -p)" if files else " (given with -p)"


def run_node(make_node: Callable[[], Node | list[Node]], args: list[str] | None, prog: str,
             description: str) -> int:
    """Init rclpy, build the node (or several composed in one process, sharing one executor thread),
    spin until SIGINT/SIGTERM or shutdown, clean up; returns the exit code.

    rclpy's own signal handlers are off: they shut the context down from another thread, which races
    with the executor taking a message (pybind11 then raises "Unable to convert call argument" in
    take_message). Ours run in the main thread: they note the stop and, unless the main thread is
    inside rclpy (`interruptible`), raise KeyboardInterrupt there, which cuts short a model load or a
    generation. Python drops an exception raised while a ``__del__`` runs, so the spin loop, in
    SIGNAL_POLL_S slices, also checks the note.

    The process ends after this: the last step freezes the garbage collector, because the interpreter's
    exit would otherwise walk every object torch and transformers made, which on a loaded machine takes
    seconds after the node has already stopped (docs/decisions.md); the OS frees the memory anyway.
    """
    argv = split_args(list(sys.argv[1:] if args is None else args), prog, description)
    stopping = []

    def on_signal(signum, frame):
        stopping.append(signum)
        if interruptible(frame):
            raise KeyboardInterrupt

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    executor = SingleThreadedExecutor()
    try:
        try:
            made = make_node()
            nodes = made if isinstance(made, list) else [made]
            for node in nodes:
                check_overrides(node, argv)
        except (ValueError, FileNotFoundError) as exc:   # what the node was given cannot work: the user's to fix
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        for node in nodes:
            executor.add_node(node)
        while rclpy.ok() and not stopping:   # the flag too: an interrupt raised inside a __del__ is swallowed
            executor.spin_once(timeout_sec=SIGNAL_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterException as exc:  # a -p or params-file value of the wrong type: the user's to fix
        print(f"{prog}: error: {exc}{given_in(argv)}", file=sys.stderr)
        return 2
    except Exception:
        if rclpy.ok() and not stopping:
            raise
        # a signal arrived inside a library call, which turned its KeyboardInterrupt into another error
    finally:
        for signum in (signal.SIGINT, signal.SIGTERM):  # a second signal ends a clean-up that hangs
            signal.signal(signum, signal.SIG_DFL)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        gc.freeze()
    return 0
