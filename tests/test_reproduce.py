"""``python -m uavrl.reproduce``: the quick reproduction end to end, its report, and its refusals.

The slow tests run ``reproduce=quick`` once (a module-scoped fixture) and check what a reader gets:
REPORT.md's sections (one subsection per paper row of ``uavrl/data/paper_tables.csv``), that every
figure it links exists, that every number in its tables is one ``report.json["numbers"]`` recorded
(and formatted by :class:`uavrl.reproduce.report.Numbers`), that the audit's findings are
report.json's; that a second run recomputes nothing and ``only_assemble=true`` rewrites the three
outputs from the job folders; and report.html as a headless Chromium shows it (every image loaded,
no console error). The fast tests check the refusals (exit 2, one stderr line, nothing written)
and ``--validate-only``.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import json
import os
import re
import subprocess
import tempfile
import time
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import pytest
import helpers
from helpers import files, refused

PAPER_TABLES = Path(__file__).resolve().parents[1] / "uavrl" / "data" / "paper_tables.csv"
OUTPUTS = ("REPORT.md", "report.html", "report.json")
PNG = b"\x89PNG\r\n\x1a\n"


def uavrl(entry: str, *args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """:func:`helpers.uavrl` as a process of its own (what these tests time and signal)."""
    return helpers.uavrl(entry, *args, cwd=cwd, timeout=timeout, separate=True)


def timed(entry: str, *args: str, cwd: Path, timeout: float = 600) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.monotonic()
    p = uavrl(entry, *args, cwd=cwd, timeout=timeout)
    return p, time.monotonic() - t0


def paper_rows() -> list[dict[str, str]]:
    """The paper's rows, read straight from the CSV (not through uavrl)."""
    with PAPER_TABLES.open(newline="") as fh:
        return list(csv.DictReader(fh))


# ---- REPORT.md parsing ---------------------------------------------------------------------------
NUMBER = re.compile(r"(?<![\w.])[+-]?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?(?![\w.])")
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
CODE = re.compile(r"`[^`]*`")
STAMP = re.compile(r"assembled \d{4}-\d{2}-\d{2} \d{2}:\d{2}")
IDENTIFIER_COLUMNS = {"table", "problem", "figure", "phase", "command"}
"""Columns of names, not measurements: "Table 4a", "Fig. 3 (maps)", a phase's command line."""


def headings(md: str, level: int) -> list[str]:
    mark = "#" * level + " "
    return [line[len(mark) :].strip() for line in md.splitlines() if line.startswith(mark)]


def section(md: str, title_start: str) -> str:
    """The text of the ``## `` section whose title starts with ``title_start`` (to the next ``## ``)."""
    out, inside = [], False
    for line in md.splitlines():
        if line.startswith("## "):
            inside = line[3:].startswith(title_start)
            continue
        if inside:
            out.append(line)
    assert out, f"no section '## {title_start}...'"
    return "\n".join(out)


def cells(line: str) -> list[str]:
    assert line.startswith("|") and line.rstrip().endswith("|"), line
    return [c.strip() for c in line.strip()[1:-1].split("|")]


