#!/usr/bin/env python3
"""Compare soapfilm's Loop limit evaluation with the OpenSubdiv 3.5 reference.

    python3 compare.py [SOAPFILM] [--osd OSD_REF] [--meshes DIR] [--keep]
                       [--all] [--timeout SEC] [--show N]

SOAPFILM   soapfilm CLI binary (default target/release/soapfilm)
--osd      osd_ref binary (default build/osd_ref next to this script)
--meshes   folder of NAME.obj (+ NAME.pts) meshes; default: generate a fresh
           set with gen_meshes.py into a temporary folder
--keep     keep the temporary folder (and print its path)
--all      also compare meshes outside the acceptance scope (open meshes with
           a boundary vertex that does not have exactly 3 faces); by default
           they are reported and skipped
--show N   number of worst errors to print per kind (default 6)

For each mesh:
  * `osd_ref limit M.obj` vs `soapfilm limit M.obj` (lines "i x y z ..."; only
    xyz compared): every vertex within 1e-12 absolute;
  * `osd_ref eval M.obj M.pts` vs `soapfilm eval M.obj --points M.pts` (lines
    "face u v px py pz sx sy sz tx ty tz"): position and both first
    derivatives within 1e-9 absolute, for every point whose (u,v) distance to
    each extraordinary corner of its face exceeds 2^-8 (extraordinary =
    valence != 6 interior, != 4 boundary); closer points are skipped.
One check per vertex and per evaluated point.  Prints per-mesh results, the
worst errors, and finally the line "N passed, M failed".  Exit status is 0
only if M == 0 and N > 0.
"""

import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
LIMIT_TOL = 1e-12
EVAL_TOL = 1e-9
EXCL = 2.0 ** -8
CORNERS = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))


# ---------------------------------------------------------------- mesh helpers

def read_obj(path):
    """Minimal OBJ reader matching osd_ref: returns (verts, faces) with
    0-based triangle faces."""
    verts, faces = [], []
    with open(path) as f:
        for ln, line in enumerate(f, 1):
            line = line.split("#", 1)[0]
            t = line.split()
            if not t:
                continue
            if t[0] == "v":
                verts.append(tuple(float(x) for x in t[1:4]))
            elif t[0] == "f":
                idx = []
                for tok in t[1:]:
                    k = int(tok.split("/")[0])
                    idx.append(k - 1 if k > 0 else len(verts) + k)
                if len(idx) != 3:
                    raise ValueError("%s:%d: not a triangle" % (path, ln))
                faces.append(tuple(idx))
    return verts, faces


def topology(mesh):
    """Per vertex: (valence = number of incident edges, number of faces, on boundary)."""
    verts, faces = mesh
    ecount = {}
    nf = [0] * len(verts)
    for f in faces:
        for k in range(3):
            a, b = f[k], f[(k + 1) % 3]
            e = (min(a, b), max(a, b))
            ecount[e] = ecount.get(e, 0) + 1
            nf[f[k]] += 1
    val = [0] * len(verts)
    bnd = [False] * len(verts)
    for (a, b), c in ecount.items():
        val[a] += 1
        val[b] += 1
        if c == 1:
            bnd[a] = bnd[b] = True
    nonmanifold = any(c > 2 for c in ecount.values())
    return val, nf, bnd, nonmanifold


def extraordinary_flags(mesh):
    val, _, bnd, _ = topology(mesh)
    return [val[i] != (4 if bnd[i] else 6) for i in range(len(val))]


def in_scope(mesh):
    """(ok, reason): closed, or every boundary vertex has exactly 3 faces."""
    val, nf, bnd, nonmanifold = topology(mesh)
    if nonmanifold:
        return False, "non-manifold edge"
    for i in range(len(val)):
        if nf[i] == 0:
            continue
        if bnd[i] and nf[i] != 3:
            return False, "boundary vertex %d has %d faces" % (i, nf[i])
    return True, ""


def ev_distance(face, u, v, evflag):
    """(u,v) distance from the nearest extraordinary corner of face (inf if none)."""
    d = math.inf
    for k in range(3):
        if evflag[face[k]]:
            cu, cv = CORNERS[k]
            d = min(d, math.hypot(u - cu, v - cv))
    return d


def read_points(path):
    pts = []
    with open(path) as f:
        for line in f:
            t = line.split("#", 1)[0].split()
            if t:
                pts.append((int(t[0]), float(t[1]), float(t[2])))
    return pts


# ---------------------------------------------------------------- output parsers

class ParseError(Exception):
    pass


def parse_limit_lines(text, ncols, who):
    """Return {index: (x, y, z)} from lines "i x y z ..."."""
    out = {}
    for n, line in enumerate(text.splitlines(), 1):
        t = line.split()
        if not t:
            continue
        if len(t) < 1 + ncols:
            raise ParseError("%s limit output line %d: too few columns: %r" % (who, n, line[:120]))
        try:
            i = int(t[0])
            xyz = tuple(float(x) for x in t[1:4])
        except ValueError:
            raise ParseError("%s limit output line %d: not numeric: %r" % (who, n, line[:120]))
        if i in out:
            raise ParseError("%s limit output: vertex %d printed twice" % (who, i))
        out[i] = xyz
    return out


