"""Run the trained tracker on the real stereo clip, save an overlay strip (close-ups), report left-right consistency.

    python -m examples.pretrain.real_clip CLIP_FOLDER --checkpoint udt.pt --out strip.png [--box U V W H]

CLIP_FOLDER holds video.mp4 (left | right stacked) and calibration.yaml, as
/work/shared/reference/real_stereo_clip. Both views are rectified with synthsurg.format.rectify (the
frame SurgT boxes live in), the left box is given (rectified px, frame 0), the right box is found on the
same rows by template matching (rectified views: a point lies on the same row in both), then each view is
tracked on its own. In rectified views the two box centres of a tracked point should share a row: the
vertical offset between them, per frame, is the check printed (px), with the disparity.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.rectify import Rectifier
from synthsurg.format.surgt import read_calibration
from synthsurg.format.video import read_frames, split_stereo


def rectified_frames(folder: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every frame of folder/video.mp4 (horizontally stacked views) as rectified (left, right) BGR."""
    calib = read_calibration(folder / "calibration.yaml")
    frames = list(read_frames(folder / "video.mp4"))
    if not frames:
        raise InputError(f"{folder / 'video.mp4'}: no frames")
    h, w2 = frames[0].shape[:2]
    rect = Rectifier.from_calibration(calib, w2 // 2, h)
    return [rect(*split_stereo(f, "horizontal", w2 // 2, h)) for f in frames]


def match_right(left: np.ndarray, right: np.ndarray, box) -> tuple[float, float, float, float]:
    """The right-view box on the same rows: best normalised cross-correlation of the left patch, x only."""
    u, v, w, h = (int(round(x)) for x in box)
    patch = left[v:v + h, u:u + w]
    band = right[v:v + h]
    score = cv.matchTemplate(band, patch, cv.TM_CCOEFF_NORMED)[0]
    score[u + 1:] = -np.inf  # a point is further left in the right view (positive disparity)
    return (float(np.argmax(score)), float(v), float(w), float(h))


def draw_strip(frames, boxes_l, boxes_r, picks, zoom: float = 5.0, view_px: int = 128) -> np.ndarray:
    """Rows of (left | right) close-ups, one row per picked frame: a square of `zoom` box sides around
    each view's frame-0 box (fixed, so motion shows), boxes drawn, frame number written."""
    rows = []
    for f in picks:
        views = []
        for k, (im, b, b0) in enumerate(((frames[f][0], boxes_l[f], boxes_l[0]), (frames[f][1], boxes_r[f], boxes_r[0]))):
            side = zoom * max(b0[2], b0[3])
            x0, y0 = b0[0] + b0[2] / 2 - side / 2, b0[1] + b0[3] / 2 - side / 2
            s = view_px / side
            m = np.array([[s, 0, -x0 * s], [0, s, -y0 * s]])
            im = cv.warpAffine(im, m, (view_px, view_px), flags=cv.INTER_AREA, borderMode=cv.BORDER_CONSTANT)
            u, v, w, h = (b[0] - x0) * s, (b[1] - y0) * s, b[2] * s, b[3] * s
            cv.rectangle(im, (int(round(u)), int(round(v))), (int(round(u + w)), int(round(v + h))), (0, 255, 0), 2)
            cv.putText(im, f"{'LR'[k]} {f}", (6, 20), cv.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 2)
            views.append(im)
        rows.append(np.concatenate(views, 1))
    return np.concatenate(rows, 0)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m examples.pretrain.real_clip", description=__doc__.split("\n")[0])
    p.add_argument("clip", type=Path)
    p.add_argument("--checkpoint", required=True, help="a checkpoint file, or `random`")
    p.add_argument("--out", type=Path, required=True, help="PNG strip to write")
    p.add_argument("--box", type=float, nargs=4, default=(740.0, 642.0, 64.0, 64.0), metavar=("U", "V", "W", "H"),
                   help="left box in rectified frame 0, px (default: the end of the blood streak)")
    a = p.parse_args(argv)
    try:
        from examples.pretrain.dcf_tracking import ViewTracker
        from examples.pretrain.model import load_net

        net = load_net(a.checkpoint)
        frames = rectified_frames(a.clip)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    box_l0 = tuple(a.box)
    box_r0 = match_right(frames[0][0], frames[0][1], box_l0)
    tl, tr = ViewTracker(net, frames[0][0], box_l0), ViewTracker(net, frames[0][1], box_r0)
    boxes_l, boxes_r = [box_l0], [box_r0]
    for left, right in frames[1:]:
        boxes_l.append(tl.update(left))
        boxes_r.append(tr.update(right))
    bl, br = np.array(boxes_l), np.array(boxes_r)
    dy = (bl[:, 1] + bl[:, 3] / 2) - (br[:, 1] + br[:, 3] / 2)
    disp = (bl[:, 0] + bl[:, 2] / 2) - (br[:, 0] + br[:, 2] / 2)
    for f in range(len(frames)):
        print(f"frame {f}: left centre ({bl[f, 0] + bl[f, 2] / 2:.1f}, {bl[f, 1] + bl[f, 3] / 2:.1f})  "
              f"vertical offset {dy[f]:+.2f} px  disparity {disp[f]:.1f} px")
    print(f"vertical offset left - right: mean |dy| {np.abs(dy).mean():.2f} px, max {np.abs(dy).max():.2f} px "
          f"over {len(frames)} frames")
    n = len(frames)
    picks = sorted({0, n // 3, 2 * n // 3, n - 1})
    a.out.parent.mkdir(parents=True, exist_ok=True)
    cv.imwrite(str(a.out), draw_strip(frames, boxes_l, boxes_r, picks), [cv.IMWRITE_PNG_COMPRESSION, 9])
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
