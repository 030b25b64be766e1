"""`era launch`: a graph of real node processes, log prefixes, and stopping everything together."""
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
