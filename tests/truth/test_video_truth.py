"""Which of a video's drawn keypoints are kept: hand-made label sequences whose ranking is known on paper."""

from synthsurg.format.gt_exact import KeypointFrame
from synthsurg.truth.keypoints import MaterialPoint
from synthsurg.truth.video_truth import KeypointTruth, keep_followable

BOX = (10, 10, 5, 5)


def keypoint(face: int, clear: str, anchors: tuple[int, ...] = (0,)) -> KeypointTruth:
    """A keypoint whose frame i is visible and clear where clear[i] == '1', not visible where '0'."""
    frames = tuple(KeypointFrame((12.0, 12.0), (10.0, 12.0), (0.0, 0.0, 50.0), c == "1", False, "" if c == "1"
                                 else "occluded_tissue", BOX if c == "1" else None, BOX if c == "1" else None)
                   for c in clear)
    return KeypointTruth(MaterialPoint(face, (1 / 3, 1 / 3, 1 / 3)), frames, anchors,
                         tuple(frozenset() for _ in frames))


# last clear frame - first anchor = the longest sub-sequence; the number of 1s = the clear frames
A = keypoint(0, "1110000000")  # sub-sequence 2, 3 clear
B = keypoint(1, "1111110000")  # sub-sequence 5, 6 clear
C = keypoint(2, "1010101010")  # sub-sequence 8, 5 clear
D = keypoint(3, "1111111111", anchors=())  # no anchor: sub-sequence 0, 10 clear
E = keypoint(4, "1111110000")  # as B, drawn later


def test_scorable_candidates_come_first_then_the_most_clear_frames():
    assert keep_followable([A, B, C, D], 1, 5, 4) == [B]  # B is clear in more frames than C, though shorter
    assert keep_followable([A, B, C, D], 2, 5, 2) == [B, C]
    assert keep_followable([A, B, C, D], 3, 5, 2) == [B, C, D]  # then the unscorable: D (10 clear) before A (3)
    assert keep_followable([C, B], 2, 5, 1) == [C, B]  # kept in draw order


def test_a_tie_goes_to_the_earlier_draw_and_the_need_decides_scorability():
    assert keep_followable([A, E, B], 1, 5, 3) == [E]
    assert keep_followable([A, B, C], 1, 6, 3) == [C]  # B's sub-sequence (5) no longer reaches the need
    assert keep_followable([A, B], 2, 5, 1) == [A, B]  # as many drawn as kept: all, as drawn


def test_a_reserve_stands_in_only_for_a_candidate_that_cannot_be_scored_and_in_draw_order():
    assert keep_followable([C, B, E], 1, 5, 1) == [C]  # the candidate can be scored: the reserves are not looked at
    assert keep_followable([A, C, B], 1, 5, 1) == [C]  # A cannot: the first scorable reserve, not the clearest (B)
    assert keep_followable([A, B, D, C], 2, 5, 1) == [B, C]  # D (no anchor) is skipped for the next reserve
    assert keep_followable([A, D], 1, 5, 1) == [A]  # none can be scored: the candidate stays (and is redrawn)
    assert keep_followable([D, A], 1, 0, 1) == [A]  # with no frames needed, a keypoint without an anchor still cannot