def parse_eval_lines(text, who):
    """Return list of (face, u, v, [9 floats]) from eval output."""
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        t = line.split()
        if not t:
            continue
        if len(t) < 12:
            raise ParseError("%s eval output line %d: expected 12 columns: %r" % (who, n, line[:120]))
        try:
            out.append((int(t[0]), float(t[1]), float(t[2]), [float(x) for x in t[3:12]]))
        except ValueError:
            raise ParseError("%s eval output line %d: not numeric: %r" % (who, n, line[:120]))
    return out


# ---------------------------------------------------------------- running

def run(cmd, timeout):
    """Run cmd; return (stdout, error message or None)."""
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True, timeout=timeout)
    except FileNotFoundError:
        return "", "not found: %s" % cmd[0]
    except PermissionError:
        return "", "not executable: %s" % cmd[0]
    except subprocess.TimeoutExpired:
        return "", "timed out after %ss: %s" % (timeout, " ".join(cmd))
    if p.returncode != 0:
        tail = p.stderr.strip().splitlines()[-3:]
        return p.stdout, "exit status %d: %s%s" % (p.returncode, " ".join(cmd),
                                                    ("\n      " + "\n      ".join(tail)) if tail else "")
    return p.stdout, None


def bad(x):
    return not math.isfinite(x)


class Stats:
    def __init__(self):
        self.passed = 0
        self.failed = 0
        self.skipped = 0
        self.worst = {"limit": [], "eval": []}  # (excess ratio, err, description)
        self.maxerr = {"limit": 0.0, "eval": 0.0}

    def record(self, err, tol, desc):
        kind = "limit" if tol == LIMIT_TOL else "eval"
        self.maxerr[kind] = max(self.maxerr[kind], err)
        w = self.worst[kind]
        w.append((err / tol if math.isfinite(err) else math.inf, err, desc))
        if len(w) > 2000:
            w.sort(key=lambda x: -x[0])
            del w[200:]


def compare_mesh(name, obj, pts_path, osd, soap, timeout, st):
    """Compare one mesh; returns (passed, failed, skipped, notes)."""
    p0, f0, s0 = st.passed, st.failed, st.skipped
    notes = []
    mesh = read_obj(obj)
    nv = len(mesh[0])
    evflag = extraordinary_flags(mesh)

    # ---- vertex limits
    ref_txt, err = run([osd, "limit", obj], timeout)
    if err:
        raise RuntimeError("osd_ref failed: " + err)
    ref = parse_limit_lines(ref_txt, 3, "osd_ref")
    got_txt, err = run([soap, "limit", obj], timeout)
    got = {}
    if err:
        notes.append("soapfilm limit: " + err)
    else:
        try:
            got = parse_limit_lines(got_txt, 3, "soapfilm")
        except ParseError as e:
            notes.append(str(e))
    for i in range(nv):
        if i not in ref:
            raise RuntimeError("osd_ref limit output lacks vertex %d" % i)
        if i not in got:
            st.failed += 1
            st.record(math.inf, LIMIT_TOL, "%s limit v%d: missing" % (name, i))
            continue
        e = max(abs(a - b) for a, b in zip(ref[i], got[i]))
        if any(bad(x) for x in got[i]):
            e = math.inf
        st.record(e, LIMIT_TOL, "%s limit v%d: osd %r soapfilm %r" % (name, i, ref[i], got[i]))
        if e <= LIMIT_TOL:
            st.passed += 1
        else:
            st.failed += 1
    extra = sorted(set(got) - set(range(nv)))
    if extra:
        notes.append("soapfilm limit printed %d unexpected indices (e.g. %d)" % (len(extra), extra[0]))

    # ---- evaluation points
    if pts_path and os.path.exists(pts_path):
        pts = read_points(pts_path)
        ref_txt, err = run([osd, "eval", obj, pts_path], timeout)
        if err:
            raise RuntimeError("osd_ref failed: " + err)
        ref = parse_eval_lines(ref_txt, "osd_ref")
        if len(ref) != len(pts):
            raise RuntimeError("osd_ref eval printed %d lines for %d points" % (len(ref), len(pts)))
        got_txt, err = run([soap, "eval", obj, "--points", pts_path], timeout)
        got = []
        if err:
            notes.append("soapfilm eval: " + err)
        else:
            try:
                got = parse_eval_lines(got_txt, "soapfilm")
            except ParseError as e:
                notes.append(str(e))
                got = []
            if got and len(got) != len(pts):
                notes.append("soapfilm eval printed %d lines for %d points" % (len(got), len(pts)))
        for k, (fi, u, v) in enumerate(pts):
            if ev_distance(mesh[1][fi], u, v, evflag) <= EXCL:
                st.skipped += 1
                continue
            where = "%s eval #%d (face %d u %r v %r)" % (name, k, fi, u, v)
            if k >= len(got):
                st.failed += 1
                st.record(math.inf, EVAL_TOL, where + ": missing")
                continue
            gf, gu, gv, gvals = got[k]
            if gf != fi or abs(gu - u) > 1e-12 or abs(gv - v) > 1e-12:
                st.failed += 1
                st.record(math.inf, EVAL_TOL, where + ": soapfilm line echoes %d %r %r" % (gf, gu, gv))
                continue
            rvals = ref[k][3]
            errs = [abs(a - b) for a, b in zip(rvals, gvals)]
            if any(bad(x) for x in gvals):
                errs = [math.inf]
            e = max(errs)
            j = errs.index(e)
            comp = ["px", "py", "pz", "du.x", "du.y", "du.z", "dv.x", "dv.y", "dv.z"][j] if len(errs) == 9 else "nan"
            st.record(e, EVAL_TOL, "%s: worst %s osd %r soapfilm %r" % (
                where, comp, rvals[j] if len(errs) == 9 else None, gvals[j] if len(errs) == 9 else None))
            if e <= EVAL_TOL:
                st.passed += 1
            else:
                st.failed += 1
    else:
        notes.append("no points file")
    return st.passed - p0, st.failed - f0, st.skipped - s0, notes


