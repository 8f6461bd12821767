// osd_ref: independent OpenSubdiv 3.5 reference for soapfilm's Loop evaluator.
//
//   osd_ref [--level N] [--endcap gregory|bspline|linear] limit MESH.obj
//       -> one line per control vertex: "i x y z"  (exact Loop vertex limit
//          positions, Far::PrimvarRefiner::Limit on the unrefined base level)
//   osd_ref [--level N] [--endcap ...] eval MESH.obj POINTS.txt
//       POINTS lines: "face u v" (0-based face in file order, (0,0)=first
//       vertex of the face, (1,0)=second, (0,1)=third)
//       -> "face u v px py pz sx sy sz tx ty tz" (position, dP/du, dP/dv)
//   osd_ref [--level N] info MESH.obj
//       -> patch table statistics (for debugging)
//   osd_ref dyadic MESH.obj L
//       -> "face u v x y z": exact limit positions of the level-L uniformly
//          refined vertices with their base-face parameters (self-check)
//   osd_ref [--level N] [--endcap ...] bench MESH.obj POINTS.txt [REPS]
//       -> timing of CPU evaluation (per point: PatchMap::FindPatch +
//          PatchTable::EvaluateBasis + combining the patch's points into
//          position, dP/du, dP/dv) over all points, REPS times (default 5);
//          the one-off refiner / patch table / patch map construction is timed
//          separately (see tests/opensubdiv/bench.sh)
//
// Scheme: Sdc::SCHEME_LOOP, VTX_BOUNDARY_EDGE_ONLY.  Everything in double
// precision (PrimvarRefinerReal<double>, double local-point stencils,
// PatchTable::EvaluateBasis<double>).  Default isolation level 10 (the
// maximum documented by Far::PatchTableFactory::Options).

#include <opensubdiv/version.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/patchTable.h>
#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/stencilTable.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace OpenSubdiv;

struct Vertex {
    double p[3];
    Vertex() { Clear(); }
    Vertex(double x, double y, double z) { p[0] = x; p[1] = y; p[2] = z; }
    void Clear(void * = 0) { p[0] = p[1] = p[2] = 0.0; }
    void AddWithWeight(Vertex const &s, double w) {
        p[0] += w * s.p[0]; p[1] += w * s.p[1]; p[2] += w * s.p[2];
    }
};

struct Mesh {
    std::vector<Vertex> verts;
    std::vector<int> faceVerts;  // 3 per face, 0-based
    int numFaces() const { return (int)faceVerts.size() / 3; }
};

static void die(const char *msg, const std::string &extra = "") {
    std::fprintf(stderr, "osd_ref: %s%s\n", msg, extra.c_str());
    std::exit(2);
}

static Mesh readObj(const char *path) {
    std::ifstream in(path);
    if (!in) die("cannot open ", path);
    Mesh m;
    std::string line;
    int lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        std::size_t h = line.find('#');
        if (h != std::string::npos) line.erase(h);
        std::istringstream ss(line);
        std::string tag;
        if (!(ss >> tag)) continue;
        if (tag == "v") {
            double x, y, z;
            if (!(ss >> x >> y >> z)) die("bad vertex line ", std::to_string(lineNo));
            m.verts.push_back(Vertex(x, y, z));
        } else if (tag == "f") {
            std::vector<int> idx;
            std::string tok;
            while (ss >> tok) {
                // accept "a", "a/b", "a//c", "a/b/c": take the first field
                std::string first = tok.substr(0, tok.find('/'));
                char *end = 0;
                long k = std::strtol(first.c_str(), &end, 10);
                if (first.empty() || *end != '\0' || k == 0)
                    die("bad face index on line ", std::to_string(lineNo));
                long i = k > 0 ? k - 1 : (long)m.verts.size() + k;  // negative = relative
                if (i < 0) die("face index out of range on line ", std::to_string(lineNo));
                idx.push_back((int)i);
            }
            if (idx.size() != 3) die("only triangles are supported, line ", std::to_string(lineNo));
            for (int i : idx) m.faceVerts.push_back(i);
        }
        // all other lines (vn, vt, o, g, s, usemtl, ...) are ignored
    }
    for (int i : m.faceVerts)
        if (i >= (int)m.verts.size()) die("face index out of range in ", path);
    if (m.faceVerts.empty()) die("no faces in ", path);
    return m;
}

