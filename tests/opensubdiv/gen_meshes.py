#!/usr/bin/env python3
"""Generate triangle test meshes (+ evaluation point files) for the
OpenSubdiv comparison.

    python3 gen_meshes.py OUTDIR [--seed N]

Writes OUTDIR/NAME.obj and OUTDIR/NAME.pts for every mesh.  All meshes are
either closed, or open with every boundary vertex having exactly 3 incident
faces (valence 4), which is where soapfilm's Loop rules must coincide with
OpenSubdiv 3.5 (Loop, VTX_BOUNDARY_EDGE_ONLY).  Interior valences 3..9 occur.

Points files hold lines "face u v" (0-based face, (0,0) = first vertex of the
face, (1,0) = second, (0,1) = third): face corners, edge points (including
boundary edges), interior points, and points at several distances from each
corner, both just outside and inside the 2^-8 exclusion radius around
extraordinary vertices (compare.py skips the ones inside).

Python 3 standard library only; output is deterministic for a given seed.
"""

import math
import os
import random
import sys

EXCL = 2.0 ** -8  # parameter-space exclusion radius around extraordinary vertices


# ---------------------------------------------------------------- topology

def edge_faces(faces):
    """Map undirected edge -> list of (face index, directed edge)."""
    ef = {}
    for fi, f in enumerate(faces):
        for k in range(3):
            a, b = f[k], f[(k + 1) % 3]
            ef.setdefault((min(a, b), max(a, b)), []).append((fi, (a, b)))
    return ef


def analyze(nv, faces):
    """Return (valence list, boundary-vertex set, face-count list); checks manifoldness."""
    ef = edge_faces(faces)
    val = [0] * nv
    nf = [0] * nv
    bnd = set()
    for (a, b), lst in ef.items():
        if len(lst) > 2:
            raise ValueError("non-manifold edge %r" % ((a, b),))
        if len(lst) == 2 and lst[0][1] == lst[1][1]:
            raise ValueError("inconsistent orientation at edge %r" % ((a, b),))
        val[a] += 1
        val[b] += 1
        if len(lst) == 1:
            bnd.add(a)
            bnd.add(b)
    for f in faces:
        if len(set(f)) != 3:
            raise ValueError("degenerate face %r" % (f,))
        for v in f:
            nf[v] += 1
    return val, bnd, nf


def check_mesh(name, verts, faces):
    val, bnd, nf = analyze(len(verts), faces)
    for v in range(len(verts)):
        if nf[v] == 0:
            raise ValueError("%s: unused vertex %d" % (name, v))
        if v in bnd:
            if nf[v] != 3 or val[v] != 4:
                raise ValueError("%s: boundary vertex %d has %d faces" % (name, v, nf[v]))
        elif not 3 <= val[v] <= 9:
            raise ValueError("%s: interior vertex %d has valence %d" % (name, v, val[v]))
    return val, bnd


def is_ev(v, val, bnd):
    return val[v] != (4 if v in bnd else 6)


def flip_edge(faces, a, b):
    """Flip the interior edge (a,b). Returns True on success."""
    ef = edge_faces(faces)
    lst = ef.get((min(a, b), max(a, b)))
    if not lst or len(lst) != 2:
        return False
    (f1, (x1, y1)), (f2, _) = lst
    # orient so that f1 holds directed a->b
    if (x1, y1) != (a, b):
        f1, f2 = f2, f1
    c = [w for w in faces[f1] if w not in (a, b)][0]
    d = [w for w in faces[f2] if w not in (a, b)][0]
    if (min(c, d), max(c, d)) in ef or c == d:
        return False
    faces[f1] = (a, d, c)
    faces[f2] = (d, b, c)
    return True