def main(argv):
    args = argv[1:]
    opts = {"--osd": os.path.join(HERE, "build", "osd_ref"), "--meshes": None,
            "--timeout": "300", "--show": "6"}
    flags = set()
    pos = []
    i = 0
    while i < len(args):
        a = args[i]
        if a in ("-h", "--help"):
            print(__doc__)
            return 0
        if a in opts:
            if i + 1 >= len(args):
                print("compare.py: %s needs a value" % a, file=sys.stderr)
                return 2
            opts[a] = args[i + 1]
            i += 2
        elif a in ("--keep", "--all"):
            flags.add(a)
            i += 1
        else:
            pos.append(a)
            i += 1
    soap = pos[0] if pos else "target/release/soapfilm"
    if os.sep in soap or os.path.exists(soap):
        soap = os.path.abspath(soap)
    else:
        soap = shutil.which(soap) or soap
    if not (os.path.isfile(soap) and os.access(soap, os.X_OK)):
        print("compare.py: soapfilm binary not found or not executable: %s" % soap, file=sys.stderr)
        print("0 passed, 1 failed")
        return 2
    osd = os.path.abspath(opts["--osd"])
    timeout = float(opts["--timeout"])
    if not os.path.exists(osd):
        print("compare.py: osd_ref not found at %s (run build.sh)" % osd, file=sys.stderr)
        print("0 passed, 1 failed")
        return 2

    mdir = opts["--meshes"]
    tmp = None
    if mdir is None:
        tmp = tempfile.mkdtemp(prefix="soapfilm_osd_")
        mdir = tmp
        subprocess.run([sys.executable, os.path.join(HERE, "gen_meshes.py"), mdir],
                       check=True, stdout=subprocess.DEVNULL)
    names = sorted(n[:-4] for n in os.listdir(mdir) if n.endswith(".obj"))
    if not names:
        print("compare.py: no .obj meshes in %s" % mdir, file=sys.stderr)

    st = Stats()
    print("soapfilm: %s\nosd_ref:  %s\nmeshes:   %s (%d)" % (soap, osd, mdir, len(names)))
    hard_errors = 0
    for name in names:
        obj = os.path.join(mdir, name + ".obj")
        ok, why = in_scope(read_obj(obj))
        if not ok and "--all" not in flags:
            print("%-24s SKIP (outside acceptance scope: %s)" % (name, why))
            continue
        try:
            p, f, s, notes = compare_mesh(name, obj, os.path.join(mdir, name + ".pts"),
                                          osd, soap, timeout, st)
        except (RuntimeError, ValueError, ParseError) as e:
            hard_errors += 1
            st.failed += 1
            print("%-24s ERROR %s" % (name, e))
            continue
        print("%-24s %6d passed %6d failed %6d skipped%s" % (name, p, f, s, "" if f == 0 else "  <-- FAIL"))
        for n in notes:
            print("    note: " + n)

    for kind, tol in (("limit", LIMIT_TOL), ("eval", EVAL_TOL)):
        w = sorted(st.worst[kind], key=lambda x: -x[0])
        print("max %s error %.3e (tolerance %g)" % (kind, st.maxerr[kind], tol))
        for ratio, err, desc in w[:int(opts["--show"])]:
            if err > 0:
                print("  %9.3g x tol  err %.3e  %s" % (ratio, err, desc))
    print("skipped %d evaluation points within 2^-8 of an extraordinary vertex" % st.skipped)
    if tmp and "--keep" in flags:
        print("meshes kept in %s" % tmp)
    elif tmp:
        for n in os.listdir(tmp):
            os.unlink(os.path.join(tmp, n))
        os.rmdir(tmp)
    print("%d passed, %d failed" % (st.passed, st.failed))
    return 0 if st.failed == 0 and st.passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
