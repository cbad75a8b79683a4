"""Property-based fuzzing of the real graph over DDS (issue 14, item 2): hypothesis-generated bad
requests to every service, the ExecuteTask goal and the command topics; no crash, no hang over
2 s, a clean message for each, and the graph healthy afterwards (test/fuzz_graph.py)."""

from __future__ import annotations

from pathlib import Path

N_REQUESTS = 300      # benchmarks/bench_fuzz.py sends >= 1000


def test_bad_requests_are_answered_cleanly_and_the_graph_survives(tmp_path: Path) -> None:
    from fuzz_graph import FuzzGraph, run_fuzz
    g = FuzzGraph(tmp_path)
    try:
        g.wait_ready()
        stats = run_fuzz(g, N_REQUESTS, seed=14)
        problems = g.healthy()
    finally:
        codes = g.close()
    report = f'{dict(stats.counts)}; {stats.unclean}'
    assert stats.requests >= N_REQUESTS * 0.9, report
    assert len(stats.per_target) == 14, report                 # every target was fuzzed
    assert stats.counts['crash'] == 0 and stats.counts['hang'] == 0, report
    assert stats.counts['unclean'] == 0, report
    assert stats.counts['clean'] >= 0.9 * stats.requests, report   # refused with a reason
    assert not problems, problems
    assert all(code == 0 for code in codes.values()), codes
