"""The README's headline, read from the benchmark's published report (its .json beside the
.md), never typed in:

    python -m benchmarks.headline                       # docs/results/univtac_pybullet.json
    python -m benchmarks.headline --report docs/results/univtac_pybullet.json --readme README.md

It rewrites the block between the README's headline markers: ViTaR against each method,
with the interquartile mean and its interval, the probability of improvement and the
paired difference on the same starts. A report without ViTaR is an error naming it."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

START = "<!-- headline: written by `python -m benchmarks.headline` from the benchmark report -->"
END = "<!-- /headline -->"
FOCUS = "vitar"


def _interval(e: dict, signed: bool = False) -> str:
    f = "{:+.3f}" if signed else "{:.3f}"
    return f"{f.format(e['value'])} [{f.format(e['low'])}, {f.format(e['high'])}]"


def headline(report: dict, source: str) -> str:
    """The headline's Markdown for the first simulator of the report."""
    sim, data = next(iter(report["sims"].items()))
    entries = data["entries"]
    if FOCUS not in entries:
        raise ValueError(f"the report {source} has no {FOCUS!r} entry; it has "
                         f"{', '.join(entries)}")
    ours = entries[FOCUS]
    lines = [f"{sim}, {len(data['tasks'])} tasks, every method at commit "
             f"`{report['commit'][:10]}` ([{Path(source).stem}.md]({source[:-5]}.md), "
             f"benchmark `{report['benchmark']}`). ViTaR's interquartile mean over task x "
             f"seed: {_interval(ours['iqm'])} ({ours['seeds']} training seeds).", "",
             "| against | its seeds | its IQM [95%] | ViTaR - it, IQM | P(ViTaR > it) [95%] | "
             "ViTaR - it, paired on the same starts [95%] |", "|---|---|---|---|---|---|"]
    for name, e in entries.items():
        if name == FOCUS or "vs_vitar" not in e:
            continue
        paired = e["vs_vitar"]["paired"]
        pair_text = (f"{paired['difference']:+.3f} [{paired['ci_low']:+.3f}, "
                     f"{paired['ci_high']:+.3f}]" if paired else "-")
        lines.append(f"| {name} | {e['seeds']} | {_interval(e['iqm'])} | "
                     f"{ours['iqm']['value'] - e['iqm']['value']:+.3f} | "
                     f"{_interval(e['vs_vitar']['poi'])} | {pair_text} |")
    return "\n".join(lines)


def rewrite(readme: Path, block: str) -> None:
    """Replace what stands between the markers; an error if they are missing."""
    text = readme.read_text()
    pattern = re.compile(re.escape(START) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise ValueError(f"{readme} has no headline markers ({START} ... {END})")
    readme.write_text(pattern.sub(lambda _: f"{START}\n{block}\n{END}", text))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", default="docs/results/univtac_pybullet.json")
    ap.add_argument("--readme", default="README.md")
    args = ap.parse_args(argv)
    report = json.loads(Path(args.report).read_text())
    rewrite(Path(args.readme), headline(report, args.report))
    print(f"{args.readme}: headline from {args.report} (commit {report['commit'][:10]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