static Far::TopologyRefiner *makeRefiner(Mesh const &m) {
    typedef Far::TopologyDescriptor Descriptor;
    Sdc::SchemeType type = Sdc::SCHEME_LOOP;
    Sdc::Options sdcOptions;
    sdcOptions.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
    sdcOptions.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);  // irrelevant

    std::vector<int> vertsPerFace(m.numFaces(), 3);
    Descriptor desc;
    desc.numVertices = (int)m.verts.size();
    desc.numFaces = m.numFaces();
    desc.numVertsPerFace = vertsPerFace.data();
    desc.vertIndicesPerFace = m.faceVerts.data();

    Far::TopologyRefinerFactory<Descriptor>::Options opts(type, sdcOptions);
    opts.validateFullTopology = true;
    Far::TopologyRefiner *r = Far::TopologyRefinerFactory<Descriptor>::Create(desc, opts);
    if (!r) die("TopologyRefinerFactory failed (non-manifold or invalid mesh?)");
    return r;
}

static void cmdLimit(Mesh const &m) {
    Far::TopologyRefiner *refiner = makeRefiner(m);
    // No refinement: the base level is the finest level, so Limit() applies the
    // exact Loop limit masks to the control points themselves.
    std::vector<Vertex> dst(m.verts.size());
    Far::PrimvarRefinerReal<double> primvar(*refiner);
    primvar.Limit(m.verts, dst);
    for (std::size_t i = 0; i < dst.size(); ++i)
        std::printf("%zu %.17g %.17g %.17g\n", i, dst[i].p[0], dst[i].p[1], dst[i].p[2]);
    delete refiner;
}

struct Evaluator {
    Far::TopologyRefiner *refiner = 0;
    Far::PatchTable *table = 0;
    Far::PatchMap *map = 0;
    std::vector<Vertex> points;  // all refined levels + local points

    Evaluator(Mesh const &m, int level, Far::PatchTableFactory::Options::EndCapType endcap) {
        refiner = makeRefiner(m);
        Far::PatchTableFactory::Options popts(level);
        popts.SetEndCapType(endcap);
        popts.SetPatchPrecision<double>();
        popts.generateVaryingTables = false;
        popts.generateVaryingLocalPoints = false;
        refiner->RefineAdaptive(popts.GetRefineAdaptiveOptions());
        table = Far::PatchTableFactory::Create(*refiner, popts);
        if (!table) die("PatchTableFactory failed");

        int nRef = refiner->GetNumVerticesTotal();
        int nLocal = table->GetNumLocalPoints();
        points.resize(nRef + nLocal);
        for (std::size_t i = 0; i < m.verts.size(); ++i) points[i] = m.verts[i];
        Far::PrimvarRefinerReal<double> primvar(*refiner);
        Vertex *src = points.data();
        for (int l = 1; l <= refiner->GetMaxLevel(); ++l) {
            Vertex *dst = src + refiner->GetLevel(l - 1).GetNumVertices();
            primvar.Interpolate(l, src, dst);
            src = dst;
        }
        if (nLocal) {
            if (!table->LocalPointStencilPrecisionMatchesType<double>())
                die("local point stencils are not double precision");
            Far::StencilTableReal<double> const *st = table->GetLocalPointStencilTable<double>();
            st->UpdateValues(points.data(), points.data() + nRef);
        }
        map = new Far::PatchMap(*table);
    }
    ~Evaluator() { delete map; delete table; delete refiner; }

    bool eval(int face, double u, double v, double P[3], double Du[3], double Dv[3]) const {
        Far::PatchMap::Handle const *h = map->FindPatch(face, u, v);
        if (!h) return false;
        double wP[20], wDu[20], wDv[20];
        table->EvaluateBasis(*h, u, v, wP, wDu, wDv);
        Far::ConstIndexArray cvs = table->GetPatchVertices(*h);
        for (int k = 0; k < 3; ++k) P[k] = Du[k] = Dv[k] = 0.0;
        for (int i = 0; i < cvs.size(); ++i) {
            Vertex const &c = points[cvs[i]];
            for (int k = 0; k < 3; ++k) {
                P[k] += wP[i] * c.p[k];
                Du[k] += wDu[i] * c.p[k];
                Dv[k] += wDv[i] * c.p[k];
            }
        }
        return true;
    }
};

static void cmdEval(Mesh const &m, const char *pointsPath, int level,
                    Far::PatchTableFactory::Options::EndCapType endcap) {
    Evaluator ev(m, level, endcap);
    std::ifstream in(pointsPath);
    if (!in) die("cannot open ", pointsPath);
    std::string line;
    int lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        std::size_t h = line.find('#');
        if (h != std::string::npos) line.erase(h);
        std::istringstream ss(line);
        long face;
        double u, v;
        if (!(ss >> face)) continue;  // blank line
        if (!(ss >> u >> v)) die("bad points line ", std::to_string(lineNo));
        if (face < 0 || face >= m.numFaces()) die("face out of range on points line ", std::to_string(lineNo));
        double P[3], Du[3], Dv[3];
        if (!ev.eval((int)face, u, v, P, Du, Dv))
            die("no patch found for points line ", std::to_string(lineNo));
        std::printf("%ld %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                    face, u, v, P[0], P[1], P[2], Du[0], Du[1], Du[2], Dv[0], Dv[1], Dv[2]);
    }
}

