"""Fuzz benchmark (issue 14, item 2): >= 1000 hypothesis-generated bad requests to the real graph
over DDS (every service, the ExecuteTask goal, the command topics); prints the counts: requests,
crashes, hangs (no answer in 2 s), clean answers (a message naming the problem), accepted (valid
after all), unclean; per target; the graph's health afterwards. Reference: the issue's target of
0 crashes, 0 hangs, 100 % clean answers (the ratio printed is clean / (requests - accepted)).

    python benchmarks/bench_fuzz.py [--requests 1000] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--requests', type=int, default=1000)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--allow-shared-domain', action='store_true',
                    help='run even when an lfd graph runs on this ROS_DOMAIN_ID')
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 230))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from lfd_ros.domain import SharedDomainError, check_domain
    try:
        check_domain(allow_shared=args.allow_shared_domain, what='bench_fuzz')
    except SharedDomainError as err:
        print(f'bench_fuzz: {err}', file=sys.stderr)
        return 2
    from fuzz_graph import FuzzGraph, run_fuzz
    with tempfile.TemporaryDirectory() as tmp:
        g = FuzzGraph(Path(tmp))
        try:
            g.wait_ready()
            t0 = time.monotonic()
            stats = run_fuzz(g, args.requests, seed=args.seed)
            elapsed = time.monotonic() - t0
            problems = g.healthy()
        finally:
            codes = g.close()
    c = stats.counts
    refused = stats.requests - c['accepted']
    print(f'requests {stats.requests}  crashes {c["crash"]}  hangs {c["hang"]}  clean '
          f'{c["clean"]}  accepted {c["accepted"]}  unclean {c["unclean"]}  in {elapsed:.0f} s')
    print(f'clean / refused = {c["clean"] / max(refused, 1):.3f} (target 1.000)')
    for name, cnt in sorted(stats.per_target.items()):
        print(f'  {name:11s} ' + '  '.join(f'{k} {v}' for k, v in sorted(cnt.items())))
    for line in stats.unclean:
        print(f'  ! {line}')
    print(f'graph afterwards: {problems if problems else "healthy"}; exit codes {codes}')
    print('uptime:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())
    ok = (c['crash'] == 0 and c['hang'] == 0 and c['unclean'] == 0 and not problems)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