def tables(md: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table: (header cells, body rows of cells)."""
    out, block = [], []
    for line in [*md.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
            continue
        if block:
            header, sep, *body = block
            assert set(sep.replace("|", "").strip()) <= {"-", ":", " "}, sep
            rows = [cells(b) for b in body]
            assert all(len(r) == len(cells(header)) for r in rows), block
            out.append((cells(header), rows))
            block = []
    return out


def table_numbers(md: str) -> list[str]:
    """The numeric tokens of every table cell, in document order (code spans, image links and the
    identifier columns left out)."""
    found = []
    for header, rows in tables(md):
        for row in rows:
            for name, cell in zip(header, row):
                if name.lower() in IDENTIFIER_COLUMNS:
                    continue
                found += NUMBER.findall(CODE.sub("", IMAGE.sub("", cell)))
    return found


def is_subsequence(needles: list[str], haystack: list[str]) -> bool:
    it = iter(haystack)
    return all(any(n == h for h in it) for n in needles)


class _Html(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.imgs: list[str] = []
        self.h2: list[str] = []
        self._in_h2 = False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.imgs.append(dict(attrs).get("src", ""))
        self._in_h2 = self._in_h2 or tag == "h2"
        if tag == "h2":
            self.h2.append("")

    def handle_endtag(self, tag):
        if tag == "h2":
            self._in_h2 = False

    def handle_data(self, data):
        if self._in_h2:
            self.h2[-1] += data


def snapshot(jobs: Path) -> dict[str, tuple[str, int]]:
    """Every file of every job folder (``jobs/<phase>/<job>/...``): content hash and mtime. The
    advisory ``.lock`` files and Hydra's per-sweep ``jobs/<phase>/multirun.yaml`` are left out."""
    out = {}
    for f in sorted(jobs.rglob("*")):
        rel = f.relative_to(jobs)
        if f.is_file() and len(rel.parts) >= 3 and f.name != ".lock":
            out[str(rel)] = (hashlib.sha256(f.read_bytes()).hexdigest(), f.stat().st_mtime_ns)
    return out


def job_folders(jobs: Path) -> set[Path]:
    return {p.parent for p in jobs.glob("*/*/run.json")}


# ---- the reproduction, run once -------------------------------------------------------------------
@dataclass
class Reproduction:
    root: Path
    dir: Path
    proc: subprocess.CompletedProcess
    wall_s: float

    @property
    def args(self) -> list[str]:
        return ["reproduce=quick", f"reproduce.dir={self.dir}"]


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory) -> Reproduction:
    root = tmp_path_factory.mktemp("reproduce")
    rep = root / "rep"
    p, wall = timed("reproduce", "reproduce=quick", f"reproduce.dir={rep}", cwd=root, timeout=900)
    return Reproduction(root, rep, p, wall)


