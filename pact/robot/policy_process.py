"""The policy in its own process: ``RemotePolicy`` (the bridge's side) and the worker's main.

Why a process of its own: the bridge's 500 Hz reference must never wait on torch (the GIL, a
slow first call, a crash in native code). The worker loads the exported policy and answers
sample requests over its stdin / stdout, one at a time, in order.

The bridge never blocks on it: ``submit(...)`` writes a request and returns a ``PendingAnswer``
at once; a reader thread takes each answer off the pipe as it arrives (and stamps its arrival);
``PendingAnswer.poll()`` returns the chunks once they are there, None before, and raises
``PolicyUnavailable`` for a dead worker or an error it answered. ``PolicyRuntime`` polls at every
30 Hz step, inserts an answer when it arrives (its actions already in the past are never
served) and, past ``timeout_s`` with no answer, counts an ``inference_late`` fault (its
watchdog): the gains slew to the low profile while the robot holds its targets. So killing or
stalling the policy process leaves the robot holding compliantly. ``sample(...)`` is the
blocking form (submit, then wait at most ``timeout_s``), for tools and tests.

The worker ignores SIGINT and runs in its own process group: a Ctrl-C at the bridge's terminal
is the bridge's to handle (release, then stop), never a dead policy mid-release.

Wire format: each message is an 8-byte little-endian length and a pickle (protocol 5). A request
is ``("sample", id, image, tau_ext, q, torque_change)``; an answer ``(id, chunks or error text,
compute seconds)``. The worker's first message is ``{"ready": True, "pid": ..., "stats": ...,
"runtime": ..., "runtime_choice": ...}``.
Run the worker by hand with ``python -m pact.robot.policy_process <policy dir> <M> <seed>
[<prior-mean first 0|1> [<extra latency s>]]``; the extra latency
(``robot.policy_extra_latency_s``) rehearses a slow policy against franky-sim.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.errors import PactError
from pact.data.stats import NormStats

_HEADER = struct.Struct("<Q")


class PolicyUnavailable(RuntimeError):
    """The policy process is dead, late or answered with an error (an inference fault)."""


def _write(stream, message: Any) -> None:
    data = pickle.dumps(message, protocol=5)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _read_exact(fd: int, size: int, deadline: float | None) -> bytes:
    chunks, remaining = [], size
    while remaining:
        if deadline is not None:
            wait = deadline - time.monotonic()
            if wait <= 0 or not select.select([fd], [], [], wait)[0]:
                raise TimeoutError
        data = os.read(fd, remaining)
        if not data:
            raise EOFError
        chunks.append(data)
        remaining -= len(data)
    return b"".join(chunks)


def _receive(fd: int, deadline: float | None) -> Any:
    (size,) = _HEADER.unpack(_read_exact(fd, _HEADER.size, deadline))
    return pickle.loads(_read_exact(fd, size, deadline))


class PendingAnswer:
    """One request in flight (``RemotePolicy.submit``)."""

    def __init__(self, remote: RemotePolicy, request_id: int, timeout_s: float) -> None:
        self.remote, self.request_id = remote, request_id
        self.sent_at = time.monotonic()
        self.deadline = self.sent_at + timeout_s
        self.latency_s = float("nan")  # arrival - sending, once arrived
        self.compute_s = float("nan")  # the worker's own time for it

    def poll(self) -> np.ndarray | None:
        """(M, k+1, d_a) normalised chunks once arrived, None before (PolicyUnavailable)."""
        return self.remote._collect(self)

    def overdue(self) -> bool:
        """Past its deadline and not arrived (the runtime's watchdog reads it)."""
        return time.monotonic() > self.deadline and self.request_id in self.remote._waiting


class RemotePolicy:
    """The bridge's handle on a policy worker: ``submit`` / ``sample`` and ``denormalize``."""

    def __init__(self, policy_dir: str | Path, num_samples: int, seed: int,
                 timeout_s: float, start_timeout_s: float = 180.0,
                 prior_mean_first: bool = False, extra_latency_s: float = 0.0,
                 runtime: str = "auto") -> None:
        self.timeout_s = float(timeout_s)
        command = [sys.executable, "-m", "pact.robot.policy_process", str(policy_dir),
                   str(int(num_samples)), str(int(seed)), str(int(prior_mean_first)),
                   repr(float(extra_latency_s)), str(runtime)]
        # process_group=0: a terminal's Ctrl-C reaches the bridge, not the worker
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        process_group=0)
        self._fd = self.process.stdout.fileno()
        try:
            hello = _receive(self._fd, time.monotonic() + start_timeout_s)
        except (TimeoutError, EOFError):
            self.close()
            raise PactError(f"policy={policy_dir}: the policy process did not start (see its "
                            "stderr above)") from None
        if not (isinstance(hello, dict) and hello.get("ready")):
            self.close()
            raise PactError(f"policy={policy_dir}: {hello}")
        self.pid = int(hello["pid"])
        self.stats = NormStats.from_dict(hello["stats"], f"{policy_dir} stats")
        # what samples (controller.inference_runtime=auto resolved in the worker) and why
        self.runtime = str(hello.get("runtime", runtime))
        self.runtime_choice = str(hello.get("runtime_choice", ""))
        self.num_samples = int(num_samples)
        self._next_id = 0
        self._waiting: set[int] = set()  # ids sent and not yet answered
        self._answers: dict[int, tuple[Any, float, float]] = {}  # id -> (answer, t, compute)
        self._gone: str | None = None  # why the worker can no longer answer
        self._lock = threading.Condition()
        self._reader = threading.Thread(target=self._read_answers, name="policy-answers",
                                        daemon=True)
        self._reader.start()

    # ------------------------------------------------------------------ the reader thread
    def _read_answers(self) -> None:
        while True:
            try:
                request_id, answer, compute_s = _receive(self._fd, None)
            except (EOFError, OSError, ValueError) as err:
                with self._lock:
                    self._gone = (f"policy process gone (exit code {self.process.poll()}): "
                                  f"{type(err).__name__}")
                    self._lock.notify_all()
                return
            arrived = time.monotonic()
            with self._lock:
                if request_id in self._waiting:  # an abandoned request's answer is dropped
                    self._answers[request_id] = (answer, arrived, compute_s)
                self._lock.notify_all()

    # ------------------------------------------------------------------ requests
    def submit(self, image: np.ndarray, torque: np.ndarray,
               joint_position: np.ndarray | None = None,
               torque_change: np.ndarray | None = None) -> PendingAnswer:
        """(H, W, 3) uint8, (7,) N m, (7,) rad, (7,) N m -> a PendingAnswer, without waiting."""
        with self._lock:
            if self._gone:
                raise PolicyUnavailable(self._gone)
            request_id = self._next_id
            self._next_id += 1
            self._waiting.add(request_id)
        pending = PendingAnswer(self, request_id, self.timeout_s)
        try:
            _write(self.process.stdin, ("sample", request_id, np.asarray(image),
                                        np.asarray(torque),
                                        None if joint_position is None
                                        else np.asarray(joint_position),
                                        None if torque_change is None
                                        else np.asarray(torque_change)))
        except (BrokenPipeError, OSError) as err:
            self.abandon(pending)
            raise PolicyUnavailable(f"policy process gone (exit code {self.process.poll()}): "
                                    f"{type(err).__name__}") from None
        return pending

    def _collect(self, pending: PendingAnswer) -> np.ndarray | None:
        with self._lock:
            entry = self._answers.pop(pending.request_id, None)
            if entry is None:
                if self._gone and pending.request_id in self._waiting:
                    self._waiting.discard(pending.request_id)
                    raise PolicyUnavailable(self._gone)
                return None
            self._waiting.discard(pending.request_id)
        answer, arrived, compute_s = entry
        pending.latency_s, pending.compute_s = arrived - pending.sent_at, compute_s
        if isinstance(answer, str):
            raise PolicyUnavailable(answer)
        return answer

    def abandon(self, pending: PendingAnswer) -> None:
        """No longer wanted: its answer, if it ever comes, is dropped."""
        with self._lock:
            self._waiting.discard(pending.request_id)
            self._answers.pop(pending.request_id, None)

    def sample(self, image: np.ndarray, torque: np.ndarray,
               joint_position: np.ndarray | None = None,
               torque_change: np.ndarray | None = None) -> np.ndarray:
        """The blocking form: submit, then wait at most ``timeout_s`` -> (M, k+1, d_a)
        normalised chunks (PolicyUnavailable when late, gone or failed)."""
        pending = self.submit(image, torque, joint_position, torque_change)
        with self._lock:
            self._lock.wait_for(lambda: pending.request_id in self._answers or self._gone,
                                timeout=max(0.0, pending.deadline - time.monotonic()))
        answer = pending.poll()
        if answer is None:
            self.abandon(pending)
            raise PolicyUnavailable(f"no answer within {self.timeout_s:.3f} s")
        return answer

    def denormalize(self, chunk: np.ndarray) -> np.ndarray:
        return self.stats.denormalize_action(np.asarray(chunk, dtype=np.float64))

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self.process.stdin.close()
                self.process.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.process.kill()
                self.process.wait()


