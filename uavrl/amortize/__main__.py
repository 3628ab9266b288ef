"""``python -m uavrl.amortize [train|query|judge] ...``: train one policy across scenarios, answer a
question with it, judge it against per-query search (``--help`` after the word for each)."""

from __future__ import annotations

import sys

from uavrl.shell import app

COMMANDS = ("train", "query", "judge")


def policy_files(cfg: object, keys: tuple[str, ...]) -> dict[str, str | None]:
    """The policy files a query or judgement reads (their digests are recorded: a resume whose policy changed
    is refused); a key that names no policy file is left to ``prepare``'s refusal."""
    from pathlib import Path

    from uavrl.amortize.train import POLICY_FILE

    out: dict[str, str | None] = {}
    for key in keys:
        given = cfg.get(key)  # type: ignore[attr-defined]
        path = Path(str(given)) if given else None
        out[key] = None if path is None else str(path / POLICY_FILE if path.is_dir() else path)
    return out


def entries() -> dict[str, app.Entry]:
    from uavrl.amortize import judge, query, train

    return {
        "train": app.Entry(
            "amortize",
            train.prepare,
            train.run,
            may_change=train.MAY_CHANGE,
            doc=train.__doc__ or "",
            check_resumable=train.check_resumable,
            sections=train.SECTIONS,
            outputs=("result.json", "policy.pt"),
            command="uavrl.amortize",
        ),
        "query": app.Entry(
            "amortize_query",
            query.prepare,
            query.run,
            may_change=("limits",),
            doc=query.__doc__ or "",
            command="uavrl.amortize query",
            inputs=lambda cfg: policy_files(cfg, ("policy",)),
        ),
        "judge": app.Entry(
            "amortize_judge",
            judge.prepare,
            judge.run,
            may_change=("limits",),
            doc=judge.__doc__ or "",
            outputs=("result.json", "judge.md"),
            command="uavrl.amortize judge",
            inputs=lambda cfg: policy_files(cfg, ("policy", "blind_policy")),
        ),
    }


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    word = argv[0] if argv and argv[0] in COMMANDS else "train"
    if argv and argv[0] in COMMANDS:
        argv = argv[1:]
    return app.main(entries()[word], argv)


if __name__ == "__main__":
    sys.exit(main())
