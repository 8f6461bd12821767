//! Initial control meshes: a user's mesh as given, or one built from boundary loops (one
//! loop: a disk, two loops of any counts: an annulus, more: an outer loop around holes),
//! with corners where the boundary has kinks (of loops, and of a mesh's boundary loops).

use anyhow::{anyhow, bail, Result};
use soapfilm_core::boundary::crossing::vector_area;
use soapfilm_core::boundary::{
    annulus, annulus_plan, annulus_rings, annulus_size, disk, disk_sectors, disk_sectors_size,
    disk_size, linking_number, self_crossing, AnnulusPlan, LatticeDisk, SectorInterior,
};
use soapfilm_io::obj::{ObjFile, ObjMesh};

use crate::region;

/// Loops of more points than this are not checked for crossing themselves or each other:
/// the checks cost the product of the counts, about half a second at this size.
pub const MAX_CHECKED_POINTS: usize = 5_000;

/// How a corner was found (the summary's `corners`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CornerFrom {
    /// A `# corners:` line of the file.
    File,
    /// The boundary's control polygon turns there by this many degrees, more than the
    /// kink angle (`--kink`).
    Kink(f64),
    /// `--corner` on the command line.
    Option,
}

/// A corner of the initial mesh and how it was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoundCorner {
    /// The vertex (mesh numbering).
    pub vertex: u32,
    /// How it was found.
    pub from: CornerFrom,
}

/// A control mesh ready for tagging.
pub struct Initial {
    /// The mesh.
    pub mesh: ObjMesh,
    /// Corner vertices (mesh numbering).
    pub corners: Vec<u32>,
    /// The same corners, each once (by vertex) with how it was found: a `# corners:` line
    /// before a kink.
    pub found: Vec<FoundCorner>,
    /// Corner sector angles from the file (mesh numbering, radians).
    pub corner_angles: Vec<(u32, f64)>,
    /// The file asks for the flatness modification at concave corners.
    pub concave_flatness: bool,
    /// How the mesh was made, and why it has irregular interior vertices if it has
    /// (the summary's `initial_mesh`).
    pub made: String,
    /// Refined loops (a region's): each loop's first vertex and count as given, its first
    /// mesh vertex and the factor it was refined by; the vertices as given, and in the
    /// mesh ([`Initial::mesh_vertex`]).
    refined: Option<(Vec<[usize; 4]>, usize, usize)>,
}

impl Initial {
    /// The vertex of this mesh that vertex `v` of the mesh built on the loops as given
    /// is: `v` itself unless a region refined its loops, when point `k` of a loop refined
    /// `s`-fold is its mesh point `s k` (and the interior vertices, after the loops, keep
    /// their place after them). What the command line's corners and corner angles name.
    pub fn mesh_vertex(&self, v: u32) -> u32 {
        let Some((loops, given, mesh)) = &self.refined else {
            return v;
        };
        let v = v as usize;
        for &[first, n, mesh_first, s] in loops {
            if (first..first + n).contains(&v) {
                return (mesh_first + s * (v - first)) as u32;
            }
        }
        if v >= *given {
            return (v - given + mesh) as u32;
        }
        v as u32
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn len(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Loop positions whose control polygon turns by more than `kink_deg` degrees.
pub(crate) fn kinks(points: &[[f64; 3]], kink_deg: f64) -> Vec<usize> {
    kink_turns(points, kink_deg)
        .into_iter()
        .map(|(i, _)| i)
        .collect()
}

/// Loop positions whose control polygon turns by more than `kink_deg` degrees, with the
/// turn (degrees).
pub(crate) fn kink_turns(points: &[[f64; 3]], kink_deg: f64) -> Vec<(usize, f64)> {
    if kink_deg <= 0.0 {
        return vec![];
    }
    let n = points.len();
    (0..n)
        .filter_map(|i| {
            let a = sub(points[i], points[(i + n - 1) % n]);
            let b = sub(points[(i + 1) % n], points[i]);
            let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (len(a) * len(b));
            let turn = c.clamp(-1.0, 1.0).acos().to_degrees();
            (turn > kink_deg).then_some((i, turn))
        })
        .collect()
}

/// The boundary loops of a triangle mesh, each in order along its half-edges without a
/// twin. A vertex with other than one outgoing boundary half-edge (where two boundary
/// loops touch) ends the loops through it, which are left out.
pub fn boundary_loops(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    use std::collections::{HashMap, HashSet};
    let edges: HashSet<(u32, u32)> = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| (f[k], f[(k + 1) % 3])))
        .collect();
    let mut next: HashMap<u32, Vec<u32>> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if !edges.contains(&(b, a)) {
                next.entry(a).or_default().push(b);
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen = HashSet::new();
    let mut loops = vec![];
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut l = vec![];
        let mut v = s;
        let closed = loop {
            match next.get(&v).map(Vec::as_slice) {
                Some(&[w]) if seen.insert(v) => {
                    l.push(v);
                    if w == s {
                        break true;
                    }
                    v = w;
                }
                _ => break false,
            }
        };
        if closed && l.len() >= 3 {
            loops.push(l);
        }
    }
    loops
}

/// Records `vertex` as found `from`, unless it is recorded already.
fn found_at(found: &mut Vec<FoundCorner>, vertex: u32, from: CornerFrom) {
    if !found.iter().any(|c| c.vertex == vertex) {
        found.push(FoundCorner { vertex, from });
    }
}

/// Control-polygon turns sharper than this (degrees) become corners, by default.
pub const DEFAULT_KINK_DEGREES: f64 = 40.0;

/// The most control vertices a job may have, by default: the initial mesh built from
/// boundary loops, and the mesh after `--level` refinements (about 1.1 KB each in `f64`:
/// 1.1 GB). Settable with `--max-vertices`.
pub const DEFAULT_MAX_VERTICES: usize = 1_000_000;

/// How a disk spans one loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DiskMesh {
    /// `Lattice` where the sector disk's centre would be irregular (a count not a
    /// multiple of 6) and a convex lattice polygon fits; `Sectors` otherwise.
    #[default]
    Auto,
    /// 3 to 6 triangular lattice sectors around one centre vertex of that valence when
    /// the loop's count divides into them, else concentric rings (`boundary::disk`).
    Sectors,
    /// A convex piece of the triangle lattice (`boundary::LatticeDisk`): every interior
    /// vertex regular, the six turns on the boundary (2 faces each, 1 at a sharp corner
    /// with two); sectors when no lattice polygon closes near the loop's turns.
    Lattice,
}

