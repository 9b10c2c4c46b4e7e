"""A dimensioned SVG drawing of each part: its outline in the X-Z plane (the side view along
the pins), bores, wrap disc and tendon channel, and the design's values rounded to 0.1 mm."""

from __future__ import annotations

import math
from xml.sax.saxutils import escape

SCALE = 12.0  # px per mm
MARGIN = 60.0  # px


class _Svg:
    def __init__(self, xs, zs, title: str):
        self.x0, self.x1 = min(xs) - 8, max(xs) + 8
        self.z0, self.z1 = min(zs) - 8, max(zs) + 8
        self.w = max((self.x1 - self.x0) * SCALE + 2 * MARGIN, 860.0)  # room for the notes
        self.h = (self.z1 - self.z0) * SCALE + 2 * MARGIN + 30
        self.items = [
            f'<text x="{MARGIN / 2:.1f}" y="24" font-size="15" font-family="sans-serif">{escape(title)}</text>'
        ]

    def p(self, x, z):
        return MARGIN + (x - self.x0) * SCALE, MARGIN + 30 + (self.z1 - z) * SCALE

    def poly(self, pts, style="fill:#dde3ea;stroke:#222;stroke-width:1.2"):
        s = " ".join("%.2f,%.2f" % self.p(x, z) for x, z in pts)
        self.items.append(f'<polygon points="{s}" style="{style}"/>')

    def circle(self, x, z, r, style="fill:white;stroke:#222;stroke-width:1"):
        cx, cy = self.p(x, z)
        self.items.append(f'<circle cx="{cx:.2f}" cy="{cy:.2f}" r="{r * SCALE:.2f}" style="{style}"/>')

    def line(self, a, b, style="stroke:#222;stroke-width:0.8"):
        (x1, y1), (x2, y2) = self.p(*a), self.p(*b)
        self.items.append(f'<line x1="{x1:.2f}" y1="{y1:.2f}" x2="{x2:.2f}" y2="{y2:.2f}" style="{style}"/>')

    def text(self, x, z, s, size=11, anchor="middle"):
        px, py = self.p(x, z)
        self.items.append(
            f'<text x="{px:.2f}" y="{py:.2f}" font-size="{size}" font-family="sans-serif" '
            f'text-anchor="{anchor}">{escape(s)}</text>'
        )

    def dim(self, a, b, offset: float, label: str):
        """A dimension between points a and b, drawn ``offset`` mm to the left of a -> b."""
        ax, az = a
        bx, bz = b
        L = math.hypot(bx - ax, bz - az)
        if L < 1e-9:
            return
        nx, nz = -(bz - az) / L, (bx - ax) / L
        a2, b2 = (ax + offset * nx, az + offset * nz), (bx + offset * nx, bz + offset * nz)
        thin = "stroke:#1565c0;stroke-width:0.6"
        self.line(a, a2, thin)
        self.line(b, b2, thin)
        self.line(a2, b2, "stroke:#1565c0;stroke-width:0.8;marker-start:url(#arr);marker-end:url(#arr)")
        mx, mz = (a2[0] + b2[0]) / 2 + 1.6 * nx, (a2[1] + b2[1]) / 2 + 1.6 * nz
        self.text(mx, mz, label, 10)

    def note(self, lines):
        y = self.h - 12 * len(lines) - 6
        for k, s in enumerate(lines):
            self.items.append(
                f'<text x="{MARGIN / 2:.1f}" y="{y + 12 * k:.1f}" font-size="10" '
                f'font-family="sans-serif">{escape(s)}</text>'
            )

    def svg(self) -> str:
        head = (
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.w:.0f}" height="{self.h + 80:.0f}" '
            f'viewBox="0 0 {self.w:.0f} {self.h + 80:.0f}">'
            '<defs><marker id="arr" viewBox="0 0 10 10" refX="5" refY="5" markerWidth="6" markerHeight="6" '
            'orient="auto-start-reverse"><path d="M0,2 L10,5 L0,8 z" fill="#1565c0"/></marker></defs>'
            '<rect width="100%" height="100%" fill="white"/>'
        )
        return head + "".join(self.items) + "</svg>\n"


def mm(v: float) -> str:
    return f"{v:.1f}"


