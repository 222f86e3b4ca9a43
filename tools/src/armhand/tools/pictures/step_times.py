"""Predicted against measured time of each step of a demo run, from the coordinator's
last state (`step_times`: what the devices predicted when they accepted each step, and what
the coordinator measured), as a horizontal bar chart."""

from __future__ import annotations

from typing import Any

from armhand.tools.pictures.svg import MUTED, Drawing

PREDICTED = "#9bbbe0"
MEASURED = "#d9822b"


def step_times_svg(final: dict[str, Any]) -> str:
    steps = [s for s in final.get("step_times", []) if s.get("measured_s") is not None]
    if not steps:
        raise ValueError("the coordinator's state has no measured step times")
    label_w, bar_w, row_h, top = 170, 620, 42, 70
    longest = max(max(s["predicted_s"], s["measured_s"]) for s in steps)
    scale = bar_w / longest
    width, height = label_w + bar_w + 130, top + row_h * len(steps) + 60
    d = Drawing(width, height)
    total_measured = sum(s["measured_s"] for s in steps)
    title = (f"{final.get('sequence', 'the sequence')}: {final.get('elapsed_s', total_measured):.2f} s, "
             f"{final.get('predicted_s') or sum(s['predicted_s'] for s in steps):.2f} s predicted")  # fmt: skip
    d.text(16, 28, title, size=17, bold=True)
    d.rect(16, 42, 14, 12, fill=PREDICTED)
    d.text(36, 53, "predicted by the devices", size=13)
    d.rect(226, 42, 14, 12, fill=MEASURED)
    d.text(246, 53, "measured by the coordinator", size=13)
    for i, step in enumerate(steps):
        y = top + i * row_h
        d.text(label_w - 10, y + 24, step["name"], size=13.5, anchor="end")
        d.rect(label_w, y + 6, step["predicted_s"] * scale, 14, fill=PREDICTED)
        d.rect(label_w, y + 21, step["measured_s"] * scale, 14, fill=MEASURED)
        end = label_w + max(step["predicted_s"], step["measured_s"]) * scale
        d.text(
            end + 8,
            y + 26,
            f"{max(0.0, step['predicted_s']):.2f} / {max(0.0, step['measured_s']):.2f} s",
            size=12.5,
            fill=MUTED,
        )
    axis_y = top + row_h * len(steps) + 8
    d.line(label_w, axis_y, label_w + bar_w, axis_y, width=1)
    tick = _tick(longest)
    value = 0.0
    while value <= longest + 1e-9:
        x = label_w + value * scale
        d.line(x, axis_y, x, axis_y + 5, width=1)
        d.text(x, axis_y + 20, f"{value:g} s", size=12, anchor="middle", fill=MUTED)
        value += tick
    return d.svg()


def _tick(longest: float) -> float:
    for step in (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0):
        if longest / step <= 8:
            return step
    return 20.0
