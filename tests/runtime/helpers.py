"""Starting peer processes (they inherit the loopback environment of tests/conftest.py)."""

import os
import subprocess
import sys
from pathlib import Path

PEER = str(Path(__file__).with_name("peer.py"))
NODE_SCRIPT = str(Path(__file__).with_name("param_node.py"))


class Peer:
    def __init__(self, *args: str, env: dict | None = None) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, PEER, *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env if env is not None else dict(os.environ),
        )

    def expect(self, prefix: str) -> str:
        """Read stdout lines until one starts with ``prefix`` (EOF -> AssertionError)."""
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(prefix):
                return line.strip()
        raise AssertionError(f"peer ended before {prefix!r}: {self.stderr()}")

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self, timeout: float = 20.0) -> int:
        if self.proc.stdin and not self.proc.stdin.closed:
            self.proc.stdin.close()
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise

    def stderr(self) -> str:
        if self.proc.poll() is None:
            return "(running)"
        return self.proc.stderr.read() if self.proc.stderr else ""

    def __enter__(self) -> "Peer":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


class NodeProcess:
    """tests/runtime/param_node.py as another process (namespace /robot)."""

    def __init__(self, *ros_args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, NODE_SCRIPT, "--ros-args", "-r", "__ns:=/robot", *ros_args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        self.lines: list[str] = []
        for line in self.proc.stdout:  # type: ignore[union-attr]
            self.lines.append(line.strip())
            if line.startswith("READY"):
                break
        else:
            err = self.proc.stderr.read()  # type: ignore[union-attr]
            raise AssertionError(f"node ended early: {err}")

    def close(self) -> tuple[list[str], str]:
        """SIGTERM; (stdout lines, stderr)."""
        self.proc.terminate()
        out, err = self.proc.communicate(timeout=20)
        assert self.proc.returncode == 0, err
        return self.lines + out.splitlines(), err

    def __enter__(self) -> "NodeProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
