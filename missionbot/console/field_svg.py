"""The field map of a snapshot as SVG: boundary, keep-outs, plots coloured by state or by flux, the
robot's pose with its 95 % ellipse, the planned and the driven path. Pure text, no browser needed."""
from __future__ import annotations

import html
import logging
import math

from missionbot.geodesy import compass_deg_to_yaw

logger = logging.getLogger(__name__)

WIDTH, HEIGHT, PAD = 640, 440, 24
STATE_COLOUR = {"pending": "#9e9e9e", "current": "#1e88e5", "arrived": "#fb8c00", "measured": "#43a047",
                "failed": "#e53935"}


def flux_colour(value: float | None, low: float, high: float) -> str:
    """Viridis-like ramp from low (purple) to high (yellow)."""
    if value is None:
        return "#9e9e9e"
    stops = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]
    u = 0.0 if high <= low else min(1.0, max(0.0, (value - low) / (high - low)))
    k = min(int(u * (len(stops) - 1)), len(stops) - 2)
    f = u * (len(stops) - 1) - k
    r, g, b = (round(a + (b_ - a) * f) for a, b_ in zip(stops[k], stops[k + 1]))
    return f"#{r:02x}{g:02x}{b:02x}"


def field_svg(s, colour_by: str = "state") -> str:
    points = [(p.x, p.y) for p in s.plots] + list(s.boundary) + list(s.driven_path[-1:]) + list(s.planned_path)
    for k in s.keep_outs:
        points += list(k)
    if s.pose is not None:
        points.append((s.pose.x, s.pose.y))
    if s.true_pose is not None:
        points.append(s.true_pose[:2])
    if s.driven_path:
        points += list(s.driven_path)
    xs, ys = [p[0] for p in points] or [0.0], [p[1] for p in points] or [0.0]
    x0, x1, y0, y1 = min(xs) - 1, max(xs) + 1, min(ys) - 1, max(ys) + 1
    scale = min((WIDTH - 2 * PAD) / (x1 - x0), (HEIGHT - 2 * PAD) / (y1 - y0))

    def px(x: float, y: float) -> tuple[float, float]:
        return PAD + (x - x0) * scale, HEIGHT - PAD - (y - y0) * scale

    def poly(pts, close: bool) -> str:
        return " ".join(f"{a:.1f},{b:.1f}" for a, b in (px(*p) for p in pts)) + \
            (f" {px(*pts[0])[0]:.1f},{px(*pts[0])[1]:.1f}" if close and pts else "")

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH} {HEIGHT}" width="100%" '
           f'data-testid="field-map" style="background:#fafaf5;border:1px solid #ccc">']
    if s.boundary:
        out.append(f'<polyline points="{poly(s.boundary, True)}" fill="#eef5e6" stroke="#556b2f" stroke-width="2"/>')
    for k in s.keep_outs:
        out.append(f'<polyline points="{poly(k, True)}" fill="#f4c7c3" stroke="#b71c1c" stroke-width="1.5"/>')
    if len(s.planned_path) > 1:
        out.append(f'<polyline points="{poly(s.planned_path, False)}" fill="none" stroke="#1e88e5" '
                   f'stroke-dasharray="6 4" stroke-width="1.5"/>')
    if len(s.driven_path) > 1:
        out.append(f'<polyline points="{poly(s.driven_path, False)}" fill="none" stroke="#6d4c41" stroke-width="2"/>')
    fluxes = [p.flux for p in s.plots if p.flux is not None]
    low, high = (min(fluxes), max(fluxes)) if fluxes else (0.0, 1.0)
    for p in s.plots:
        cx, cy = px(p.x, p.y)
        fill = flux_colour(p.flux, low, high) if colour_by == "flux" and p.flux is not None else \
            STATE_COLOUR.get(p.state, "#9e9e9e")
        label = html.escape(p.id) + ("" if p.flux is None else f" {p.flux:.1f}")
        out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="7" fill="{fill}" stroke="#333"><title>{label} '
                   f'({p.state})</title></circle><text x="{cx + 9:.1f}" y="{cy - 9:.1f}" font-size="11">{label}</text>')
    if s.pose is not None:
        p = s.pose
        cx, cy = px(p.x, p.y)
        a, b, angle = p.ellipse
        rot = -math.degrees(angle)
        out.append(f'<ellipse cx="{cx:.1f}" cy="{cy:.1f}" rx="{max(a * scale, 1.5):.1f}" ry="{max(b * scale, 1.5):.1f}" '
                   f'transform="rotate({rot:.1f} {cx:.1f} {cy:.1f})" fill="#1e88e533" stroke="#1e88e5"/>')
        yaw = compass_deg_to_yaw(p.heading_deg)
        tip = (cx + 14 * math.cos(yaw), cy - 14 * math.sin(yaw))
        left = (cx + 7 * math.cos(yaw + 2.5), cy - 7 * math.sin(yaw + 2.5))
        right = (cx + 7 * math.cos(yaw - 2.5), cy - 7 * math.sin(yaw - 2.5))
        out.append(f'<polygon data-testid="robot" points="{tip[0]:.1f},{tip[1]:.1f} {left[0]:.1f},{left[1]:.1f} '
                   f'{right[0]:.1f},{right[1]:.1f}" fill="#0d47a1"/>')
    if s.true_pose is not None:
        tx, ty = px(*s.true_pose[:2])
        out.append(f'<circle cx="{tx:.1f}" cy="{ty:.1f}" r="3" fill="#e53935"><title>true pose (simulation)'
                   f'</title></circle>')
    out.append(f'<text x="{PAD}" y="{HEIGHT - 6}" font-size="10" fill="#555">1 m = {scale:.0f} px · north up · '
               f'ellipse: 95 %</text></svg>')
    return "".join(out)