@pytest.mark.slow
def test_quick_reproduction_writes_a_complete_consistent_report(reproduction):
    from uavrl.reproduce.report import Numbers

    r = reproduction
    assert r.proc.returncode == 0, r.proc.stderr[-4000:]
    for name in OUTPUTS:
        assert (r.dir / name).is_file() and (r.dir / name).stat().st_size > 0, name
    from uavrl.reporting.records import SolverResult

    results = sorted((r.dir / "jobs").rglob("result.json"))  # every solver job's, read back typed and written again
    assert results and all(
        SolverResult.from_json(d).to_json() == d for d in (json.loads(f.read_text()) for f in results)
    )
    assert r.proc.stdout.strip().splitlines()[-1] == (
        f"written: {r.dir / 'REPORT.md'}, {r.dir / 'report.html'}, {r.dir / 'report.json'}"
    )
    md = (r.dir / "REPORT.md").read_text()
    model = json.loads(
        (r.dir / "report.json").read_text(), parse_constant=lambda x: pytest.fail(f"report.json holds {x}, not JSON")
    )
    assert model["missing"] == [] and "Missing jobs" not in md

    # ---- structure: the sections, in order; one subsection per paper row --------------------------
    h2 = headings(md, 2)
    expected = [
        "Headline",
        "The paper's problems in its own design space",
        "Tables 2-5 in detail",
        "Figures 1-11",
        "Fig. 12",
        "Convention audit",
        "How it was made",
    ]
    assert len(h2) == len(expected) and all(h.startswith(e) for h, e in zip(h2, expected)), h2
    rows = paper_rows()
    assert len(rows) == 6
    detail = section(md, "Tables 2-5 in detail")
    assert all(row["label"].startswith(f"Table {row['table']} ") for row in rows)
    assert headings(detail, 3) == [row["label"] for row in rows]
    figures = section(md, "Figures 1-11")
    assert headings(md, 3) == headings(detail, 3) + headings(figures, 3)  # no subsection elsewhere
    headline_header, headline_rows = tables(section(md, "Headline"))[0]
    assert headline_header[:2] == ["table", "problem"]
    assert [(c[0], c[1]) for c in headline_rows] == [(row["table"], row["label"]) for row in rows]
    # each detail subsection: the paper's numbers as reported and the paper's design under our physics
    num = Numbers()
    by_id = {m["id"]: m for m in model["rows"]}
    for row, block in zip(rows, re.split(r"^### .*$", detail, flags=re.MULTILINE)[1:]):
        t = tables(block)
        assert len(t) == 1, block
        body = {c[0]: c for c in t[0][1]}
        m = by_id[row["id"]]
        assert body["paper (as reported)"][2:4] == [num(float(row["power_w"]), "W"), num(float(row["tmax_s"]), "s")]
        ours = body["the paper's design, our physics"]
        assert ours[2:6] == [
            num(m["ours_paper_design"][k], kind)
            for k, kind in (
                ("avg_power_w", "W"),
                ("tmax_worst_s", "s"),
                ("coverage_min", "frac"),
                ("hole_fraction", "frac"),
            )
        ]
        assert any(k.startswith("our validated optimum") for k in body) and "TD3, best visited" in body

    # ---- figures: every link exists; Figs. 1-11 side by side, Fig. 12 ----------------------------
    from uavrl.reproduce.report import anchor

    links = LINK.findall(md)
    local = [x for x in links if not x.startswith(("http://", "https://", "#", "data:"))]
    contents = [x for x in links if x.startswith("#")]  # the table of contents: every heading, by its anchor
    assert contents + local == links, links
    assert contents == [f"#{anchor(h)}" for h in re.findall(r"^#{2,3} (.+)$", md, flags=re.MULTILINE)]
    missing = [x for x in local if not (r.dir / x).is_file()]
    assert not missing, missing
    for x in local:
        assert (r.dir / x).read_bytes()[:8] == PNG, x
    want = []
    for row in rows:
        numbers = [int(f) for f in row["figures"].split(";")]
        want += [
            f"Fig. {n} ({kind}), {row['label']}"
            for n, kind in zip(numbers, ["maps", "paths"] if len(numbers) == 2 else ["paths"])
        ]
    assert headings(figures, 3) == want and len(want) == 11
    blocks = re.split(r"^### .*$", figures, flags=re.MULTILINE)[1:]
    assert all(len(IMAGE.findall(b)) == 2 for b in blocks), blocks  # both sides present
    assert not tables(figures)
    assert [Path(x).name for x in IMAGE.findall(section(md, "Fig. 12"))] == ["fig12_tradeoff.png"]
    assert len(IMAGE.findall(md)) == 2 * 11 + 1

    # ---- numbers: every number of every table is one report.json recorded, as Numbers formats it ----
    recorded = model["numbers"]
    assert recorded and all(set(n) == {"text", "value", "kind"} for n in recorded)
    for n in recorded:
        assert Numbers()(n["value"], n["kind"]) == n["text"], n
    texts = [n["text"] for n in recorded]
    in_tables = table_numbers(md)
    assert len(in_tables) > 200, len(in_tables)  # the quick report has about 300
    stray = sorted(set(in_tables) - set(texts))
    assert not stray, f"numbers in REPORT.md's tables that report.json does not hold: {stray}"
    assert is_subsequence(in_tables, texts), "REPORT.md's table numbers are not report.json's, in order"
    # and the resolution the preset asked for is the one reported
    assert model["resolutions"]["report"] == {"grid_n": 21, "dt_s": 2.0}
    assert "Report resolution: grid 21 points a side" in md

    # ---- the audit's findings, verbatim --------------------------------------------------------------
    audit = section(md, "Convention audit")
    assert "What the numbers reveal about the paper:" in audit
    bullets = [
        line[2:]
        for line in audit.split("What the numbers reveal about the paper:", 1)[1].splitlines()
        if line.startswith("- ")
    ]
    findings = [f["what"] for f in model["audit"]["findings"]]
    assert bullets and bullets == findings
    assert len(tables(audit)[0][1]) == len(rows)

    # ---- how it was made: one command per phase, the commands report.json lists -------------------
    made = {c[0].strip("`"): c[1].strip("`") for c in tables(section(md, "How it was made"))[0][1]}
    assert made == model["commands"]
    assert set(made) == {
        "audit",
        "paper",
        "truth",
        "td3",
        "front",
        "front_tau_spiral",
        "front_tau_oval",
        "front_free",
        "sweep_spiral",
        "sweep_oval",
        "tau_spiral",
        "tau_oval",
    }
    assert model["free_form"]["searched"][-1] == "tau" and len(model["free_form"]["searched"]) == 71
    assert len(model["free_form"]["front"]) >= 1
    for curve in ("spiral", "oval"):  # the fronts with tau searched, and the bounds drawn beside them
        front = model["tradeoff"][curve]["nsga2_tau"]
        assert front["searched"][-1] == "tau" and len(front["front"]) >= 1
    assert model["bounds"]["floor_w"] == pytest.approx(99.8396, abs=1e-4)
    assert model["bounds"]["covering"]["static_cover"] == "possible"
    # ---- the paper's problems with tau searched: each beside its ground truth --------------------------
    tau = {t["problem"]: t for t in model["tau"]}
    assert set(tau) == set(model["settings"]["problems"])
    for t in tau.values():
        assert t["tau_searched"] is not None and t["searched"][-1] == "tau"
        assert (t["change"] is None) == (not (t["frame"]["feasible"] and t["tau_searched"]["feasible"]))

    # ---- report.html: the same page, standing alone ----------------------------------------------------
    page = _Html()
    page.feed((r.dir / "report.html").read_text())
    assert [h.strip() for h in page.h2] == h2
    assert len(page.imgs) == len(IMAGE.findall(md))
    for src in page.imgs:
        assert src.startswith("data:image/png;base64,"), src[:80]
        assert base64.b64decode(src.split(",", 1)[1])[:8] == PNG


