"""Assemble the reproduction report from the job folders: ``REPORT.md``, ``report.html``, ``report.json``.

Everything the report says is first gathered into one data model (``report.json``); ``REPORT.md``
is rendered from it with a Jinja2 template (``templates/REPORT.md.j2``), and ``report.html`` from the
same Markdown with Python-Markdown inside an HTML template (``templates/report.html.j2``), its
figures embedded as data URIs so the page stands alone. Every number in ``REPORT.md`` passes through
one formatter that records it in ``report.json["numbers"]`` (text and value), so the two can be
checked against each other.
"""

from __future__ import annotations

import base64
import json
import math
import re
import shlex
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavrl.core.errors import ConfigError
from uavrl.reporting.paper_tables import paper_rows
from uavrl.solvers.front import Points, cheapest_within, hypervolume
from uavrl.reproduce.figures import plot_tradeoff
from uavrl.shell.orchestrator import Phase
from uavrl.reproduce.plan import commands
from uavrl.reproduce.reproduce_settings import ReproduceSettings
from uavrl.reporting.records import DesignRecord, SolverResult
from uavrl.shell.runs import RunFolder

TEMPLATES = Path(__file__).with_name("templates")


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text()) if path.is_file() else None
    except ValueError:
        return None


def _result(path: Path) -> SolverResult | None:
    """A job's ``result.json`` as a :class:`~uavrl.reporting.records.SolverResult` (None while the job has not
    finished or its file is not readable JSON: the job is reported missing, and a re-run rebuilds a finished
    run's lost result). JSON that is no result (a key missing, a trace point not a list) is refused with
    one line naming the file."""
    data = _json(path)
    try:
        return None if data is None else SolverResult.from_json(data)
    except (KeyError, TypeError, IndexError, AttributeError) as e:
        raise ConfigError(
            f"{path}: not a result.json of a uavrl solver ({type(e).__name__}: {e}): remove that job's folder "
            "and run the same command again (the job runs again)"
        ) from None


