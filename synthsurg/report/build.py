"""index.html: the figures (PNG), a sortable table of the numbers and the overlay clips, one static page
that opens from disk (no server, nothing fetched from elsewhere)."""

from __future__ import annotations

import html
from pathlib import Path

from synthsurg.errors import InputError
from synthsurg.files import atomic_write_text
from synthsurg.report import plots
from synthsurg.report.overlay import overlay_clip, points_overlay_clip, worst_video
from synthsurg.report.results import BoxResult, PointResult, read_results

IMG = "img"  # the folder under --out that holds the figures and clips
GENERATOR = '<meta name="generator" content="synthsurg report">'  # marks a folder as one this wrote

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; margin-top: 2em; }
h3 { font-size: 1.05em; margin-bottom: 0.3em; }
figure { margin: 0.8em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
table { border-collapse: collapse; font-size: 0.82em; margin: 0.5em 0; }
th, td { border: 1px solid #ddd; padding: 2px 7px; text-align: right; }
th { background: #f3f3f3; cursor: pointer; user-select: none; } th:first-child, td:first-child { text-align: left; }
th[aria-sort=ascending]::after { content: " \\25B2"; } th[aria-sort=descending]::after { content: " \\25BC"; }
td.l { text-align: left; } tr.overall td { font-weight: bold; }
.files td { text-align: left; } .note { font-size: 0.85em; color: #555; }
"""

# The self-check records whether every image loaded and any error, in <body data-images data-errors> (what
# the browser test reads). Its error listener is in <head>, so that it is there before any <img> can fail.
HEAD_SCRIPT = """
var errors = [];
window.addEventListener("error", function (e) { errors.push(e.message || (e.target && e.target.src) || "error"); }, true);
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute("data-images", ok + "/" + imgs.length);
  document.body.setAttribute("data-errors", String(errors.length));
});
"""

# Sorting: click a header; numbers sort as numbers, "-" last.
SCRIPT = """
document.querySelectorAll("table.sortable").forEach(function (table) {
  table.querySelectorAll("th").forEach(function (th, col) {
    th.addEventListener("click", function () {
      var up = th.getAttribute("aria-sort") !== "ascending";
      table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
      th.setAttribute("aria-sort", up ? "ascending" : "descending");
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      function key(r) { var t = r.cells[col].textContent; var x = parseFloat(t); return isNaN(x) ? t : x; }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x !== typeof y) { return typeof x === "number" ? -1 : 1; }
        return (x < y ? -1 : x > y ? 1 : 0) * (up ? 1 : -1);
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def _fmt(x, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def _table(head: list[str], rows: list[tuple[list[str], bool]], n_text: int = 2) -> str:
    """A sortable table; its first n_text columns are text (left-aligned), the rest numbers."""
    out = ['<table class="sortable"><thead><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in head)
           + "</tr></thead><tbody>"]
    for cells, overall in rows:
        out.append(f'<tr{" class=overall" if overall else ""}>' + "".join(
            f'<td{" class=l" if i < n_text else ""}>{html.escape(c)}</td>' for i, c in enumerate(cells)) + "</tr>")
    return "\n".join(out) + "</tbody></table>"


BOX_COLUMNS = ("Rob 2D", "Acc 2D", "Err 2D [px]", "Rob 3D", "Err 3D [mm]", "EAO", "frames")


def _box_cells(s: dict) -> list[str]:
    return [_fmt(s.get("rob_2d")), _fmt(s.get("acc_2d")), _fmt(s.get("err_2d"), ".1f"), _fmt(s.get("rob_3d")),
            _fmt(s.get("err_3d"), ".2f"), _fmt(s.get("eao")), str(s.get("n_frames_rob", "-"))]


def _figure(fig, out: Path, name: str, caption: str) -> str:
    fig.savefig(out / IMG / f"{name}.png", dpi=96)
    return (f'<figure><img src="{IMG}/{html.escape(name)}.png" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def box_section(subset: str, series: list[tuple[str, dict]], out: Path) -> str:
    parts = [f"<h2>{html.escape(subset)}: boxes (SurgT protocol)</h2>"]
    parts.append(_figure(plots.eao_curve(subset, series), out, f"{subset}_eao_curve",
                         "Expected overlap against sequence length; the EAO is its mean over the shaded window."))
    parts.append(_figure(plots.accuracy_robustness(subset, series, "2d"), out, f"{subset}_ar_2d",
                         "Accuracy-robustness, 2D: one marker per tracker, overall and per case (top right is best)."))
    parts.append(_figure(plots.accuracy_robustness(subset, series, "3d"), out, f"{subset}_ar_3d",
                         "Accuracy-robustness, 3D: Rob 3D against the 3D error (bottom right is best)."))
    parts.append(_figure(plots.case_bars(subset, series), out, f"{subset}_cases",
                         "EAO, Rob 2D and Rob 3D per case; n/a: no score (no scored frame)."))
    if any(d.get("events") for _, d in series):
        parts.append(_figure(plots.event_bars(subset, series), out, f"{subset}_events",
                             "Rob 2D and Acc 2D over the frames inside each event type's events (every anchor of "
                             "the keypoint the events belong to). 'all difficult': its frames are all difficult, "
                             "so the protocol scores none of them; 'no scored frame': none was scored (some "
                             "not visible, or no longer tracked). Inside an occlusion the target is hidden, so a "
                             "frame where the tracker still reports a box counts against its robustness (the "
                             "protocol's excess frames): a tracker that never reports the target lost scores 0 "
                             "there."))
    rows = []
    for label, d in series:
        for case, c in d["cases"].items():
            rows.append(([label, case, *_box_cells(c)], False))
        rows.append(([label, "overall", *_box_cells(d)], True))
    parts.append("<h3>Numbers</h3>" + _table(["tracker", "case", *BOX_COLUMNS], rows))
    return "\n".join(parts)


POINT_COLUMNS = ("AJ", "<d avg", "OA", "AJ tissue", "<d avg tissue", "queries")


def points_section(series: list[tuple[str, dict]], out: Path) -> str:
    parts = ["<h2>Point tracks (TAP-Vid)</h2>"]
    parts.append(_figure(plots.tapvid_curves(series), out, "points_curves",
                         "Share of points within each threshold and the Jaccard at each threshold (overall)."))
    parts.append(_figure(plots.aj_by_group(series), out, "points_aj_groups",
                         "Average Jaccard per case, and per preset where the dataset names it."))
    parts.append(_figure(plots.tissue_vs_all(series), out, "points_tissue",
                         "Over all tracks, and over the tracks on the tissue alone (points on tools left out)."))
    rows = []
    for label, d in series:
        tissue = d.get("tissue", {})
        for video, m in [*d["videos"].items(), ("overall", d["overall"])]:
            t = tissue.get("overall", {}) if video == "overall" else tissue.get("videos", {}).get(video, {})
            rows.append(([label, video, d.get("presets", {}).get(video, ""), _fmt(m.get("aj")),
                          _fmt(m.get("delta_avg")), _fmt(m.get("oa")), _fmt(t.get("aj")), _fmt(t.get("delta_avg")),
                          str(m.get("n_queries", "-"))], video == "overall"))
    parts.append("<h3>Numbers</h3>" + _table(["tracker", "video", "preset", *POINT_COLUMNS], rows, 3))
    return "\n".join(parts)


def overlay_section(results: list[BoxResult], dataset: Path, out: Path) -> tuple[str, dict[str, list[dict]]]:
    parts = ["<h2>Worst video of each tracker</h2>",
             '<p class="note">Green: ground truth; magenta: the tracker. Left and right rectified views. A red border '
             "marks a failure frame (held longer).</p>"]
    marks = {}
    for i, r in enumerate(results):
        w = worst_video(r.subsets)
        if w is None:
            parts.append(f"<p>{html.escape(r.label)}: no scored video.</p>")
            continue
        name = f"overlay_{i}.gif"
        marks[r.label] = overlay_clip(dataset, w, out / IMG / name, r.label)
        failed = ", ".join(f"{m['kind']} at frame {m['frame']}" for m in marks[r.label]) or "no failure"
        caption = (f"{r.label}: {w.subset}/{w.case}/{w.video} (Rob 2D {w.rob_2d:.3f}), keypoint {w.keypoint}, anchor "
                   f"{w.anchor['anchor']} (initialised on frame {w.anchor['init_frame']}); {failed}")
        parts.append(f'<figure><img src="{IMG}/{name}" alt="{html.escape(caption)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    return "\n".join(parts), marks


def points_overlay_section(results: list[PointResult], dataset: Path, out: Path) -> tuple[str, dict[str, list[dict]]]:
    parts = ["<h2>Worst video of each point tracker</h2>",
             '<p class="note">Left rectified view. Green: ground truth; magenta: the tracker, joined to its ground '
             "truth; red once the point is lost (16 px or more off at 256x256, or called occluded while visible). "
             "A red border marks a frame where points are first lost (held longer).</p>"]
    marks = {}
    for i, r in enumerate(results):
        w = r.data.get("worst_video")
        if w is None:
            parts.append(f"<p>{html.escape(r.label)}: no worst video in its result file (no scored video, or "
                         "written before schema_version 3).</p>")
            continue
        name = f"points_overlay_{i}.gif"
        marks[r.label] = points_overlay_clip(dataset, w, out / IMG / name, r.label)
        lost = sum(int(m["kind"].split()[0]) for m in marks[r.label])
        caption = (f"{r.label}: {w['video']} (AJ {w['aj']:.3f}), {len(w['track'])} of its queries; {lost} lost"
                   + (f", first on frame {marks[r.label][0]['frame']}" if marks[r.label] else ""))
        parts.append(f'<figure><img src="{IMG}/{name}" alt="{html.escape(caption)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    return "\n".join(parts), marks


def _written_here(out: Path) -> bool:
    """Whether out/index.html is a page this module wrote."""
    try:
        return GENERATOR in (out / "index.html").read_text(encoding="utf-8", errors="replace")[:2000]
    except OSError:
        return False


def build_report(paths: list[Path], out: Path, dataset: Path | None = None) -> tuple[Path, dict[str, list[dict]]]:
    """Write out/index.html and out/img/; returns the page and the overlays' marks per tracker."""
    results = read_results([Path(p) for p in paths])
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: --out must be a folder, this is a file")
    if out.is_dir() and any(out.iterdir()) and not _written_here(out):
        raise InputError(f"{out}: --out is a folder that holds no synthsurg report: name a new or empty folder "
                         f"(its files would be overwritten)")
    (out / IMG).mkdir(parents=True, exist_ok=True)
    boxes = [r for r in results if isinstance(r, BoxResult)]
    points = [r for r in results if isinstance(r, PointResult)]
    body = ["<h1>synthsurg evaluation report</h1>", '<table class="files"><tr><th>tracker</th><th>result file</th>'
            "<th>dataset</th></tr>" + "".join(
                f"<tr><td>{html.escape(r.label)}</td><td>{html.escape(r.path.name)}</td>"
                f"<td>{html.escape(r.dataset if isinstance(r, BoxResult) else '')}</td></tr>" for r in results)
            + "</table>"]
    for subset in dict.fromkeys(s for r in boxes for s in r.subsets):
        body.append(box_section(subset, [(r.label, r.subsets[subset]) for r in boxes if subset in r.subsets], out))
    if points:
        body.append(points_section([(r.label, r.data) for r in points], out))
    marks: dict[str, list[dict]] = {}
    if dataset is not None and boxes:
        section, marks = overlay_section(boxes, dataset, out)
        body.append(section)
    if dataset is not None and points:
        section, point_marks = points_overlay_section(points, dataset, out)
        body.append(section)
        marks |= point_marks
    page = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">{GENERATOR}<title>synthsurg report</title>'
            f"<style>{STYLE}</style><script>{HEAD_SCRIPT}</script></head>\n<body>\n" + "\n".join(body)
            + f"\n<script>{SCRIPT}</script>\n</body></html>\n")
    atomic_write_text(out / "index.html", page)
    return out / "index.html", marks
