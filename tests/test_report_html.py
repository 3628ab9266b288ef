"""report.html as a reader gets it: a table of contents whose every link lands, figures at a readable
width, nothing fetched from outside; and REPORT.md's own table of contents.

The page is rendered from a stored report model (``tests/data/report_model.json``: the
``report.json`` of a quick reproduction, trimmed) and stand-in PNGs of the real figures' sizes, so
no reproduction runs here. Regenerate the model after a change of the report's schema::

    python -m uavrl.reproduce reproduce=quick
    python tests/test_report_html.py runs/reproduce-quick/report.json

The headless Chromium checks (a screenshot that is not blank; the DOM after load: every contents link
resolves, every image decodes, maps at least :data:`MAP_MIN_PX` wide, a pair side by side only where
both fit) need ``/usr/bin/chromium`` and skip without it (Debian: ``apt-get install chromium``).
:func:`check_in_chromium` is also run on a real quick reproduction by ``tests/test_reproduce.py``
(slow).
"""

from __future__ import annotations

import base64
import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

MODEL = Path(__file__).with_name("data") / "report_model.json"
CHROMIUM = Path("/usr/bin/chromium")
CHROME_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)
PNG = b"\x89PNG\r\n\x1a\n"
MAP_MIN_PX = 600
"""The narrowest a map may be shown where the window is wider than that (px)."""
SIZES = {"maps": (1210, 539), "paths": (814, 594), "fig12": (1452, 748)}
"""Pixel sizes of the real figures (uavrl.reporting.plots at its dpi), for the stand-ins."""


# ---- the page from a stored model -------------------------------------------------------------------
def trimmed(report: dict) -> dict:
    """A report.json as the stored model: what the templates read (the recorded numbers and the
    audit's per-reading lists left out)."""
    m = {k: v for k, v in report.items() if k != "numbers"}
    if m.get("audit"):
        m["audit"] = {
            **m["audit"],
            "rows": [{k: v for k, v in r.items() if k not in ("powers", "tmaxes")} for r in m["audit"]["rows"]],
        }
    return m


