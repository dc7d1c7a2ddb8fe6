"""Overlapping text on a page and in a chart: the checks of tests/test_report_layout.py.

On the page (:func:`page_overlaps`): every visible text node of a region (a card) as
the boxes of its lines (``Range.getClientRects``), clipped by any ancestor that
clips (``overflow`` other than ``visible``), and every picture (``img``, the
viewer's stage) as one box; two boxes of different nodes that overlap by more than
``SLACK`` pixels both ways are a problem. The viewer's label (``.flip-label``) lies
on its picture by design and is compared only with text.

In a chart (:func:`chart_overlaps`): the window extents (matplotlib's renderer) of
every tick label, axis label, title and legend of a ``Figure``.
"""

from __future__ import annotations


def tick_labels(axis) -> list:
    """The tick labels matplotlib draws on ``axis`` (major and minor, in view, with text)."""
    lo, hi = sorted(axis.get_view_interval())
    slack = 1e-9 * max(abs(lo), abs(hi), 1e-300)
    out = []
    for which in ("major", "minor"):
        locs = axis.get_majorticklocs() if which == "major" else axis.get_minorticklocs()
        ticks = axis.get_major_ticks(len(locs)) if which == "major" else axis.get_minor_ticks(len(locs))
        out += [
            t.label1
            for t, loc in zip(ticks, locs)
            if lo - slack <= loc <= hi + slack and t.label1.get_visible() and t.label1.get_text().strip()
        ]
    return out


#: overlaps up to this many CSS pixels are rounding (line boxes touching)
SLACK = 1.5

_JS = r"""
([selector, slack]) => {
  const out = [];
  const clip = (node, r) => {
    let box = {l: r.left, t: r.top, r: r.right, b: r.bottom};
    for (let e = node.nodeType === 1 ? node.parentElement : node.parentElement; e; e = e.parentElement) {
      const s = getComputedStyle(e);
      if (s.overflowX !== "visible" || s.overflowY !== "visible") {
        const c = e.getBoundingClientRect();
        box = {l: Math.max(box.l, c.left), t: Math.max(box.t, c.top),
               r: Math.min(box.r, c.right), b: Math.min(box.b, c.bottom)};
      }
    }
    return box.r - box.l > 0.5 && box.b - box.t > 0.5 ? box : null;
  };
  const visible = e => {
    for (; e; e = e.parentElement) {
      const s = getComputedStyle(e);
      if (s.visibility === "hidden" || s.display === "none" || +s.opacity === 0) return false;
    }
    return true;
  };
  const name = e => {
    let n = e.tagName.toLowerCase();
    if (e.id) n += "#" + e.id;
    if (e.classList.length) n += "." + Array.from(e.classList).join(".");
    return n;
  };
  for (const region of document.querySelectorAll(selector)) {
    const boxes = [];
    const walker = document.createTreeWalker(region, NodeFilter.SHOW_TEXT);
    for (let t = walker.nextNode(); t; t = walker.nextNode()) {
      if (!t.textContent.trim() || !visible(t.parentElement)) continue;
      const range = document.createRange();
      range.selectNodeContents(t);
      const overlay = !!t.parentElement.closest(".flip-label");
      for (const r of range.getClientRects()) {
        const b = clip(t, r);
        if (b) boxes.push({...b, id: boxes.length, node: t, overlay, kind: "text",
                           what: name(t.parentElement) + " '" + t.textContent.trim().slice(0, 40) + "'"});
      }
    }
    for (const e of region.querySelectorAll("img, .stage")) {
      if (e.closest(".stage") && e.tagName === "IMG") continue;  // the stage stands for its pictures
      if (!visible(e)) continue;
      const b = clip(e, e.getBoundingClientRect());
      if (b) boxes.push({...b, id: boxes.length, node: e, overlay: false, kind: "picture", what: name(e)});
    }
    boxes.sort((p, q) => p.t - q.t);
    for (let i = 0; i < boxes.length; i++) {
      const p = boxes[i];
      for (let j = i + 1; j < boxes.length && boxes[j].t < p.b - slack; j++) {
        const q = boxes[j];
        if (p.node === q.node) continue;
        if ((p.overlay || q.overlay) && (p.kind === "picture" || q.kind === "picture")) continue;
        const w = Math.min(p.r, q.r) - Math.max(p.l, q.l), h = Math.min(p.b, q.b) - Math.max(p.t, q.t);
        if (w > slack && h > slack) {
          out.push(`${region.id || name(region)}: ${p.what} overlaps ${q.what} (${w.toFixed(0)}x${h.toFixed(0)} px)`);
        }
      }
    }
  }
  return out;
}
"""


def page_overlaps(page, selector: str = "article.card, .approx, #summary, #pipeline") -> list[str]:
    """What overlaps in each region ``selector`` matches, as lines (empty: nothing)."""
    return page.evaluate(_JS, [selector, SLACK])


def chart_overlaps(fig) -> list[str]:
    """Pairs of overlapping texts (tick labels, axis labels, titles, legends) of a drawn ``Figure``."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = []
    texts = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            texts += tick_labels(axis)
            texts.append(axis.label)
        texts.append(ax.title)
        legend = ax.get_legend()
        if legend is not None:
            boxes.append(("legend", legend.get_window_extent(renderer)))
    for legend in fig.legends:
        boxes.append(("legend", legend.get_window_extent(renderer)))
    for t in texts:
        if t.get_visible() and t.get_text().strip():
            boxes.append((repr(t.get_text()), t.get_window_extent(renderer)))
    problems = []
    for i, (a, p) in enumerate(boxes):
        for b, q in boxes[i + 1 :]:
            w = min(p.x1, q.x1) - max(p.x0, q.x0)
            h = min(p.y1, q.y1) - max(p.y0, q.y0)
            if w > 0.5 and h > 0.5:
                problems.append(f"{a} overlaps {b} ({w:.0f}x{h:.0f} px)")
    return problems
