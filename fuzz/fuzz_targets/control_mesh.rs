//! The core's control mesh and boundary builders on decoded input:
//! `ControlMesh::new` (and the same build in work-bounded slices, `MeshBuild`, which must
//! agree with it) on meshes from templates with edits, any positions, any tags, both
//! scalar and index types and short buffers; then `disk`, `annulus` and `disk_sectors`
//! on arbitrary loops with exact or short buffers, and the crossing checks on those loops.
//! Contract: `Ok` or a typed error.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use soapfilm_core::boundary::{
    annulus, annulus_size, disk, disk_sectors, disk_sectors_size, disk_size, linking_number,
    self_crossing, Built, SectorInterior,
};
use soapfilm_core::mesh::{MeshBuild, MeshIndex, TagOptions};
use soapfilm_core::work::Budget;
use soapfilm_core::{Scalar, Vec3};
use soapfilm_fuzz::{Coord, MeshSpec, Store, TagSpec};

#[derive(Debug, Arbitrary)]
enum Case {
    Mesh {
        mesh: MeshSpec,
        tags: TagSpec,
        f32: bool,
        u16: bool,
        /// Which buffer is short (0..=2; others: none) and by how much.
        short: (u8, u8),
        /// Work units per slice of the resumable build.
        units: u16,
    },
    Disk {
        points: LoopSpec,
        f32: bool,
        short: (u8, u8),
    },
    Annulus {
        first: LoopSpec,
        second: LoopSpec,
        rings: u8,
        f32: bool,
        short: (u8, u8),
    },
    Sectors {
        points: LoopSpec,
        sectors: u8,
        harmonic: bool,
        f32: bool,
        short: (u8, u8),
    },
}

/// Most points of a loop: a few hundred faces of disk.
const MAX_LOOP: usize = 96;

/// Most points of a loop for the sector disk's harmonic interior, whose sweeps cost about
/// `n^3`: 85 points took 0.3 s under the sanitizers and ran past the 10 s timeout when the
/// fuzzer was niced beside a build (docs/experiments/fuzzing.md); 48 take a fifth of that.
const MAX_HARMONIC_LOOP: usize = 48;

/// A loop: `n` points on a circle (radius, height, start), moved point by point.
#[derive(Debug, Arbitrary)]
struct LoopSpec {
    n: u8,
    radius: Coord,
    height: Coord,
    moves: Vec<[Coord; 3]>,
    /// The points are `moves` themselves, not a moved circle.
    raw: bool,
}

impl LoopSpec {
    fn points(&self, max: usize) -> Vec<[f64; 3]> {
        if self.raw {
            return self
                .moves
                .iter()
                .take(max)
                .map(|m| m.map(|c| c.0))
                .collect();
        }
        let n = usize::from(self.n) % (max + 1);
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let r = 1.0 + self.radius.0;
                let mut p = [r * a.cos(), r * a.sin(), self.height.0];
                if !self.moves.is_empty() {
                    let m = self.moves[i % self.moves.len()];
                    for c in 0..3 {
                        p[c] += m[c].0 / 8.0;
                    }
                }
                p
            })
            .collect()
    }
}

fn mesh<T: Scalar, I: MeshIndex>(spec: &MeshSpec, t: &TagSpec, short: (u8, u8), units: u16) {
    let d = spec.data();
    let owned = t.for_mesh(d.positions.len());
    let tags = t.options(&owned);
    let mut one = Store::<T, I>::new(&d, short.0, usize::from(short.1));
    let whole = one.mesh(&tags);
    // The same build in slices of `units` work units.
    let mut sliced = Store::<T, I>::new(&d, short.0, usize::from(short.1));
    let built = match MeshBuild::start(
        &mut sliced.positions,
        &sliced.faces,
        &mut sliced.words,
        &mut sliced.bytes,
        &mut sliced.scalars,
        &tags,
    ) {
        Ok(mut b) => {
            let mut calls = 0usize;
            loop {
                calls += 1;
                assert!(calls < 10_000_000, "the sliced build does not end");
                match b.advance(&mut Budget::units(u32::from(units)), &tags) {
                    Ok(true) => break b.finish(),
                    Ok(false) => {}
                    Err(e) => break Err(e),
                }
            }
        }
        Err(e) => Err(e),
    };
    match (&whole, &built) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.vertex_count(), b.vertex_count());
            for v in 0..a.vertex_count() as u32 {
                assert_eq!(a.tag(v), b.tag(v), "vertex {v}");
            }
            for f in 0..a.face_count() {
                assert_eq!(a.is_regular_face(f), b.is_regular_face(f), "face {f}");
            }
        }
        (Err(a), Err(b)) => assert_eq!(a, b),
        _ => panic!(
            "the sliced build disagrees: whole {:?}, sliced {:?}",
            whole.as_ref().err(),
            built.as_ref().err()
        ),
    }
    let Ok(m) = whole else {
        return;
    };
    // Every accessor of a valid mesh answers.
    for v in 0..m.vertex_count() as u32 {
        let _ = m.corner_sector_angle(v);
        let _ = m.is_boundary_vertex(v);
        let n = m.for_each_outgoing(v, |m, h| {
            assert_eq!(m.origin(h), v);
        });
        assert!((1..=soapfilm_core::MAX_VALENCE + 1).contains(&n));
    }
    for f in 0..m.face_count() {
        if m.is_regular_face(f) {
            let _ = m.regular_stencil(f);
        }
        let _ = m.lattice_stencil(f);
    }
    let _ = m.positions_hash();
}

