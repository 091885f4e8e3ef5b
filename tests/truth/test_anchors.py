"""Anchors from hand-made ground truth."""

from synthsurg.surgt.format import GTFrame
from synthsurg.truth.anchors import anchors, subsequence_lengths

OK = GTFrame(True, False, (10, 10, 8, 8), (4, 10, 8, 8))


def gt(n, invisible=(), difficult=(), outside=()):
    out = []
    for i in range(n):
        if i in invisible:
            out.append(GTFrame(False, False, None, None))
        elif i in outside:
            out.append(GTFrame(True, False, (95, 10, 8, 8), (4, 10, 8, 8)))  # 95 + 8 >= 100: not inside
        else:
            out.append(GTFrame(True, i in difficult, OK.box_left, OK.box_right))
    return out


def test_anchors_every_spacing_skip_unclear_frames():
    g = gt(200, invisible=range(100, 108), difficult=(50, 51), outside=(150,))
    assert anchors(g, 100, 100, 50) == [0, 52, 108, 151]
    assert subsequence_lengths(g, [0, 52, 108, 151]) == [199, 147, 91, 48]


def test_no_anchor_at_or_after_the_terminator():
    g = gt(120, invisible=range(101, 120))  # terminator 100
    assert anchors(g, 100, 100, 50) == [0, 50]
    assert anchors(gt(10, invisible=range(10)), 100, 100, 50) == []
