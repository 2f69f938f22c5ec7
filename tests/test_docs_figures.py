"""The README quotes figures; the reports and guides measured them. Every decimal figure a row of
the README's "Measured" table quotes must stand in the document the row links: no hand-copied
number drifts from the report it came from."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measured_rows() -> list[str]:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Measured"):]
    section = section[: section.index("\n## ", 5)]
    return [line for line in section.splitlines() if line.startswith("| ") and "](docs/" in line]


def figures(text: str) -> set[str]:
    return set(re.findall(r"\d+\.\d+", text.replace("−", "-")))


def test_every_figure_a_row_quotes_stands_in_the_document_it_links():
    rows = measured_rows()
    for row in rows:
        links = re.findall(r"\]\((docs/[^)#]+\.md)", row)
        assert links, f"README row {row[:60]!r}… links no document"
        text = "".join((ROOT / link).read_text(encoding="utf-8") for link in links).replace("−", "-")
        missing = sorted(f for f in figures(row.rsplit("|", 2)[0]) if f not in text)
        assert not missing, f"README row {row[:60]!r}…: {missing} stand in none of {links}"
    assert len(rows) >= 6  # the headline table: landscapes, selection, learning, §5, speed, evaluators, resume