static void cmdInfo(Mesh const &m, int level, Far::PatchTableFactory::Options::EndCapType endcap) {
    Evaluator ev(m, level, endcap);
    std::printf("base vertices %zu faces %d\n", m.verts.size(), m.numFaces());
    std::printf("max level %d, refined vertices %d, local points %d\n",
                ev.refiner->GetMaxLevel(), ev.refiner->GetNumVerticesTotal(),
                ev.table->GetNumLocalPoints());
    for (int a = 0; a < ev.table->GetNumPatchArrays(); ++a) {
        Far::PatchDescriptor d = ev.table->GetPatchArrayDescriptor(a);
        int nReg = 0, maxDepth = 0;
        Far::PatchParamTable const &pp = ev.table->GetPatchParamTable();
        (void)pp;
        for (int p = 0; p < ev.table->GetNumPatches(a); ++p) {
            Far::PatchParam prm = ev.table->GetPatchParam(a, p);
            nReg += prm.IsRegular();
            if (prm.GetDepth() > maxDepth) maxDepth = prm.GetDepth();
        }
        std::printf("array %d: type %d (%d cvs), %d patches, %d flagged regular, max depth %d\n",
                    a, (int)d.GetType(), d.GetNumControlVertices(), ev.table->GetNumPatches(a),
                    nReg, maxDepth);
    }
}

// dyadic: independent check of the patch evaluation.  Uniformly refine to
// level L, take exact vertex limit positions (PrimvarRefiner::Limit on the
// last level), and print for every base face and every level-L vertex lying
// in it "face u v x y z", where (u,v) is obtained by tracking parent
// vertices/edges down the hierarchy (vertex child keeps its parameter, edge
// child gets the mean of the edge's endpoints).  These must equal
// "eval face u v" wherever the level-L vertex is regular.
static void cmdDyadic(Mesh const &m, int L) {
    Far::TopologyRefiner *refiner = makeRefiner(m);
    Far::TopologyRefiner::UniformOptions uo(L);
    uo.fullTopologyInLastLevel = true;
    refiner->RefineUniform(uo);
    std::vector<std::vector<Vertex> > lv(L + 1);
    lv[0] = m.verts;
    Far::PrimvarRefinerReal<double> primvar(*refiner);
    for (int l = 1; l <= L; ++l) {
        lv[l].resize(refiner->GetLevel(l).GetNumVertices());
        primvar.Interpolate(l, lv[l - 1], lv[l]);
    }
    std::vector<Vertex> lim(lv[L].size());
    primvar.Limit(lv[L], lim);
    for (int f = 0; f < m.numFaces(); ++f) {
        std::vector<int> faces(1, f);
        std::vector<std::pair<double, double> > par;  // per-vertex params at current level
        std::vector<char> has;
        par.assign(refiner->GetLevel(0).GetNumVertices(), std::make_pair(0.0, 0.0));
        has.assign(par.size(), 0);
        Far::ConstIndexArray fv = refiner->GetLevel(0).GetFaceVertices(f);
        par[fv[0]] = std::make_pair(0.0, 0.0);
        par[fv[1]] = std::make_pair(1.0, 0.0);
        par[fv[2]] = std::make_pair(0.0, 1.0);
        has[fv[0]] = has[fv[1]] = has[fv[2]] = 1;
        for (int l = 0; l < L; ++l) {
            Far::TopologyLevel const &tl = refiner->GetLevel(l);
            int nc = refiner->GetLevel(l + 1).GetNumVertices();
            std::vector<std::pair<double, double> > cpar(nc);
            std::vector<char> chas(nc, 0);
            std::vector<int> cfaces;
            for (int pf : faces) {
                Far::ConstIndexArray pv = tl.GetFaceVertices(pf);
                Far::ConstIndexArray pe = tl.GetFaceEdges(pf);
                for (int k = 0; k < 3; ++k) {
                    int c = tl.GetVertexChildVertex(pv[k]);
                    cpar[c] = par[pv[k]]; chas[c] = 1;
                    Far::ConstIndexArray ev = tl.GetEdgeVertices(pe[k]);
                    int ce = tl.GetEdgeChildVertex(pe[k]);
                    if (!has[ev[0]] || !has[ev[1]]) die("dyadic: bad hierarchy");
                    cpar[ce] = std::make_pair(0.5 * (par[ev[0]].first + par[ev[1]].first),
                                              0.5 * (par[ev[0]].second + par[ev[1]].second));
                    chas[ce] = 1;
                }
                Far::ConstIndexArray cf = tl.GetFaceChildFaces(pf);
                for (int i = 0; i < cf.size(); ++i) cfaces.push_back(cf[i]);
            }
            faces.swap(cfaces);
            par.swap(cpar);
            has.swap(chas);
        }
        for (std::size_t i = 0; i < par.size(); ++i) {
            if (!has[i]) continue;
            std::printf("%d %.17g %.17g %.17g %.17g %.17g\n", f, par[i].first, par[i].second,
                        lim[i].p[0], lim[i].p[1], lim[i].p[2]);
        }
    }
    delete refiner;
}

