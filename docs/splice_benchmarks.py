"""Copy the tables of results/bench/*.md into docs/benchmarks.md and docs/inverse.md:
every "#### Title" (or "##### Title") section of a page whose title is a "### Title"
section of a bench report gets that section's body, and a "Machine: ... Produced by
`ancf-opt bench X` ..." line gets report X's, so the pages show what the last
`ancf-opt bench ...` runs wrote.

Only the tables of a page's titled section are replaced (its prose, which interprets
the figures, is the page's: re-read it after a splice). A title in several reports (bench
forward also runs contact's forward table) is taken from the most recently written one
with as many tables as the page's section; none is refused.

Run from the repository after the benchmarks: python3 docs/splice_benchmarks.py
"""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = (ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "inverse.md")


def sections(text: str, level: str) -> dict[str, str]:
    parts = re.split(rf"^{level} (.+)$", text, flags=re.M)
    return {title.strip(): body for title, body in zip(parts[1::2], parts[2::2])}


def tables(text: str) -> list[str]:
    """The text's tables: runs of lines that begin with "|"."""
    return re.findall(r"(?:^\|.*\n?)+", text, flags=re.M)


def with_tables(body: str, sources: list[str], title: str) -> str:
    """``body`` with its tables replaced, in order, by those of the latest of the
    reports' sections ``sources`` (oldest first) that has as many; its prose kept."""
    old = tables(body)
    matching = [tables(source) for source in sources if len(tables(source)) == len(old)]
    if not matching:
        raise SystemExit(f"section '{title}': the page has {len(old)} tables, no report's "
                         f"section as many; update the page's section by hand")
    parts = iter(matching[-1])
    return re.sub(r"(?:^\|.*\n?)+", lambda m: next(parts).rstrip("\n") + "\n" * (
        m.group(0).endswith("\n")), body, flags=re.M)


def spliced(page: str, reports: dict[str, str], machine_lines: dict[str, str]) -> str:
    # A section of the page ends at the next heading or figure, which stay as they are.
    head, *rest = re.split(r"^(#{3,5} .+|!\[.*)$", page, flags=re.M)
    out = [head]
    for marker, body in zip(rest[0::2], rest[1::2]):
        level, _, title = marker.partition(" ")
        title = title.strip() if level in ("####", "#####") else None
        out += [marker, with_tables(body, reports[title], title)
                if title in reports else body]
    return re.sub(r"^Machine: .*Produced by `ancf-opt bench (\w+)`.*$",
                  lambda m: machine_lines.get(m.group(1), m.group(0)), "".join(out),
                  flags=re.M)


def main() -> None:
    reports, machine_lines = {}, {}
    # Oldest first: a section two benches write (bench forward also runs contact's
    # forward table) is the most recently written report's.
    for report in sorted((ROOT / "results" / "bench").glob("*.md"),
                         key=lambda path: path.stat().st_mtime):
        text = report.read_text()
        for title, body in sections(text, "###").items():
            reports.setdefault(title, []).append(body)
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
