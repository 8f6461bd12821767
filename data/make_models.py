#!/usr/bin/env python3
"""Writes the boundary files of soapfilm's data-file models (Pan & Xu 2011, Figs 4.1, 4.3).

Each file holds closed loops (`l` records) of cubic B-spline control points and, where
the boundary has kinks, a `# corners: i j ...` line (1-based vertex numbers): the limit
curve interpolates a corner and is a uniform cubic B-spline of the control polygon
between corners. The control points are samples of the design curves named below, so
the limit boundary is a slightly smoothed copy of each design curve.

Run from anywhere: `python3 data/make_models.py` rewrites the files beside this script
and prints, per loop, its size and the sharpest turn of its control polygon away from
the marked corners (it should stay below the 40 degrees at which `soapfilm solve`
turns kinks into corners by default).

Loop sizes: `soapfilm solve` spans one loop by lattice sectors (no interior vertex of
valence above 6) when its point count is a multiple of 6, 5, 4 or 3 (the first that
divides it), the piece corners at points 0, K, 2K, ...; the sizes here are chosen so the
marked corners fall on piece corners where they can (pavilion: 4 x 8, palace: 6 x 6,
kinks: 6 x 6, with the tips at 0, 12, 24).

Python 3 standard library only.
"""

import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def turn_deg(pts, i):
    """Turning angle (degrees) of a closed polygon at point i."""
    n = len(pts)
    a = [pts[i][k] - pts[i - 1][k] for k in range(3)]
    b = [pts[(i + 1) % n][k] - pts[i][k] for k in range(3)]
    c = sum(x * y for x, y in zip(a, b)) / (math.hypot(*a) * math.hypot(*b))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def tangent_angle_deg(pts, i):
    """Angle (degrees) at point i between the polygon's edges to its two neighbours: the
    angle between the limit curve's two tangents where it interpolates corner i."""
    n = len(pts)
    a = [pts[i - 1][k] - pts[i][k] for k in range(3)]
    b = [pts[(i + 1) % n][k] - pts[i][k] for k in range(3)]
    c = sum(x * y for x, y in zip(a, b)) / (math.hypot(*a) * math.hypot(*b))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def write(name, description, loops, corners=(), tangent_angles=False):
    """Writes data/NAME.obj: loops of points, corners as (loop, index) pairs; with
    `tangent_angles`, a `# corner-angles:` line gives each corner the angle between its
    two boundary tangents as its sector angle."""
    lines = ["# soapfilm boundary: " + name + " (written by data/make_models.py)"]
    lines += ["# " + d for d in description]
    lines.append("# `l` records: closed loops of cubic B-spline control points.")
    lines.append("# points: control")
    base = []
    count = 0
    for pts in loops:
        base.append(count)
        for p in pts:
            lines.append("v %.9f %.9f %.9f" % tuple(0.0 if abs(x) < 5e-10 else x for x in p))
        count += len(pts)
    for b, pts in zip(base, loops):
        idx = [str(b + i + 1) for i in range(len(pts))]
        lines.append("l " + " ".join(idx + [idx[0]]))
    if corners:
        lines.append("# corners: " + " ".join(str(base[l] + i + 1) for l, i in corners))
    if tangent_angles:
        lines.append(
            "# corner-angles: "
            + " ".join(
                "%d:%.1f" % (base[l] + i + 1, tangent_angle_deg(loops[l], i)) for l, i in corners
            )
        )
    with open(os.path.join(HERE, name + ".obj"), "w") as f:
        f.write("\n".join(lines) + "\n")
    for li, pts in enumerate(loops):
        own = {i for l, i in corners if l == li}
        smooth = max(turn_deg(pts, i) for i in range(len(pts)) if i not in own)
        sharp = min((turn_deg(pts, i) for i in own), default=float("nan"))
        print(
            "%-17s loop %d: %2d points, %d corners, max smooth turn %5.1f deg, "
            "min corner turn %5.1f deg" % (name, li, len(pts), len(own), smooth, sharp)
        )


def arcs(corner_pts, intervals, point):
    """A closed loop through `corner_pts` with `intervals[k]` control-polygon intervals
    from corner k to corner k+1, interior points `point(k, u)` for u in (0, 1)."""
    pts, corners = [], []
    m = len(corner_pts)
    for k in range(m):
        corners.append((0, len(pts)))
        pts.append(corner_pts[k])
        for j in range(1, intervals[k]):
            pts.append(point(k, j / intervals[k]))
    return pts, corners


