#!/usr/bin/env python3
"""Sanity checks of the OpenSubdiv reference itself (not of soapfilm).

    python3 osd_selfcheck.py [OSD_REF] [MESHDIR]

OSD_REF defaults to build/osd_ref next to this script; MESHDIR to a fresh
temporary directory filled by gen_meshes.py.  Checks, per mesh:

  corners   eval at face corners == limit, for regular corner vertices
  dyadic    eval at dyadic (u,v) == exact limit of the uniformly refined
            vertex (PrimvarRefiner::Limit after RefineUniform(5)); this also
            verifies the (u,v) convention (0,0)=v0, (1,0)=v1, (0,1)=v2
            including the rotated middle sub-triangles
  fd        dP/du, dP/dv == Richardson-extrapolated central differences of P
  levels    eval with isolation 9 and with B-spline end caps == isolation 10
            (Gregory) at points > 2^-8 from extraordinary vertices
and reports (informational) how far the end caps deviate inside 2^-8.
Exits non-zero if a check fails.
"""

import math
import os
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, here)
import compare  # noqa: E402  (read_obj, vertex classification, parsers)

EXCL = 2.0 ** -8


def run(cmd):
    return subprocess.run(cmd, check=True, stdout=subprocess.PIPE,
                          universal_newlines=True).stdout


def parse_eval(text):
    out = []
    for line in text.split("\n"):
        t = line.split()
        if t:
            out.append((int(t[0]), float(t[1]), float(t[2]), [float(x) for x in t[3:12]]))
    return out


def evaluate(osd, obj, pts, extra=()):
    with tempfile.NamedTemporaryFile("w", suffix=".pts", delete=False) as f:
        for (fi, u, v) in pts:
            f.write("%d %r %r\n" % (fi, u, v))
        name = f.name
    try:
        return parse_eval(run([osd] + list(extra) + ["eval", obj, name]))
    finally:
        os.unlink(name)


def main(argv):
    osd = argv[1] if len(argv) > 1 else os.path.join(here, "build", "osd_ref")
    if len(argv) > 2:
        mdir = argv[2]
    else:
        tmp = tempfile.TemporaryDirectory(prefix="osdmeshes_")
        mdir = tmp.name
        run([sys.executable, os.path.join(here, "gen_meshes.py"), mdir])
    names = sorted(n[:-4] for n in os.listdir(mdir) if n.endswith(".obj"))
    worst = {"corners": 0.0, "dyadic": 0.0, "fd": 0.0, "levels": 0.0,
             "endcap_inside(info)": 0.0, "ev_corner_pos(info)": 0.0}
    tol = {"corners": 1e-13, "dyadic": 1e-12, "fd": 1e-7, "levels": 1e-13}
    fails = 0
    for name in names:
        obj = os.path.join(mdir, name + ".obj")
        mesh = compare.read_obj(obj)
        evflag = compare.extraordinary_flags(mesh)
        faces = mesh[1]
        lim = compare.parse_limit_lines(run([osd, "limit", obj]), 3, "osd_ref")
        w = dict.fromkeys(worst, 0.0)

        # corners
        cpts = [(f, u, v) for f in range(len(faces)) for (u, v) in ((0, 0), (1, 0), (0, 1))]
        for (f, u, v, r) in evaluate(osd, obj, cpts):
            k = 0 if (u, v) == (0, 0) else (1 if u == 1 else 2)
            vi = faces[f][k]
            d = max(abs(r[j] - lim[vi][j]) for j in range(3))
            key = "ev_corner_pos(info)" if evflag[vi] else "corners"
            w[key] = max(w[key], d)

        # dyadic
        dy = []
        for line in run([osd, "dyadic", obj, "5"]).split("\n"):
            t = line.split()
            if t:
                dy.append((int(t[0]), float(t[1]), float(t[2]), [float(x) for x in t[3:6]]))
        keep = [(f, u, v, p) for (f, u, v, p) in dy
                if compare.ev_distance(faces[f], u, v, evflag) > EXCL]
        res = evaluate(osd, obj, [(f, u, v) for (f, u, v, p) in keep])
        for (f, u, v, p), (_, _, _, r) in zip(keep, res):
            w["dyadic"] = max(w["dyadic"], max(abs(r[j] - p[j]) for j in range(3)))

        # finite differences + level independence on the mesh's points file
        pts = compare.read_points(os.path.join(mdir, name + ".pts"))
        far = [(f, u, v) for (f, u, v) in pts if compare.ev_distance(faces[f], u, v, evflag) > EXCL]
        near = [(f, u, v) for (f, u, v) in pts if compare.ev_distance(faces[f], u, v, evflag) <= EXCL
                and (u, v) not in ((0, 0), (1, 0), (0, 1))]
        # step shrinks near EVs, where higher derivatives blow up
        step = lambda f, u, v: min(1e-3, compare.ev_distance(faces[f], u, v, evflag) / 1024)
        fdp = [(f, u, v, step(f, u, v)) for (f, u, v) in far]
        fdp = [(f, u, v, h) for (f, u, v, h) in fdp
               if u - 2 * h >= 0 and v - 2 * h >= 0 and u + v + 4 * h <= 1]
        offs = []
        for (f, u, v, h) in fdp:
            for s in (h, h / 2):
                offs += [(f, u + s, v), (f, u - s, v), (f, u, v + s), (f, u, v - s)]
        base = evaluate(osd, obj, [p[:3] for p in fdp])
        ev = evaluate(osd, obj, offs)
        for i, (f, u, v, r) in enumerate(base):
            h = fdp[i][3]
            o = ev[8 * i:8 * i + 8]
            for j in range(3):
                du1 = (o[0][3][j] - o[1][3][j]) / (2 * h)
                du2 = (o[4][3][j] - o[5][3][j]) / h
                dv1 = (o[2][3][j] - o[3][3][j]) / (2 * h)
                dv2 = (o[6][3][j] - o[7][3][j]) / h
                du = (4 * du2 - du1) / 3
                dv = (4 * dv2 - dv1) / 3
                w["fd"] = max(w["fd"], abs(du - r[3 + j]), abs(dv - r[6 + j]))
        ref = evaluate(osd, obj, far)
        for extra in (["--level", "9"], ["--endcap", "bspline"]):
            alt = evaluate(osd, obj, far, extra)
            for a, b in zip(ref, alt):
                w["levels"] = max(w["levels"], max(abs(x - y) for x, y in zip(a[3], b[3])))
        if near:
            r10 = evaluate(osd, obj, near)
            r6 = evaluate(osd, obj, near, ["--endcap", "bspline"])
            for a, b in zip(r10, r6):
                w["endcap_inside(info)"] = max(w["endcap_inside(info)"],
                                               max(abs(x - y) for x, y in zip(a[3][:3], b[3][:3])))
        bad = [k for k in tol if w[k] > tol[k]]
        fails += bool(bad)
        print("%-22s %s%s" % (name, "  ".join("%s=%.1e" % (k, w[k]) for k in worst),
                              ("  FAIL " + ",".join(bad)) if bad else ""))
        for k in worst:
            worst[k] = max(worst[k], w[k])
    print("worst: " + "  ".join("%s=%.2e" % kv for kv in worst.items()))
    print("selfcheck %s" % ("FAILED" if fails else "OK"))
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