def _lines(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


class Numbers:
    """The one formatter of the report's numbers; remembers every text it produced and its value."""

    FORMATS = {
        "W": "{:.1f}",
        "s": "{:.1f}",
        "dW": "{:+.1f}",
        "ds": "{:+.1f}",
        "pct": "{:+.1f}",
        "p": "{:.5g}",
        "int": "{:d}",
        "frac": "{:.3f}",
        "hv": "{:.3f}",
    }

    def __init__(self) -> None:
        self.seen: list[dict[str, Any]] = []

    def __call__(self, value: Any, kind: str = "p") -> str:
        import jinja2

        # a number of a job that has not run (a partial reproduction) is missing: "-", like a non-finite one
        if (
            value is None
            or isinstance(value, jinja2.Undefined)
            or (isinstance(value, float) and not math.isfinite(value))
        ):
            return "-"
        v = int(value) if kind == "int" else float(value)
        text = self.FORMATS[kind].format(v)
        self.seen.append({"text": text, "value": v, "kind": kind})
        return text


def _summary(r: dict[str, Any] | DesignRecord | None) -> dict[str, Any] | None:
    """The reported numbers of one evaluated design (a result's best, a results.jsonl row)."""
    if r is None:
        return None
    if isinstance(r, DesignRecord):
        r = r.to_json()
    keys = ("avg_power_w", "tmax_worst_s", "coverage_min", "coverage_mean", "hole_fraction", "objective", "feasible")
    return {k: r[k] for k in keys if k in r}


NOT_REDONE = ("reproduce", "reproduce.phases", "only_assemble")
"""Overrides a printed regenerate command leaves out: the preset (named from the settings), the
phases (each command names its own) and assembling alone."""


def redo_command(s: ReproduceSettings, overrides: Sequence[str] = ()) -> str:
    """The command that regenerates this reproduction: the preset and every override of the command
    that assembled it (``reproduce.curves``, ``hydra.searchpath``, ``reproduce.dir``, ...) but those
    of :data:`NOT_REDONE`, each quoted for a POSIX shell."""
    preset = [] if s.name == "default" else [f"reproduce={s.name}"]
    kept = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") not in NOT_REDONE]
    return " ".join(["python -m uavrl.reproduce", *(shlex.quote(o) for o in [*preset, *kept])])


def gather(s: ReproduceSettings, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The report's data model, from the job folders under ``s.dir`` (``overrides``: the command's,
    for the regenerate commands it prints)."""
    root = Path(s.dir)
    jobs = root / "jobs"
    phases = {p.name: p for p in commands(s)}
    missing: list[str] = []
    audit = _json(jobs / "audit" / "all" / "audit.json")
    if audit is None:
        missing.append("jobs/audit/all")
    paper_eval = {c: _lines(jobs / "paper" / c / "results.jsonl") for c in s.paper_curves()}
    truth = {p: _result(jobs / "truth" / p / "result.json") for p in s.problems}
    td3 = {p: _result(jobs / "td3" / p / "result.json") for p in s.problems}
    missing += [f"jobs/paper/{c}" for c, v in paper_eval.items() if not v]
    missing += [f"jobs/truth/{p}" for p, v in truth.items() if v is None]
    missing += [f"jobs/td3/{p}" for p, v in td3.items() if v is None]
    rows, index = [], dict.fromkeys(paper_eval, 0)
    for row in paper_rows():
        if row.curve not in index:  # a family this reproduction leaves out
            continue
        i = index[row.curve]
        index[row.curve] += 1
        ours = paper_eval[row.curve][i] if i < len(paper_eval[row.curve]) else None
        t, a = truth.get(row.problem), td3.get(row.problem)
        rows.append(
            {
                "id": row.id,
                "table": row.table,
                "label": row.label,
                "problem": row.problem,
                "curve": row.curve,
                "figures": list(row.figures),
                "paper_index": i,
                "paper": {"design": row.design, "power_w": row.power_w, "tmax_s": row.tmax_s, "t_th_s": row.t_th_s},
                "ours_paper_design": _summary(ours),
                "optimum": None
                if t is None
                else {
                    "design": t.design,
                    "feasible": t.feasible,
                    **_summary(t.best),
                    "least_tmax": None if t.least_tmax is None else t.least_tmax.to_json(),
                    "unit": t.objective_unit,
                },
                "td3": None
                if a is None
                else {
                    "design": a.design,
                    "feasible": a.feasible,
                    "best": _summary(a.best),
                    "greedy_final": _summary(a.extra["greedy_final"]),
                    "greedy_design": {k: a.extra["greedy_final"][k] for k in a.design},
                    "evaluations": a.evaluations,
                    "wall_time_s": a.wall_time_s,
                },
            }
        )
    tau_rows = _tau_rows(jobs, s, truth, missing)
    bounds = _bounds(truth)
    tradeoff = {}
    for curve in s.curves:
        tradeoff[curve] = _tradeoff(jobs, curve, s, rows, missing)
    free = None
    if s.free_form:
        meta = _json(jobs / "front" / "fourier_tau_nsga2" / "front.json")
        if meta is None:
            missing.append("jobs/front/fourier_tau_nsga2")
        else:
            free = {"front": meta["front"], "evaluations": meta["evaluations"], "searched": meta.get("searched")}
    preset = "" if s.name == "default" else f" reproduce={s.name}"
    return {
        "title": "Reproduction of the paper's results",
        "settings": _settings(s),
        "generated": time.strftime("%Y-%m-%d %H:%M"),
        "commands": {n: p.command() for n, p in phases.items()},
        "redo": {
            "preset": preset,
            "base": redo_command(s, overrides),
            "tradeoff_phases": ",".join(
                [
                    *(["paper"] if s.paper_curves() else []),
                    "front",
                    *s.front_tau_phases(),
                    *(["front_free"] if s.free_form else []),
                    *s.sweep_phases(),
                ]
            ),
            "sweep_phases": ", ".join(f"`{p}`" for p in s.sweep_phases()),
        },
        "rows": rows,
        "tradeoff": tradeoff,
        "free_form": free,
        "tau": tau_rows,
        "tau_budget": s.tau_budget,
        "bounds": bounds,
        "audit": audit,
        "missing": missing,
        "resolutions": _resolutions(truth, audit),
    }


def _bounds(truth: dict[str, SolverResult | None]) -> dict[str, Any]:
    """The bounds every design of the scenario shares, from any ground truth's best: the level-flight
    floor (W) and the static covering bound (N disks of the coverage radius)."""
    best = next((t.best for t in truth.values() if t is not None), None)
    if best is None:
        return {"floor_w": None, "covering": None}
    return {"floor_w": best.numbers.get("level_flight_min_power_w"), "covering": best.numbers.get("covering_bound")}


def _tau_rows(
    jobs: Path, s: ReproduceSettings, truth: dict[str, SolverResult | None], missing: list[str]
) -> list[dict[str, Any]]:
    """Each problem in the paper's frame (its ground truth, tau fixed) beside the same problem with
    tau searched (phase ``tau_<family>``): objective, power, worst T_max, tau and the flight limits."""
    out = []
    for curve, probs in s.problem_families().items():
        for p in probs:
            run = _result(jobs / "tau" / p / "result.json")
            if run is None:
                missing.append(f"jobs/tau/{p}")
            t = truth.get(p)

            def side(r: SolverResult | None) -> dict[str, Any] | None:
                if r is None:
                    return None
                return {
                    **_summary(r.best),
                    "feasible": r.feasible,
                    "tau_s": r.design.get("tau"),
                    "design": r.design,
                    "within_limits": r.best.flight.get("within_limits"),
                }

            frame, free = side(t), side(run)
            # the objective's change where both designs meet the problem (infeasible objectives do not compare)
            change = (
                free["objective"] - frame["objective"]
                if frame is not None and free is not None and frame["feasible"] and free["feasible"]
                else None
            )
            either = run or t
            out.append(
                {
                    "problem": p,
                    "curve": curve,
                    "unit": None if either is None else either.objective_unit,
                    "searched": None if run is None else run.searched,
                    "frame": frame,
                    "tau_searched": free,
                    "change": change,
                }
            )
    return out


def _settings(s: ReproduceSettings) -> dict[str, Any]:
    return {
        "name": s.name,
        "dir": s.dir,
        "problems": list(s.problems),
        "curves": list(s.curves),
        "t_th": {c: list(v) for c, v in s.t_th.items()},
        "physics": list(s.physics),
        "search": list(s.search),
        "train": list(s.train),
        "scan": list(s.scan),
        "pareto": list(s.pareto),
    }


def _resolutions(truth: dict[str, SolverResult | None], audit: Any) -> dict[str, Any]:
    any_truth = next((t for t in truth.values() if t is not None), None)
    if any_truth is None:
        return {}
    report, search = any_truth.report_resolution, any_truth.search_resolution
    return {
        "report": None if report is None else report.to_json(),
        "search": None if search is None else search.to_json(),
        "conventions": any_truth.best.numbers["conventions"],
    }


def _tradeoff(
    jobs: Path, curve: str, s: ReproduceSettings, rows: list[dict[str, Any]], missing: list[str]
) -> dict[str, Any]:
    # every key the report reads is present, None where its phase has not run
    out: dict[str, Any] = {"dense": None, "nsga2": None, "infeasible_below_s": None}
    loaded = {}
    for method in ("dense", "nsga2"):
        folder = jobs / "front" / f"{curve}_{method}"
        meta = _json(folder / "front.json")
        if meta is None or not (folder / "points.npz").is_file():
            missing.append(f"jobs/front/{curve}_{method}")
            continue
        with np.load(folder / "points.npz") as z:
            loaded[method] = Points(z["params"], z["tmax_s"], z["power_w"])
        out[method] = {"front": meta["front"], "evaluations": meta["evaluations"], "hv_ratio": None}
        out["window_s"] = meta["window_s"]
    if loaded:
        ref = (
            out["window_s"],
            max(float(np.nanmax(np.where(np.isfinite(p.power_w), p.power_w, np.nan))) for p in loaded.values()),
        )
        for method, pts in loaded.items():
            f = pts.front()
            out[method]["hv"] = hypervolume(pts.tmax_s[f], pts.power_w[f], ref)
        if out["dense"] and out["nsga2"] and out["dense"]["hv"] > 0:
            out["nsga2"]["hv_ratio"] = out["nsga2"]["hv"] / out["dense"]["hv"]
        out["hv_reference"] = {"tmax_s": ref[0], "power_w": ref[1]}
    tau_front = _json(jobs / "front" / f"{curve}_tau_nsga2" / "front.json")
    if tau_front is None:
        missing.append(f"jobs/front/{curve}_tau_nsga2")
    out["nsga2_tau"] = (
        None
        if tau_front is None
        else {
            "front": tau_front["front"],
            "evaluations": tau_front["evaluations"],
            "searched": tau_front.get("searched"),
        }
    )
    dense = loaded.get("dense")
    if dense is not None:
        out["dense_points"] = {"tmax_s": dense.tmax_s, "power_w": dense.power_w}
        out["infeasible_below_s"] = float(out["dense"]["front"][0]["tmax_worst_s"]) if out["dense"]["front"] else None
    names = None
    sweep = []
    caps = s.t_th.get(curve, ())
    for cap in caps:
        run = _result(jobs / "sweep" / f"{curve}_t{cap}" / "result.json")
        if run is None:
            missing.append(f"jobs/sweep/{curve}_t{cap}")
        names = names or (list(run.design) if run else None)
        entry: dict[str, Any] = {"t_th_s": cap, "td3": None, "dense": None, "nsga2": None}
        if run is not None:
            entry["td3"] = {"design": run.design, "feasible": run.feasible, **_summary(run.best)}
        for method, pts in loaded.items():
            i = cheapest_within(pts, cap)
            if i is not None:
                pn = [str(x) for x in np.load(jobs / "front" / f"{curve}_{method}" / "points.npz")["param_names"]]
                entry[method] = {
                    "design": dict(zip(pn, map(float, pts.params[i]))),
                    "tmax_worst_s": float(pts.tmax_s[i]),
                    "avg_power_w": float(pts.power_w[i]),
                }
        feasible = {
            k: entry[k]["avg_power_w"]
            for k in ("dense", "nsga2", "td3")
            if entry[k] is not None and entry[k].get("feasible", True)
        }
        entry["cheapest"] = min(feasible, key=feasible.__getitem__) if feasible else None
        sweep.append(entry)
    out["p4"] = sweep
    out["paper"] = [
        {
            "label": r["label"],
            "paper": {"tmax_s": r["paper"]["tmax_s"], "power_w": r["paper"]["power_w"]},
            "ours": {
                "tmax_s": r["ours_paper_design"]["tmax_worst_s"],
                "power_w": r["ours_paper_design"]["avg_power_w"],
            },
        }
        for r in rows
        if r["curve"] == curve and r["ours_paper_design"]
    ]
    return out


# ---- figures ------------------------------------------------------------------------------------
def copy_figures(s: ReproduceSettings, model: dict[str, Any]) -> None:
    """Figs. 1-11 side by side (the paper's design, our optimum) and Fig. 12, into ``<dir>/figures``."""
    root = Path(s.dir)
    fig_dir = root / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    jobs = root / "jobs"
    figures = []
    for r in model["rows"]:
        kinds = ["maps", "paths"] if len(r["figures"]) == 2 else ["paths"]
        for number, kind in zip(r["figures"], kinds):
            src_paper = jobs / "paper" / r["curve"] / f"design_{r['paper_index']:03d}_{kind}.png"
            src_ours = jobs / "truth" / r["problem"] / f"best_{kind}.png"
            item = {
                "fig": number,
                "kind": kind,
                "row": r["id"],
                "label": r["label"],
                "problem": r["problem"],
                "paper": None,
                "ours": None,
            }  # None: that phase has not run
            for who, src in (("paper", src_paper), ("ours", src_ours)):
                name = f"fig{number:02d}_{who}_{kind}.png"
                if src.is_file():
                    shutil.copyfile(src, fig_dir / name)
                    item[who] = f"figures/{name}"
            figures.append(item)
    model["figures"] = sorted(figures, key=lambda f: f["fig"])
    plot_tradeoff(fig_dir / "fig12_tradeoff.png", model["tradeoff"], model.get("bounds"), model.get("free_form"))
    model["fig12"] = "figures/fig12_tradeoff.png"


# ---- rendering ----------------------------------------------------------------------------------
def _env() -> Any:
    import jinja2

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def render_markdown(model: dict[str, Any], numbers: Numbers) -> str:
    """REPORT.md's body from the model (no table of contents: :func:`with_contents` adds it)."""
    env = _env()
    env.filters["num"] = numbers
    env.filters["design"] = lambda d: ", ".join(f"{k}={numbers(v, 'p')}" for k, v in d.items())
    return env.get_template("REPORT.md.j2").render(m=model)


def anchor(text: str) -> str:
    """The anchor GitHub gives a heading, and the id ``report.html`` gives it: lower case, every
    character but letters, digits, ``_``, ``-`` and spaces dropped, each space a hyphen
    ("Fig. 3 (maps), Table 3 Oval 1 (P2)" -> ``fig-3-maps-table-3-oval-1-p2``)."""
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


HEADING = re.compile(r"^(#{2,3}) (.+?)\s*$")
CONTENTS_TITLE = "**Contents**"


def with_contents(md: str) -> str:
    """The Markdown with a table of contents (its ``##`` and ``###`` headings, linked by
    :func:`anchor`) before its first ``##`` heading. Fails on two headings with one anchor."""
    lines = md.splitlines(keepends=True)
    entries, seen, first = [], set(), None
    for i, line in enumerate(lines):
        m = HEADING.match(line)
        if not m:
            continue
        first = i if first is None else first
        text = m.group(2)
        a = anchor(text)
        if a in seen:
            raise ValueError(f"two headings of REPORT.md share the anchor #{a}: {text!r}")
        seen.add(a)
        entries.append(f"{'    ' * (len(m.group(1)) - 2)}- [{text}](#{a})\n")
    if first is None:
        return md
    return "".join([*lines[:first], CONTENTS_TITLE + "\n\n", *entries, "\n", *lines[first:]])


CAPTION = "Table: "
"""A paragraph that starts so, right before a table, is that table's caption (Pandoc's convention);
``report.html`` makes it the table's ``<caption>`` and gives the table an anchor of its own."""
NUMERIC_CELL = re.compile(r"^[+-]?\d[\d.]*(?:e[+-]?\d+)?(?: \((?:infeasible)\))?$|^-$")


def _layout(root: Any, used: set[str]) -> list[dict[str, Any]]:
    """Shape the rendered Markdown's tree (``root``, its blocks as children) for reading, in place,
    and return its table of contents (``used``: the ids already taken, the headings').

    A ``Table: ...`` paragraph before a table becomes the table's caption; every table is wrapped in
    a horizontally scrolling box and gets an id of its own; a column whose every cell is a number,
    ``-`` or empty gets class ``num`` (right aligned). A paragraph of images alone becomes a grid of
    ``<figure>``, each image with its alt text as caption and an id of its own (side by side where
    the page is wide enough, else one under the other), linked to its file (an embedded image's
    ``data-file``: its path relative to the page). The contents: each ``h2``, each ``h3``
    under it, and under a section without subsections its captioned tables and its figures (a
    subsection's are reached through the subsection). The ``h1`` is taken out (the page's header
    holds the title)."""
    from xml.etree import ElementTree as ET

    def unique(base: str) -> str:
        name, k = base, 1
        while name in used:
            k += 1
            name = f"{base}-{k}"
        used.add(name)
        return name

    def text(el: Any) -> str:
        return " ".join("".join(el.itertext()).split())

    toc: list[dict[str, Any]] = []
    current: list[dict[str, Any]] | None = None  # where a table or figure entry goes (None: under an h3)
    heading = "table"  # the last heading's text: an uncaptioned table's id
    children = list(root)
    i = 0
    while i < len(children):
        el = children[i]
        if el.tag == "h1":  # the page's title, above the contents and the text (the template's header)
            root.remove(el)
        elif el.tag in ("h2", "h3"):
            entry = {"id": el.get("id"), "text": text(el), "kind": "section", "children": []}
            heading = entry["text"]
            if el.tag == "h2" or not toc:
                toc.append(entry)
                current = entry["children"]
            else:
                toc[-1]["children"].append(entry)
                current = None
        elif (
            el.tag == "p"
            and (el.text or "").startswith(CAPTION)
            and i + 1 < len(children)
            and children[i + 1].tag == "table"
        ):
            table = children[i + 1]
            caption = ET.Element("caption")
            caption.text = el.text[len(CAPTION) :]
            caption.extend(list(el))
            table.insert(0, caption)
            root.remove(el)
            table.set("data-caption", text(caption))
            children.pop(i)
            continue
        elif el.tag == "table":
            label = el.attrib.pop("data-caption", None)
            el.set("id", unique("tab-" + anchor(label or heading)))
            rows = [list(tr.iter("td")) for tr in el.iter("tr")]
            for column in zip(*[r for r in rows if r]):
                if all(NUMERIC_CELL.match(text(td)) or not text(td) for td in column):
                    for td in column:
                        td.set("class", "num")
            box = ET.Element("div", {"class": "table-box"})
            root.insert(list(root).index(el), box)
            root.remove(el)
            box.append(el)
            if label and current is not None:
                current.append({"id": el.get("id"), "text": label, "kind": "table", "children": []})
        elif (
            el.tag == "p"
            and len(el)
            and all(c.tag == "img" for c in el)
            and not (el.text or "").strip()
            and all(not (c.tail or "").strip() for c in el)
        ):
            imgs = list(el)
            el.tag, el.text = "div", None
            el.set("class", "figures" + (" pair" if len(imgs) > 1 else ""))
            for img in imgs:
                el.remove(img)
                alt = img.get("alt", "")
                fig = ET.SubElement(el, "figure", {"id": unique(anchor(alt) or "figure")})
                img.tail = None
                src = img.attrib.pop("data-file", None)
                if src:  # the PNG beside the page, at full size (where the page is opened from its run folder)
                    link = ET.SubElement(fig, "a", {"href": src, "title": "the PNG at full size"})
                    link.append(img)
                else:
                    fig.append(img)
                ET.SubElement(fig, "figcaption").text = alt
                if current is not None:
                    current.append({"id": fig.get("id"), "text": alt, "kind": "figure", "children": []})
        i += 1
    return toc


def render_html(markdown_text: str, root: Path, title: str) -> str:
    """The Markdown as one self-contained HTML page: figures embedded as data URIs, a table of
    contents (:func:`_layout`) beside the text, maps at a readable width."""
    import markdown
    from markdown.extensions import Extension
    from markdown.extensions.toc import TocExtension
    from markdown.treeprocessors import Treeprocessor

    contents: list[dict[str, Any]] = []

    class Layout(Treeprocessor):
        def run(self, tree: Any) -> None:
            for img in tree.iter("img"):
                src = img.get("src", "")
                path = root / src
                if src and not src.startswith("data:") and path.is_file():
                    img.set("src", "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode())
                    img.set("data-file", src)
            used = {el.get("id") for el in tree.iter() if el.get("id")}
            contents.extend(_layout(tree, used))

    class ReportLayout(Extension):
        def extendMarkdown(self, md: Any) -> None:  # noqa: N802 (Python-Markdown's name)
            md.treeprocessors.register(Layout(md), "report_layout", 0)  # after the toc extension's ids (5)

    body = markdown.markdown(
        markdown_text, extensions=["tables", TocExtension(slugify=lambda v, _sep: anchor(v)), ReportLayout()]
    )
    return _env().get_template("report.html.j2").render(title=title, body=body, contents=contents)


def jsonable(x: Any) -> Any:
    """The model as strict-JSON data (arrays become lists, non-finite floats None)."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def assemble(s: ReproduceSettings, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Gather, draw, render and write the three outputs; returns the model (``overrides``: the
    command's, for the regenerate commands)."""
    root = Path(s.dir)
    if not (root / "jobs").is_dir():
        raise ConfigError(f"reproduce.dir={s.dir!r}: no jobs folder (run the reproduction first)")
    model = gather(s, overrides)
    copy_figures(s, model)
    numbers = Numbers()
    md = render_markdown(model, numbers)
    html = render_html(md, root, model["title"])
    md = with_contents(md)
    model["numbers"] = numbers.seen
    for t in model.get("tradeoff", {}).values():
        t.pop("dense_points", None)
    out = RunFolder(root)
    out.write_text("REPORT.md", md)
    out.write_text("report.html", html)
    out.write_json("report.json", jsonable(model))
    return model


__all__ = ["Numbers", "Phase", "anchor", "assemble", "gather", "render_html", "render_markdown", "with_contents"]