def pavilion():
    # Corners on the square [-1, 1]^2 at z = 0; each edge arches up to 0.55 and bows
    # inward by 0.12 in plan, like a tent roof held down at four posts.
    cs = [(1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]

    def point(k, u):
        a, b = cs[k], cs[(k + 1) % 4]
        x = a[0] + u * (b[0] - a[0])
        y = a[1] + u * (b[1] - a[1])
        # Outward normal of the edge (the loop runs counter-clockwise).
        nx, ny = (b[1] - a[1]) / 2.0, -(b[0] - a[0]) / 2.0
        s = math.sin(math.pi * u)
        return (x - 0.12 * s * nx, y - 0.12 * s * ny, 0.55 * s)

    pts, corners = arcs([(x, y, 0.0) for x, y in cs], [8] * 4, point)
    write(
        "pavilion",
        [
            "Pavilion roof (Fig 4.3(a)): four corners on the square [-1,1]^2 at z = 0;",
            "each edge arches up to z = 0.55 and bows 0.12 inward, 8 intervals per edge.",
        ],
        [pts],
        corners,
    )


def umbrella():
    # 8 rib tips on the unit circle at z = 0; between tips the edge bulges up (0.25) and
    # out (radius 1.12).
    m, q = 8, 6
    tips = [(math.cos(2 * math.pi * k / m), math.sin(2 * math.pi * k / m), 0.0) for k in range(m)]

    def point(k, u):
        t = 2 * math.pi * (k + u) / m
        s = math.sin(math.pi * u)
        r = 1.0 + 0.12 * s
        return (r * math.cos(t), r * math.sin(t), 0.25 * s)

    pts, corners = arcs(tips, [q] * m, point)
    write(
        "umbrella",
        [
            "Umbrella (Fig 4.3(b)): 8 corners (rib tips) on the unit circle at z = 0;",
            "between them arcs bulging up to z = 0.25 and out to radius 1.12, 6 intervals each.",
            "The film meets each tip in the convex angle between the two hem arcs' tangents,",
            "which `# corner-angles:` gives as the tips' sector angle (the initial control",
            "mesh would measure 174 to 199 degrees, putting some identical tips on the",
            "concave side).",
        ],
        [pts],
        corners,
        tangent_angles=True,
    )


def palace():
    # A rectangular eave line, nearly straight and level in the middle of each side,
    # sweeping up (z = 0.3 w^4) and out (0.12 w^4) toward the four corners.
    X, Y, d, h = 1.2, 0.8, 0.12, 0.3
    cs = [(X + d, -(Y + d)), (X + d, Y + d), (-(X + d), Y + d), (-(X + d), -(Y + d))]
    nint = [6, 12, 6, 12]

    def point(k, u):
        w = 2.0 * u - 1.0  # -1 .. 1 along the side
        e = w**4
        z = h * e
        if k == 0:  # x = +, y from - to +
            return (X + d * e, (Y + d) * w, z)
        if k == 1:  # y = +, x from + to -
            return (-(X + d) * w, Y + d * e, z)
        if k == 2:  # x = -, y from + to -
            return (-(X + d * e), -(Y + d) * w, z)
        return ((X + d) * w, -(Y + d * e), z)  # y = -, x from - to +

    pts, corners = arcs([(x, y, h) for x, y in cs], nint, point)
    write(
        "palace",
        [
            "Chinese palace roof (Fig 4.3(c)): an eave line around a 2.4 x 1.6 rectangle, level in",
            "the middle of each side, sweeping up (0.3 w^4) and out (0.12 w^4) to the",
            "four corners (w = -1..1 along a side); 12 intervals on the long, 6 on the short sides.",
        ],
        [pts],
        corners,
    )


def freeform_kinks():
    # A rounded triangle with three sharp, raised tips: in plan r = 1 - 0.35 |sin(3t/2)|
    # (tips at t = 0, 2pi/3, 4pi/3, where the curve has kinks), z = 0.35 (1 - |sin(3t/2)|)^2.
    n = 36
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        s = abs(math.sin(1.5 * t))
        r = 1.0 - 0.35 * s
        pts.append((r * math.cos(t), r * math.sin(t), 0.35 * (1.0 - s) ** 2))
    corners = [(0, 0), (0, 12), (0, 24)]
    write(
        "freeform-kinks",
        [
            "Free-form boundary with kinks (Fig 4.1(a)): a rounded triangle with three sharp",
            "raised tips, r = 1 - 0.35 |sin(3t/2)|, z = 0.35 (1 - |sin(3t/2)|)^2, 36 points,",
            "the tips (t = 0, 2pi/3, 4pi/3) marked as corners.",
        ],
        [pts],
        corners,
    )


def freeform_annulus():
    # Two ellipses, not coaxial: the lower one in z = 0, the upper one smaller, shifted
    # and tilted by 20 degrees about the x axis, 0.55 higher. Both run counter-clockwise.
    n = 24
    lower, upper = [], []
    tilt = math.radians(20.0)
    for i in range(n):
        t = 2 * math.pi * i / n
        lower.append((1.0 * math.cos(t), 0.75 * math.sin(t), 0.0))
        x, y = 0.75 * math.cos(t), 0.55 * math.sin(t)
        upper.append((0.2 + x, 0.1 + y * math.cos(tilt), 0.55 + y * math.sin(tilt)))
    write(
        "freeform-annulus",
        [
            "Free-form annulus (Fig 4.1(b)): two loops of 24 points, the ellipse",
            "(cos t, 0.75 sin t, 0) and the ellipse (0.75 cos t, 0.55 sin t) tilted 20 degrees",
            "about the x axis and moved to (0.2, 0.1, 0.55); spanned by an annulus.",
        ],
        [lower, upper],
    )


def freeform_saddle():
    n = 36
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        pts.append((math.cos(t), math.sin(t), 0.35 * math.cos(3 * t)))
    write(
        "freeform-saddle",
        [
            "Free-form saddle (Fig 4.1(c)): the monkey-saddle loop (cos t, sin t, 0.35 cos 3t),",
            "36 control points, smooth (no corners).",
        ],
        [pts],
    )


def polygons():
    # Skew polygons of 4 to 6 corners on the unit circle at heights 0.3 cos 2t, straight
    # sides; a triangle with sides bowed out of its plane (0.35, -0.2, 0.1 sin(pi u)).
    for m in (3, 4, 5, 6):
        c = [
            (math.cos(2 * math.pi * k / m), math.sin(2 * math.pi * k / m),
             0.3 * math.cos(4 * math.pi * k / m))
            for k in range(m)
        ]
        bumps = (0.35, -0.2, 0.1)

        def point(k, u, c=c, m=m, bumps=bumps):
            a, b = c[k], c[(k + 1) % m]
            z = bumps[k] * math.sin(math.pi * u) if m == 3 else 0.0
            return tuple(a[i] + (b[i] - a[i]) * u + (z if i == 2 else 0.0) for i in range(3))

        pts, corners = arcs(c, [8] * m, point)
        write(
            "polygon-%d" % m,
            [
                "A polygon of %d corners on the unit circle, 8 intervals a side (any boundary:" % m,
                "interior max |H| against the level, docs/results.md).",
            ],
            [pts],
            corners,
        )


def rings():
    # Coaxial rings of 48 and 32 points, radii 1 and 0.7, 0.7 apart (a catenoid between
    # them), and a flat washer between rings of 64 and 24 points, radii 1 and 0.35.
    def ring(n, r, z):
        return [
            (r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n), z)
            for i in range(n)
        ]

    write(
        "rings-48-32",
        [
            "Coaxial rings of 48 and 32 points, radii 1 and 0.7 at z = -0.35 and 0.35: an",
            "annulus of unequal counts (with --points on-curve, the catenoid through both circles).",
        ],
        [ring(48, 1.0, -0.35), ring(32, 0.7, 0.35)],
    )
    write(
        "washer-64-24",
        ["A flat washer: rings of 64 and 24 points, radii 1 and 0.35, in z = 0."],
        [ring(64, 1.0, 0.0), ring(24, 0.35, 0.0)],
    )


