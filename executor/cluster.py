"""A throwaway Ray cluster on this machine (loopback), for the tests and the scaling benchmark.

``ray start --head`` and, for each further node, ``ray start --address``, as a user starts a real
cluster; its own token for Ray's token authentication; :meth:`LocalCluster.stop` ends only this
cluster's processes (``ray stop`` would end every cluster on the machine).
"""

from __future__ import annotations

import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from executor import ExecutorError


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LocalCluster:
    """``nodes`` Ray nodes of ``cpus`` CPUs each on 127.0.0.1. While it runs, this process's
    environment points Ray at its token (``RAY_AUTH_TOKEN_PATH``)."""

    def __init__(self, nodes: int = 1, cpus: int = 1):
        self.temp = tempfile.mkdtemp(prefix="v2pray", dir="/tmp")  # short: Ray's socket paths are limited
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.node_ports: list[int] = []  # the node-manager port of each node after the head
        token = Path(self.temp) / "auth_token"
        token.write_text(secrets.token_hex(32))
        self._saved = {k: os.environ.get(k) for k in ("RAY_AUTH_TOKEN_PATH", "RAY_USAGE_STATS_ENABLED")}
        os.environ.update(RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0")
        os.environ.setdefault("MUJOCO_GL", "egl")  # the nodes' workers render offscreen
        self._common = ["--num-cpus", str(cpus), "--node-ip-address", "127.0.0.1", "--disable-usage-stats"]
        try:
            self._ray("start", "--head", "--port", str(self.port), "--include-dashboard=false", "--temp-dir",
                      self.temp, *self._common)
            for _ in range(nodes - 1):
                self.add_node()
            self.wait_for(nodes)
        except BaseException:
            self.stop()
            raise

    def _ray(self, *args) -> None:
        exe = Path(sys.executable).with_name("ray")
        r = subprocess.run([str(exe), *args], env=dict(os.environ), capture_output=True, text=True, timeout=180)
        if r.returncode != 0:
            raise ExecutorError(f"ray {args[0]} failed: {(r.stderr or r.stdout).strip().splitlines()[-1:]}")

    def add_node(self) -> None:
        port = free_port()
        self._ray("start", "--address", self.address, "--node-manager-port", str(port), *self._common)
        self.node_ports.append(port)

    def alive(self) -> int:
        """How many nodes the cluster counts as alive."""
        import ray

        own = not ray.is_initialized()
        if own:
            ray.init(address=self.address, logging_level="ERROR", log_to_driver=False)
        try:
            return sum(n["Alive"] for n in ray.nodes())
        finally:
            if own:
                ray.shutdown()

    def wait_for(self, nodes: int, timeout: float = 60) -> None:
        deadline = time.time() + timeout
        while self.alive() < nodes:
            if time.time() > deadline:
                raise ExecutorError(f"the local Ray cluster has {self.alive()} of {nodes} nodes after {timeout:.0f} s")
            time.sleep(0.5)

    def _raylets(self, port: int):
        import psutil

        for p in psutil.process_iter(["cmdline"]):
            cmd = " ".join(p.info["cmdline"] or [])
            if "raylet" in cmd and f"--node_manager_port={port}" in cmd:
                yield p

    def kill_node(self, k: int = 0) -> int:
        """Kill node ``k`` after the head (its raylet; its workers die with it), as a machine lost;
        how many processes were killed."""
        killed = 0
        for p in self._raylets(self.node_ports[k]):
            p.kill()
            killed += 1
        return killed

    def stop(self) -> None:
        import psutil

        marks = [self.temp, self.address] + [f"--node_manager_port={p}" for p in self.node_ports]
        for p in psutil.process_iter(["cmdline"]):
            cmd = " ".join(p.info["cmdline"] or [])
            if any(m in cmd for m in marks):
                try:
                    p.kill()
                except psutil.Error:
                    pass
        shutil.rmtree(self.temp, ignore_errors=True)
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
