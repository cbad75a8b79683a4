"""Short segments are merged across every demonstration, so each skill can be fitted."""

from lfd_ros.core.skills.learning import merge_short_segments


def test_a_one_sample_segment_is_merged_everywhere() -> None:
    bounds = [[100, 101, 300], [90, 200, 310]]      # demo 0 has a 1-sample segment
    merged = merge_short_segments(bounds, [400, 420], 10)
    assert len(merged[0]) == len(merged[1]) == 2
    for b, n in zip(merged, [400, 420], strict=False):
        edges = [0, *b, n]
        assert min(e1 - e0 for e0, e1 in zip(edges, edges[1:], strict=False)) >= 10


def test_first_and_last_segments_and_untouched_cases() -> None:
    assert merge_short_segments([[5, 200]], [400], 10) == [[200]]
    assert merge_short_segments([[100, 395]], [400], 10) == [[100]]
    assert merge_short_segments([[100, 200]], [400], 10) == [[100, 200]]
    assert merge_short_segments([[3]], [5], 10) == [[]]