/// Builds the initial control mesh of `file`: its faces if it has any, else a disk or an
/// annulus spanning its `l` loops. `kink_deg` turns control-polygon kinks into corners.
/// At most [`DEFAULT_MAX_VERTICES`] vertices are built, disks as [`DiskMesh::Auto`]
/// chooses (see [`build_with`]).
pub fn build(file: &ObjFile, kink_deg: f64, name: &str) -> Result<Initial> {
    build_with(
        file,
        kink_deg,
        name,
        DEFAULT_MAX_VERTICES,
        DiskMesh::Auto,
        None,
    )
}

/// [`build`], refusing before anything is allocated a disk or annulus of more than
/// `max_vertices` control vertices (a boundary loop of `n` points spans a disk of about
/// `n^2 / 12` of them), with a single loop spanned as `disk_mesh` says and, of three or
/// more loops, `outer_loop` (0-based, file order) the outer one when given (else the one
/// of largest vector area).
pub fn build_with(
    file: &ObjFile,
    kink_deg: f64,
    name: &str,
    max_vertices: usize,
    disk_mesh: DiskMesh,
    outer_loop: Option<usize>,
) -> Result<Initial> {
    build_with_corners(
        file,
        kink_deg,
        name,
        max_vertices,
        disk_mesh,
        outer_loop,
        &[],
    )
}

