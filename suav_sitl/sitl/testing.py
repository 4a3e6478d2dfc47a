"""Helpers for tests, tools and examples: plans from bank sequences, a SITL in a thread and
a lossy UDP relay."""

from __future__ import annotations

import random
import select
import socket
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager, suppress
from pathlib import Path

import numpy as np

from suav_sitl import dynamics
from suav_sitl.plan import Plan
from suav_sitl.scenario import Scenario
from suav_sitl.sitl.link import HOST


def plan_from_banks(scenario: Scenario, banks, method: str = "banks") -> Plan:
    """A Plan flown by :func:`suav_sitl.dynamics.fly_banks` from a bank sequence [rad]."""
    samples = dynamics.fly_banks(scenario, np.asarray(banks, dtype=float))
    return Plan(
        samples=samples,
        params=np.zeros((len(scenario.buildings), 3)),
        building_names=tuple(b.name for b in scenario.buildings),
        history=np.zeros(0),
        cost=float("nan"),
        feasible=True,
        infeasible_reason="",
        scenario_text=scenario.text,
        scenario_source=scenario.source,
        method=method,
        objective="none",
        seed=None,
        pop_size=0,
        max_iter=0,
    )


def weaving_banks(scenario: Scenario, seconds: float, seed: int = 0) -> np.ndarray:
    """A smooth, bounded bank sequence of ``seconds`` of flight (deterministic per seed)."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds / scenario.flight.dt))
    t = np.arange(n) * scenario.flight.dt
    limit = 0.6 * scenario.aircraft.max_bank
    phases = rng.uniform(0, 2 * np.pi, 3)
    periods = np.array([23.0, 11.0, 5.0])
    weights = np.array([0.5, 0.3, 0.2])
    terms = zip(weights, periods, phases, strict=True)
    wave = sum(w * np.sin(2 * np.pi * t / p + f) for w, p, f in terms)
    return limit * wave


@contextmanager
def running_sitl(scenario: Scenario, speed: float | None = None, **kwargs):
    """A :class:`~suav_sitl.sitl.server.SitlServer` serving in a thread on a free port."""
    from suav_sitl.sitl.link import free_udp_port
    from suav_sitl.sitl.server import SitlServer

    server = SitlServer(scenario, free_udp_port(), speed, **kwargs).start()
    try:
        yield server
    finally:
        server.close()


class LossyProxy:
    """A UDP relay on 127.0.0.1 that drops a share of the datagrams in each direction.

    Clients talk to ``proxy.port``; the proxy relays to ``target_port`` and back to the last
    client heard. ``drop`` is the probability of dropping each datagram (seeded RNG);
    ``also_drop(data, upstream)``, when given, drops the datagrams it is true of as well
    (``upstream``: from the client to the target).
    """

    def __init__(
        self,
        target_port: int,
        drop: float,
        seed: int = 0,
        also_drop: Callable[[bytes, bool], bool] | None = None,
    ):
        self.target = (HOST, target_port)
        self.drop = drop
        self.also_drop = also_drop
        self.rng = random.Random(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind((HOST, 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind((HOST, 0))
        self.port = self.front.getsockname()[1]
        self.client = None
        self.relayed = 0
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lossy-proxy", daemon=True)

    def __enter__(self) -> LossyProxy:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.front.close()
        self.back.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for sock in ready:
                try:
                    data, address = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self.front:
                    self.client = address
                    destination, out = self.target, self.back
                else:
                    destination, out = self.client, self.front
                if destination is None:
                    continue
                lost = self.rng.random() < self.drop
                if lost or (
                    self.also_drop is not None and self.also_drop(data, sock is self.front)
                ):
                    self.dropped += 1
                    continue
                self.relayed += 1
                with suppress(OSError):
                    out.sendto(data, destination)


def process_cpu_seconds(pid: int | None = None) -> float:
    """CPU time [s] (user and system) of process ``pid`` so far (None: this process), for
    benchmarks on a shared machine: unlike wall time, it does not grow with the others' load.
    Linux only for another process (it reads ``/proc/PID/stat``)."""
    if pid is None:
        return time.process_time()
    import os

    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
