"""`era launch graph.yaml`: start a whole node graph as child processes, the part of ros2 launch we need.

A graph file lists nodes; each runs in its own process (as `ros2 run` would), with its namespace,
parameters and extra arguments turned into `--ros-args`. The launcher prefixes every log line with the
node's name, and stops everything (SIGINT, then SIGTERM, then SIGKILL) on Ctrl-C, on SIGTERM, when a node
fails (the exit code is non-zero and names the node), when a node marked `required` exits, or, with
`--exit-with-parent`, when the process that started the launcher is gone.

    nodes:
      - name: sim                 # label for logs; also passed as __node unless `node_name: false`
        executable: era-sim-node  # a console script of an installed package, or module:function
        namespace: /env0
        parameters: {image_size: 224}
        params_file: params.yaml  # optional
        args: []                  # extra arguments before --ros-args
        env: {}                   # extra environment variables
        required: false           # true: when this node exits (even with 0) the graph stops
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path

import yaml


class LaunchError(ValueError):
    """A graph file that cannot be launched (unknown executable, missing field, bad YAML)."""


@dataclass
class NodeSpec:
    name: str = field(metadata={"help": "label used in log prefixes and as the ROS node name"})
    executable: str = field(metadata={"help": "console script name (era-sim-node) or module:function"})
    namespace: str = field(default="", metadata={"help": "ROS namespace, e.g. /env0"})
    parameters: dict = field(default_factory=dict, metadata={"help": "ROS parameters, name: value"})
    params_file: str = field(default="", metadata={"help": "YAML parameter file (ros__parameters)"})
    args: list = field(default_factory=list, metadata={"help": "arguments placed before --ros-args"})
    env: dict = field(default_factory=dict, metadata={"help": "extra environment variables"})
    required: bool = field(default=False, metadata={"help": "stop the whole graph when this node exits"})
    node_name: bool = field(default=True, metadata={"help": "remap the node name to `name` (__node:=name)"})


def load_graph(path: str | Path) -> list[NodeSpec]:
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise LaunchError(f"cannot read graph file {path}: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("nodes"), list) or not doc["nodes"]:
        raise LaunchError(f"{path}: expected a mapping with a non-empty `nodes:` list")
    specs = []
    for i, entry in enumerate(doc["nodes"]):
        try:
            specs.append(NodeSpec(**entry))
        except TypeError as exc:
            raise LaunchError(f"{path}: node #{i}: {exc}") from exc
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise LaunchError(f"{path}: node names must be unique, got {names}")
    return specs


def _ros_value(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("\n...").strip()


def command_for(spec: NodeSpec) -> list[str]:
    """The child's argv: the entry point run by this interpreter (same venv, same ROS bootstrap)."""
    target = spec.executable
    if ":" not in target:
        found = [ep for ep in entry_points(group="console_scripts") if ep.name == target]
        if not found:
            raise LaunchError(f"node '{spec.name}': unknown executable '{target}' (no such console script)")
        target = found[0].value
    module, _, func = target.partition(":")
    code = f"import sys; from {module} import {func} as main; sys.exit(main())"
    ros = ["--ros-args"]
    if spec.node_name:
        ros += ["-r", f"__node:={spec.name}"]
    if spec.namespace:
        if not spec.namespace.startswith("/"):     # rcl refuses a relative one only inside the child
            raise LaunchError(f"node '{spec.name}': namespace '{spec.namespace}' must start with '/' "
                              f"(e.g. /{spec.namespace})")
        ros += ["-r", f"__ns:={spec.namespace}"]
    for k, v in spec.parameters.items():
        ros += ["-p", f"{k}:={_ros_value(v)}"]
    if spec.params_file:
        ros += ["--params-file", spec.params_file]
    return [sys.executable, "-u", "-c", code, *map(str, spec.args), *ros]


class Graph:
    """The running children; `wait()` returns the launcher's exit code."""

    def __init__(self, specs: list[NodeSpec], out=None, stop_timeout: float = 10.0, parent: int | None = None):
        self.specs = specs
        self.parent = parent     # stop the graph once this process is no longer our parent
        self.out = out or sys.stdout
        self.stop_timeout = stop_timeout
        self.procs: dict[str, subprocess.Popen] = {}
        self._print_lock = threading.Lock()
        self._stopping = threading.Event()

    def log(self, name: str, line: str) -> None:
        with self._print_lock:
            self.out.write(f"[{name}] {line}\n")
            self.out.flush()

    def start(self) -> None:
        commands = [command_for(spec) for spec in self.specs]     # a bad spec stops the graph before any child
        for spec, command in zip(self.specs, commands):
            env = {**os.environ, **{k: str(v) for k, v in spec.env.items()}, "PYTHONUNBUFFERED": "1"}
            proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    env=env, text=True, bufsize=1, start_new_session=True)
            self.procs[spec.name] = proc
            threading.Thread(target=self._pump, args=(spec.name, proc), daemon=True).start()
            self.log("launch", f"started {spec.name} (pid {proc.pid}): {spec.executable}")

    def _pump(self, name: str, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.log(name, line.rstrip("\n"))

    def stop(self) -> None:
        """SIGINT every child still running, then escalate for the ones that do not exit in time."""
        self._stopping.set()
        for sig, grace in ((signal.SIGINT, self.stop_timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                return
            for p in alive:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)

    def wait(self) -> int:
        """Block until the graph ends; a failing or required node ends it for everyone."""
        required = {s.name for s in self.specs if s.required}
        code = 0
        while not self._stopping.is_set():
            finished = {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}
            failed = [(n, rc) for n, rc in finished.items() if rc != 0]
            if failed:
                name, rc = failed[0]
                self.log("launch", f"node '{name}' failed with exit code {rc}; stopping the graph")
                code = rc if rc > 0 else 1
                self.stop()
            elif required & finished.keys():
                self.log("launch", f"required node '{sorted(required & finished.keys())[0]}' finished; "
                                   "stopping the graph")
                self.stop()
            elif len(finished) == len(self.procs):
                break
            elif self.parent is not None and os.getppid() != self.parent:
                self.log("launch", f"the process that started this graph (pid {self.parent}) has exited; "
                                   "stopping the graph")
                self.stop()
            time.sleep(0.05)
        for proc in self.procs.values():
            proc.wait()
        return code


def launch(path: str | Path, out=None, exit_with_parent: bool = False) -> int:
    graph = Graph(load_graph(path), out=out, parent=os.getppid() if exit_with_parent else None)

    def on_signal(signum, _frame):
        graph.log("launch", f"received {signal.Signals(signum).name}; stopping all nodes")
        threading.Thread(target=graph.stop, daemon=True).start()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    graph.start()
    code = graph.wait()
    graph.log("launch", f"all nodes stopped (exit code {code})")
    return code


def register(subparsers) -> None:
    p = subparsers.add_parser("launch", help="start a node graph from a YAML file (see era_ros/graph/launch.py)")
    p.add_argument("graph", help="graph file with a `nodes:` list")
    p.add_argument("--exit-with-parent", action="store_true",
                   help="stop the graph when the process that started this launcher exits, even by SIGKILL "
                        "(the trainer and the evaluator set it, so their graphs never outlive them)")
    p.set_defaults(func=lambda args: _run(args.graph, args.exit_with_parent))


def _run(path: str, exit_with_parent: bool = False) -> int:
    try:
        return launch(path, exit_with_parent=exit_with_parent)
    except LaunchError as exc:
        print(f"era launch: error: {exc}", file=sys.stderr)
        return 2