/// [`build_with`], told of corners the command line will add (`extra_corners`, vertices
/// of the mesh on the loops as given, which [`Initial::mesh_vertex`] maps): loops a
/// region refines are refined with those corners kept too, so their limit curves are the
/// given loops' with those corners. They change nothing else: the caller adds them.
pub fn build_with_corners(
    file: &ObjFile,
    kink_deg: f64,
    name: &str,
    max_vertices: usize,
    disk_mesh: DiskMesh,
    outer_loop: Option<usize>,
    extra_corners: &[u32],
) -> Result<Initial> {
    if !file.faces.is_empty() {
        if !file.loops.is_empty() {
            bail!("{name}: holds both faces and boundary loops; give one or the other");
        }
        // Corners: the file's, and kinks of the mesh's boundary loops.
        let mut found = vec![];
        for &c in &file.corners {
            found_at(&mut found, c, CornerFrom::File);
        }
        for l in boundary_loops(&file.faces) {
            let points: Vec<[f64; 3]> = l.iter().map(|&v| file.positions[v as usize]).collect();
            for (k, turn) in kink_turns(&points, kink_deg) {
                found_at(&mut found, l[k], CornerFrom::Kink(turn));
            }
        }
        found.sort_by_key(|c| c.vertex);
        return Ok(Initial {
            mesh: ObjMesh {
                positions: file.positions.clone(),
                faces: file.faces.clone(),
            },
            corners: found.iter().map(|c| c.vertex).collect(),
            found,
            corner_angles: file.corner_angles.clone(),
            concave_flatness: file.concave_flatness,
            made: "the file's faces".into(),
            refined: None,
        });
    }
    let loops: Vec<Vec<[f64; 3]>> = file
        .loops
        .iter()
        .map(|l| l.iter().map(|&i| file.positions[i as usize]).collect())
        .collect();
    // Corners: by directive (file vertex -> position in a loop) and by kinks.
    let mut found = vec![];
    if loops.is_empty() {
        bail!("{name}: no faces and no boundary loops (`l` records)");
    }
    if let Some(l) = outer_loop {
        if loops.len() < 3 {
            bail!(
                "{name}: --outer-loop chooses among three or more loops; the file has {}",
                loops.len()
            );
        }
        if l >= loops.len() {
            bail!(
                "{name}: --outer-loop {} names no loop; the file has {} (numbered from 1)",
                l + 1,
                loops.len()
            );
        }
    }
    let too_many = |loop_points: &str, vertices: usize| {
        anyhow!(
            "{name}: {loop_points} would span a control mesh of {vertices} vertices, more than the limit of {max_vertices} (--max-vertices raises it)"
        )
    };
    let check = |vertices: usize, n: usize| {
        if vertices > max_vertices {
            return Err(too_many(
                &format!("a boundary loop of {n} points"),
                vertices,
            ));
        }
        Ok(())
    };
    if loops.len() == 1 {
        if let Some(sectors) = sector_count(loops[0].len()) {
            check(disk_sectors_size(loops[0].len(), sectors).0, loops[0].len())?;
        }
    }
    // One or two loops: a disk or annulus on a loop that crosses itself, or between linked
    // loops, would cross itself too (three or more: the region's plan checks its loops).
    if loops.len() <= 2 && loops.iter().all(|l| l.len() <= MAX_CHECKED_POINTS) {
        for (l, points) in loops.iter().enumerate() {
            if let Some((i, j)) = self_crossing(points) {
                let v = |k: usize| file.loops[l][k] + 1;
                let next = |k: usize| file.loops[l][(k + 1) % points.len()] + 1;
                bail!(
                    "{name}: boundary loop {} crosses itself seen along its normal (its edges from file vertex {} to {} and from {} to {}): a surface spanning it would fold; give an initial control mesh (`f` faces) instead",
                    l + 1,
                    v(i),
                    next(i),
                    v(j),
                    next(j)
                );
            }
        }
        if loops.len() == 2 {
            let lk = linking_number(&loops[0], &loops[1]);
            if lk != 0 {
                bail!(
                    "{name}: the two boundary loops are linked (linking number {lk}): an annulus joining them would pass through itself; give an initial control mesh (`f` faces) instead"
                );
            }
        }
    }
    let sectored = if loops.len() == 1 {
        // A smooth loop gets the harmonic interior, one with corners the radial one (see
        // `SectorInterior`).
        let smooth = kinks(&loops[0], kink_deg).is_empty()
            && !file.corners.iter().any(|c| file.loops[0].contains(c));
        let interior = if smooth {
            SectorInterior::Harmonic
        } else {
            SectorInterior::Radial
        };
        sector_disk(&loops[0], interior)
    } else {
        None
    };
    let want_lattice = match disk_mesh {
        DiskMesh::Lattice => true,
        DiskMesh::Sectors => false,
        DiskMesh::Auto => sector_count(loops.first().map_or(0, |l| l.len())) != Some(6),
    };
    let lattice = if loops.len() == 1 && want_lattice {
        let mut at: Vec<u32> = kinks(&loops[0], kink_deg)
            .into_iter()
            .map(|k| k as u32)
            .collect();
        for c in &file.corners {
            if let Some(k) = file.loops[0].iter().position(|x| x == c) {
                at.push(k as u32);
            }
        }
        lattice_disk(&loops[0], &at, max_vertices)
    } else {
        None
    };
    let n0 = loops[0].len();
    let why_not_lattice = match disk_mesh {
        DiskMesh::Sectors => "--disk sectors",
        _ => "no convex lattice polygon fits the loop (its projection is not convex)",
    };
    let mut made;
    // Mesh point of each loop's file point `k`: `firsts[l] + strides[l] k` (1 unless a
    // region refined the loop).
    let mut strides: Vec<usize> = vec![];
    let mut refined = None;
    let (mesh, firsts) = if loops.len() >= 3 {
        let r = region::region(
            file,
            &loops,
            kink_deg,
            name,
            max_vertices,
            outer_loop,
            extra_corners,
        )?;
        made = format!(
            "lattice region: loop {} around {} holes, every interior vertex regular{}",
            r.outer + 1,
            loops.len() - 1,
            if r.note.is_empty() {
                String::new()
            } else {
                format!("; {}", r.note)
            }
        );
        if r.strides.iter().any(|&k| k > 1) {
            let mut given = 0;
            let spans = loops
                .iter()
                .zip(&r.firsts)
                .zip(&r.strides)
                .map(|((l, &first), &k)| {
                    given += l.len();
                    [given - l.len(), l.len(), first, k]
                })
                .collect();
            let mesh: usize = loops.iter().zip(&r.strides).map(|(l, k)| l.len() * k).sum();
            refined = Some((spans, given, mesh));
        }
        strides = r.strides;
        (r.mesh, r.firsts)
    } else if let Some(mesh) = lattice {
        made = "lattice disk: every interior vertex regular".to_string();
        (mesh, vec![0usize])
    } else if let Some(mesh) = sectored {
        let s = sector_count(n0).unwrap_or(0);
        made = if s == 6 {
            "disk of 6 lattice sectors: every interior vertex regular".to_string()
        } else {
            format!(
                "disk of {s} lattice sectors: its centre has valence {s} ({n0} points are not a multiple of 6, and {why_not_lattice})"
            )
        };
        (mesh, vec![0usize])
    } else if loops.len() == 1 {
        made = format!(
            "disk of rings: vertices of valence 5 to 7 beside its halving strips ({n0} points make no 3 to 6 sectors of 2 or more intervals, and {why_not_lattice})"
        );
        let n = loops[0].len();
        let (nv, nf) = disk_size(n);
        check(nv, n)?;
        let mut p = vec![[0.0f64; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        let b = disk(&loops[0], &mut p, &mut f).map_err(|e| match e {
            soapfilm_core::boundary::BoundaryError::Folded { face } => {
                let why = why_folded(&loops[0], &file.loops[0]);
                anyhow!("{name}: face {face} of the initial disk of rings folds over: {why}; smooth the loop or give an initial control mesh (`f` faces)")
            }
            e => anyhow!("{name}: {e}"),
        })?;
        p.truncate(b.vertices);
        f.truncate(b.faces);
        (
            ObjMesh {
                positions: p,
                faces: f,
            },
            vec![0usize],
        )
    } else {
        let (n, m) = (loops[0].len(), loops[1].len());
        // Everything below sees the loops aligned, so the mesh does not depend on where
        // the file starts them or which way they run.
        let aligned = AlignedPair::new(&loops[0], &loops[1]);
        let (first, second) = (&aligned.first, &aligned.second);
        let c0 = sorted_centroid(first);
        let c1 = sorted_centroid(second);
        let mean_edge = |l: &[[f64; 3]]| {
            let n = l.len();
            (0..n).map(|i| len(sub(l[(i + 1) % n], l[i]))).sum::<f64>() / n as f64
        };
        let spacing = if n == m {
            mean_edge(first)
        } else {
            0.5 * (mean_edge(first) + mean_edge(second))
        };
        // The loops' distance: of their centroids for equal counts; for unequal counts,
        // the mean distance of points at the same fraction of each loop, which also
        // counts the radial gap of concentric loops.
        let gap = if n == m {
            len(sub(c1, c0))
        } else {
            let k = n.max(m);
            (0..k)
                .map(|j| {
                    let t = j as f64 / k as f64;
                    len(sub(at(first, t), at(second, t)))
                })
                .sum::<f64>()
                / k as f64
        };
        let target = ((gap / spacing).round() as usize).clamp(2, 64) - 1;
        // Unequal counts: a ring count whose strips share the difference, if one is near.
        let rings = annulus_rings(n, m, target);
        let (nv, nf) = annulus_size(n, m, rings);
        if nv > max_vertices {
            return Err(too_many(
                &format!("two boundary loops of {n} and {m} points"),
                nv,
            ));
        }
        made = match annulus_plan(n, m, rings) {
            AnnulusPlan::Regular => "annulus: every interior vertex regular".to_string(),
            AnnulusPlan::Seams { seams } => format!(
                "annulus of {n} and {m} points, {seams} seams a strip: every interior vertex regular"
            ),
            AnnulusPlan::Transition => format!(
                "annulus of {n} and {m} points: {} vertices of valence 5 on the ring beside the smaller loop (no strip count near the loops' distance shares the difference)",
                n.abs_diff(m)
            ),
        };
        let mut p = vec![[0.0f64; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        let b =
            annulus(first, second, rings, &mut p, &mut f).map_err(|e| anyhow!("{name}: {e}"))?;
        p.truncate(b.vertices);
        f.truncate(b.faces);
        let second = b.vertices - m;
        if aligned.loops_run_opposite() {
            made += "; loop 2 runs the other way round to loop 1 in the file: joined reversed";
        }
        (aligned.in_file_order(p, f, second), vec![0usize, second])
    };
    let mut corner_angles = vec![];
    for (li, l) in file.loops.iter().enumerate() {
        let s = strides.get(li).copied().unwrap_or(1);
        for &(v, a) in &file.corner_angles {
            if let Some(k) = l.iter().position(|&x| x == v) {
                corner_angles.push(((firsts[li] + s * k) as u32, a));
            }
        }
        for &c in &file.corners {
            if let Some(k) = l.iter().position(|&x| x == c) {
                // A corner the fitter found as a kink of the points is a kink.
                let from = match file.kinked.iter().find(|&&(v, _)| v == c) {
                    Some(&(_, turn)) => CornerFrom::Kink(turn),
                    None => CornerFrom::File,
                };
                found_at(&mut found, (firsts[li] + s * k) as u32, from);
            }
        }
        for (k, turn) in kink_turns(&loops[li], kink_deg) {
            found_at(
                &mut found,
                (firsts[li] + s * k) as u32,
                CornerFrom::Kink(turn),
            );
        }
    }
    found.sort_by_key(|c| c.vertex);
    Ok(Initial {
        mesh,
        corners: found.iter().map(|c| c.vertex).collect(),
        found,
        corner_angles,
        concave_flatness: file.concave_flatness,
        made,
        refined,
    })
}

/// A disk on a convex lattice polygon (every interior vertex regular) when the loop's turns
/// close one and its positions do not fold.
fn lattice_disk(points: &[[f64; 3]], corners: &[u32], max_vertices: usize) -> Option<ObjMesh> {
    let plan = LatticeDisk::plan(points, corners).ok()?;
    let (nv, nf) = plan.size();
    if nv > max_vertices {
        return None;
    }
    let mut p = vec![[0.0f64; 3]; nv];
    let mut f = vec![[0u32; 3]; nf];
    let b = plan.build(points, &mut p, &mut f).ok()?;
    p.truncate(b.vertices);
    f.truncate(b.faces);
    Some(ObjMesh {
        positions: p,
        faces: f,
    })
}

/// The lattice sectors a disk spanning a loop of `n` points is made of: 6, 5, 4 or 3,
/// the first that divides `n` into pieces of at least 2 intervals.
fn sector_count(n: usize) -> Option<usize> {
    [6, 5, 4, 3]
        .into_iter()
        .find(|&s| n.is_multiple_of(s) && n / s >= 2)
}

/// A disk of 6, 5, 4 or 3 lattice sectors (no interior vertex of valence above 6) when
/// the loop's size allows it and the interpolation does not fold.
fn sector_disk(points: &[[f64; 3]], interior: SectorInterior) -> Option<ObjMesh> {
    let n = points.len();
    let sectors = sector_count(n)?;
    let (nv, nf) = disk_sectors_size(n, sectors);
    let mut p = vec![[0.0f64; 3]; nv];
    let mut f = vec![[0u32; 3]; nf];
    let b = disk_sectors(points, sectors, interior, &mut p, &mut f).ok()?;
    p.truncate(b.vertices);
    f.truncate(b.faces);
    Some(ObjMesh {
        positions: p,
        faces: f,
    })
}

/// Two loops as the annulus joins them, whatever point each starts at and whichever way
/// each runs: the first from its canonical start ([`canonical_order`]), the second from the
/// start and in the direction that best match it (point `i` of one joined to the point at
/// the same fraction of the other), so that the strips between them do not twist.
struct AlignedPair {
    first: Vec<[f64; 3]>,
    second: Vec<[f64; 3]>,
    /// The file position of each point of `first` and `second`.
    first_from: Vec<usize>,
    second_from: Vec<usize>,
    /// `first` runs the other way round to the file's first loop.
    first_reversed: bool,
}

impl AlignedPair {
    fn new(first: &[[f64; 3]], second: &[[f64; 3]]) -> AlignedPair {
        let (first_from, first_reversed) = canonical_order(first);
        let (canonical_second, _) = canonical_order(second);
        let a = first_from.iter().map(|&i| first[i]).collect::<Vec<_>>();
        let shape_a = Shape::new(&a);
        let m = canonical_second.len();
        // Every start and both directions of the second loop, from its canonical order (so
        // the choice does not depend on the file's), the first best one kept.
        let mut best = (f64::INFINITY, vec![]);
        for reverse in [false, true] {
            for shift in 0..m {
                let order: Vec<usize> = (0..m)
                    .map(|i| {
                        let k = if reverse { (m - i) % m } else { i };
                        canonical_second[(k + shift) % m]
                    })
                    .collect();
                let b: Vec<[f64; 3]> = order.iter().map(|&i| second[i]).collect();
                let cost = shape_a.mismatch(&Shape::new(&b));
                if cost < best.0 {
                    best = (cost, order);
                }
            }
        }
        let second_from = best.1;
        AlignedPair {
            second: second_from.iter().map(|&i| second[i]).collect(),
            first: a,
            first_from,
            second_from,
            first_reversed,
        }
    }

    /// The file's two loops run opposite ways round (the aligned pair runs one way: the
    /// second loop was taken reversed against the first).
    fn loops_run_opposite(&self) -> bool {
        let m = self.second_from.len();
        let second_reversed = m > 1 && (self.second_from[1] + m - self.second_from[0]) % m != 1;
        second_reversed != self.first_reversed
    }

    /// The annulus built on the aligned loops, renumbered so each loop's points are in file
    /// order (the first loop from vertex 0, the second from `second`) and its faces turned
    /// so the normals follow the file's first loop by the right-hand rule.
    fn in_file_order(
        &self,
        positions: Vec<[f64; 3]>,
        faces: Vec<[u32; 3]>,
        second: usize,
    ) -> ObjMesh {
        let mut perm: Vec<usize> = (0..positions.len()).collect();
        for (i, &k) in self.first_from.iter().enumerate() {
            perm[i] = k;
        }
        for (j, &k) in self.second_from.iter().enumerate() {
            perm[second + j] = second + k;
        }
        let mut out = vec![[0.0f64; 3]; positions.len()];
        for (v, q) in positions.into_iter().enumerate() {
            out[perm[v]] = q;
        }
        let faces = faces
            .into_iter()
            .map(|t| {
                let t = t.map(|v| perm[v as usize] as u32);
                if self.first_reversed {
                    [t[0], t[2], t[1]]
                } else {
                    t
                }
            })
            .collect();
        ObjMesh {
            positions: out,
            faces,
        }
    }
}

/// A loop's points in an order that depends on the points alone, not on where the file
/// starts the loop or which way it runs: from the point farthest from the centroid (to a
/// relative 1e-9; ties to the largest `x`, then `y`, `z`), in the direction whose vector
/// area has its largest component positive. Returns the file positions in that order and
/// whether it runs against the file.
fn canonical_order(l: &[[f64; 3]]) -> (Vec<usize>, bool) {
    let n = l.len();
    let c = sorted_centroid(l);
    let d: Vec<f64> = l.iter().map(|&p| len(sub(p, c))).collect();
    let far = d.iter().copied().fold(0.0f64, f64::max);
    let bucket = |x: f64| {
        if far > 0.0 {
            (x / far * 1e9).round()
        } else {
            0.0
        }
    };
    let start = (0..n)
        .max_by(|&a, &b| {
            bucket(d[a])
                .total_cmp(&bucket(d[b]))
                .then(l[a][0].total_cmp(&l[b][0]))
                .then(l[a][1].total_cmp(&l[b][1]))
                .then(l[a][2].total_cmp(&l[b][2]))
        })
        .unwrap_or(0);
    let forward: Vec<usize> = (0..n).map(|i| (start + i) % n).collect();
    let a = vector_area(&forward.iter().map(|&i| l[i]).collect::<Vec<_>>());
    let big = (0..3)
        .max_by(|&x, &y| a[x].abs().total_cmp(&a[y].abs()))
        .unwrap_or(2);
    if a[big] >= 0.0 {
        (forward, false)
    } else {
        ((0..n).map(|i| (start + n - i) % n).collect(), true)
    }
}

/// The centroid summed in sorted order: the same bits whatever order the points come in.
fn sorted_centroid(l: &[[f64; 3]]) -> [f64; 3] {
    let mut sorted = l.to_vec();
    sorted.sort_by(|a, b| {
        a[0].total_cmp(&b[0])
            .then(a[1].total_cmp(&b[1]))
            .then(a[2].total_cmp(&b[2]))
    });
    centroid(&sorted)
}

/// A loop's points about its centroid, scaled to unit root-mean-square radius, sampled at
/// up to [`Shape::SAMPLES`] equal fractions of the loop.
struct Shape(Vec<[f64; 3]>);

impl Shape {
    const SAMPLES: usize = 256;

    fn new(l: &[[f64; 3]]) -> Shape {
        let c = centroid(l);
        let rms = (l.iter().map(|&p| len(sub(p, c)).powi(2)).sum::<f64>() / l.len() as f64)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let k = Self::SAMPLES;
        Shape(
            (0..k)
                .map(|j| sub(at(l, j as f64 / k as f64), c).map(|x| x / rms))
                .collect(),
        )
    }

    /// The sum of squared distances between samples at the same fraction.
    fn mismatch(&self, other: &Shape) -> f64 {
        self.0
            .iter()
            .zip(&other.0)
            .map(|(&a, &b)| len(sub(a, b)).powi(2))
            .sum()
    }
}

/// The point at fraction `t` of a closed polygon's points (linear between them).
/// Why a disk of rings on the loop `points` (file vertices `ids`, 0-based) folded, for
/// the user: the loop's projection on its plane (along its vector area, about its area
/// centroid, as `boundary::disk` places the rings) is not star-shaped about the centroid
/// (the first edge running backward around it), else its sharpest reflex turn, else its
/// uneven spacing.
fn why_folded(points: &[[f64; 3]], ids: &[u32]) -> String {
    let n = points.len();
    let va = vector_area(points);
    let nl = len(va);
    let nrm = [va[0] / nl, va[1] / nl, va[2] / nl];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    // Area centroid of the projection (a fan from the mean), in the plane.
    let mean = centroid(points);
    let q = |i: usize| {
        let d = sub(points[i % n], mean);
        let h = dot(d, nrm);
        [d[0] - h * nrm[0], d[1] - h * nrm[1], d[2] - h * nrm[2]]
    };
    let (mut acc, mut area) = ([0.0; 3], 0.0);
    for i in 0..n {
        let (a, b) = (q(i), q(i + 1));
        let w = dot(cross(a, b), nrm);
        area += w;
        for d in 0..3 {
            acc[d] += w * (a[d] + b[d]);
        }
    }
    let c = [
        acc[0] / (3.0 * area),
        acc[1] / (3.0 * area),
        acc[2] / (3.0 * area),
    ];
    let r = |i: usize| sub(q(i), c);
    let v = |k: usize| ids.get(k % n).map_or(k % n + 1, |&x| x as usize + 1);
    if let Some(i) = (0..n).find(|&i| dot(cross(r(i), r(i + 1)), nrm) <= 0.0) {
        return format!(
            "the loop is not star-shaped about its centroid (seen along its normal, its edge from file vertex {} to {} runs backward around it)",
            v(i),
            v(i + 1)
        );
    }
    // Star-shaped: the sharpest inward (reflex) turn of the projected polygon.
    let turn = |i: usize| {
        let a = sub(q(i + n), q(i + n - 1));
        let b = sub(q(i + 1), q(i));
        dot(cross(a, b), nrm).atan2(dot(a, b)).to_degrees()
    };
    let (k, t) = (0..n)
        .map(|i| (i, turn(i)))
        .fold((0, 0.0f64), |m, x| if x.1 < m.1 { x } else { m });
    if t < 0.0 {
        return format!(
            "the loop is star-shaped about its centroid, but too jagged for concentric rings: seen along its normal it turns inward by {:.0} degrees at file vertex {} (a sharp reflex corner)",
            -t,
            v(k)
        );
    }
    let edges: Vec<f64> = (0..n).map(|i| len(sub(q(i + 1), q(i)))).collect();
    let (lo, hi) = edges.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    format!(
        "the loop is star-shaped about its centroid and convex, but its points are spaced very unevenly (edges {lo:.3e} to {hi:.3e} long)"
    )
}

fn at(p: &[[f64; 3]], t: f64) -> [f64; 3] {
    let x = t * p.len() as f64;
    let i = (x.floor() as usize) % p.len();
    let f = x - x.floor();
    let (a, b) = (p[i], p[(i + 1) % p.len()]);
    [
        a[0] + f * (b[0] - a[0]),
        a[1] + f * (b[1] - a[1]),
        a[2] + f * (b[2] - a[2]),
    ]
}

fn centroid(p: &[[f64; 3]]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for q in p {
        for d in 0..3 {
            c[d] += q[d] / p.len() as f64;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resample;

    /// The rectangle `[x0, x1] x [y0, y1]` counter-clockwise from `(x0, y0)`, `nx` and `ny`
    /// intervals along its sides, about `(cx, cy)` turned by `turn` radians.
    fn rectangle(
        (x0, x1, y0, y1): (f64, f64, f64, f64),
        (nx, ny): (usize, usize),
        (cx, cy, turn): (f64, f64, f64),
    ) -> Vec<[f64; 3]> {
        let mut p = vec![];
        let side = |p: &mut Vec<[f64; 3]>, a: [f64; 2], b: [f64; 2], n: usize| {
            for i in 0..n {
                let t = i as f64 / n as f64;
                p.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.0]);
            }
        };
        side(&mut p, [x0, y0], [x1, y0], nx);
        side(&mut p, [x1, y0], [x1, y1], ny);
        side(&mut p, [x1, y1], [x0, y1], nx);
        side(&mut p, [x0, y1], [x0, y0], ny);
        let (c, s) = (turn.cos(), turn.sin());
        p.iter()
            .map(|q| [cx + c * q[0] - s * q[1], cy + s * q[0] + c * q[1], 0.0])
            .collect()
    }

    fn file_of(loops: &[Vec<[f64; 3]>]) -> ObjFile {
        let mut positions = vec![];
        let mut ls = vec![];
        for l in loops {
            let first = positions.len() as u32;
            ls.push((first..first + l.len() as u32).collect());
            positions.extend_from_slice(l);
        }
        ObjFile {
            positions,
            faces: vec![],
            loops: ls,
            corners: vec![],
            corner_angles: vec![],
            concave_flatness: false,
            points: None,
            kinked: vec![],
            notes: vec![],
        }
    }

    /// A 3 x 2 rectangle of 40 points (spacing 0.25) around two squares of side 0.6 of 32
    /// points (spacing 0.075): at their own points no lattice fits (refused before), so
    /// the outer loop is refined threefold to 120 points, its limit curve unchanged.
    fn two_fine_holes() -> Vec<Vec<[f64; 3]>> {
        let square = |cx: f64| rectangle((-0.3, 0.3, -0.3, 0.3), (8, 8), (cx, 0.0, 0.0));
        vec![
            rectangle((-1.5, 1.5, -1.0, 1.0), (12, 8), (0.0, 0.0, 0.0)),
            square(-0.75),
            square(0.75),
        ]
    }

    #[test]
    fn holes_finer_than_the_outer_loop_refine_it_exactly() {
        let loops = two_fine_holes();
        let init = build(&file_of(&loops), DEFAULT_KINK_DEGREES, "t").unwrap();
        assert!(
            init.made.contains("loop 1 from 40 to 120 points"),
            "{}",
            init.made
        );
        let p = &init.mesh.positions;
        // The outer loop refined: its corners (the rectangle's) at 3 k, the same limit.
        let corner: Vec<bool> = (0..40).map(|k| [0, 12, 20, 32].contains(&k)).collect();
        let refined = resample::refine_loop_by(&loops[0], &corner, 3);
        assert_eq!(&p[..120], refined.as_slice());
        let fine: Vec<bool> = (0..120).map(|k| k % 3 == 0 && corner[k / 3]).collect();
        for j in 0..4000 {
            let u = 40.0 * j as f64 / 4000.0;
            let (a, b) = (
                resample::limit_point(&loops[0], &corner, u),
                resample::limit_point(&p[..120], &fine, 3.0 * u),
            );
            let d = sub(a, b);
            assert!(len(d) < 1e-12, "u {u}: {a:?} {b:?}");
        }
        // The holes as given, after it; every corner where the file's points are.
        assert_eq!(&p[120..152], loops[1].as_slice());
        assert_eq!(&p[152..184], loops[2].as_slice());
        for c in [0, 36, 60, 96, 120, 128, 136, 144, 152, 160, 168, 176] {
            assert!(init.corners.contains(&c), "{c}: {:?}", init.corners);
        }
        // Holes of different counts, turned by 0: refined to their spacing too.
        let mut loops = two_fine_holes();
        loops[2] = rectangle((-0.3, 0.3, -0.3, 0.3), (5, 5), (0.75, 0.0, 0.0));
        let init = build(&file_of(&loops), DEFAULT_KINK_DEGREES, "t").unwrap();
        assert!(
            init.made
                .contains("loop 1 from 40 to 120 points, loop 3 from 20 to 40 points"),
            "{}",
            init.made
        );
    }

    /// Holes no outer-loop-around-holes surface spans are refused naming the loop and why.
    #[test]
    fn holes_outside_or_across_the_outer_loop_are_refused_by_name() {
        let square = |cx: f64| rectangle((-0.3, 0.3, -0.3, 0.3), (8, 8), (cx, 0.0, 0.0));
        for (cx, want) in [
            (
                2.5,
                "loop 3: a hole must lie inside the outer loop, and it lies outside loop 1",
            ),
            (
                1.5,
                "loop 3: a hole must lie inside the outer loop, and it crosses loop 1",
            ),
            (
                -0.2,
                "loops 2 and 3: holes must lie apart from each other, and these cross",
            ),
        ] {
            let mut loops = two_fine_holes();
            loops[2] = square(cx);
            let e = build(&file_of(&loops), DEFAULT_KINK_DEGREES, "t")
                .err()
                .unwrap()
                .to_string();
            assert!(e.contains(want), "{cx}: {e}");
            assert!(e.contains("give an initial control mesh"), "{e}");
        }
    }

    fn loop_file(points: &[[f64; 3]]) -> ObjFile {
        let mut text = String::new();
        for p in points {
            text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
        let ids: Vec<String> = (1..=points.len()).map(|i| i.to_string()).collect();
        text += &format!("l {}\n", ids.join(" "));
        soapfilm_io::obj::parse_any(&text).unwrap()
    }

    /// `n` points at angles `2 pi i / n`, at radius `r(i)`, in z = 0.
    fn polar(n: usize, r: impl Fn(usize) -> f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                [r(i) * t.cos(), r(i) * t.sin(), 0.0]
            })
            .collect()
    }

    /// A star-shaped but jagged loop is refused for what it is: its sharp reflex corner,
    /// not for failing to be star-shaped about its centroid.
    #[test]
    fn a_folded_disk_names_the_loops_actual_problem() {
        // 23 points (no sectors): a star, valleys at 0.7 of the tips' radius.
        let star = loop_file(&polar(23, |i| if i % 2 == 1 { 1.0 } else { 0.7 }));
        let e = build(&star, 40.0, "star.obj").err().unwrap().to_string();
        assert!(
            e.contains("the loop is star-shaped about its centroid, but too jagged"),
            "{e}"
        );
        assert!(
            e.contains("turns inward by 89 degrees at file vertex"),
            "{e}"
        );
        // A "C" (300 degrees of a thick ring): not star-shaped about its centroid.
        let mut c: Vec<[f64; 3]> = (0..=20)
            .map(|i| {
                let t = (30.0 + 15.0 * i as f64).to_radians();
                [t.cos(), t.sin(), 0.0]
            })
            .collect();
        c.extend((0..=20).rev().map(|i| {
            let t = (30.0 + 15.0 * i as f64).to_radians();
            [0.6 * t.cos(), 0.6 * t.sin(), 0.0]
        }));
        c.pop(); // 41 points: no sectors
        let e = build(&loop_file(&c), 0.0, "c.obj")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("the loop is not star-shaped about its centroid"),
            "{e}"
        );
    }

    /// The boundary loops of a face mesh, and its corners where they turn sharply.
    #[test]
    fn a_face_meshs_boundary_kinks_are_corners() {
        // A 3 x 3 grid of vertices, 8 triangles.
        let mut text = String::new();
        for i in 0..3 {
            for j in 0..3 {
                text += &format!("v {j} {i} 0\n");
            }
        }
        for i in 0..2 {
            for j in 0..2 {
                let a = i * 3 + j + 1;
                text += &format!("f {} {} {}\nf {} {} {}\n", a, a + 1, a + 4, a, a + 4, a + 3);
            }
        }
        let file = soapfilm_io::obj::parse_any(&text).unwrap();
        assert_eq!(boundary_loops(&file.faces), [vec![0, 1, 2, 5, 8, 7, 6, 3]]);
        let init = build(&file, 40.0, "grid.obj").unwrap();
        assert_eq!(init.corners, [0, 2, 6, 8]);
        assert!(init.found.iter().all(|c| c.from == CornerFrom::Kink(90.0)));
        assert!(build(&file, 0.0, "grid.obj").unwrap().corners.is_empty());
    }
}
