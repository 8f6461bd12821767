//! The mass and stiffness matrices `M` and `L` on the current limit surface: each face's
//! quadrature points into a dense [`Element`], added into the sparse rows once per face.

use super::pattern::Pattern;
use super::sharing::{Classes, Regular};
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
            classes,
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
        let pos = mesh.positions();
        let collapsed = |face| StepError::Collapsed { step: *steps, face };
        let mut area = T::ZERO;
        let mut el = Element::<T>::new();
        for r in 0..regular.faces.len() {
            regular
                .element(r, pos, &mut el, &mut area)
                .map_err(collapsed)?;
            el.scatter(unknown_of, pattern, mass, stiff);
        }
        for r in 0..classes.faces.len() {
            classes
                .element(r, pos, &mut el, &mut area)
                .map_err(collapsed)?;
            el.scatter(unknown_of, pattern, mass, stiff);
        }
        Ok(area)
    }
}

impl<T: Scalar> Regular<'_, T> {
    /// The element of regular face `r` (12 vertices, 7 points from the shared block) on
    /// the surface of `pos`; its points' area weights are added to `area` in order. A
    /// degenerate point is `Err` with the face.
    fn element(
        &self,
        r: usize,
        pos: &[Vec3<T>],
        el: &mut Element<T>,
        area: &mut T,
    ) -> Result<(), u32> {
        el.clear();
        let st = &self.stencils[12 * r..12 * r + 12];
        for &v in st {
            el.local(v);
        }
        for q in 0..7 {
            let block = &self.block[q * 72..q * 72 + 72];
            let mut idx = [0u8; 12];
            let mut w = [[T::ZERO; 3]; 12];
            for i in 0..12 {
                idx[i] = i as u8;
                w[i] = [block[6 * i], block[6 * i + 1], block[6 * i + 2]];
            }
            *area += el
                .add_point(pos, st, &idx, &w, self.weights[q])
                .ok_or(self.faces[r])?;
        }
        Ok(())
    }
}