@pytest.mark.slow
def test_a_second_run_recomputes_nothing_and_only_assemble_rewrites_the_report(reproduction):
    r = reproduction
    assert r.proc.returncode == 0, r.proc.stderr[-4000:]
    jobs = r.dir / "jobs"
    folders = job_folders(jobs)
    settings = json.loads((r.dir / "report.json").read_text())["settings"]
    # audit, paper (2 families), truth and td3 per problem, dense and NSGA-II fronts per family, the
    # trade-off sweeps, tau searched per problem, the fronts with tau searched per family, the free-form front
    assert len(folders) == (
        1
        + 2
        + 2 * len(settings["problems"])
        + 4
        + sum(map(len, settings["t_th"].values()))
        + len(settings["problems"])
        + len(settings["curves"])
        + 1
    )
    for f in folders:
        assert json.loads((f / "run.json").read_text())["status"] == "done", f
    before = snapshot(jobs)
    md_before = (r.dir / "REPORT.md").read_text()
    numbers_before = json.loads((r.dir / "report.json").read_text())["numbers"]

    # the same command again: every job is skipped, no file of any job folder is touched
    p, wall = timed("reproduce", *r.args, cwd=r.root)
    assert p.returncode == 0, p.stderr[-4000:]
    skipped = set(re.findall(r"^(.+) is finished and nothing changed: nothing to do$", p.stderr, flags=re.MULTILINE))
    assert {Path(s) for s in skipped} == folders
    assert snapshot(jobs) == before

    # only_assemble=true: the three outputs come back from the folders alone
    for name in OUTPUTS:
        (r.dir / name).unlink()
    p, wall = timed("reproduce", *r.args, "only_assemble=true", cwd=r.root)
    assert p.returncode == 0, p.stderr[-4000:]
    assert not re.search(r"^uavrl\.reproduce: \w+: ", p.stderr, flags=re.MULTILINE), p.stderr  # no phase ran
    assert all((r.dir / name).is_file() for name in OUTPUTS)
    assert snapshot(jobs) == before
    assert STAMP.sub("", (r.dir / "REPORT.md").read_text()) == STAMP.sub("", md_before)
    assert json.loads((r.dir / "report.json").read_text())["numbers"] == numbers_before
    assert wall < 120, f"only_assemble took {wall:.0f} s"


