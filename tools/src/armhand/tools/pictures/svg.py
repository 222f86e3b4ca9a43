"""Just enough SVG for the documentation's diagrams, written as text (no plotting library
in the dev environment), then turned into PNG by headless Chromium."""

from __future__ import annotations

from html import escape
from pathlib import Path

FONT = "DejaVu Sans, Liberation Sans, Arial, sans-serif"
INK = "#222"
MUTED = "#666"


class Drawing:
    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.parts: list[str] = []

    def rect(self, x: float, y: float, w: float, h: float, *, fill: str, stroke: str = "none", radius: float = 0,
             width: float = 1.5) -> None:  # fmt: skip
        self.parts.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" height="{h:.1f}" rx="{radius}" '
                          f'fill="{fill}" stroke="{stroke}" stroke-width="{width}"/>')  # fmt: skip

    def line(self, x1: float, y1: float, x2: float, y2: float, *, stroke: str = MUTED, width: float = 2,
             dash: str | None = None) -> None:  # fmt: skip
        dashes = f' stroke-dasharray="{dash}"' if dash else ""
        self.parts.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="{stroke}" '
                          f'stroke-width="{width}"{dashes}/>')  # fmt: skip

    def text(self, x: float, y: float, text: str, *, size: float = 14, fill: str = INK, anchor: str = "start",
             bold: bool = False) -> None:  # fmt: skip
        weight = ' font-weight="bold"' if bold else ""
        self.parts.append(f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" fill="{fill}" text-anchor="{anchor}"'
                          f'{weight}>{escape(text)}</text>')  # fmt: skip

    def svg(self) -> str:
        return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.width}" height="{self.height}" '
                f'viewBox="0 0 {self.width} {self.height}" font-family="{FONT}">'
                f'<rect width="100%" height="100%" fill="white"/>{"".join(self.parts)}</svg>\n')  # fmt: skip


def write_page(svg: str, html: Path) -> None:
    """An HTML page showing the SVG at its size, nothing around it."""
    html.write_text(f'<!doctype html><html><body style="margin:0">{svg}</body></html>\n')
