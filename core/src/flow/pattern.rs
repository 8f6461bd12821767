//! The matrix rows' pattern (CSR): per unknown, the control vertices whose basis
//! functions overlap its own, sorted; `M` and `L` share it.

use super::LayoutError;
use crate::eval::EvalError;
use crate::mesh::{prev, ControlMesh, NONE};
use crate::region::Region;
use crate::scalar::Scalar;

/// Most columns of one matrix row (control points whose basis overlaps one unknown's).
pub const ROW_CAPACITY: usize = 512;

/// The rows of the unknowns in order, each over all control vertices (fixed ones
/// included: their columns carry the boundary's part of the right-hand side).
pub(super) struct Pattern<'b> {
    /// Where each row starts in `cols` (one more than unknowns).
    pub offsets: &'b mut [u32],
    /// The rows' columns, each row sorted.
    pub cols: &'b mut [u32],
}

impl Pattern<'_> {
    /// Fills the rows of the vertices that have an unknown number in `unknown_of`
    /// (`offsets` holds one more than there are); columns that do not fill `cols`
    /// exactly are [`LayoutError::Mismatch`].
    pub fn fill<T: Scalar>(
        &mut self,
        mesh: &ControlMesh<'_, T>,
        unknown_of: &[u32],
    ) -> Result<(), LayoutError> {
        let mut at = 0usize;
        self.offsets[0] = 0;
        let mut buf = [0u32; ROW_CAPACITY];
        let mut row = 0;
        for v in 0..unknown_of.len() as u32 {
            if unknown_of[v as usize] == NONE {
                continue;
            }
            let nc = row_columns(mesh, v, &mut buf)?;
            self.cols
                .get_mut(at..at + nc)
                .ok_or(LayoutError::Mismatch)?
                .copy_from_slice(&buf[..nc]);
            at += nc;
            row += 1;
            self.offsets[row] = at as u32;
        }
        if at != self.cols.len() {
            return Err(LayoutError::Mismatch);
        }
        Ok(())
    }

    /// The range of row `r` in `cols`.
    pub fn row(&self, r: usize) -> (usize, usize) {
        (self.offsets[r] as usize, self.offsets[r + 1] as usize)
    }
}

/// The closed one-ring of `v`.
fn closed_ring<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    v: u32,
    out: &mut [u32; 2 * crate::MAX_VALENCE + 2],
) -> usize {
    let mut n = 0;
    out[n] = v;
    n += 1;
    let mut last = NONE;
    mesh.for_each_outgoing(v, |m, h| {
        if n < out.len() {
            out[n] = m.target(h);
            n += 1;
        }
        last = h;
    });
    let p = prev(last);
    if mesh.twin(p) == NONE && n < out.len() {
        out[n] = mesh.origin(p);
        n += 1;
    }
    n
}

fn insert_unique(buf: &mut [u32], n: &mut usize, x: u32) -> bool {
    if buf[..*n].contains(&x) {
        return true;
    }
    if *n >= buf.len() {
        return false;
    }
    buf[*n] = x;
    *n += 1;
    true
}

/// The control vertices whose basis functions overlap that of `v`, sorted: the union of
/// the stencils of all faces touching `v`'s closed one-ring.
pub(super) fn row_columns<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    v: u32,
    cols: &mut [u32; ROW_CAPACITY],
) -> Result<usize, LayoutError> {
    let mut ring = [0u32; 2 * crate::MAX_VALENCE + 2];
    let nr = closed_ring(mesh, v, &mut ring);
    let mut faces = [0u32; ROW_CAPACITY];
    let mut nf = 0;
    for &a in &ring[..nr] {
        let mut ok = true;
        mesh.for_each_outgoing(a, |_, h| {
            ok &= insert_unique(&mut faces, &mut nf, h / 3);
        });
        if !ok {
            return Err(LayoutError::RowTooLong { vertex: v });
        }
    }
    let mut nc = 0;
    for &f in &faces[..nf] {
        let f = f as usize;
        if mesh.is_regular_face(f) {
            for c in mesh.regular_stencil(f) {
                if !insert_unique(cols, &mut nc, c) {
                    return Err(LayoutError::RowTooLong { vertex: v });
                }
            }
        } else {
            let r = Region::from_mesh(mesh, f)
                .map_err(|_| LayoutError::Eval(EvalError::RegionOverflow))?;
            for i in 0..r.vertex_count() {
                if !insert_unique(cols, &mut nc, r.origin(i)) {
                    return Err(LayoutError::RowTooLong { vertex: v });
                }
            }
        }
    }
    cols[..nc].sort_unstable();
    Ok(nc)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::super::FlowOptions;
    use crate::mesh::NONE;
    use std::collections::BTreeSet;
    use std::vec::Vec;

    /// Per vertex, the vertices whose basis functions overlap its own, from the faces
    /// alone: a face's basis functions are those of the vertices of the faces sharing a
    /// vertex with it, and two bases overlap where both are a face's.
    fn overlaps(nv: usize, faces: &[[u32; 3]]) -> Vec<BTreeSet<u32>> {
        let support = |f: &[u32; 3]| -> BTreeSet<u32> {
            faces
                .iter()
                .filter(|g| g.iter().any(|v| f.contains(v)))
                .flatten()
                .copied()
                .collect()
        };
        let mut out = std::vec![BTreeSet::new(); nv];
        for f in faces {
            let s = support(f);
            for &v in &s {
                out[v as usize].extend(s.iter().copied());
            }
        }
        out
    }

    #[test]
    fn the_rows_are_the_overlapping_bases_of_an_independent_count() {
        for mut owned in [Owned::grid(4), Owned::fan(5), Owned::fan(7)] {
            let want = overlaps(owned.positions.len(), &owned.faces.clone());
            let mut mesh = owned.mesh();
            let mut arenas = Arenas::new(&mesh, FlowOptions::default());
            let flow = arenas.flow(&mut mesh);
            let p = &flow.pattern;
            let mut rows = 0;
            for (v, &row) in flow.unknown_of.iter().enumerate() {
                if row == NONE {
                    continue;
                }
                assert_eq!(row as usize, rows, "unknowns numbered in vertex order");
                let (a, b) = p.row(rows);
                let cols = &p.cols[a..b];
                assert!(cols.windows(2).all(|w| w[0] < w[1]), "row {rows} sorted");
                let got: Vec<u32> = cols.to_vec();
                let expected: Vec<u32> = want[v].iter().copied().collect();
                assert_eq!(got, expected, "vertex {v}");
                rows += 1;
            }
            assert_eq!(rows, flow.layout.unknowns);
            assert_eq!(p.offsets[rows] as usize, flow.layout.nonzeros);
            assert_eq!(p.cols.len(), flow.layout.nonzeros);
        }
    }
}