// bench: throughput of OpenSubdiv's CPU evaluation at fixed points, for
// comparison with soapfilm's `cargo bench -p soapfilm-tests --bench evaluation`
// (tests/opensubdiv/bench.sh runs both on the same mesh and points).
struct FacePoint { int face; double u, v; };

static std::vector<FacePoint> readPoints(const char *path, int numFaces) {
    std::ifstream in(path);
    if (!in) die("cannot open ", path);
    std::vector<FacePoint> pts;
    std::string line;
    int lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        std::size_t h = line.find('#');
        if (h != std::string::npos) line.erase(h);
        std::istringstream ss(line);
        long face;
        double u, v;
        if (!(ss >> face)) continue;
        if (!(ss >> u >> v)) die("bad points line ", std::to_string(lineNo));
        if (face < 0 || face >= numFaces) die("face out of range on points line ", std::to_string(lineNo));
        FacePoint p = {(int)face, u, v};
        pts.push_back(p);
    }
    if (pts.empty()) die("no points in ", path);
    return pts;
}

static double seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

static void cmdBench(Mesh const &m, const char *pointsPath, int reps, int level,
                     Far::PatchTableFactory::Options::EndCapType endcap) {
    typedef std::chrono::steady_clock Clock;
    if (reps < 1) reps = 1;
    std::vector<FacePoint> pts = readPoints(pointsPath, m.numFaces());
    const std::size_t np = pts.size();

    // One-off construction (refiner, adaptive refinement, patch table, refined
    // and local point values, patch map), timed a few times, best kept.
    double build = 1e300;
    Evaluator *ev = 0;
    for (int r = 0; r < std::min(reps, 3); ++r) {
        delete ev;
        Clock::time_point t0 = Clock::now();
        ev = new Evaluator(m, level, endcap);
        build = std::min(build, seconds(t0, Clock::now()));
    }

    std::vector<double> times;
    double checksum = 0.0;
    for (int r = 0; r < reps; ++r) {
        double s = 0.0;
        Clock::time_point t0 = Clock::now();
        for (std::size_t i = 0; i < np; ++i) {
            double P[3], Du[3], Dv[3];
            if (!ev->eval(pts[i].face, pts[i].u, pts[i].v, P, Du, Dv))
                die("no patch found for point ", std::to_string(i));
            s += P[0] + Du[1] + Dv[2];
        }
        times.push_back(seconds(t0, Clock::now()));
        checksum = s;
    }
    std::sort(times.begin(), times.end());
    double best = times.front(), median = times[times.size() / 2];

    // The same with second derivatives (soapfilm always computes them).
    std::vector<double> times2;
    double checksum2 = 0.0;
    for (int r = 0; r < reps; ++r) {
        double s = 0.0;
        Clock::time_point t0 = Clock::now();
        for (std::size_t i = 0; i < np; ++i) {
            Far::PatchMap::Handle const *h = ev->map->FindPatch(pts[i].face, pts[i].u, pts[i].v);
            if (!h) die("no patch found for point ", std::to_string(i));
            double w[6][20];
            ev->table->EvaluateBasis(*h, pts[i].u, pts[i].v, w[0], w[1], w[2], w[3], w[4], w[5]);
            Far::ConstIndexArray cvs = ev->table->GetPatchVertices(*h);
            double acc[6][3] = {{0.0}};
            for (int j = 0; j < cvs.size(); ++j) {
                Vertex const &c = ev->points[cvs[j]];
                for (int k = 0; k < 6; ++k)
                    for (int d = 0; d < 3; ++d) acc[k][d] += w[k][j] * c.p[d];
            }
            s += acc[0][0] + acc[1][1] + acc[2][2] + acc[3][0] + acc[4][1] + acc[5][2];
        }
        times2.push_back(seconds(t0, Clock::now()));
        checksum2 = s;
    }
    std::sort(times2.begin(), times2.end());

    int nPatches = ev->table->GetNumPatchesTotal();
    std::printf("OpenSubdiv %d.%d.%d CPU evaluation (double, single thread, %d reps)\n",
                OPENSUBDIV_VERSION_MAJOR, OPENSUBDIV_VERSION_MINOR, OPENSUBDIV_VERSION_PATCH, reps);
    std::printf("mesh: %zu vertices, %d faces; isolation level %d, %s end caps\n",
                m.verts.size(), m.numFaces(), level,
                endcap == Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS ? "Gregory"
                : endcap == Far::PatchTableFactory::Options::ENDCAP_BSPLINE_BASIS ? "B-spline"
                : "linear");
    std::printf("patch table: %d patches, %d refined + %d local points\n", nPatches,
                ev->refiner->GetNumVerticesTotal(), ev->table->GetNumLocalPoints());
    std::printf("points: %zu\n\n", np);
    std::printf("%-34s %12s %12s %14s\n", "pass", "best", "median", "points/s (med)");
    double rate = np / median;
    char buf[64];
    if (rate >= 1e6) std::snprintf(buf, sizeof buf, "%.2f M/s", rate / 1e6);
    else std::snprintf(buf, sizeof buf, "%.1f k/s", rate / 1e3);
    std::printf("%-34s %9.2f ms %9.2f ms %14s\n", "FindPatch+EvaluateBasis+combine",
                best * 1e3, median * 1e3, buf);
    double median2 = times2[times2.size() / 2], rate2 = np / median2;
    if (rate2 >= 1e6) std::snprintf(buf, sizeof buf, "%.2f M/s", rate2 / 1e6);
    else std::snprintf(buf, sizeof buf, "%.1f k/s", rate2 / 1e3);
    std::printf("%-34s %9.2f ms %9.2f ms %14s\n", "  same, with 2nd derivatives",
                times2.front() * 1e3, median2 * 1e3, buf);
    std::printf("\none-off construction (refiner + adaptive refinement + patch table + "
                "point values + patch map): %.1f ms\n", build * 1e3);
    std::printf("checksums %.17g %.17g\n", checksum, checksum2);
    std::printf("summary: points=%zu osd_pts_per_s=%.0f osd2_pts_per_s=%.0f osd_build_s=%.6f\n",
                np, rate, rate2, build);
    delete ev;
}

