"""Copy the tables of results/bench/*.md into docs/benchmarks.md and docs/inverse.md:
every "#### Title" (or "##### Title") section of a page whose title is a "### Title"
section of a bench report gets that section's body, and a "Machine: ... Produced by
`ancf-opt bench X` ..." line gets report X's, so the pages show what the last
`ancf-opt bench ...` runs wrote.

Run from the repository after the benchmarks: python3 docs/splice_benchmarks.py
"""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = (ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "inverse.md")


def sections(text: str, level: str) -> dict[str, str]:
    parts = re.split(rf"^{level} (.+)$", text, flags=re.M)
    return {title.strip(): body for title, body in zip(parts[1::2], parts[2::2])}


def spliced(page: str, reports: dict[str, str], machine_lines: dict[str, str]) -> str:
    # A section of the page ends at the next heading or figure, which stay as they are.
    head, *rest = re.split(r"^(#{3,5} .+|!\[.*)$", page, flags=re.M)
    out = [head]
    for marker, body in zip(rest[0::2], rest[1::2]):
        level, _, title = marker.partition(" ")
        title = title.strip() if level in ("####", "#####") else None
        out += [marker, ("\n\n" + reports[title].strip() + "\n\n") if title in reports else body]
    return re.sub(r"^Machine: .*Produced by `ancf-opt bench (\w+)`.*$",
                  lambda m: machine_lines.get(m.group(1), m.group(0)), "".join(out),
                  flags=re.M)


def main() -> None:
    reports, machine_lines = {}, {}
    for report in sorted((ROOT / "results" / "bench").glob("*.md")):
        text = report.read_text()
        reports.update(sections(text, "###"))
        if text.startswith("Machine: "):
            machine_lines[report.stem] = text.splitlines()[0]
    for page_path in PAGES[1:]:
        page_path.write_text(spliced(page_path.read_text(), reports, machine_lines))
    page = spliced(PAGES[0].read_text(), reports, machine_lines)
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
    PAGES[0].write_text(page)


if __name__ == "__main__":
    main()
