"""The goal commands as a user runs them, against the real stack: Ctrl-C on `unopush track` cancels the
goal over goal/cancel and exits 130 without a traceback; progress in a log is a line every few
seconds; `cancel` of an unknown goal says so and exits 1; UNOPUSH_CONNECT / UNOPUSH_PREFIX are honoured."""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import time

import pytest

from tests.service.stack import ServiceStack
from tests.support.processes import BIN

pytestmark = pytest.mark.integration

EXIT_INTERRUPTED = 130
LEARN_POSE = (-0.02, 0.0, 0.0)   # room for random pushes around it
PUSHES_BEFORE_SIGINT = 2   # feedback lines were printed, and exploring (of LEARN_PUSHES) still runs
LEARN_PUSHES = 60          # in lockstep on a fast machine 10 pushes take < 6 s: the goal must outlast the wait
EXIT_AFTER_SIGINT_S = 15.0  # cancel (the service answers once the goal stopped, <= 5 s) + result


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("cli")).start()
    yield s
    s.stop()


def env_without_unopush() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(("UNOPUSH_", "ZENOH_"))}


def start_track(stack: ServiceStack, goal_id: str, *extra: str, sigint_ignored: bool = False) -> subprocess.Popen:
    """`unopush track circle --learn 60` (exploring first: it runs long enough to be interrupted),
    returned once the service's feedback counted PUSHES_BEFORE_SIGINT pushes."""
    pushed = queue.Queue()

    def on_feedback(sample) -> None:
        feedback = json.loads(bytes(sample.payload.to_bytes()))
        if feedback["pushes"] >= PUSHES_BEFORE_SIGINT:
            pushed.put(feedback)

    sub = stack.session.declare_subscriber(stack.keys.goal_feedback(goal_id), on_feedback)
    try:
        proc = subprocess.Popen([str(BIN / "unopush"), "track", "circle", "--learn", str(LEARN_PUSHES), "--goal-id",
                                 goal_id, *stack.common, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env_without_unopush(),
                                preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored
                                else None)
        assert pushed.get(timeout=120)["state"] == "exploring"
    finally:
        sub.undeclare()
    time.sleep(1.0)  # the CLI printed the feedback it received
    return proc


def interrupt(proc: subprocess.Popen) -> tuple[str, str, float]:
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=EXIT_AFTER_SIGINT_S + 10)
    return out, err, time.monotonic() - t0


def test_ctrl_c_cancels_the_goal_and_exits_130_without_a_traceback(stack):
    stack.reset(pose=LEARN_POSE)
    proc = start_track(stack, "cli-sigint")
    out, err, took = interrupt(proc)
    assert proc.returncode == EXIT_INTERRUPTED, out + err
    assert "Traceback" not in err and took < EXIT_AFTER_SIGINT_S, err
    assert "cancelling goal cli-sigint" in err and "error: interrupted; goal cli-sigint canceled" in err
    # stderr is a pipe: whole lines, no redraws, pushes done/total while exploring
    assert "\r" not in err and "exploring  pushes 0/60" in err
    result = stack.wait_result("cli-sigint", 10.0)
    assert result.status == "canceled", result


def test_ctrl_c_with_json_prints_the_interruption_as_a_json_object(stack):
    stack.reset(pose=LEARN_POSE)
    proc = start_track(stack, "cli-sigint-json", "--json")
    out, err, _ = interrupt(proc)
    assert proc.returncode == EXIT_INTERRUPTED, out + err
    error = json.loads(out.strip().splitlines()[-1])
    assert error["code"] == "interrupted" and error["status"] == "canceled", error
    assert error["result"]["goal_id"] == "cli-sigint-json"
    feedback = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    assert feedback and feedback[0]["goal_id"] == "cli-sigint-json" and "Traceback" not in err


def test_sigint_cancels_even_when_the_parent_started_the_cli_with_sigint_ignored(stack):
    """A shell without job control starts `cmd &` with SIGINT ignored; Python would keep that."""
    stack.reset(pose=LEARN_POSE)
    proc = start_track(stack, "cli-sigint-ign", sigint_ignored=True)
    out, err, _ = interrupt(proc)
    assert proc.returncode == EXIT_INTERRUPTED, out + err
    assert stack.wait_result("cli-sigint-ign", 10.0).status == "canceled"


@pytest.mark.parametrize("as_json", [False, True])
def test_cancel_of_an_unknown_goal_says_so_and_exits_1(stack, as_json):
    out = subprocess.run([str(BIN / "unopush"), "cancel", "nope", *stack.common, *(["--json"] if as_json else [])],
                         capture_output=True, text=True, timeout=60, env=env_without_unopush())
    assert out.returncode == 1, out
    if as_json:
        assert json.loads(out.stdout.strip().splitlines()[-1]) == {
            "error": "no active goal 'nope'", "code": "not_active", "goal_id": "nope"}
    else:
        assert out.stderr.strip() == "error: no active goal 'nope'"


def test_status_reads_the_router_and_the_prefix_from_the_environment(stack):
    env = {**env_without_unopush(), "UNOPUSH_CONNECT": stack.endpoint, "UNOPUSH_PREFIX": stack.keys.prefix}
    out = subprocess.run([str(BIN / "unopush"), "status", "--json"], capture_output=True, text=True, timeout=60,
                         env=env)
    assert out.returncode == 0, out
    assert {"service", "endpoint"} <= set(json.loads(out.stdout.strip().splitlines()[-1])["components"])
    wrong = subprocess.run([str(BIN / "unopush"), "status", "--json", "--prefix", "uno/nobody"], capture_output=True,
                           text=True, timeout=60, env=env)
    assert wrong.returncode == 3  # the command line wins over UNOPUSH_PREFIX


def test_feedback_streams_ndjson_on_stdout_with_the_result_last(stack):
    stack.reset(pose=LEARN_POSE)
    out = subprocess.run([str(BIN / "unopush"), "learn", "--pushes", "2", "--save-as", "cli-ndjson", "--feedback",
                          *stack.common], capture_output=True, text=True, timeout=300, env=env_without_unopush())
    assert out.returncode == 0, out
    lines = [json.loads(line) for line in out.stdout.strip().splitlines()]
    feedback, result = lines[:-1], lines[-1]
    assert feedback and all(m["state"] == "exploring" and "tick" in m for m in feedback)
    assert [m["tick"] for m in feedback] == sorted(m["tick"] for m in feedback)
    assert result["status"] == "succeeded" and result["model"] == "cli-ndjson"


def test_detach_prints_the_id_and_leaves_the_goal_running(stack):
    stack.reset(pose=LEARN_POSE)
    out = subprocess.run([str(BIN / "unopush"), "track", "circle", "--learn", str(LEARN_PUSHES), "--goal-id",
                          "cli-detached", "--detach", *stack.common], capture_output=True, text=True, timeout=60,
                         env=env_without_unopush())
    assert out.returncode == 0 and out.stdout.strip() == "cli-detached", out
    cancel = subprocess.run([str(BIN / "unopush"), "cancel", "cli-detached", *stack.common], capture_output=True,
                            text=True, timeout=60, env=env_without_unopush())
    if cancel.returncode != 0:  # it should still be running: say what became of it
        pytest.fail(f"{cancel}\n{stack.wait_result('cli-detached', 10.0)}\n{stack.process_report()}")
    assert stack.wait_result("cli-detached", 30.0).status == "canceled"