static void usage() {
    std::fprintf(stderr,
        "usage: osd_ref [--level N] [--endcap gregory|bspline|linear] limit MESH.obj\n"
        "       osd_ref [--level N] [--endcap ...] eval MESH.obj POINTS.txt\n"
        "       osd_ref [--level N] [--endcap ...] info MESH.obj\n"
        "       osd_ref dyadic MESH.obj L    (self-check data, see source)\n"
        "       osd_ref [--level N] [--endcap ...] bench MESH.obj POINTS.txt [REPS]\n");
    std::exit(2);
}

int main(int argc, char **argv) {
    int level = 10;
    Far::PatchTableFactory::Options::EndCapType endcap =
        Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS;
    std::vector<std::string> args;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--level" && i + 1 < argc) {
            level = std::atoi(argv[++i]);
            if (level < 1 || level > 10) die("--level must be in 1..10");
        } else if (a == "--endcap" && i + 1 < argc) {
            std::string e = argv[++i];
            if (e == "gregory") endcap = Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS;
            else if (e == "bspline") endcap = Far::PatchTableFactory::Options::ENDCAP_BSPLINE_BASIS;
            else if (e == "linear") endcap = Far::PatchTableFactory::Options::ENDCAP_BILINEAR_BASIS;
            else usage();
        } else {
            args.push_back(a);
        }
    }
    if (args.size() < 2) usage();
    Mesh m = readObj(args[1].c_str());
    if (args[0] == "limit" && args.size() == 2) cmdLimit(m);
    else if (args[0] == "eval" && args.size() == 3) cmdEval(m, args[2].c_str(), level, endcap);
    else if (args[0] == "info" && args.size() == 2) cmdInfo(m, level, endcap);
    else if (args[0] == "dyadic" && args.size() == 3) cmdDyadic(m, std::atoi(args[2].c_str()));
    else if (args[0] == "bench" && (args.size() == 3 || args.size() == 4))
        cmdBench(m, args[2].c_str(), args.size() == 4 ? std::atoi(args[3].c_str()) : 5, level, endcap);
    else usage();
    return 0;
}