def phalanx_svg(parts, i: int) -> str:
    """Phalanx i (1..3) of the right finger, seen along the pins (+Y toward the viewer)."""
    dm, st = parts.dims, parts.settings
    o = parts.profiles[f"phalanx{i}"]
    k = i - 1
    pts = list(o["body"]) + [p for key in ("proximal", "distal") if key in o for poly in o[key][1] for p in poly]
    xs, zs = [p[0] for p in pts], [p[1] for p in pts]
    s = _Svg(xs, zs, f"phalanx {i} (right finger; the left one is the same part, turned over) - mm")
    for key in ("proximal", "distal"):
        if key in o:
            kind, polys = o[key]
            for hull in polys:
                s.poly(
                    hull,
                    "fill:#eef1f4;stroke:#555;stroke-width:1;stroke-dasharray:4 2"
                    if kind == "cheeks"
                    else "fill:#cfd8e3;stroke:#333;stroke-width:1",
                )
    s.poly(o["body"])
    if "wrap" in o:
        x, z, r = o["wrap"]
        s.circle(x, z, r, "fill:#cfd8e3;stroke:#333;stroke-width:1")
    for x, z in o["bores"]:
        s.circle(x, z, st.bore_radius)
    xc, u0, u1 = o["channel"]
    s.line((xc, u0), (xc, u1), "stroke:#2e7d32;stroke-width:1.4;stroke-dasharray:6 3")
    x_in, x_out = o["body"][0][0], o["body"][1][0]
    s.dim((x_out, u0), (x_out, u1), -(4.0), mm(u1 - u0) + f" (2 L{2 * i})")
    s.dim((0.0, 0.0), (0.0, u0), 3.0, mm(u0) + f" (L{2 * i - 1})")
    um = (u0 + u1) / 2
    s.dim((x_in, um), (x_out, um), 0.0, mm(x_out - x_in) + " (W)")
    if abs(xc) > 0.05:  # the channel from the joint, across (n = H + K): drawn below the body's near end
        s.dim((0.0, u0), (xc, u0), 2.5 if xc < 0 else -2.5, mm(-xc) + f" (H{i}+K{i})")
    if "distal" in o:
        jx, jz = o["bores"][1]
        s.dim((jx, u1), (jx, jz), -3.0, mm(jz - u1) + f" (L{2 * i + 1})")
        if abs(jx) > 0.05:
            s.dim((0.0, jz), (jx, jz), 5.0, mm(abs(jx)) + f" (H{i}-H{i + 1})")
    centre = -dm.n_c[k]
    s.line((centre, u0 - 1), (centre, u1 + 1), "stroke:#999;stroke-width:0.6;stroke-dasharray:8 2 2 2")
    s.text(centre, u0 - 1.5, "centre line", 9)
    s.note(
        [
            f"bores {mm(2 * st.bore_radius)} for {mm(st.pin_diameter_mm)} pins; joint {i} at the origin"
            + (f"; wrap disc R{i} - tendon/2 = {mm(o['wrap'][2])}" if "wrap" in o else ""),
            f"tendon channel {mm(2 * st.channel_half)} wide (green), {mm(dm.n_p[k] - dm.n_c[k])} (K{i}) from the "
            f"centre line; the centre line is H{i} = {mm(dm.n_c[k])} from the joint (+: toward the inner side)",
            f"depth {mm(15.0)}; tongue {mm(7.5)} in the middle, cheeks (dashed) in the outer slabs;"
            f" flexion range 0..{math.degrees(dm.q_max[k]):.1f} deg",
        ]
    )
    return s.svg()


def palm_svg(parts) -> str:
    dm, st = parts.dims, parts.settings
    o = parts.profiles["palm"]
    stop = o["stop"]
    pts = list(o["body"]) + list(stop) + [(-x, z) for x, z in stop]
    s = _Svg([p[0] for p in pts], [p[1] for p in pts] + [dm.R[0] + 2], "palm - mm (both joint 1s; seen along the pins)")
    s.poly(o["body"])
    for sign in (1, -1):
        s.poly([(sign * x, z) for x, z in stop], "fill:#eef1f4;stroke:#555;stroke-width:1;stroke-dasharray:4 2")
    x, z, r = o["wrap"]
    for sign in (1, -1):
        s.circle(sign * x, z, r, "fill:#cfd8e3;stroke:#333;stroke-width:1")
        s.circle(sign * x, z, st.bore_radius)
        ex = sign * o["exit"][0]
        s.line((ex, -10.0), (ex, 0.0), "stroke:#2e7d32;stroke-width:1.4;stroke-dasharray:6 3")
    L0 = dm.L0
    s.dim((-L0, -10.0), (L0, -10.0), -4.0, mm(2 * L0) + " (2 L0), joint to joint")
    s.dim((-L0, -10.0), (-L0, 0.0), 8.0, mm(10.0))
    s.dim((L0 - dm.R[0], 0.0), (L0, 0.0), 4.0, mm(dm.R[0]) + " (R1)")
    s.text(L0 + 4, 6.0, f"stop: rest angle theta = {math.degrees(dm.theta):.1f} deg", 10, "start")
    s.note(
        [
            f"bores {mm(2 * st.bore_radius)} for {mm(st.pin_diameter_mm)} pins at (+-L0, 0); wrap discs "
            f"{mm(2 * r)} in the middle slab ({mm(7.5)}); tendon exits down at x = +-(L0 - R1)",
            "dashed: the joint stops in the outer slabs; phalanx 1's cheeks rest on them at theta",
            f"depth {mm(15.0)}; flexion range of joint 1: 0..{math.degrees(dm.q_max[0]):.1f} deg",
        ]
    )
    return s.svg()
