"""Copy the tables of results/bench/*.md into docs/benchmarks.md: every "#### Title"
section of the page whose title is a "### Title" section of a bench report gets that
section's body, so the page shows what the last `ancf-opt bench ...` runs wrote.

Run from the repository after the benchmarks: python3 docs/splice_benchmarks.py
"""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "benchmarks.md"


def sections(text: str, level: str) -> dict[str, str]:
    parts = re.split(rf"^{level} (.+)$", text, flags=re.M)
    return {title.strip(): body for title, body in zip(parts[1::2], parts[2::2])}


def main() -> None:
    reports = {}
    for report in sorted((ROOT / "results" / "bench").glob("*.md")):
        reports.update(sections(report.read_text(), "###"))
    page = PAGE.read_text()
    # A section of the page ends at the next heading or figure, which stay as they are.
    head, *rest = re.split(r"^(#{3,4} .+|!\[.*)$", page, flags=re.M)
    out = [head]
    for marker, body in zip(rest[0::2], rest[1::2]):
        title = marker[5:].strip() if marker.startswith("#### ") else None
        out += [marker, ("\n\n" + reports[title].strip() + "\n\n") if title in reports else body]
    page = "".join(out)
    # Two passages that sit outside a titled section of their report: the stress grid's
    # table and the scaling exponents' sentence.
    stress = (ROOT / "results" / "bench" / "stress.md").read_text()
    table = stress[stress.index("| case | verdict"):].split("\n\n")[0].strip()
    start = page.index("| case | verdict")
    end = page.index("\n\n", start)
    page = page[:start] + table + page[end:]
    scaling = (ROOT / "results" / "bench" / "scaling.md").read_text()
    sentence = re.search(r"^Per-iteration cost exponent.*$", scaling, flags=re.M).group(0)
    page = re.sub(r"^Per-iteration cost exponent.*$", sentence, page, count=1, flags=re.M)
    PAGE.write_text(page)


if __name__ == "__main__":
    main()