def skylights():
    # A square roof [-2, 2]^2 at z = 0 (16 intervals a side) with two square skylights of
    # side 1 centred at (-1, 0) and (1, 0), their curbs raised to z = 0.4 (4 intervals a
    # side), all counter-clockwise: three loops, an outer one around two holes.
    def square(cx, cy, half, per_side, z):
        c = [(cx + half, cy - half), (cx + half, cy + half), (cx - half, cy + half),
             (cx - half, cy - half)]
        pts, corners = arcs(
            [(x, y, z) for x, y in c],
            [per_side] * 4,
            lambda k, u: tuple(
                c[k][i] + (c[(k + 1) % 4][i] - c[k][i]) * u for i in range(2)) + (z,),
        )
        return pts, corners

    outer, oc = square(0.0, 0.0, 2.0, 16, 0.0)
    left, lc = square(-1.0, 0.0, 0.5, 4, 0.4)
    right, rc = square(1.0, 0.0, 0.5, 4, 0.4)
    corners = [(0, i) for _, i in oc] + [(1, i) for _, i in lc] + [(2, i) for _, i in rc]
    write(
        "roof-two-skylights",
        [
            "A square roof [-2, 2]^2 at z = 0 with two square skylights of side 1 at (-1, 0)",
            "and (1, 0), their curbs at z = 0.4: an outer loop around two holes.",
        ],
        [outer, left, right],
        corners,
    )


if __name__ == "__main__":
    freeform_kinks()
    freeform_annulus()
    freeform_saddle()
    pavilion()
    umbrella()
    palace()
    polygons()
    rings()
    skylights()
