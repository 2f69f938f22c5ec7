"""The README quotes figures; the reports measured them. Every decimal figure a bullet of the
README's "Measured" section quotes must stand in a document the bullet links, when one of those
is a report (docs/reports/): no hand-copied number drifts from the report it came from."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measured_bullets() -> list[str]:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Measured"):]
    section = section[: section.index("\n## ", 5)]
    return re.split(r"\n- ", section)[1:]


def figures(text: str) -> set[str]:
    return set(re.findall(r"\d+\.\d+", text.replace("−", "-")))


def test_every_figure_a_bullet_quotes_stands_in_the_report_it_links():
    checked = 0
    for bullet in measured_bullets():
        links = re.findall(r"\]\((docs/[^)#]+\.md)", bullet)
        if not any(link.startswith("docs/reports/") for link in links):
            continue
        text = "".join((ROOT / link).read_text(encoding="utf-8") for link in links).replace("−", "-")
        missing = sorted(f for f in figures(bullet) if f not in text)
        assert not missing, f"README bullet {bullet[:60]!r}…: {missing} stand in none of {links}"
        checked += 1
    assert checked >= 2  # the learning and speed bullets link their reports
