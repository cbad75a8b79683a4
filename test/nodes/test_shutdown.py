"""Every node exits 0 on SIGINT/SIGTERM at a random moment (start-up included), over real DDS.

Each round starts every node at once (as the launcher starts it), stops each after its own
random delay and checks the exit code and the output; ``benchmarks/bench_shutdown.py`` is the
100-cycle soak with idle and busy stops.
"""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT

from lfd_ros.launcher import popen
from lfd_ros.nodes import NODE_MODULES

ROUNDS = 4
BAD_OUTPUT = ('Traceback', 'never retrieved', 'Segmentation fault')


def node_args(node: str, tmp: Path) -> list[str]:
    params = {'recorder': [f'bag_root:={tmp / "bags"}', 'perceive_parameters:=false'],
              'skill_server': [f'library:={tmp / "skills.db"}']}.get(node, [])
    args = ['--ros-args', '-r', f'__node:=shutdown_{node}']
    for p in params:
        args += ['-p', p]
    return args


def test_every_node_exits_0_when_stopped_at_a_random_moment(tmp_path: Path) -> None:
    rng = random.Random(20261215)
    failures = []
    for round_ in range(ROUNDS):
        procs = {}
        for node in NODE_MODULES:
            log = tmp_path / f'{node}-{round_}.log'
            with log.open('wb') as fh:
                procs[node] = (popen([sys.executable, '-m', f'lfd_ros.nodes.{node}',
                                      *node_args(node, tmp_path)],
                                     stdout=fh, stderr=subprocess.STDOUT, cwd=ROOT), log)
        t0 = time.monotonic()
        # from the first instant of the interpreter to well after the node is up
        stops = sorted((rng.uniform(0.0, 4.0), node) for node in procs)
        sig = signal.SIGINT if round_ % 2 == 0 else signal.SIGTERM
        for delay, node in stops:
            time.sleep(max(0.0, t0 + delay - time.monotonic()))
            procs[node][0].send_signal(sig)
        for node, (proc, log) in procs.items():
            try:
                code = proc.wait(120.0)   # a loaded machine: seconds of imports
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
            text = log.read_text(errors='replace')
            if code != 0 or any(b in text for b in BAD_OUTPUT):
                failures.append((node, round_, sig.name, code, text[-1500:]))
    assert not failures, failures
