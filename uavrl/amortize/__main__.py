"""``python -m uavrl.amortize [train|query|judge] ...``: train one policy across scenarios, answer a
question with it, judge it against per-query search (``--help`` after the word for each)."""

from __future__ import annotations

import sys

from uavrl import app

COMMANDS = ("train", "query", "judge")


def entries() -> dict[str, app.Entry]:
    from uavrl.amortize import judge, query, train

    return {
        "train": app.Entry("amortize", train.prepare, train.run, may_change=train.MAY_CHANGE, doc=train.__doc__ or "",
                           check_resumable=train.check_resumable, sections=train.SECTIONS,
                           outputs=("result.json", "policy.pt"), command="uavrl.amortize"),
        "query": app.Entry("amortize_query", query.prepare, query.run, may_change=("limits",), doc=query.__doc__ or "",
                           command="uavrl.amortize query"),
        "judge": app.Entry("amortize_judge", judge.prepare, judge.run, may_change=("limits",),
                           doc=judge.__doc__ or "", outputs=("result.json", "judge.md"),
                           command="uavrl.amortize judge"),
    }


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    word = argv[0] if argv and argv[0] in COMMANDS else "train"
    if argv and argv[0] in COMMANDS:
        argv = argv[1:]
    return app.main(entries()[word], argv)


if __name__ == "__main__":
    sys.exit(main())