def random_flips(verts, faces, rng, count, allowed, lo=3, hi=9, spread=True):
    """Apply up to `count` random edge flips.  Only vertices in `allowed` may
    change valence.  With spread=True, flips never touch an existing EV or a
    neighbour of one (keeps EVs isolated); otherwise valences just stay in
    [lo, hi]."""
    done = 0
    tries = 0
    while done < count and tries < 200 * count:
        tries += 1
        ef = edge_faces(faces)
        val, bnd, _ = analyze(len(verts), faces)
        edges = sorted(e for e, l in ef.items() if len(l) == 2)
        a, b = rng.choice(edges)
        lst = ef[(a, b)]
        f1, f2 = lst[0][0], lst[1][0]
        c = [w for w in faces[f1] if w not in (a, b)][0]
        d = [w for w in faces[f2] if w not in (a, b)][0]
        quad = (a, b, c, d)
        if any(w not in allowed for w in quad):
            continue
        if val[a] - 1 < lo or val[b] - 1 < lo or val[c] + 1 > hi or val[d] + 1 > hi:
            continue
        if spread:
            nbrs = set()
            for (p, q) in ef:
                if p in quad:
                    nbrs.add(q)
                if q in quad:
                    nbrs.add(p)
            if any(is_ev(w, val, bnd) for w in nbrs | set(quad)):
                continue
        if flip_edge(faces, a, b):
            done += 1
    return done


def split_face(verts, faces, fi):
    """1-to-3 split of face fi at its centroid (new valence-3 vertex)."""
    a, b, c = faces[fi]
    p = [(verts[a][k] + verts[b][k] + verts[c][k]) / 3.0 for k in range(3)]
    verts.append(p)
    m = len(verts) - 1
    faces[fi] = (a, b, m)
    faces.append((b, c, m))
    faces.append((c, a, m))


# ---------------------------------------------------------------- geometry

def normalize_size(verts):
    """Centre at the bounding-box centre and scale so the largest extent is 2."""
    lo = [min(v[k] for v in verts) for k in range(3)]
    hi = [max(v[k] for v in verts) for k in range(3)]
    c = [(lo[k] + hi[k]) / 2 for k in range(3)]
    s = 2.0 / max(hi[k] - lo[k] for k in range(3))
    return [[(v[k] - c[k]) * s for k in range(3)] for v in verts]


def perturb(verts, rng, amount):
    return [[v[k] + rng.uniform(-amount, amount) for k in range(3)] for v in verts]


# ---------------------------------------------------------------- meshes

def tetrahedron():
    v = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    f = [(0, 1, 2), (0, 3, 1), (0, 2, 3), (1, 3, 2)]
    return v, f