def stand_in(path: Path, size: tuple[int, int], seed: int) -> None:
    """A PNG of ``size`` px with a few shapes on it (not blank, a few kB)."""
    from PIL import Image, ImageDraw

    im = Image.new("RGB", size, "white")
    d = ImageDraw.Draw(im)
    w, h = size
    d.rectangle([w // 10, h // 10, w // 2, 9 * h // 10], outline="black", width=3, fill=(250, 230, 170))
    d.ellipse([w // 2, h // 5, 9 * w // 10, 4 * h // 5], fill=((37 * seed) % 256, 80, 160))
    path.parent.mkdir(parents=True, exist_ok=True)
    im.save(path)


def render(root: Path) -> Path:
    """REPORT.md and report.html of the stored model in ``root`` (its figures as stand-ins); the page."""
    from uavrl.reproduce.report import Numbers, render_html, render_markdown, with_contents

    model = json.loads(MODEL.read_text())
    for i, f in enumerate(model["figures"]):
        for side in ("paper", "ours"):
            if f[side]:
                stand_in(root / f[side], SIZES[f["kind"]], i)
    stand_in(root / model["fig12"], SIZES["fig12"], 99)
    md = render_markdown(model, Numbers())
    (root / "report.html").write_text(render_html(md, root, model["title"]))
    (root / "REPORT.md").write_text(with_contents(md))
    return root / "report.html"


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    return render(tmp_path_factory.mktemp("report"))


class Dom(HTMLParser):
    """Ids, links, images (src, their figure's id, the file their link names) and tags of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: list[str] = []
        self.hrefs: list[str] = []
        self.nav_hrefs: list[str] = []
        self.imgs: list[dict[str, str | None]] = []
        self.tags: set[str] = set()
        self._stack: list[tuple[str, dict[str, str | None]]] = []
        self.probe = ""
        self._in_probe = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if a.get("id"):
            self.ids.append(a["id"])
        if tag == "a" and a.get("href"):
            self.hrefs.append(a["href"])
            if any(t == "nav" for t, _ in self._stack):
                self.nav_hrefs.append(a["href"])
        if tag == "img":
            fig = next((x.get("id") for t, x in reversed(self._stack) if t == "figure"), None)
            link = next((x.get("href") for t, x in reversed(self._stack) if t == "a"), None)
            self.imgs.append({"src": a.get("src", ""), "figure": fig, "file": link, "alt": a.get("alt")})
        self._in_probe = tag == "pre" and a.get("id") == "probe"
        if tag not in ("img", "br", "hr", "meta", "input", "link"):
            self._stack.append((tag, a))

    def handle_endtag(self, tag):
        while self._stack:
            if self._stack.pop()[0] == tag:
                break
        self._in_probe = False

    def handle_data(self, data):
        if self._in_probe:
            self.probe += data


def parse(html: str) -> Dom:
    d = Dom()
    d.feed(html)
    return d


def check_page(html: Path) -> Dom:
    """The checks that need no browser: every contents link names an id, every id is unique, every
    image is an embedded PNG linked to its file beside the page, nothing is fetched from outside."""
    text = html.read_text()
    d = parse(text)
    assert len(d.ids) == len(set(d.ids)), sorted({i for i in d.ids if d.ids.count(i) > 1})
    assert d.nav_hrefs and all(h.startswith("#") for h in d.nav_hrefs), d.nav_hrefs[:5]
    dangling = [h for h in d.hrefs if h.startswith("#") and h[1:] not in d.ids]
    assert not dangling, dangling
    assert d.imgs
    for img in d.imgs:
        assert img["src"].startswith("data:image/png;base64,"), img["src"][:60]
        assert base64.b64decode(img["src"].split(",", 1)[1])[:8] == PNG, img["alt"]
        assert img["figure"] is not None and img["file"], img["alt"]
        assert (html.parent / img["file"]).read_bytes()[:8] == PNG, img["file"]
    # offline: no script, no style sheet or font to fetch, no link out of the page
    assert not d.tags & {"script", "link", "iframe"}, d.tags & {"script", "link", "iframe"}
    assert not re.search(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", text), "a reference out of the page"
    assert "@import" not in text and "url(" not in text
    assert f"minmax(min(100%, {MAP_MIN_PX}px), 1fr)" in text  # the figures' grid: what docs/results.md says
    return d


# ---- headless Chromium --------------------------------------------------------------------------------
PROBE = """<script>
window.addEventListener('load', () => {
  const box = e => e.getBoundingClientRect();
  const out = {width: window.innerWidth, overflow: document.documentElement.scrollWidth > window.innerWidth,
    imgs: Array.from(document.images).map(i => ({figure: i.closest('figure').id, natural: i.naturalWidth,
                                               shown: box(i).width, top: box(i).top})),
    pairs: Array.from(document.querySelectorAll('.figures.pair')).map(d => {
      const [a, b] = d.querySelectorAll('img'); return {id: d.querySelector('figure').id, side: box(a).top === box(b).top};
    })};
  window.scrollTo(0, document.documentElement.scrollHeight / 2);
  out.nav_top = box(document.querySelector('nav.contents')).top;
  const pre = document.createElement('pre'); pre.id = 'probe'; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""
"""Appended to a copy of the page for :func:`check_in_chromium`: the layout after load, as JSON in
``<pre id="probe">`` of the dumped DOM (the page itself has no script)."""


def chromium_or_skip() -> Path:
    if not (CHROMIUM.is_file() and os.access(CHROMIUM, os.X_OK)):
        pytest.skip(f"{CHROMIUM} is missing (Debian: apt-get install chromium)")
    return CHROMIUM


def chromium(url: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp / "profile"
    profile.mkdir(exist_ok=True)
    return subprocess.run(
        [str(chromium_or_skip()), *CHROME_FLAGS, f"--user-data-dir={profile}", *args, url],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )


def layout(html: Path, tmp: Path, width: int) -> dict:
    """The page's layout at a window ``width`` px wide, by the probe (and the dumped DOM's checks)."""
    probe = tmp / f"probe_{width}.html"  # beside the page: the figures' links resolve the same
    probe.write_text(html.read_text().replace("</body>", PROBE + "\n</body>"))
    try:
        p = chromium(probe.resolve().as_uri(), tmp, f"--window-size={width},3000", "--dump-dom")
    finally:
        probe.unlink()
    assert p.returncode == 0, p.stderr[-2000:]
    d = parse(p.stdout)
    assert d.probe, p.stdout[-500:]
    dangling = [h for h in d.nav_hrefs if h[1:] not in d.ids]  # the contents, in the page as loaded
    assert d.nav_hrefs and not dangling, dangling
    out = json.loads(d.probe)
    assert out["width"] == width
    return out


def check_in_chromium(html: Path, tmp: Path) -> None:
    """The page in a headless Chromium: a screenshot with text and figures on it; every image
    decoded; maps at least :data:`MAP_MIN_PX` wide; a pair of maps side by side in a wide window
    (1920 px), one under the other where both do not fit (1400 px); no sideways scroll of the
    page; the contents beside the text stay in view as it scrolls."""
    shot = tmp / "report.png"
    p = chromium(html.resolve().as_uri(), tmp, f"--screenshot={shot}", "--window-size=1400,3000")
    assert p.returncode == 0 and shot.is_file(), p.stderr[-2000:]
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size == (1400, 3000)
        lo, hi = im.convert("L").getextrema()
        colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert hi - lo > 100 and (colours is None or len(colours) > 16), (lo, hi)  # not a blank page

    wide, narrow = layout(html, tmp, 1920), layout(html, tmp, 1400)
    for view in (wide, narrow):
        assert not view["overflow"]
        assert view["nav_top"] == 0
        assert view["imgs"] and all(i["natural"] > 0 for i in view["imgs"]), view["imgs"]
        maps = [i for i in view["imgs"] if "-maps-" in i["figure"]]
        assert maps and all(i["shown"] >= min(MAP_MIN_PX, i["natural"]) for i in maps), maps
    wide_pairs = {x["id"]: x["side"] for x in wide["pairs"]}
    narrow_pairs = {x["id"]: x["side"] for x in narrow["pairs"]}
    map_pairs = [k for k in wide_pairs if "-maps-" in k]
    assert map_pairs and all(wide_pairs[k] for k in map_pairs), wide_pairs
    assert not any(narrow_pairs.values()), narrow_pairs  # 2 x 600 px do not fit beside the contents


# ---- the tests ----------------------------------------------------------------------------------------
def test_report_md_contents_link_every_heading_by_the_anchor_the_page_gives_it(page):
    from uavrl.reproduce.report import anchor

    md = (page.parent / "REPORT.md").read_text()
    heads = re.findall(r"^#{2,3} (.+)$", md, flags=re.MULTILINE)
    links = re.findall(r"^ *- \[(.+)\]\(#(.+)\)$", md, flags=re.MULTILINE)
    assert [t for t, _ in links] == heads and len(heads) == 7 + 6 + 11  # sections, Tables 2-5's rows, Figs. 1-11
    assert [a for _, a in links] == [anchor(h) for h in heads]
    ids = set(parse(page.read_text()).ids)
    assert all(a in ids for _, a in links)
    assert md.index("**Contents**") < md.index("\n## ")
    assert anchor("Fig. 3 (maps), Table 3 Oval 1 (P2)") == "fig-3-maps-table-3-oval-1-p2"  # GitHub's
    assert (
        anchor("The paper's problems in its own design space (τ searched)")
        == "the-papers-problems-in-its-own-design-space-τ-searched"
    )


def test_report_html_contents_tables_and_figures(page):
    from uavrl.reproduce.report import anchor

    d = check_page(page)
    md = (page.parent / "REPORT.md").read_text()
    model = json.loads(MODEL.read_text())
    n_imgs = sum(bool(f[s]) for f in model["figures"] for s in ("paper", "ours")) + 1
    assert len(d.imgs) == n_imgs == 23
    # every table has an anchor; the captioned ones are in the contents, under their section
    n_tables = len(re.findall(r"^\|[-|]+\|$", md, flags=re.MULTILINE))
    table_ids = [i for i in d.ids if i.startswith("tab-")]
    assert len(table_ids) == n_tables
    captions = re.findall(r"^Table: (.+)$", md, flags=re.MULTILINE)
    nav = set(d.nav_hrefs)
    assert len(captions) == 7 and [t for t in table_ids if f"#{t}" in nav] == [f"tab-{anchor(c)}" for c in captions]
    assert sum(f"<caption>{c}</caption>" in page.read_text().replace("&#x27;", "'") for c in captions) == len(captions)
    # every figure is in the contents: Fig. 12 itself, Figs. 1-11 through the subsection of each
    figure_heads = re.findall(r"^### (Fig\. .+)$", md, flags=re.MULTILINE)
    assert len(figure_heads) == 11 and all(f"#{anchor(h)}" in nav for h in figure_heads)
    fig12 = [i["figure"] for i in d.imgs if i["file"] == model["fig12"]]
    assert len(fig12) == 1 and f"#{fig12[0]}" in nav
    # a map pair is one grid of two figures, each captioned
    text = page.read_text()
    assert text.count('<div class="figures pair">') == 11
    assert text.count("<figcaption>") == n_imgs
    assert 'class="num"' in text


def test_report_html_in_headless_chromium(page, tmp_path):
    chromium_or_skip()
    check_in_chromium(page, tmp_path)


def test_fig12_joins_each_paper_point_to_our_evaluation_of_its_design():
    """Which X is which row's: a dotted line from the paper's number to the circle of our evaluation,
    the row's label at the circle, to its left near the window's end (inside the panel)."""
    from uavrl.reporting.plots import plt
    from uavrl.reproduce.figures import PAIR_LABEL, tradeoff_figure

    paper = [
        {
            "label": "Table 2 (P1)",
            "paper": {"tmax_s": 50.0, "power_w": 98.3},
            "ours": {"tmax_s": 200.0, "power_w": 102.2},
        },
        {
            "label": "Oval 1",
            "paper": {"tmax_s": 1000.0, "power_w": 104.0},
            "ours": {"tmax_s": 1000.0, "power_w": 108.7},
        },
    ]
    fig = tradeoff_figure({"spiral": {"paper": paper, "window_s": 1000.0}})
    try:
        ax = fig.axes[0]
        joins = [line for line in ax.get_lines() if line.get_linestyle() == ":" and len(line.get_xdata()) == 2]
        assert [(list(j.get_xdata()), list(j.get_ydata())) for j in joins] == [
            ([p["paper"]["tmax_s"], p["ours"]["tmax_s"]], [p["paper"]["power_w"], p["ours"]["power_w"]]) for p in paper
        ]
        assert [j.get_label() for j in joins][0] == PAIR_LABEL
        assert PAIR_LABEL in [t.get_text() for t in fig.legends[0].get_texts()]
        labels = {t.get_text(): t.get_horizontalalignment() for t in ax.texts}
        assert labels == {"Table 2 (P1)": "left", "Oval 1": "right"}
    finally:
        plt.close(fig)


if __name__ == "__main__":  # python tests/test_report_html.py runs/reproduce-quick/report.json
    MODEL.parent.mkdir(exist_ok=True)
    MODEL.write_text(json.dumps(trimmed(json.loads(Path(sys.argv[1]).read_text())), indent=1) + "\n")
    print(f"written: {MODEL}")
