"""Console-script conventions of `ros2 run`: --ros-args -p, params files, namespaces, clean SIGINT/SIGTERM."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
CMD = [sys.executable, "-u", "-m", "tests.era_ros.graph.fixture_nodes"]


def start(*args):
    return subprocess.Popen([*CMD, *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for(proc, text, timeout=30.0):
    """Read the node's log until `text` shows up; returns everything read."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        seen.append(line)
        if text in line:
            return "".join(seen)
    raise AssertionError(f"'{text}' not in node output:\n{''.join(seen)}")


def stop(proc, sig=signal.SIGINT):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:   # a node that ignored the signal must not outlive the test
        proc.kill()
        out, _ = proc.communicate()
        raise AssertionError(f"the node ignored {signal.Signals(sig).name} for 20 s:\n{out}") from None
    return proc.returncode, out


def test_ros_args_parameters_and_namespace():
    proc = start("--ros-args", "-p", "label:=hello", "-p", "rate:=2.5", "-p", "count:=7", "-r", "__ns:=/env3")
    log = wait_for(proc, "namespace=")
    code, _ = stop(proc)
    assert "label='hello', rate=2.5, count=7" in log
    assert "namespace=/env3" in log
    assert code == 0


def test_nested_configs_are_dotted_parameters_with_one_default_each(tmp_path):
    proc = start("--ros-args", "-p", "inner.gain:=2.0", "-p", "inner.limit:=5", "-p", "inner.steps:=none")
    log = wait_for(proc, "namespace=")
    stop(proc)
    assert "inner.gain=2.0, inner.limit=5, inner.steps=None" in log
    assert "inner=InnerConfig(gain=2.0, limit=5, steps=None)" in log

    params = tmp_path / "params.yaml"
    params.write_text("fixture:\n  ros__parameters:\n    inner:\n      gain: 3.0\n")
    proc = start("--params-file", str(params))
    log = wait_for(proc, "namespace=")
    stop(proc)
    assert "inner=InnerConfig(gain=3.0, limit=None, steps=1)" in log


def test_a_parameter_of_the_wrong_type_is_refused_by_name():
    proc = start("--ros-args", "-p", "inner.gain:=loud")
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "Traceback" not in out
    assert "fixture: error: Trying to set parameter 'inner.gain' to 'loud'" in out


@pytest.mark.parametrize("form", ["bare", "ros-args"])
def test_params_file(tmp_path, form):
    params = tmp_path / "params.yaml"
    params.write_text("fixture:\n  ros__parameters:\n    label: from_file\n    count: 42\n")
    args = ["--params-file", str(params)] if form == "bare" else ["--ros-args", "--params-file", str(params)]
    proc = start(*args)
    log = wait_for(proc, "parameters:")
    stop(proc)
    assert "label='from_file', rate=1.0, count=42" in log


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_exits_zero_without_traceback(sig):
    proc = start()
    wait_for(proc, "parameters:")
    code, out = stop(proc, sig)
    assert code == 0, out
    assert "Traceback" not in out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_busy_taking_messages_exits_zero(sig):
    """A signal that lands while the executor takes a message or runs a callback still ends the node
    quietly (rclpy's own handlers shut the context down from another thread, which once broke a take)."""
    for delay in (0.05, 0.3, 0.6):
        proc = start("--ros-args", "-p", "flood:=true")
        wait_for(proc, "flooding")
        time.sleep(delay)
        code, out = stop(proc, sig)
        assert code == 0 and "Traceback" not in out, f"after {delay} s:\n{out}"


def test_a_signal_swallowed_by_a_finalizer_still_stops_the_node():
    """Python drops an exception raised inside __del__ ("Exception ignored in ..."): the node must stop
    on the signal anyway (once it printed that and spun on)."""
    for delay in (0.1, 0.3, 0.5, 0.7):
        proc = start("--ros-args", "-p", "busy_finalizers:=true")
        wait_for(proc, "finalizing")
        time.sleep(delay)
        code, out = stop(proc)
        assert code == 0, f"after {delay} s:\n{out}"


def test_help_lists_ros_args():
    out = subprocess.run([*CMD, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "--ros-args" in out.stdout


def test_real_node_reports_ros_args_and_params_file(tmp_path):
    """The same conventions on a shipped console script (era-reward-node)."""
    params = tmp_path / "reward.yaml"
    params.write_text("reward_node:\n  ros__parameters:\n    use_behavior: false\n    shaping_steps: 50\n")
    exe = str(Path(sys.executable).with_name("era-reward-node"))
    proc = subprocess.Popen([exe, "--ros-args", "-p", "low_success:=5.0", "--params-file", str(params)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = wait_for(proc, "parameters:")
    code, _ = stop(proc)
    assert "use_behavior=False, shaping_steps=50" in log and "low_success=5.0" in log
    assert code == 0


def _frame_in(*files):
    """The innermost frame of a chain of calls, outermost first, each in a function compiled as if it
    lived in that file."""
    code = "import sys\ndef call(inner):\n    return inner() if inner else sys._getframe()\n"
    inner = None
    for path in reversed(files):
        scope = {}
        exec(compile(code, path, "exec"), scope)
        inner = (lambda f, i: (lambda: f(i)))(scope["call"], inner)
    return inner()


def test_a_signal_interrupts_project_code_and_libraries_it_calls_but_never_rclpy():
    from era_ros.graph.node_runtime import _PROJECT, interruptible

    ours, rclpy_file, torch_file = _PROJECT[1] + "hf_backend.py", "/v/site-packages/rclpy/task.py", "/v/torch/nn.py"
    assert interruptible(_frame_in(ours, torch_file))                 # a generation: cut short
    assert not interruptible(_frame_in(rclpy_file))                   # the executor between callbacks
    assert not interruptible(_frame_in(ours, rclpy_file))             # a callback inside publish()
    assert not interruptible(_frame_in(rclpy_file, "/usr/lib/python3.11/threading.py"))   # stdlib under rclpy
    assert interruptible(_frame_in(rclpy_file, ours, torch_file))     # a callback the executor runs