def main(argv: list[str]) -> None:
    """The worker: load the policy, announce it, answer requests until stdin closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the bridge handles Ctrl-C (module doc)
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    sys.stdout = sys.stderr  # library prints must never corrupt the wire
    policy_dir, num_samples, seed = argv[0], int(argv[1]), int(argv[2])
    prior_mean_first = len(argv) > 3 and argv[3] == "1"  # controller.execute=prior_mean
    extra_latency_s = float(argv[4]) if len(argv) > 4 else 0.0  # a rehearsal's slow policy
    runtime = argv[5] if len(argv) > 5 else "auto"  # controller.inference_runtime
    import torch

    from pact.model import load_policy

    torch.set_num_threads(1)  # measured: one thread beats two on small shared CPUs
    try:
        why = f"controller.inference_runtime={runtime}"
        if runtime == "auto":  # OpenVINO where it matches torch (pact.model.graph)
            from pact.model.graph import choose_runtime

            policy = load_policy(policy_dir)
            runtime, why = choose_runtime(policy, num_samples, prior_mean_first)
            policy = policy if runtime == "torch" else policy.with_runtime(runtime)
        else:
            policy = load_policy(policy_dir, runtime=runtime)
        # a graph runtime compiles before "ready", not at the first request
        policy.prepare(num_samples, prior_mean_first)
    except (OSError, ValueError, ImportError) as err:
        _write(out, f"cannot load the policy: {err}")
        return
    generator = torch.Generator().manual_seed(seed)
    _write(out, {"ready": True, "pid": os.getpid(), "stats": policy.stats.to_dict(),
                 "runtime": runtime, "runtime_choice": why})
    stdin = sys.stdin.buffer
    while True:
        header = stdin.read(_HEADER.size)
        if len(header) < _HEADER.size:
            return
        _, request_id, image, torque, joint_position, torque_change = pickle.loads(
            stdin.read(_HEADER.unpack(header)[0]))
        started = time.perf_counter()
        try:
            answer: Any = policy.sample(image, torque, num_samples=num_samples,
                                        generator=generator, joint_position=joint_position,
                                        torque_change=torque_change,
                                        prior_mean_first=prior_mean_first)
        except Exception as err:  # the bridge counts it as a fault and goes on
            answer = f"{type(err).__name__}: {err}"
        if extra_latency_s > 0:
            time.sleep(extra_latency_s)
        _write(out, (request_id, answer, time.perf_counter() - started))


if __name__ == "__main__":
    main(sys.argv[1:])
