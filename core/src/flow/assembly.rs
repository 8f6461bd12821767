//! The mass and stiffness matrices `M` and `L` on the current limit surface: each face's
//! quadrature points into a dense [`Element`], added into the sparse rows once per face.

use super::pattern::Pattern;
use super::{Flow, StepError};
use crate::mesh::NONE;
use crate::region::REGION_VERTICES;
use crate::scalar::{add, dot, scale, Scalar, Vec3};

impl<T: Scalar> Flow<'_, '_, '_, T> {
    /// Assembles `M` and `L` on the current surface; returns its area.
    ///
    /// Each face's points are accumulated into small dense element matrices over the
    /// face's control vertices, which are then added into the sparse rows once per face.
    pub(super) fn assemble(&mut self) -> Result<T, StepError> {
        let Flow {
            mesh,
            unknown_of,
            regular,
            classes: cl,
            pattern,
            mass,
            stiff,
            steps,
            ..
        } = self;
        for x in mass.iter_mut() {
            *x = T::ZERO;
        }
        for x in stiff.iter_mut() {
            *x = T::ZERO;
        }
        let mut area = T::ZERO;
        let mut el = Element::<T>::new();
        // Regular faces: 12 vertices, 7 points from the shared block.
        for r in 0..regular.faces.len() {
            el.clear();
            let st = &regular.stencils[12 * r..12 * r + 12];
            for &v in st {
                el.local(v);
            }
            for q in 0..7 {
                let block = &regular.block[q * 72..q * 72 + 72];
                let mut idx = [0u8; 12];
                let mut w = [[T::ZERO; 3]; 12];
                for i in 0..12 {
                    idx[i] = i as u8;
                    w[i] = [block[6 * i], block[6 * i + 1], block[6 * i + 2]];
                }
                let pos = mesh.positions();
                match el.add_point(pos, st, &idx, &w, regular.weights[q]) {
                    Some(a) => area += a,
                    None => {
                        return Err(StepError::Collapsed {
                            step: *steps,
                            face: regular.faces[r],
                        })
                    }
                }
            }
            el.scatter(unknown_of, pattern, mass, stiff);
        }
        // Other faces: their class's points, through their vertex maps.
        for r in 0..cl.faces.len() {
            el.clear();
            let face = cl.faces[r];
            let c = cl.face_class[r] as usize;
            let (ma, mb) = (cl.map_offsets[r] as usize, cl.map_offsets[r + 1] as usize);
            for pt in cl.class_points[c] as usize..cl.class_points[c + 1] as usize {
                let (a, b) = (
                    cl.point_entries[pt] as usize,
                    cl.point_entries[pt + 1] as usize,
                );
                let n = (b - a).min(REGION_VERTICES);
                let mut idx = [0u8; REGION_VERTICES];
                let mut w = [[T::ZERO; 3]; REGION_VERTICES];
                for i in 0..n {
                    idx[i] = el.local(cl.map[ma..mb][cl.entry_local[a + i] as usize]);
                    let e = &cl.entry_weights[3 * (a + i)..3 * (a + i) + 3];
                    w[i] = [e[0], e[1], e[2]];
                }
                let pos = mesh.positions();
                match el.add_point(
                    pos,
                    &el.verts_copy(),
                    &idx[..n],
                    &w[..n],
                    cl.point_weights[pt],
                ) {
                    Some(x) => area += x,
                    None => return Err(StepError::Collapsed { step: *steps, face }),
                }
            }
            el.scatter(unknown_of, pattern, mass, stiff);
        }
        Ok(area)
    }
}

/// Dense element matrices over one face's control vertices.
struct Element<T: Scalar> {
    n: usize,
    verts: [u32; REGION_VERTICES],
    m: [[T; REGION_VERTICES]; REGION_VERTICES],
    l: [[T; REGION_VERTICES]; REGION_VERTICES],
}

impl<T: Scalar> Element<T> {
    fn new() -> Self {
        Element {
            n: 0,
            verts: [0; REGION_VERTICES],
            m: [[T::ZERO; REGION_VERTICES]; REGION_VERTICES],
            l: [[T::ZERO; REGION_VERTICES]; REGION_VERTICES],
        }
    }
    fn clear(&mut self) {
        for i in 0..self.n {
            for j in 0..self.n {
                self.m[i][j] = T::ZERO;
                self.l[i][j] = T::ZERO;
            }
        }
        self.n = 0;
    }
    /// The local number of control vertex `v`, added if new.
    fn local(&mut self, v: u32) -> u8 {
        if let Some(i) = self.verts[..self.n].iter().position(|&x| x == v) {
            return i as u8;
        }
        let i = self.n.min(REGION_VERTICES - 1);
        self.verts[i] = v;
        self.n = (i + 1).max(self.n);
        i as u8
    }
    fn verts_copy(&self) -> [u32; REGION_VERTICES] {
        self.verts
    }
    /// Adds the element's matrices into the sparse rows of its free vertices (`mass`
    /// empty for the steady-state iteration, which never uses it).
    fn scatter(&self, unknown_of: &[u32], pattern: &Pattern<'_>, mass: &mut [T], stiff: &mut [T]) {
        for i in 0..self.n {
            let row = unknown_of[self.verts[i] as usize];
            if row == NONE {
                continue;
            }
            let (a, b) = pattern.row(row as usize);
            let cols = &pattern.cols[a..b];
            for j in 0..self.n {
                if let Ok(k) = cols.binary_search(&self.verts[j]) {
                    if let Some(m) = mass.get_mut(a + k) {
                        *m += self.m[i][j];
                    }
                    stiff[a + k] += self.l[i][j];
                }
            }
        }
    }
    /// Adds one quadrature point with entries `idx` (local numbers) and weights `w`
    /// (value, d/du, d/dv); `verts` maps local numbers to control vertices. Returns the
    /// point's area weight, or `None` where the surface is degenerate.
    fn add_point(
        &mut self,
        pos: &[Vec3<T>],
        verts: &[u32],
        idx: &[u8],
        w: &[[T; 3]],
        wq: T,
    ) -> Option<T> {
        let mut xu = [T::ZERO; 3];
        let mut xv = [T::ZERO; 3];
        for (k, &i) in idx.iter().enumerate() {
            let x = pos[verts[i as usize] as usize];
            xu = add(xu, scale(w[k][1], x));
            xv = add(xv, scale(w[k][2], x));
        }
        let (g11, g12, g22) = (dot(xu, xu), dot(xu, xv), dot(xv, xv));
        let det = g11 * g22 - g12 * g12;
        if det.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) || !det.is_finite() {
            return None;
        }
        let sq = det.sqrt();
        let ws = wq * sq;
        let inv = T::ONE / det;
        for (a, &i) in idx.iter().enumerate() {
            let (pu, pv) = (w[a][1], w[a][2]);
            let ga = [(g22 * pu - g12 * pv) * inv, (g11 * pv - g12 * pu) * inv];
            let (wi, gi0, gi1) = (ws * w[a][0], ws * ga[0], ws * ga[1]);
            let i = i as usize;
            for (b, &j) in idx.iter().enumerate() {
                let j = j as usize;
                self.m[i][j] += wi * w[b][0];
                self.l[i][j] += gi0 * w[b][1] + gi1 * w[b][2];
            }
        }
        Some(ws)
    }
}
