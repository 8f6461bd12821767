#!/usr/bin/env python3
"""Stand-in for the soapfilm CLI, backed by osd_ref, to test compare.py.

    fake_soapfilm.py limit MESH.obj             -> "i x y z nx ny nz"
    fake_soapfilm.py eval MESH.obj --points P   -> "face u v px .. tz"

Environment: FAKE_SOAPFILM_NOISE=eps adds eps to every x coordinate /
position x, FAKE_SOAPFILM_DROP=1 drops the last output line,
FAKE_SOAPFILM_FAIL=1 exits with status 3 (negative tests of compare.py).
"""
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
osd = os.environ.get("OSD_REF", os.path.join(here, "build", "osd_ref"))
a = sys.argv[1:]
if os.environ.get("FAKE_SOAPFILM_FAIL"):
    sys.stderr.write("fake failure\n")
    sys.exit(3)
noise = float(os.environ.get("FAKE_SOAPFILM_NOISE", "0"))
if a[:1] == ["limit"] and len(a) == 2:
    out = subprocess.run([osd, "limit", a[1]], check=True, stdout=subprocess.PIPE,
                         universal_newlines=True).stdout.splitlines()
    out = ["%s %r %s %s 0 0 1" % (t[0], float(t[1]) + noise, t[2], t[3])
           for t in (l.split() for l in out)]
elif a[:1] == ["eval"] and len(a) == 4 and a[2] == "--points":
    out = subprocess.run([osd, "eval", a[1], a[3]], check=True, stdout=subprocess.PIPE,
                         universal_newlines=True).stdout.splitlines()
    out = [" ".join(t[:3] + [repr(float(t[3]) + noise)] + t[4:])
           for t in (l.split() for l in out)]
else:
    sys.stderr.write("usage: fake_soapfilm.py limit MESH | eval MESH --points P\n")
    sys.exit(2)
if os.environ.get("FAKE_SOAPFILM_DROP"):
    out = out[:-1]
print("\n".join(out))
