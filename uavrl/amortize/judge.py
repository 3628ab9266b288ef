"""Judge an amortised policy on held-out scenarios against per-query search:
``python -m uavrl.amortize judge policy=RUN [blind_policy=RUN] [heldout=100] [budget=1000] [refine=100]``.

``heldout`` contexts are drawn from the policy's distribution with a seed of their own (``seed`` +
:data:`HELDOUT_SEED`; continuous quantities, so none is a training context). For each: the zero-shot
answer (one forward pass), the refined answer (CMA-ES of ``refine`` evaluations warm-started there; the
better of it and the zero-shot design), per-query CMA-ES of ``budget`` evaluations from the box's
centre, and the context-blind policy's answer where ``blind_policy`` is given; the ``keep`` best
distinct designs of each search and every answer are validated at the report resolution in the
context's scenario. The best known of a context is the best validated design of all methods (P4's
order); a method's gap is its validated power over that, in %, and infinite where its answer breaks the
cap while another's meets it. Contexts that no method meets are counted apart.

Writes ``rows.jsonl`` (one line per context, streamed: an interrupted judgement resumes with
``resume=<run folder>``), ``result.json`` (the summary: gaps, feasibility, wall times, break-even),
``judge.md`` (the table docs/amortized.md quotes) and ``gaps.png``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig

from uavrl.core import interrupt
from uavrl.amortize.context import KEYS, describe
from uavrl.amortize.query import refine_setting, refine_sigma_setting
from uavrl.configuration.config import settings
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import RootConfig, seed_setting
from uavrl.shell.runs import RunFolder
from uavrl.core.settings import setting

HELDOUT_SEED = 2_000_003
"""Offset of the held-out contexts' seed (training draws from the run's seed, validation from +1 000 003)."""
ROWS = "rows.jsonl"
METHODS = ("zero_shot", "refined", "search", "blind")
LABELS = {
    "zero_shot": "policy, zero-shot",
    "refined": "policy + CMA-ES {refine}",
    "search": "CMA-ES {budget}",
    "blind": "context-blind policy",
}
LADDER = (10, 25, 50, 100, 200, 500, 1000, 2000, 5000, 10_000)
"""Evaluation counts at which the per-query search is read as a search of that budget (the same seed
stopped there returns the same design), so the break-even compares searches of equal quality."""
THRESHOLDS_PCT = (0.2, 2.0)
"""The gaps (%) the judgement counts contexts within (the issue's targets: 2 % zero-shot, 0.2 % refined)."""


@dataclass(frozen=True)
class JudgeConfig(RootConfig):
    """``conf/amortize_judge.yaml``."""

    policy: str | None = setting(None, optional=True, doc="a run folder of python -m uavrl.amortize")
    blind_policy: str | None = setting(None, optional=True, doc="the context-blind ablation's run folder (blind=true)")
    heldout: int = setting(100, doc="held-out contexts", ge=1, le=100_000, integer=True)
    budget: int = setting(1000, doc="evaluations of the per-query CMA-ES", ge=1, le=10**7, integer=True)
    refine: int = refine_setting(200)
    keep: int = setting(
        2, doc="best distinct designs of each search validated at the report resolution", ge=1, le=100, integer=True
    )
    limits: Any = None
    refine_sigma: float = refine_sigma_setting()
    seed: int = seed_setting()


@dataclass
class Job:
    config: JudgeConfig
    policy: Any
    blind: Any
    train: dict[str, Any]
    contexts: Any


def _train_result(path: Any) -> dict[str, Any]:
    from pathlib import Path

    from uavrl.amortize.policy import policy_path

    res = Path(policy_path(str(path))).parent / "result.json"
    return json.loads(res.read_text()) if res.is_file() else {}


def check_budget(c: JudgeConfig, policy: Any, cfg: DictConfig) -> None:
    """Refuse a judgement that cannot finish within ``limits.hours`` (its searches at the training resolution,
    sized at the distribution's largest fleet and cell: a lower bound)."""
    from uavrl.shell.resources import Limits, check_time, resolution_of

    limits = settings(Limits, cfg.limits, "limits")
    phys = policy.physics(policy.dist.bounds()[1])
    res = resolution_of(phys.curve, policy.search_res, phys.energy, phys.extremes())
    check_time(
        c.heldout * (c.budget + c.refine),
        res,
        limits,
        f"judging {c.heldout} held-out contexts",
        "use a smaller heldout, budget or refine",
    )


def prepare(cfg: DictConfig) -> Job:
    from uavrl.amortize.train import policy_path

    c = settings(JudgeConfig, cfg, "")
    policy_path(c.policy)  # missing policies are refused before torch is imported
    if c.blind_policy:
        policy_path(c.blind_policy, "blind_policy")

    import torch

    from uavrl.amortize.policy import Policy, load_policy

    policy = Policy(load_policy(c.policy))
    if policy.blind:
        raise ConfigError(
            f"policy={c.policy} is a context-blind policy (blind=true): allowed the policy that sees "
            "the context, with the blind one as blind_policy="
        )
    blind = None
    if c.blind_policy:
        blind = Policy(load_policy(c.blind_policy, "blind_policy"))
        for what, a, b in (
            ("family", policy.family, blind.family),
            ("searched parameters", policy.state["search"], blind.state["search"]),
            ("context distribution", policy.state["config"].get("context"), blind.state["config"].get("context")),
        ):
            if a != b:
                raise ConfigError(
                    f"blind_policy={c.blind_policy}: its {what} {b} differ from the policy's {a}: "
                    "allowed a blind run of the same family and distribution"
                )
        if not blind.blind:
            raise ConfigError(f"blind_policy={c.blind_policy} sees the context: allowed a run trained with blind=true")
    check_budget(c, policy, cfg)
    g = torch.Generator().manual_seed(c.seed + HELDOUT_SEED)
    contexts = policy.dist.sample(c.heldout, g)
    return Job(c, policy, blind, _train_result(c.policy), contexts)


def ladder_of(budget: int) -> tuple[int, ...]:
    """The evaluation counts at which the per-query search's best so far is validated too (:data:`LADDER`
    up to ``budget``, and ``budget``)."""
    return tuple(sorted({k for k in LADDER if k < budget} | {budget}))


def judge_one(job: Job, i: int) -> dict[str, Any]:
    """The row of held-out context ``i``: every method's validated answer and its times."""
    c, p = job.config, job.policy
    ctx = job.contexts[i]
    phys = p.physics(ctx)
    zero = p.answer(ctx, phys)
    designs: dict[str, list[list[float]]] = {"zero_shot": [zero.params]}
    seconds = {"zero_shot": zero.seconds}
    evaluations = {"zero_shot": 0}
    if c.refine:
        ref = p.search(ctx, c.refine, c.seed + i, start=zero.params, phys=phys, keep=c.keep, sigma=c.refine_sigma)
        designs["refined"] = [zero.params, *[list(x.params) for x in ref.candidates]]
        seconds["refined"] = zero.seconds + ref.answer.seconds
        evaluations["refined"] = ref.answer.evaluations
    full = p.search(ctx, c.budget, c.seed + i, phys=phys, keep=c.keep, ladder=ladder_of(c.budget))
    designs["search"] = [list(x.params) for x in full.candidates] or [full.answer.params]
    seconds["search"], evaluations["search"] = full.answer.seconds, full.answer.evaluations
    if job.blind is not None:
        b = job.blind.answer(ctx, job.blind.physics(ctx))
        designs["blind"] = [b.params]
        seconds["blind"], evaluations["blind"] = b.seconds, 0
    steps = sorted(full.ladder)
    flat = [d for m in designs for d in designs[m]] + [d for k in steps for d in full.ladder[k][0]]
    t0 = time.perf_counter()
    records = p.validate(ctx, flat, phys)
    validation_s = time.perf_counter() - t0
    out: dict[str, Any] = {
        "index": i,
        "context": {k: float(ctx[j]) for j, k in enumerate(KEYS)},
        "validation_s": validation_s,
    }
    n = 0
    for m, ds in designs.items():
        out[m] = {**p.best_of(records[n : n + len(ds)]), "seconds": seconds[m], "evaluations": evaluations[m]}
        n += len(ds)
    out["formation"] = certified_formation(p, ctx)
    out["ladder"] = {}
    for k in steps:
        ds = full.ladder[k][0]
        out["ladder"][str(k)] = {**p.best_of(records[n : n + len(ds)]), "seconds": full.ladder[k][1], "evaluations": k}
        n += len(ds)
    return out


def certified_formation(p: Any, ctx: Any) -> dict[str, Any] | None:
    """The planner's certified formation for the context (:func:`uavrl.physics.formations.formation_of`: every
    UAV circling the centre, worst T_max = 0 over the continuum cell, so under any cap): its fleet-mean power
    (W, closed form) and whether it keeps to the flight limits; None where none certifies. Another family
    than the policy's (each UAV its own circle): a reference for what the family leaves, not a rival answer."""
    from uavrl.amortize.context import scenario_of
    from uavrl.physics.formations import formation_of

    scenario = scenario_of(p.phys.scenario, ctx)
    f = formation_of(scenario.N, scenario)
    return None if f is None else {"avg_power_w": f.power_w, "within_limits": f.within, "tau_s": f.tau_s}


def formation_summary(rows: list[dict[str, Any]], methods: list[str]) -> dict[str, Any]:
    """How the family's best answer of each context compares with the certified formation: the contexts with
    one, those where it is cheaper than every answer (and by how much, median %), and those it serves where
    no answer of the family meets the cap."""
    have, cheaper, only = 0, [], 0
    for r in rows:
        f = r.get("formation")
        if f is None:
            continue
        have += 1
        answers = [a["avg_power_w"] for a in _answers(r, methods).values() if a["feasible"]]
        if not answers:
            only += 1
        elif f["avg_power_w"] < min(answers):
            cheaper.append(100.0 * (min(answers) - f["avg_power_w"]) / f["avg_power_w"])
    return {
        "contexts": have,
        "cheaper": len(cheaper),
        "median_excess_pct": float(np.median(cheaper)) if cheaper else None,
        "only_formation": only,
    }


def _answers(row: dict[str, Any], methods: list[str]) -> dict[str, dict[str, Any]]:
    return {**{m: row[m] for m in methods}, **{f"search@{k}": v for k, v in row.get("ladder", {}).items()}}


def gaps(row: dict[str, Any], methods: list[str]) -> dict[str, float | None]:
    """The gap in % to the best known of the row of each method and of the search's ladder
    (``search@k``): None where no answer meets the cap; inf where this one breaks it while another meets it."""
    from uavrl.amortize.policy import unit_gap

    answers = _answers(row, methods)
    feasible = [a["avg_power_w"] for a in answers.values() if a["feasible"]]
    if not feasible:
        return {m: None for m in answers}
    best = min(feasible)
    return {m: unit_gap(a["avg_power_w"], best) if a["feasible"] else math.inf for m, a in answers.items()}


def _shares(values: np.ndarray) -> dict[str, float | None]:
    return {f"within_{t:g}_pct": float(np.mean(values <= t)) if values.size else None for t in THRESHOLDS_PCT}


def equal_quality(share: float | None, ladder: dict[int, dict[str, Any]], key: str) -> int | None:
    """The fewest evaluations of the per-query search whose share of contexts within the gap ``key`` reaches
    ``share`` (None: not even its whole budget does)."""
    if share is None:
        return None
    for k in sorted(ladder):
        got = ladder[k][key]
        if got is not None and got >= share - 1e-12:
            return k
    return None


def summarise(
    rows: list[dict[str, Any]], methods: list[str], train: dict[str, Any], config: JudgeConfig
) -> dict[str, Any]:
    """The judgement: per method (and per rung of the search's ladder) the share of the solvable contexts
    within each gap of :data:`THRESHOLDS_PCT`, the median gap, the feasibility rate, the mean wall time and
    evaluations per query; and, per policy answer, the break-even number of queries against the search of
    equal quality (the fewest evaluations that reach the same share within 2 %, zero-shot, or within 0.2 %,
    refined)."""
    all_gaps = [gaps(r, methods) for r in rows]
    solvable = [g for g in all_gaps if g[methods[0]] is not None]
    out: dict[str, Any] = {"contexts": len(rows), "solvable": len(solvable), "methods": {}, "ladder": {}}
    for m in methods:
        values = np.array([g[m] for g in solvable], dtype=float)
        out["methods"][m] = {
            "feasible_share": float(np.mean([r[m]["feasible"] for r in rows])) if rows else 0.0,
            "median_gap_pct": float(np.median(values)) if values.size else None,
            "mean_seconds": float(np.mean([r[m]["seconds"] for r in rows])) if rows else 0.0,
            "mean_evaluations": float(np.mean([r[m]["evaluations"] for r in rows])) if rows else 0.0,
            **_shares(values),
        }
    for k in sorted({int(k) for r in rows for k in r.get("ladder", {})}):
        have = [r for r in rows if str(k) in r.get("ladder", {})]
        values = np.array([g[f"search@{k}"] for g in solvable if f"search@{k}" in g], dtype=float)
        out["ladder"][k] = {
            "mean_seconds": float(np.mean([r["ladder"][str(k)]["seconds"] for r in have])),
            "feasible_share": float(np.mean([r["ladder"][str(k)]["feasible"] for r in have])),
            **_shares(values),
        }
    out["formation"] = formation_summary(rows, methods)
    train_s = float(train.get("train_seconds", 0.0)) or None
    frames = int(train.get("evaluations", 0)) or None
    out["train"] = {"seconds": train_s, "evaluations": frames}
    out["break_even"] = {}
    for m, key in (("zero_shot", "within_2_pct"), ("refined", "within_0.2_pct")):
        if m not in out["methods"]:
            continue
        q = out["methods"][m]
        k = equal_quality(q[key], out["ladder"], key)
        be: dict[str, Any] = {"quality": key, "share": q[key], "search_evaluations": k}
        if k is not None and train_s is not None:
            saved_s = out["ladder"][k]["mean_seconds"] - q["mean_seconds"]
            saved_e = k - q["mean_evaluations"]
            be["queries_by_time"] = math.ceil(train_s / saved_s) if saved_s > 0 else None
            be["queries_by_evaluations"] = math.ceil(frames / saved_e) if frames and saved_e > 0 else None
        out["break_even"][m] = be
    return out


def pct(share: float | None) -> str:
    """A share in [0, 1] as a whole percentage ("–" for none)."""
    return "–" if share is None else f"{100 * share:.0f} %"


def table(summary: dict[str, Any], methods: list[str], config: JudgeConfig) -> str:
    """``judge.md``: the held-out table in Markdown."""
    head = (
        "| method | feasible | within 0.2 % | within 2 % | median gap | wall time per query | evaluations per query |\n"
        "|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for m in methods:
        s = summary["methods"][m]
        label = LABELS[m].format(refine=config.refine, budget=config.budget)
        gap = s["median_gap_pct"]
        gap_text = "–" if gap is None else ("∞" if not math.isfinite(gap) else f"{gap:.3g} %")
        secs = s["mean_seconds"]
        time_text = f"{1e3 * secs:.2f} ms" if secs < 1 else f"{secs:.2f} s"
        lines.append(
            f"| {label} | {pct(s['feasible_share'])} | {pct(s['within_0.2_pct'])} | {pct(s['within_2_pct'])} "
            f"| {gap_text} | {time_text} | {s['mean_evaluations']:.0f} |"
        )
    n, k = summary["contexts"], summary["solvable"]
    lines.append("")
    lines.append(
        f"{n} held-out contexts, {k} of them met by at least one method (the gaps are over those {k}; "
        "a method's answer that breaks the cap there counts as outside every gap)."
    )
    lines.append("")
    lines.append("| CMA-ES stopped at | feasible | within 0.2 % | within 2 % | wall time per query |")
    lines.append("|---|---|---|---|---|")
    for k, s in summary["ladder"].items():
        lines.append(
            f"| {k} evaluations | {pct(s['feasible_share'])} | {pct(s['within_0.2_pct'])} | "
            f"{pct(s['within_2_pct'])} | {s['mean_seconds']:.3f} s |"
        )
    f = summary.get("formation")
    if f and f["contexts"]:
        excess = (
            ""
            if f["median_excess_pct"] is None
            else f" (the family's best {f['median_excess_pct']:.3g} % above, median)"
        )
        lines.append("")
        lines.append(
            f"The planner's certified formation (each UAV its own circle, T_max = 0 over the continuum cell) "
            f"exists in {f['contexts']} of {summary['contexts']} contexts: cheaper than every answer of the "
            f"family in {f['cheaper']}{excess}, and the only design meeting the cap in {f['only_formation']}."
        )
    t = summary["train"]
    if t["seconds"]:
        lines.append("")
        lines.append(f"Training: {t['evaluations']} evaluations in {t['seconds']:.0f} s.")
    for m, be in summary["break_even"].items():
        label = LABELS[m].format(refine=config.refine, budget=config.budget)
        gap = "2 %" if be["quality"] == "within_2_pct" else "0.2 %"
        share = "–" if be["share"] is None else f"{100 * be['share']:.0f} %"
        if not be["share"]:
            lines.append(
                f"{label}: within {gap} on none of the solvable contexts: no search of equal quality to "
                "break even against."
            )
            continue
        if be["search_evaluations"] is None:
            lines.append(
                f"{label}: {share} of the solvable contexts within {gap}; CMA-ES does not reach that share "
                f"in {config.budget} evaluations."
            )
            continue
        bt, bq = be.get("queries_by_time"), be.get("queries_by_evaluations")
        lines.append(
            f"{label}: {share} within {gap}, as CMA-ES stopped at {be['search_evaluations']} evaluations; "
            f"break-even after {bt if bt else 'never'} queries by wall time, {bq if bq else 'never'} by "
            "evaluations (training included)."
        )
    return "\n".join(lines) + "\n"


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    from uavrl.amortize.figures import plot_gaps
    from uavrl.core.progress import progress_bar

    c = job.config
    rows = [json.loads(x) for x in folder.read_lines(ROWS)] if resumed else []
    folder.keep_lines(ROWS, len(rows)) if rows else None
    methods = [m for m in METHODS if (m != "refined" or c.refine) and (m != "blind" or job.blind is not None)]
    with interrupt.deferred(), progress_bar(total=c.heldout, initial=len(rows), unit="context", desc="judge") as bar:
        for i in range(len(rows), c.heldout):
            row = judge_one(job, i)
            folder.append_lines(ROWS, [json.dumps(row)])
            rows.append(row)
            bar.update(1)
            interrupt.pause_point("context")
            if interrupt.requested():
                return 0
    summary = summarise(rows, methods, job.train, c)
    summary.update(
        {
            "kind": "amortized_judge",
            "budget": c.budget,
            "refine": c.refine,
            "seed": c.seed,
            "family": job.policy.family,
            "context": job.policy.state["config"].get("context"),
        }
    )
    folder.write_json("result.json", summary)
    folder.write_text("judge.md", table(summary, methods, c))
    all_gaps = [gaps(r, methods) for r in rows]
    per = {
        LABELS[m].format(refine=c.refine, budget=c.budget): [g[m] for g in all_gaps if g[m] is not None]
        for m in methods
    }
    plot_gaps(
        folder.file("gaps.png"),
        per,
        f"{summary['solvable']} of {len(rows)} held-out contexts met by some method "
        f"({job.policy.family}, context={job.policy.dist.name})",
    )
    z = summary["methods"]["zero_shot"]
    words = "–" if z["within_2_pct"] is None else f"{100 * z['within_2_pct']:.0f} %"
    print(
        f"judge: {len(rows)} held-out contexts ({summary['solvable']} met by some method): zero-shot within 2 % on "
        f"{words}, {1e3 * z['mean_seconds']:.2f} ms a query; {folder.file('judge.md')}"
    )
    return 0


def context_words(row: dict[str, Any]) -> str:
    import torch

    return describe(torch.tensor([row["context"][k] for k in KEYS]))