# ---- the page as a reader sees it ----------------------------------------------------------------
CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
CHROME_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,1600",
)


@pytest.mark.slow
def test_report_html_in_a_headless_browser(reproduction, tmp_path):
    for exe in (CHROMIUM, CHROMEDRIVER):
        if not (exe.is_file() and os.access(exe, os.X_OK)):
            pytest.skip(f"{exe} is missing (Debian: apt-get install chromium chromium-driver, or `make browser`)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.support.ui import WebDriverWait
    except ImportError:
        pytest.skip("selenium is not installed (pip install -e '.[test]')")
    r = reproduction
    assert r.proc.returncode == 0, r.proc.stderr[-4000:]
    html = r.dir / "report.html"
    expected_imgs = len(IMAGE.findall((r.dir / "REPORT.md").read_text()))
    expected_h2 = headings((r.dir / "REPORT.md").read_text(), 2)

    opts = Options()
    opts.binary_location = str(CHROMIUM)
    for flag in (*CHROME_FLAGS, f"--user-data-dir={tempfile.mkdtemp(prefix='profile-', dir=tmp_path)}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    try:
        driver.set_page_load_timeout(120)
        driver.get(html.resolve().as_uri())
        WebDriverWait(driver, 60).until(lambda d: d.execute_script("return document.readyState") == "complete")
        WebDriverWait(driver, 60).until(
            lambda d: d.execute_script("return Array.from(document.images).every(i => i.complete)")
        )
        assert driver.title == "Reproduction of the paper's results"
        imgs = driver.execute_script(
            "return Array.from(document.images).map(i => ({src: i.src.slice(0, 40), complete: i.complete,"
            " w: i.naturalWidth, h: i.naturalHeight, alt: i.alt}))"
        )
        assert len(imgs) == expected_imgs
        broken = [i for i in imgs if not (i["complete"] and i["w"] > 0 and i["h"] > 0)]
        assert not broken, broken
        h2 = driver.execute_script("return Array.from(document.querySelectorAll('h2')).map(h => h.textContent.trim())")
        assert h2 == expected_h2
        assert driver.execute_script("return document.querySelectorAll('table').length") == len(
            tables((r.dir / "REPORT.md").read_text())
        )

        shot = tmp_path / "report.png"
        assert driver.save_screenshot(str(shot))
        errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        assert not errors, errors
        # the console check is live: an error the page logs is seen
        driver.execute_script("console.error('uavrl-probe')")
        assert any(
            "uavrl-probe" in e.get("message", "") and e.get("level") == "SEVERE" for e in driver.get_log("browser")
        )
    finally:
        driver.quit()

    data = shot.read_bytes()
    assert data[:8] == PNG and data[12:16] == b"IHDR"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width >= 800 and height >= 600, (width, height)
    assert len(data) > 20_000, len(data)
    from PIL import Image

    with Image.open(shot) as im:
        gray = im.convert("L")
        lo, hi = gray.getextrema()
        colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert hi - lo > 100 and (colours is None or len(colours) > 16), (lo, hi)  # text and figures, not a blank page


@pytest.mark.slow
def test_quick_report_html_reads_in_headless_chromium(reproduction, tmp_path):
    """The real page (not the stand-ins of tests/test_report_html.py): contents, figures' widths,
    offline; needs only the chromium binary, not chromedriver."""
    from test_report_html import check_in_chromium, check_page, chromium_or_skip

    chromium_or_skip()
    r = reproduction
    assert r.proc.returncode == 0, r.proc.stderr[-4000:]
    check_page(r.dir / "report.html")
    check_in_chromium(r.dir / "report.html", tmp_path)


# ---- refusals and --validate-only (fast) ---------------------------------------------------------
def test_reproduce_refuses_multirun(tmp_path):
    p = uavrl("reproduce", "-m", f"reproduce.dir={tmp_path / 'rep'}", cwd=tmp_path, timeout=120)
    refused(p, "reproduce", "leave out -m")
    assert files(tmp_path) == set()


@pytest.mark.parametrize(
    "override,needle",
    [
        ("reproduce.phases=[nope]", "reproduce.phases: 'nope' is not a phase"),
        ("reproduce=nope", "reproduce=nope"),
        ("reproduce.t_th.spiral=[-1]", "reproduce.t_th.spiral=[-1.0]: allowed caps >= 0"),
        ("reproduce.curves=[nope]", "reproduce.curves='nope' is not a known option"),
        ("reproduce.curves=[spiral,spiral]", "lists spiral more than once: use reproduce.curves=[spiral]"),
        ("+reproduce.t_th.nope=[1]", "reproduce.t_th.nope: the family='nope' is not a known option"),
        ("reproduce.problems=[]", "reproduce.problems"),
        ("reproduce.nope=1", "reproduce.nope"),
        ("only_assemble=maybe", "only_assemble"),
    ],
)
def test_reproduce_refuses_a_bad_preset_value_writing_nothing(tmp_path, override, needle):
    p = uavrl("reproduce", "reproduce=quick", f"reproduce.dir={tmp_path / 'rep'}", override, cwd=tmp_path, timeout=120)
    refused(p, "reproduce", needle)
    assert files(tmp_path) == set()


def test_only_assemble_without_jobs_is_refused(tmp_path):
    p = uavrl(
        "reproduce",
        "reproduce=quick",
        f"reproduce.dir={tmp_path / 'rep'}",
        "only_assemble=true",
        cwd=tmp_path,
        timeout=120,
    )
    refused(p, "reproduce", "no jobs folder")
    assert files(tmp_path) == set()


@pytest.mark.parametrize(
    "override,needle",
    [("reproduce.physics=['coverage.grid_n=0']", "coverage.grid_n=0"), ("reproduce.problems=[P9]", "problem=P9")],
)
def test_a_preset_value_a_phase_refuses_writes_nothing(tmp_path, override, needle):
    p = uavrl("reproduce", "reproduce=quick", f"reproduce.dir={tmp_path / 'rep'}", override, cwd=tmp_path, timeout=300)
    assert p.returncode == 2, p.stderr[-3000:]
    assert "Traceback" not in p.stderr and needle in p.stderr
    assert files(tmp_path) == set(), "a refused reproduction left files behind"
    refused(p, "reproduce", needle)


def test_validate_only_checks_and_writes_nothing(tmp_path):
    run = tmp_path / "run"
    p = uavrl("evaluate", "--validate-only", "coverage.grid_n=11", f"hydra.run.dir={run}", cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines() == ["uavrl.evaluate: 1 job(s) valid"] and p.stdout == ""
    p = uavrl(
        "evaluate",
        "--validate-only",
        "-m",
        "curve.k=0.6,0.7",
        "coverage.grid_n=11",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
        cwd=tmp_path,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines() == ["uavrl.evaluate: 2 job(s) valid"]
    assert files(tmp_path) == set()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["coverage.grid_n=0"], "coverage.grid_n=0 is out of range"),
        (["-m", "curve.k=0.6,-1"], "sweep job 1 of 2 (curve.k=-1)"),
        (["curve.nope=1"], "curve.nope"),
    ],
)
def test_validate_only_refuses_bad_values(tmp_path, args, needle):
    p = uavrl("evaluate", "--validate-only", *args, f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path, timeout=120)
    refused(p, "evaluate", needle)
    assert files(tmp_path) == set()


@pytest.mark.slow
def test_a_reproduction_of_a_plugin_family(tmp_path):
    """reproduce.curves takes any registered family: the test plugin's ``wobble`` gets its front and
    its trade-off sweep (``+reproduce.t_th.wobble``), its plugin configs reaching every phase through
    ``hydra.searchpath``, and its own panel of Fig. 12 and rows of the trade-off tables."""
    plugins = Path(__file__).resolve().parent / "plugins"
    env = {
        "UAVRL_PLUGINS": "wobble",
        "PYTHONPATH": os.pathsep.join([str(plugins), *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    from helpers import uavrl as run_entry

    rep = tmp_path / "rep"
    p = run_entry(
        "reproduce",
        "reproduce=quick",
        "reproduce.curves=[wobble]",
        "+reproduce.t_th.wobble=[200]",
        f"hydra.searchpath=[file://{plugins / 'conf'}]",
        f"reproduce.dir={rep}",
        "reproduce.phases=[front,sweep_wobble]",
        cwd=tmp_path,
        env=env,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    report = json.loads((rep / "report.json").read_text())
    assert list(report["tradeoff"]) == ["wobble"]
    t = report["tradeoff"]["wobble"]
    assert t["dense"]["front"] and t["p4"][0]["t_th_s"] == 200.0 and t["p4"][0]["td3"] is not None
    md = (rep / "REPORT.md").read_text()
    # the figure's regenerate command names every phase it draws (the fronts with tau searched too)
    assert "reproduce.phases=[front,front_tau_wobble,front_free,sweep_wobble]" in md and "| wobble | 200.0 |" in md
    # its regenerate commands carry what made it a plugin family's reproduction
    assert "'reproduce.curves=[wobble]' '+reproduce.t_th.wobble=[200]' 'hydra.searchpath=[file://" in md
    assert (rep / "figures" / "fig12_tradeoff.png").is_file()


def test_the_regenerate_commands_carry_the_commands_overrides():
    # a plugin family's report regenerates with its curves, its threshold and its configs' folder
    from uavrl.configuration.config import compose, settings
    from uavrl.reproduce.report import redo_command
    from uavrl.reproduce.reproduce_settings import ReproduceSettings

    s = settings(ReproduceSettings, compose("reproduce", ["reproduce=quick"]).reproduce, "reproduce")
    argv = [
        "reproduce=quick",
        "reproduce.curves=[wobble]",
        "+reproduce.t_th.wobble=[200]",
        "hydra.searchpath=[file:///my plugins/conf]",
        "reproduce.dir=/tmp/rep",
        "reproduce.phases=[front]",
        "only_assemble=true",
    ]
    assert redo_command(s, argv) == (
        "python -m uavrl.reproduce reproduce=quick 'reproduce.curves=[wobble]' "
        "'+reproduce.t_th.wobble=[200]' 'hydra.searchpath=[file:///my plugins/conf]' "
        "reproduce.dir=/tmp/rep"
    )
    default = settings(ReproduceSettings, compose("reproduce", []).reproduce, "reproduce")
    assert redo_command(default, ["reproduce.phases=[truth]"]) == "python -m uavrl.reproduce"


def test_the_tau_table_sets_each_problem_beside_its_ground_truth(tmp_path):
    """Fabricated job folders: the change is the searched objective minus the ground truth's, for
    feasible pairs only; a missing tau job is named."""
    from uavrl.configuration.config import compose, settings
    from uavrl.reporting.records import SolverResult
    from uavrl.reproduce.report import _tau_rows
    from uavrl.reproduce.reproduce_settings import ReproduceSettings

    s = settings(ReproduceSettings, compose("reproduce", ["reproduce.problems=[P1,P2,P4]"]).reproduce, "reproduce")
    assert s.problem_families() == {"spiral": ("P1", "P4"), "oval": ("P2",)}
    assert s.tau_phases() == ("tau_spiral", "tau_oval")

    def result(objective: float, feasible: bool, tau: float) -> dict:
        return {
            "objective_unit": "W",
            "feasible": feasible,
            "searched": ["k", "zeta", "tau"],
            "design": {"tau": tau},
            "best": {
                "objective": objective,
                "avg_power_w": objective,
                "tmax_worst_s": 5.0,
                "feasible": feasible,
                "flight": {"within_limits": True},
            },
            "trace": [],
        }

    jobs = tmp_path / "jobs"
    for p, r in (("P1", result(100.5, True, 650.0)), ("P4", result(900.0, False, 100.0))):
        (jobs / "tau" / p).mkdir(parents=True)
        (jobs / "tau" / p / "result.json").write_text(json.dumps(r))
    truth = {
        p: SolverResult.from_json(result(*args))
        for p, args in (("P1", (100.8, True, 1000.0)), ("P2", (104.2, True, 1000.0)), ("P4", (3471.7, False, 1000.0)))
    }
    missing: list[str] = []
    rows = {r["problem"]: r for r in _tau_rows(jobs, s, truth, missing)}
    assert missing == ["jobs/tau/P2"]
    assert rows["P1"]["change"] == pytest.approx(100.5 - 100.8) and rows["P1"]["tau_searched"]["tau_s"] == 650.0
    assert rows["P1"]["frame"]["objective"] == 100.8 and rows["P1"]["curve"] == "spiral"
    assert rows["P4"]["change"] is None  # infeasible objectives do not compare
    assert rows["P2"]["tau_searched"] is None and rows["P2"]["change"] is None
    # a feasible ground truth beside an infeasible searched design: no change either
    (jobs / "tau" / "P1" / "result.json").write_text(json.dumps(result(90.0, False, 400.0)))
    rows = {r["problem"]: r for r in _tau_rows(jobs, s, truth, [])}
    assert rows["P1"]["change"] is None and rows["P1"]["frame"]["feasible"]


def test_a_result_that_is_no_result_is_refused_naming_its_file(tmp_path):
    """Unreadable JSON is a job not finished (reported missing; a re-run rebuilds a finished run's lost
    result), but JSON that is no solver's result.json is one line naming the file, not a KeyError out
    of the report or a job reported missing forever."""
    from uavrl.core.errors import ConfigError
    from uavrl.reproduce.report import _result

    f = tmp_path / "result.json"
    assert _result(f) is None  # not there yet
    f.write_text('{"design": {"k": 1.0}, "best": {"obje')
    assert _result(f) is None  # truncated
    f.write_text(json.dumps({"design": {"k": 1.0}, "best": {"objective": 1.0}}))
    with pytest.raises(ConfigError, match=r"result\.json: not a result\.json of a uavrl solver \(KeyError"):
        _result(f)


def test_a_reproduction_interrupted_before_its_jobs_says_nothing_was_written(tmp_path):
    """SIGINT once every phase is validated, before the first job: one line and 130, "nothing was
    written", and the inputs it wrote for the paper's designs are gone with the folder it created."""
    import signal

    from helpers import start

    rep = tmp_path / "rep"
    proc, _ = start(
        "reproduce", "reproduce=quick", f"reproduce.dir={rep}", cwd=tmp_path, pause="study-validated", tmp=tmp_path
    )
    assert (rep / "inputs").is_dir()  # written before the validation
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == (
        "uavrl.reproduce: interrupted by signal 2; nothing was written"
    ), err[-2000:]
    assert not rep.exists()