impl<T: Scalar> Classes<'_, T> {
    /// The element of non-regular face `r`: its class's points, through its vertex map;
    /// otherwise as [`Regular::element`].
    fn element(
        &self,
        r: usize,
        pos: &[Vec3<T>],
        el: &mut Element<T>,
        area: &mut T,
    ) -> Result<(), u32> {
        el.clear();
        let c = self.face_class[r] as usize;
        let map = &self.map[self.map_offsets[r] as usize..self.map_offsets[r + 1] as usize];
        for pt in self.class_points[c] as usize..self.class_points[c + 1] as usize {
            let (a, b) = (
                self.point_entries[pt] as usize,
                self.point_entries[pt + 1] as usize,
            );
            let n = (b - a).min(REGION_VERTICES);
            let mut idx = [0u8; REGION_VERTICES];
            let mut w = [[T::ZERO; 3]; REGION_VERTICES];
            for i in 0..n {
                idx[i] = el.local(map[self.entry_local[a + i] as usize]);
                let e = &self.entry_weights[3 * (a + i)..3 * (a + i) + 3];
                w[i] = [e[0], e[1], e[2]];
            }
            *area += el
                .add_point(
                    pos,
                    &el.verts_copy(),
                    &idx[..n],
                    &w[..n],
                    self.point_weights[pt],
                )
                .ok_or(self.faces[r])?;
        }
        Ok(())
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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::super::FlowOptions;
    use super::*;
    use crate::quadrature::RULE7;
    use crate::scalar::{cross, norm, sub};

    /// Hat functions on one triangle (value `1 - u - v`, `u`, `v`): the element is the
    /// linear finite element's, the cotangent Laplacian and the mass `A (1 + [i = j]) / 12`
    /// (the seven-point rule integrates their quadratic products exactly).
    #[test]
    fn hat_functions_give_the_cotangent_laplacian_and_the_linear_mass() {
        let pos = [[0.3, -0.2, 0.1], [2.1, 0.4, -0.3], [0.7, 1.9, 0.5]];
        let verts = [0u32, 1, 2];
        let mut el = Element::<f64>::new();
        for v in verts {
            el.local(v);
        }
        let mut area = 0.0;
        for (b, wq) in RULE7 {
            let (u, v) = (b[1], b[2]);
            let w = [[1.0 - u - v, -1.0, -1.0], [u, 1.0, 0.0], [v, 0.0, 1.0]];
            area += el
                .add_point(&pos, &verts, &[0, 1, 2], &w, 0.5 * wq)
                .unwrap();
        }
        let a = 0.5 * norm(cross(sub(pos[1], pos[0]), sub(pos[2], pos[0])));
        assert!((area - a).abs() < 1e-14 * a, "{area} vs {a}");
        let cot = |k: usize| {
            // Cotangent of the angle at corner k.
            let (e1, e2) = (sub(pos[(k + 1) % 3], pos[k]), sub(pos[(k + 2) % 3], pos[k]));
            dot(e1, e2) / norm(cross(e1, e2))
        };
        for i in 0..3 {
            for j in 0..3 {
                let l = if i == j {
                    0.5 * (cot((i + 1) % 3) + cot((i + 2) % 3))
                } else {
                    -0.5 * cot(3 - i - j)
                };
                let m = a * if i == j { 2.0 } else { 1.0 } / 12.0;
                assert!(
                    (el.l[i][j] - l).abs() < 1e-14,
                    "L[{i}][{j}] {} vs {l}",
                    el.l[i][j]
                );
                assert!(
                    (el.m[i][j] - m).abs() < 1e-14,
                    "M[{i}][{j}] {} vs {m}",
                    el.m[i][j]
                );
            }
        }
        // A degenerate triangle has no element.
        let flat = [[0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]];
        let w = [
            [1.0 / 3.0, -1.0, -1.0],
            [1.0 / 3.0, 1.0, 0.0],
            [1.0 / 3.0, 0.0, 1.0],
        ];
        assert_eq!(el.add_point(&flat, &verts, &[0, 1, 2], &w, 0.5), None);
    }

    /// On a flat mesh the rows of `L` annihilate constants and linear functions (the
    /// Laplacian of `a x + b y + c` is zero and the unknowns' basis functions vanish on
    /// the boundary); every element's mass sums to its area, and the areas to the
    /// domain's. (A triangle: at its corners, on one face each, the limit is a box spline
    /// like everywhere else and the quadrature exact; a square grid's corners on two faces
    /// are not, and integrate to about 1e-5.)
    #[test]
    fn flat_stiffness_annihilates_linear_functions_and_mass_sums_to_the_area() {
        let n = 6;
        let mut owned = Owned::triangle(n);
        let mut mesh = owned.mesh();
        let opts = FlowOptions {
            tau: Some(0.1),
            ..Default::default()
        };
        let mut arenas = Arenas::new(&mesh, opts);
        let mut flow = arenas.flow(&mut mesh);
        assert!(!flow.regular.faces.is_empty() && !flow.classes.faces.is_empty());
        let area = flow.assemble().unwrap();
        let exact = libm::sqrt(3.0) / 4.0 * (n * n) as f64;
        assert!((area - exact).abs() < 1e-14 * exact, "{area} vs {exact}");
        let pos = flow.mesh.positions();
        for r in 0..flow.layout.unknowns {
            let (a, b) = flow.pattern.row(r);
            let (mut l1, mut lx, mut ly, mut size) = (0.0, 0.0, 0.0, 0.0f64);
            for s in a..b {
                let p = pos[flow.pattern.cols[s] as usize];
                let l = flow.stiff[s];
                (l1, lx, ly) = (l1 + l, lx + l * (p[0] - 0.3), ly + l * (2.0 * p[1] + 1.0));
                size = size.max(l.abs());
            }
            for (what, x) in [("1", l1), ("x", lx), ("2 y + 1", ly)] {
                assert!(x.abs() < 1e-14 * size, "row {r}: L ({what}) = {x:e}");
            }
        }
        // Element by element, in the order `assemble` adds them.
        let mut el = Element::new();
        let mut total = 0.0;
        let mut check = |el: &Element<f64>, a: f64| {
            let m: f64 = (0..el.n).flat_map(|i| el.m[i][..el.n].iter()).sum();
            assert!((m - a).abs() < 1e-14 * a, "mass {m} vs area {a}");
            for i in 0..el.n {
                let row: f64 = el.l[i][..el.n].iter().sum();
                assert!(row.abs() < 1e-14, "element row {i} of L sums to {row:e}");
            }
            total += a;
        };
        for r in 0..flow.regular.faces.len() {
            let mut a = 0.0;
            flow.regular.element(r, pos, &mut el, &mut a).unwrap();
            check(&el, a);
        }
        for r in 0..flow.classes.faces.len() {
            let mut a = 0.0;
            flow.classes.element(r, pos, &mut el, &mut a).unwrap();
            check(&el, a);
        }
        assert!((total - exact).abs() < 1e-14 * exact, "{total} vs {exact}");
    }

    /// The mass matrix is only kept for time steps; the steady-state iteration's
    /// assembly leaves it empty and still fills `L`, the same `L`.
    #[test]
    fn the_steady_state_assembles_the_same_stiffness_without_mass() {
        let bump = |x: f64, y: f64| 0.2 * libm::sin(x) * libm::cos(y);
        let mut stiff = std::vec::Vec::new();
        for tau in [Some(0.1), None] {
            let mut owned = Owned::triangle(5).lift(bump);
            let mut mesh = owned.mesh();
            let mut arenas = Arenas::new(
                &mesh,
                FlowOptions {
                    tau,
                    ..Default::default()
                },
            );
            let mut flow = arenas.flow(&mut mesh);
            flow.assemble().unwrap();
            assert_eq!(
                flow.mass.len(),
                if tau.is_some() {
                    flow.layout.nonzeros
                } else {
                    0
                }
            );
            stiff.push(flow.stiff.to_vec());
        }
        assert_eq!(stiff[0], stiff[1]);
    }
}
