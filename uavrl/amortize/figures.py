"""The amortised runs' figures: the training curve and the judgement's gaps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uavrl.reporting.plots import _line, _note, log_if_wide, plt, save_figure

Series = Sequence[tuple[int, float]]


REWARD_WORDS = {
    "log": "reward: -ln(P4's penalised power / level-flight floor)",
    "problem": "reward (P4, eq. 22-23, per context)",
}


def plot_learning(
    path: Path, history: Mapping[str, Series], title: str, total_frames: int, reward: str = "log"
) -> None:
    """``learning_curve.png``: (a) the mean reward of training batches (with exploration noise) and of the
    greedy policy on the validation contexts; (b) the share of feasible answers, both; (c) the mean power
    (W) of the feasible validation answers; (d) the critic loss (log scale) and the actor's."""
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 6.4), constrained_layout=True, sharex=True)
    a, b, c, d = axes.flat
    _line(a, history.get("train/episode_reward", ()), label="training batches (exploration noise)")
    _line(a, history.get("eval/reward", ()), label="greedy, validation contexts", color="tab:orange")
    a.set_ylabel("mean reward")
    a.set_title(f"(a) {REWARD_WORDS[reward]}", fontsize=9)
    a.legend(fontsize=7)
    _line(b, history.get("train/feasible_share", ()), label="training batches")
    _line(b, history.get("eval/feasible_share", ()), label="greedy, validation contexts", color="tab:orange")
    b.set_ylim(-0.05, 1.05)
    b.set_ylabel("share feasible")
    b.set_title("(b) answers under their context's cap", fontsize=9)
    b.legend(fontsize=7)
    if _line(c, history.get("eval/power_w", ()), color="tab:orange"):
        log_if_wide(c, np.array([v for _, v in history["eval/power_w"]]))
    else:
        _note(c, "no feasible validation answer yet")
    c.set_ylabel("mean power of feasible answers [W]")
    c.set_title("(c) validation: power of the feasible answers", fontsize=9)
    if _line(d, history.get("loss/critic", ()), color="tab:green", label="critic (log scale, left)"):
        d.set_yscale("log")
        twin = d.twinx()
        _line(twin, history.get("loss/actor", ()), color="tab:red", label="actor (right)")
        twin.set_ylabel("actor loss (-Q)")
        d.legend(handles=d.get_lines() + twin.get_lines(), fontsize=7)
    else:
        _note(d, "no gradient update")
    d.set_ylabel("critic loss")
    d.set_title("(d) losses: mean over a batch's updates", fontsize=9)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.set_xlim(0, max(total_frames, 1) * 1.02)
    for ax in axes[-1]:
        ax.set_xlabel("frames (contexts answered)")
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    plt.close(fig)


def plot_gaps(path: Path, gaps: Mapping[str, Sequence[float]], title: str) -> None:
    """``gaps.png``: for each method, the share of held-out contexts whose validated answer is within a gap
    (%) of the best known (a cumulative curve; infeasible answers never reach it)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    for i, (name, values) in enumerate(gaps.items()):
        v = np.sort(np.asarray([x for x in values if np.isfinite(x)], dtype=float))
        n = max(len(values), 1)
        if v.size:
            x = np.maximum(v, 1e-4)
            ax.step(np.concatenate(([1e-4], x)), np.arange(v.size + 1) / n, where="post", color=f"C{i}", label=name)
    ax.set_xscale("log")
    ax.set_xlim(1e-4, 1e3)
    ax.set_ylim(0, 1.02)
    for x, ls in ((2.0, "--"), (0.2, ":")):
        ax.axvline(x, color="0.5", lw=0.8, ls=ls)
        ax.text(x * 1.08, 0.03, f"{x:g} %", fontsize=7, color="0.35")
    n = max((len(v) for v in gaps.values()), default=0)
    ax.set_xlabel("gap to the best known [%] (validated; 0 drawn at 1e-4; an answer over the cap never arrives)")
    ax.set_ylabel(f"share of the {n} contexts some method meets")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)
    plt.close(fig)
