"""`era launch`: a graph of real node processes, log prefixes, and stopping everything together."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
FIXTURE = "tests.era_ros.graph.fixture_nodes:main"


def write_graph(tmp_path, nodes: str) -> Path:
    path = tmp_path / "graph.yaml"
    path.write_text("nodes:\n" + nodes)
    return path


def launch(graph: Path):
    return subprocess.Popen([sys.executable, "-u", "-m", "era_ros.cli", "launch", str(graph)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def child_pids(log: str) -> dict[str, int]:
    return {m[0]: int(m[1]) for m in re.findall(r"\[launch\] started (\S+) \(pid (\d+)\)", log)}


def test_failing_node_stops_the_graph(tmp_path):
    graph = write_graph(tmp_path, f"""
  - {{name: a, executable: "{FIXTURE}", namespace: /env0, parameters: {{label: first}}}}
  - {{name: b, executable: "{FIXTURE}", namespace: /env1, parameters: {{label: second}}}}
  - {{name: crasher, executable: "{FIXTURE}", parameters: {{fail_after: 2.0}}}}
""")
    proc = launch(graph)
    out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 3, out
    assert "node 'crasher' failed with exit code 3" in out
    assert "[a] " in out and "label='first'" in out and "namespace=/env1" in out
    pids = child_pids(out)
    assert set(pids) == {"a", "b", "crasher"}
    assert not any(alive(p) for p in pids.values())


def test_sigint_stops_all_children_cleanly(tmp_path):
    graph = write_graph(tmp_path, f"""
  - {{name: a, executable: "{FIXTURE}"}}
  - {{name: b, executable: "{FIXTURE}", namespace: /env1}}
""")
    proc = launch(graph)
    lines = []
    deadline = time.monotonic() + 60
    while sum("parameters:" in line for line in lines) < 2 and time.monotonic() < deadline:
        lines.append(proc.stdout.readline())
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=60)
    out = "".join(lines) + rest
    assert proc.returncode == 0, out
    assert "Traceback" not in out
    assert not any(alive(p) for p in child_pids(out).values())


def test_required_node_exit_ends_graph_with_its_code(tmp_path):
    graph = write_graph(tmp_path, f"""
  - {{name: a, executable: "{FIXTURE}"}}
  - {{name: job, executable: "{FIXTURE}", required: true, parameters: {{fail_after: 1.0}}}}
""")
    proc = launch(graph)
    out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 3 and "node 'job' failed" in out


def test_bad_graph_file_is_a_clear_error(tmp_path):
    graph = write_graph(tmp_path, "  - {name: x, executable: no-such-node}\n")
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "launch", str(graph)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "unknown executable 'no-such-node'" in out.stderr


def test_a_relative_namespace_is_a_clear_error_before_any_node_starts(tmp_path):
    graph = write_graph(tmp_path, f"  - {{name: a, executable: '{FIXTURE}'}}\n"
                                  f"  - {{name: b, executable: '{FIXTURE}', namespace: vis}}\n")
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "launch", str(graph)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "namespace 'vis' must start with '/'" in out.stderr
    assert "[launch] started" not in out.stdout + out.stderr


def test_the_graph_stops_when_the_process_that_started_it_is_killed(tmp_path):
    """A parent that dies without its clean-up (SIGKILL here) takes its graph with it under --exit-with-parent;
    without the flag the graph keeps running, as a graph started by hand and left in the background should."""
    graph = write_graph(tmp_path, f"""
  - {{name: a, executable: "{FIXTURE}"}}
""")
    logs = {}
    for flag in ("--exit-with-parent", ""):
        log = tmp_path / f"launch{flag}.log"
        starter = (f"import subprocess, sys, time; subprocess.Popen([sys.executable, '-u', '-m', 'era_ros.cli', "
                   f"'launch', *{[flag] if flag else []!r}, {str(graph)!r}], stdout=open({str(log)!r}, 'w'), "
                   "stderr=subprocess.STDOUT); time.sleep(600)")
        parent = subprocess.Popen([sys.executable, "-c", starter], cwd=ROOT)
        deadline = time.monotonic() + 60
        while "parameters:" not in (log.read_text() if log.exists() else "") and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = child_pids(log.read_text())
        assert set(pids) == {"a"}, log.read_text()
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + (30 if flag else 5)    # the stop takes about a second; 30 is for a busy machine
        while alive(pids["a"]) and time.monotonic() < deadline:
            time.sleep(0.1)
        logs[flag] = (alive(pids["a"]), log.read_text())
        if alive(pids["a"]):
            launcher = [int(p) for p in subprocess.run(["pgrep", "-f", f"launch {graph}"], capture_output=True,
                                                        text=True).stdout.split()]
            for pid in launcher:
                os.kill(pid, signal.SIGINT)      # the orphan the flagless case leaves on purpose
            deadline = time.monotonic() + 30
            while alive(pids["a"]) and time.monotonic() < deadline:
                time.sleep(0.1)
    assert logs["--exit-with-parent"][0] is False, logs["--exit-with-parent"][1]
    assert "has exited; stopping the graph" in logs["--exit-with-parent"][1]
    assert logs[""][0] is True, logs[""][1]