fn cut((which, by): (u8, u8), n: usize, me: u8) -> usize {
    if which == me {
        n.saturating_sub(usize::from(by))
    } else {
        n
    }
}

fn to<T: Scalar>(p: &[[f64; 3]]) -> Vec<Vec3<T>> {
    p.iter().map(|q| q.map(T::from_f64)).collect()
}

/// What a builder built lies in its buffers, and is handed to the control mesh (only
/// exercised: the builders' own checks are the contract).
fn as_mesh<T: Scalar>(r: Built, p: &[Vec3<T>], f: &[[u32; 3]]) {
    assert!(r.vertices <= p.len() && r.faces <= f.len());
    let (p, f) = (&p[..r.vertices], &f[..r.faces]);
    assert!(f.iter().flatten().all(|&v| (v as usize) < r.vertices));
    let d = soapfilm_fuzz::Data {
        positions: p.iter().map(|q| q.map(|c| c.to_f64())).collect(),
        faces: f.to_vec(),
    };
    if d.positions.len() <= 20_000 {
        let mut s = Store::<T, u32>::new(&d, 9, 0);
        let _ = s.mesh(&TagOptions::default());
    }
}

/// The crossing checks answer on any loop: two edges that are not neighbours.
fn crossing_case<T: Scalar>(b: &[Vec3<T>]) {
    if let Some((i, j)) = self_crossing(b) {
        assert!(
            i + 2 <= j && j < b.len() && (i, j) != (0, b.len() - 1),
            "{i} {j}"
        );
    }
}

fn disk_case<T: Scalar>(l: &LoopSpec, short: (u8, u8)) {
    let b = to::<T>(&l.points(MAX_LOOP));
    crossing_case(&b);
    let (nv, nf) = disk_size(b.len());
    let mut p = vec![[T::ZERO; 3]; cut(short, nv, 0)];
    let mut f = vec![[0u32; 3]; cut(short, nf, 1)];
    if let Ok(r) = disk(&b, &mut p, &mut f) {
        as_mesh(r, &p, &f);
    }
}

fn annulus_case<T: Scalar>(a: &LoopSpec, b: &LoopSpec, rings: u8, short: (u8, u8)) {
    let (a, b) = (to::<T>(&a.points(MAX_LOOP)), to::<T>(&b.points(MAX_LOOP)));
    let _ = linking_number(&a, &b);
    let rings = usize::from(rings % 24);
    let (nv, nf) = annulus_size(a.len(), b.len(), rings);
    let mut p = vec![[T::ZERO; 3]; cut(short, nv, 0)];
    let mut f = vec![[0u32; 3]; cut(short, nf, 1)];
    if let Ok(r) = annulus(&a, &b, rings, &mut p, &mut f) {
        as_mesh(r, &p, &f);
    }
}

fn sectors_case<T: Scalar>(l: &LoopSpec, sectors: u8, harmonic: bool, short: (u8, u8)) {
    let max = if harmonic {
        MAX_HARMONIC_LOOP
    } else {
        MAX_LOOP
    };
    let b = to::<T>(&l.points(max));
    let sectors = usize::from(sectors % 8);
    let (nv, nf) = disk_sectors_size(b.len(), sectors);
    let mut p = vec![[T::ZERO; 3]; cut(short, nv, 0)];
    let mut f = vec![[0u32; 3]; cut(short, nf, 1)];
    let interior = if harmonic {
        SectorInterior::Harmonic
    } else {
        SectorInterior::Radial
    };
    if let Ok(r) = disk_sectors(&b, sectors, interior, &mut p, &mut f) {
        as_mesh(r, &p, &f);
    }
}

fuzz_target!(|case: Case| {
    match case {
        Case::Mesh {
            mesh: m,
            tags,
            f32,
            u16,
            short,
            units,
        } => match (f32, u16) {
            (false, false) => mesh::<f64, u32>(&m, &tags, short, units),
            (false, true) => mesh::<f64, u16>(&m, &tags, short, units),
            (true, false) => mesh::<f32, u32>(&m, &tags, short, units),
            (true, true) => mesh::<f32, u16>(&m, &tags, short, units),
        },
        Case::Disk { points, f32, short } => {
            if f32 {
                disk_case::<f32>(&points, short)
            } else {
                disk_case::<f64>(&points, short)
            }
        }
        Case::Annulus {
            first,
            second,
            rings,
            f32,
            short,
        } => {
            if f32 {
                annulus_case::<f32>(&first, &second, rings, short)
            } else {
                annulus_case::<f64>(&first, &second, rings, short)
            }
        }
        Case::Sectors {
            points,
            sectors,
            harmonic,
            f32,
            short,
        } => {
            if f32 {
                sectors_case::<f32>(&points, sectors, harmonic, short)
            } else {
                sectors_case::<f64>(&points, sectors, harmonic, short)
            }
        }
    }
});
