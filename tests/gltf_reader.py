#!/usr/bin/env python3
"""A second, independent glTF 2.0 reader (standard library only) for soapfilm's tests.

Reads a .glb (or a .gltf with its buffers), checks the container, the accessors' ranges,
the declared POSITION min/max against the data and the normals' lengths, and prints one
JSON object: per mesh and primitive the mode and counts, the computed min/max, and an
FNV-1a hash of the positions (each coordinate widened to a float64, little-endian bits,
as soapfilm's `positions_hash`), plus the control mesh's tags from its extras.
Exits 1 with one line on stderr on the first inconsistency.

    python3 tests/gltf_reader.py FILE.glb
"""

import json
import math
import os
import struct
import sys
import urllib.parse

COMPONENTS = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2),
              5125: ("I", 4), 5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Bad(Exception):
    pass


def load(path):
    with open(path, "rb") as f:
        data = f.read()
    blob = None
    if data[:4] == b"glTF":
        if len(data) < 20:
            raise Bad("GLB header truncated")
        magic, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise Bad(f"GLB version {version}")
        if length != len(data):
            raise Bad(f"GLB declares {length} bytes, the file has {len(data)}")
        off = 12
        chunks = []
        while off < len(data):
            if off + 8 > len(data):
                raise Bad("chunk header truncated")
            clen, ctype = struct.unpack_from("<I4s", data, off)
            if clen % 4:
                raise Bad("chunk length not a multiple of 4")
            if off + 8 + clen > len(data):
                raise Bad("chunk truncated")
            chunks.append((ctype, data[off + 8:off + 8 + clen]))
            off += 8 + clen
        if not chunks or chunks[0][0] != b"JSON":
            raise Bad("first chunk is not JSON")
        doc = json.loads(chunks[0][1].decode("utf-8"))
        if len(chunks) > 1 and chunks[1][0] == b"BIN\0":
            blob = chunks[1][1]
    else:
        doc = json.loads(data.decode("utf-8"))
    buffers = []
    for i, b in enumerate(doc.get("buffers", [])):
        if "uri" in b:
            uri = b["uri"]
            if uri.startswith("data:"):
                raise Bad("data URIs are not handled by this reader")
            with open(os.path.join(os.path.dirname(path), urllib.parse.unquote(uri)), "rb") as f:
                raw = f.read()
        else:
            if blob is None:
                raise Bad(f"buffer {i} refers to a missing BIN chunk")
            raw = blob
        if len(raw) < b["byteLength"]:
            raise Bad(f"buffer {i} holds {len(raw)} bytes, declares {b['byteLength']}")
        buffers.append(raw[:b["byteLength"]])
    return doc, buffers


def read_accessor(doc, buffers, index):
    a = doc["accessors"][index]
    if "sparse" in a:
        raise Bad(f"accessor {index}: sparse accessors are not handled by this reader")
    fmt, size = COMPONENTS[a["componentType"]]
    width = WIDTH[a["type"]]
    count = a["count"]
    view = doc["bufferViews"][a["bufferView"]]
    buf = buffers[view["buffer"]]
    vstart = view.get("byteOffset", 0)
    vlen = view["byteLength"]
    if vstart + vlen > len(buf):
        raise Bad(f"buffer view {a['bufferView']} runs past its buffer")
    stride = view.get("byteStride", size * width)
    start = vstart + a.get("byteOffset", 0)
    if start + stride * (count - 1) + size * width > vstart + vlen:
        raise Bad(f"accessor {index} runs past its buffer view")
    if start % size:
        raise Bad(f"accessor {index} is not aligned")
    out = []
    for k in range(count):
        out.append(struct.unpack_from("<" + fmt * width, buf, start + k * stride))
    return a, out


def fnv1a(values):
    h = 0xCBF29CE484222325
    for x in values:
        for b in struct.pack("<d", x):
            h ^= b
            h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def main(path):
    doc, buffers = load(path)
    meshes = []
    control = None
    for mi, mesh in enumerate(doc.get("meshes", [])):
        extras = mesh.get("extras", {}).get("soapfilm", {})
        prims = []
        for pi, prim in enumerate(mesh["primitives"]):
            where = f"mesh {mi} primitive {pi}"
            acc, pos = read_accessor(doc, buffers, prim["attributes"]["POSITION"])
            lo = [min(p[d] for p in pos) for d in range(3)]
            hi = [max(p[d] for p in pos) for d in range(3)]
            if acc.get("min") != lo or acc.get("max") != hi:
                raise Bad(f"{where}: POSITION min/max {acc.get('min')}/{acc.get('max')} "
                          f"but the data has {lo}/{hi}")
            if "NORMAL" in prim["attributes"]:
                _, nrm = read_accessor(doc, buffers, prim["attributes"]["NORMAL"])
                for k, n in enumerate(nrm):
                    if abs(math.sqrt(sum(c * c for c in n)) - 1.0) > 1e-6:
                        raise Bad(f"{where}: normal {k} is not unit length")
            mode = prim.get("mode", 4)
            if "indices" in prim:
                _, idx = read_accessor(doc, buffers, prim["indices"])
                idx = [i[0] for i in idx]
            else:
                idx = list(range(len(pos)))
            if any(i >= len(pos) for i in idx):
                raise Bad(f"{where}: an index is out of range")
            per = {4: 3, 1: 2}.get(mode)
            if per and len(idx) % per:
                raise Bad(f"{where}: {len(idx)} indices for mode {mode}")
            prims.append({
                "mode": mode,
                "vertices": len(pos),
                "indices": len(idx),
                "min": lo,
                "max": hi,
                "positions_hash": fnv1a([c for p in pos for c in p]),
            })
            if extras.get("role") == "control mesh" and mode == 4 and control is None:
                control = {
                    "vertices": len(pos),
                    "faces": len(idx) // 3,
                    "positions_hash": prims[-1]["positions_hash"],
                    "corners": extras.get("corners", []),
                    "creases": extras.get("creases", []),
                }
        meshes.append({"name": mesh.get("name"), "primitives": prims})
    print(json.dumps({"generator": doc["asset"].get("generator"), "meshes": meshes,
                      "control_mesh": control}, sort_keys=True))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        sys.exit(2)
    try:
        main(sys.argv[1])
    except (Bad, OSError, ValueError, KeyError, struct.error) as e:
        print(f"{sys.argv[1]}: {e}", file=sys.stderr)
        sys.exit(1)