def octahedron():
    v = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    f = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4),
         (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    return v, f


def icosahedron():
    t = (1 + 5 ** 0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
         [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
         (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
         (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
         (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    return v, f


def midpoint_subdivide(verts, faces, project=True):
    """Topological Loop split (1 -> 4), new points at edge midpoints
    (optionally projected on the unit sphere)."""
    verts = [list(p) for p in verts]
    mid = {}

    def m(a, b):
        key = (min(a, b), max(a, b))
        if key not in mid:
            p = [(verts[a][k] + verts[b][k]) / 2 for k in range(3)]
            verts.append(p)
            mid[key] = len(verts) - 1
        return mid[key]

    out = []
    for a, b, c in faces:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
    if project:
        verts = [[x / math.sqrt(sum(y * y for y in p)) for x in p] for p in verts]
    return verts, out


def bipyramid(n, height=1.2):
    v = [[math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n), 0.0] for i in range(n)]
    v += [[0, 0, height], [0, 0, -height]]
    top, bot = n, n + 1
    f = []
    for i in range(n):
        j = (i + 1) % n
        f.append((i, j, top))
        f.append((j, i, bot))
    return v, f


def cube():
    v = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    idx = lambda x, y, z: (x > 0) * 4 + (y > 0) * 2 + (z > 0)
    quads = [
        [(-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1)],
        [(1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1)],
        [(-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)],
        [(-1, 1, -1), (-1, 1, 1), (1, 1, 1), (1, 1, -1)],
        [(-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1)],
        [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
    ]
    f = []
    for qi, q in enumerate(quads):
        a, b, c, d = [idx(*p) for p in q]
        if qi % 2 == 0:
            f += [(a, b, c), (a, c, d)]
        else:
            f += [(a, b, d), (b, c, d)]
    return v, f


def torus(n, m, R=1.0, r=0.4, shear=0):
    """n x m triangulated torus grid; all vertices valence 6."""
    vid = lambda i, j: (i % n) * m + (j % m)
    v = []
    for i in range(n):
        for j in range(m):
            th = 2 * math.pi * i / n
            ph = 2 * math.pi * (j + shear * i / n) / m
            v.append([(R + r * math.cos(ph)) * math.cos(th),
                      (R + r * math.cos(ph)) * math.sin(th),
                      r * math.sin(ph)])
    f = []
    for i in range(n):
        for j in range(m):
            a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
            f += [(a, b, c), (a, c, d)]
    return v, f


def band(n, rows, kind="cylinder"):
    """Triangle-lattice band, periodic in i (n columns), rows 0..rows.
    Every boundary vertex (rows 0 and `rows`) has exactly 3 faces."""
    vid = lambda i, j: j * n + (i % n)
    v = []
    for j in range(rows + 1):
        for i in range(n):
            th = 2 * math.pi * (i + 0.5 * j) / n
            if kind == "cylinder":
                v.append([math.cos(th), math.sin(th), 1.6 * j / rows - 0.8])
            elif kind == "annulus":  # flat annulus in z=0
                rad = 0.45 + 0.55 * j / rows
                v.append([rad * math.cos(th), rad * math.sin(th), 0.0])
            else:  # wavy: cone-ish with ripple
                rad = 0.6 + 0.4 * j / rows
                v.append([rad * math.cos(th), rad * math.sin(th),
                          0.7 * j / rows + 0.15 * math.sin(3 * th)])
    f = []
    for j in range(rows):
        for i in range(n):
            a, b = vid(i, j), vid(i + 1, j)
            c, d = vid(i, j + 1), vid(i + 1, j + 1)
            # shifted lattice: row j+1 is offset by half a column
            f += [(a, b, c), (b, d, c)]
    return v, f


def cup(n, rows):
    """Band with the bottom row closed by a fan: one boundary loop (top row,
    valence 4), centre vertex valence n, former bottom row valence 5."""
    v, f = band(n, rows, kind="cylinder")
    v.append([0.0, 0.0, -1.2])
    cen = len(v) - 1
    for i in range(n):
        f.append(((i + 1) % n, i, cen))
    return v, f


# ---------------------------------------------------------------- points

def fmt(x):
    return repr(float(x))


def face_points(fi, ev_corners, rng, n_interior=6, n_edge=2):
    """(face, u, v) triples for one face."""
    pts = []
    corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    pts += corners
    # edge midpoints + random edge points (edge 0: v=0, edge 1: u+v=1, edge 2: u=0)
    pts += [(0.5, 0.0), (0.5, 0.5), (0.0, 0.5)]
    for _ in range(n_edge):
        t = rng.uniform(0.02, 0.98)
        pts += [(t, 0.0), (t, 1.0 - t), (0.0, t)]
    pts.append((1.0 / 3.0, 1.0 / 3.0))
    for _ in range(n_interior):
        while True:
            u, w = rng.random(), rng.random()
            if u + w < 1.0:
                break
        pts.append((u, w))
    # points at given distances from each corner: just outside and inside the
    # exclusion radius (dense for EV corners, a few for regular corners)
    for k, (cu, cv) in enumerate(corners):
        if k in ev_corners:
            dists = [1.01 * EXCL, 1.5 * EXCL, 2 * EXCL, 4 * EXCL, 16 * EXCL, 0.5 * EXCL, 0.1 * EXCL]
        else:
            dists = [0.3 * EXCL, 1.5 * EXCL, 8 * EXCL]
        others = [corners[j] for j in range(3) if j != k]
        dirs = []
        for (ou, ov) in others:
            du, dv = ou - cu, ov - cv
            l = math.hypot(du, dv)
            dirs.append((du / l, dv / l))
        bu, bv = dirs[0][0] + dirs[1][0], dirs[0][1] + dirs[1][1]
        l = math.hypot(bu, bv)
        dirs.append((bu / l, bv / l))
        a = rng.uniform(0.1, 0.9)  # random direction inside the corner's wedge
        ru, rv = a * dirs[0][0] + (1 - a) * dirs[1][0], a * dirs[0][1] + (1 - a) * dirs[1][1]
        l = math.hypot(ru, rv)
        dirs.append((ru / l, rv / l))
        for d in dists:
            for (du, dv) in dirs:
                u, w = cu + d * du, cv + d * dv
                u = min(max(u, 0.0), 1.0)
                w = min(max(w, 0.0), 1.0 - u)
                pts.append((u, w))
    return [(fi, u, w) for (u, w) in pts]


# ---------------------------------------------------------------- driver

def build_all(seed):
    rng = random.Random(seed)
    meshes = []

    def add(name, v, f, amount=0.0):
        v = normalize_size(v)
        if amount:
            v = perturb(v, rng, amount)
        meshes.append((name, v, [tuple(x) for x in f]))

    add("tetrahedron", *tetrahedron(), amount=0.05)
    add("octahedron", *octahedron(), amount=0.05)
    add("icosahedron", *icosahedron(), amount=0.03)
    add("icosa_sub2", *midpoint_subdivide(*midpoint_subdivide(*icosahedron())), amount=0.01)
    add("cube_tri", *cube(), amount=0.05)
    cv, cf = cube()
    add("cube_tri_sub1", *midpoint_subdivide(cv, cf, project=False), amount=0.03)
    for n in (3, 5, 6, 7, 8, 9):
        v, f = bipyramid(n)
        add("bipyramid%d" % n, v, f, amount=0.03)
        if n >= 7:
            add("bipyramid%d_sub1" % n, *midpoint_subdivide(v, f, project=False), amount=0.02)

    v, f = torus(12, 8)
    add("torus_regular", v, f, amount=0.02)
    add("torus_regular_exact", v, f)  # unperturbed, symmetric

    v, f = torus(16, 10, shear=1)
    f = list(f)
    random_flips(v, f, rng, 6, set(range(len(v))), lo=5, hi=7, spread=True)
    add("torus_flips_sparse", v, f, amount=0.02)

    v, f = torus(16, 10)
    f = list(f)
    random_flips(v, f, rng, 40, set(range(len(v))), lo=3, hi=9, spread=False)
    add("torus_flips_dense", v, f, amount=0.015)

    v, f = torus(14, 10)
    f = list(f)
    v = [list(p) for p in v]
    for fi in (0, 37, 90, 151, 230):
        split_face(v, f, fi)
    add("torus_split", v, f, amount=0.015)

    # ---- open meshes: every boundary vertex has 3 faces
    v, f = band(12, 4, "cylinder")
    add("cyl_regular", v, f, amount=0.02)
    v, f = band(10, 3, "annulus")
    add("annulus_regular_flat", v, f)

    n, rows = 14, 6
    v, f = band(n, rows, "wavy")
    f = list(f)
    interior = set(range(n, n * rows))  # rows 1 .. rows-1
    random_flips(v, f, rng, 8, interior, lo=5, hi=7, spread=True)
    add("band_flips_sparse", v, f, amount=0.02)

    v, f = band(n, rows, "cylinder")
    f = list(f)
    random_flips(v, f, rng, 30, interior, lo=3, hi=9, spread=False)
    add("band_flips_dense", v, f, amount=0.015)

    v, f = band(12, 5, "annulus")
    f = list(f)
    v = [list(p) for p in v]
    # split faces whose vertices are all interior (rows 1..4)
    cand = [fi for fi, t in enumerate(f) if all(12 <= w < 12 * 5 for w in t)]
    for fi in cand[::9][:5]:
        split_face(v, f, fi)
    add("annulus_split", v, f, amount=0.02)

    for n in (6, 7, 9):
        v, f = cup(n, 4)
        add("cup%d" % n, v, f, amount=0.02)

    return meshes


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 2
    out = argv[1]
    seed = 20240611
    if "--seed" in argv:
        seed = int(argv[argv.index("--seed") + 1])
    os.makedirs(out, exist_ok=True)
    meshes = build_all(seed)
    prng = random.Random(seed + 1)
    for name, verts, faces in meshes:
        val, bnd = check_mesh(name, verts, faces)
        with open(os.path.join(out, name + ".obj"), "w") as fo:
            fo.write("# %s: %d vertices, %d faces, generated by gen_meshes.py\n"
                     % (name, len(verts), len(faces)))
            for p in verts:
                fo.write("v %s %s %s\n" % tuple(fmt(x) for x in p))
            for t in faces:
                fo.write("f %d %d %d\n" % tuple(w + 1 for w in t))
        with open(os.path.join(out, name + ".pts"), "w") as fo:
            for fi, t in enumerate(faces):
                evc = [k for k in range(3) if is_ev(t[k], val, bnd)]
                for (face, u, w) in face_points(fi, evc, prng):
                    fo.write("%d %s %s\n" % (face, fmt(u), fmt(w)))
        vals = sorted(set(val[w] for w in range(len(verts)) if w not in bnd))
        print("%-22s %4d verts %4d faces  interior valences %s  boundary verts %d"
              % (name, len(verts), len(faces), vals, len(bnd)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
