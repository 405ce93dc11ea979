"""The policy in its own process: ``RemotePolicy`` (the bridge's side) and the worker's main.

Why a process of its own: the bridge's 500 Hz loop must never wait on torch (the GIL, a slow
first call, a crash in native code). The worker loads the exported policy and answers
``sample(image, tau_ext) -> (M, k+1, d_a)`` requests over its stdin / stdout; the bridge waits at
most ``timeout_s`` for an answer. A late answer, a dead worker or an error are all exceptions of
``sample``, which ``PolicyRuntime`` counts as an ``inference_error`` fault: the gains slew to the
low profile and the last valid target is held. So killing the policy process leaves the robot
holding compliantly.

Wire format: each message is an 8-byte little-endian length and a pickle (protocol 5). The
worker's first message is ``{"ready": True, "pid": ..., "stats": NormStats.to_dict(), ...}``.
Run the worker by hand with ``python -m pact.robot.policy_process <policy dir> <M> <seed>``.
"""

from __future__ import annotations

import os
import pickle
import select
import struct
import subprocess
import sys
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


class RemotePolicy:
    """The bridge's handle on a policy worker: ``sample`` (M chunks) and ``denormalize``."""

    def __init__(self, policy_dir: str | Path, num_samples: int, seed: int,
                 timeout_s: float, start_timeout_s: float = 180.0,
                 prior_mean_first: bool = False) -> None:
        self.timeout_s = float(timeout_s)
        command = [sys.executable, "-m", "pact.robot.policy_process", str(policy_dir),
                   str(int(num_samples)), str(int(seed)), str(int(prior_mean_first))]
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._fd = self.process.stdout.fileno()
        self._pending = 0  # answers still owed for requests that timed out
        try:
            hello = self._receive(time.monotonic() + start_timeout_s)
        except (TimeoutError, EOFError):
            self.close()
            raise PactError(f"policy={policy_dir}: the policy process did not start (see its "
                            "stderr above)") from None
        if not (isinstance(hello, dict) and hello.get("ready")):
            self.close()
            raise PactError(f"policy={policy_dir}: {hello}")
        self.pid = int(hello["pid"])
        self.stats = NormStats.from_dict(hello["stats"], f"{policy_dir} stats")
        self.num_samples = int(num_samples)

    def _receive(self, deadline: float | None) -> Any:
        (size,) = _HEADER.unpack(_read_exact(self._fd, _HEADER.size, deadline))
        return pickle.loads(_read_exact(self._fd, size, deadline))

    def sample(self, image: np.ndarray, torque: np.ndarray,
               joint_position: np.ndarray | None = None,
               torque_change: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8, (7,) N m, (7,) rad, (7,) N m (the torque change) -> (M, k+1, d_a)
        normalised chunks (PolicyUnavailable)."""
        deadline = time.monotonic() + self.timeout_s
        try:
            while self._pending:  # drop answers to requests that came too late
                self._receive(deadline)
                self._pending -= 1
            _write(self.process.stdin, ("sample", np.asarray(image), np.asarray(torque),
                                        None if joint_position is None
                                        else np.asarray(joint_position),
                                        None if torque_change is None
                                        else np.asarray(torque_change)))
            self._pending += 1
            answer = self._receive(deadline)
            self._pending -= 1
        except TimeoutError:
            raise PolicyUnavailable(f"no answer within {self.timeout_s:.3f} s") from None
        except (EOFError, BrokenPipeError, OSError) as err:
            code = self.process.poll()
            raise PolicyUnavailable(f"policy process gone (exit code {code}): "
                                    f"{type(err).__name__}") from None
        if isinstance(answer, str):
            raise PolicyUnavailable(answer)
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
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    sys.stdout = sys.stderr  # library prints must never corrupt the wire
    policy_dir, num_samples, seed = argv[0], int(argv[1]), int(argv[2])
    prior_mean_first = len(argv) > 3 and argv[3] == "1"  # controller.execute=prior_mean
    import torch

    from pact.model import load_policy

    torch.set_num_threads(1)  # measured: one thread beats two on small shared CPUs
    try:
        policy = load_policy(policy_dir)
    except (OSError, ValueError) as err:
        _write(out, f"cannot load the policy: {err}")
        return
    generator = torch.Generator().manual_seed(seed)
    _write(out, {"ready": True, "pid": os.getpid(), "stats": policy.stats.to_dict()})
    stdin = sys.stdin.buffer
    while True:
        header = stdin.read(_HEADER.size)
        if len(header) < _HEADER.size:
            return
        _, image, torque, joint_position, torque_change = pickle.loads(
            stdin.read(_HEADER.unpack(header)[0]))
        try:
            answer: Any = policy.sample(image, torque, num_samples=num_samples,
                                        generator=generator, joint_position=joint_position,
                                        torque_change=torque_change,
                                        prior_mean_first=prior_mean_first)
        except Exception as err:  # the bridge counts it as a fault and goes on
            answer = f"{type(err).__name__}: {err}"
        _write(out, answer)


if __name__ == "__main__":
    main(sys.argv[1:])
