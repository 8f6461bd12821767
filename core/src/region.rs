//! The local neighbourhood of one face (its corners' one-rings) and its refinement toward
//! one of the four children: the engine behind exact evaluation and stencil tables.

use crate::mesh::{ControlMesh, MeshIndex};
use crate::rules::{
    concave_flat_weights, interior_edge_weights, is_concave_sector, Beta, VertexTag,
    CONCAVE_FLATNESS, MAX_VALENCE, REGULAR_GAMMA,
};
use crate::scalar::Scalar;

/// Most vertices a region can hold: the union of three closed one-rings.
pub const REGION_VERTICES: usize = 3 * MAX_VALENCE + 4;
/// Most faces a region can hold: the faces around three vertices.
pub const REGION_FACES: usize = 3 * MAX_VALENCE;
/// Most parents one refined vertex depends on (an interior vertex and its ring).
pub const MAX_RULE: usize = MAX_VALENCE + 1;
/// Slots of the per-vertex flags looked up by a local vertex number: a power of two
/// above [`REGION_VERTICES`], so `number & (VERTEX_SLOTS - 1)` is a visible bound (local
/// numbers are below `REGION_VERTICES` by construction, the mask changes none).
const VERTEX_SLOTS: usize = 64;
const _: () = assert!(REGION_VERTICES <= VERTEX_SLOTS && VERTEX_SLOTS.is_power_of_two());

/// A face's neighbourhood. Face 0 is the face itself, with local vertices 0, 1, 2 as its
/// corners in order; those three have complete one-rings, outer vertices need not.
#[derive(Clone)]
pub struct Region<T: Scalar> {
    pub(crate) nv: usize,
    pub(crate) nf: usize,
    pub(crate) faces: [[u8; 3]; REGION_FACES],
    /// Bit `i` set: edge `(faces[f][i], faces[f][i + 1])` is a crease.
    pub(crate) crease: [u8; REGION_FACES],
    /// Sector gamma at each face corner.
    pub(crate) gamma: [[T; 3]; REGION_FACES],
    pub(crate) tag: [VertexTag; VERTEX_SLOTS],
    /// The vertex is a corner with a concave sector: its spokes get Biermann's flatness
    /// modification, and the region holds its whole fan.
    pub(crate) concave: [bool; VERTEX_SLOTS],
    /// Global control vertex of each local vertex (level 0 only).
    pub(crate) origin: [u32; REGION_VERTICES],
    /// Global face of each local face (level 0 only).
    pub(crate) face_origin: [u32; REGION_FACES],
    pub(crate) beta: Beta,
}

/// The refinement of a region toward one child: what each new local vertex is (a vertex
/// point or an edge point of the parent's local vertices). Its subdivision rule follows
/// from the parent ([`Region::rule`]), so no table of weights is kept.
#[derive(Clone, Copy)]
pub struct Children {
    pub(crate) n: usize,
    ids: [ChildVertex; REGION_VERTICES],
}

/// One refined vertex's weights over the parent's local vertices.
pub struct Rule<T> {
    /// Number of parents.
    pub len: usize,
    /// Parent local vertices.
    pub idx: [u8; MAX_RULE],
    /// Their weights.
    pub w: [T; MAX_RULE],
}

/// Errors of region construction: only a configuration beyond the fixed capacities.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RegionOverflow;

/// How the edge point on an interior spoke of a concave corner is flattened: `(1 - s)`
/// times the plain rule plus `s` times the tangent-plane part (see
/// [`crate::rules::concave_flat_weights`]).
#[derive(Clone, Copy)]
pub(crate) struct FlatSpoke {
    /// `s`.
    pub flatness: f64,
    /// Weights `(corner, p_0, p_k)` of the tangent-plane part.
    pub weights: (f64, f64, f64),
    /// The sector's first crease spoke.
    pub p0: u8,
    /// Its last crease spoke.
    pub pk: u8,
}

/// A vertex of the refined mesh: a vertex point (`a == b`) or an edge point.
#[derive(Clone, Copy, PartialEq, Eq)]
struct ChildVertex {
    a: u8,
    b: u8,
}
fn vp(a: u8) -> ChildVertex {
    ChildVertex { a, b: a }
}
fn ep(a: u8, b: u8) -> ChildVertex {
    if a < b {
        ChildVertex { a, b }
    } else {
        ChildVertex { a: b, b: a }
    }
}

impl<T: Scalar> Region<T> {
    /// An empty region (a buffer for [`Self::refine_into`]).
    pub fn empty(beta: Beta) -> Self {
        Region {
            nv: 0,
            nf: 0,
            faces: [[0; 3]; REGION_FACES],
            crease: [0; REGION_FACES],
            gamma: [[T::ZERO; 3]; REGION_FACES],
            tag: [VertexTag::Smooth; VERTEX_SLOTS],
            concave: [false; VERTEX_SLOTS],
            origin: [0; REGION_VERTICES],
            face_origin: [u32::MAX; REGION_FACES],
            beta,
        }
    }

    /// Clears the region for reuse (only the counts and what refinement reads unwritten).
    fn reset(&mut self, beta: Beta) {
        self.nv = 0;
        self.nf = 0;
        self.beta = beta;
    }

    /// The tag of local vertex `x`.
    pub(crate) fn vertex_tag(&self, x: u8) -> VertexTag {
        self.tag[x as usize & (VERTEX_SLOTS - 1)]
    }
    /// Whether local vertex `x` is a corner with a concave sector.
    pub(crate) fn is_concave(&self, x: u8) -> bool {
        self.concave[x as usize & (VERTEX_SLOTS - 1)]
    }
    /// Local vertices: `nv <= REGION_VERTICES` (every push checks), so the `min` changes
    /// nothing but spares the checks of the loops over them.
    fn vertices(&self) -> usize {
        self.nv.min(REGION_VERTICES)
    }
    /// Local faces: `nf <= REGION_FACES` (every push checks), the `min` as above.
    fn face_slots(&self) -> usize {
        self.nf.min(REGION_FACES)
    }

    /// The neighbourhood of `face` in `mesh`: all faces touching one of its corners.
    pub fn from_mesh<I: MeshIndex>(
        mesh: &ControlMesh<'_, T, I>,
        face: usize,
    ) -> Result<Self, RegionOverflow> {
        let mut r = Region::empty(mesh.beta());
        r.build(mesh, face)?;
        Ok(r)
    }

    /// [`Self::from_mesh`] into this region (overwritten), so no region is copied out.
    pub fn build<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        face: usize,
    ) -> Result<(), RegionOverflow> {
        self.reset(mesh.beta());
        let corners = mesh.face(face);
        for &c in &corners {
            self.local_vertex(mesh, c)?;
        }
        self.push_face(mesh, 3 * face as u32)?;
        for &c in &corners {
            self.push_fan(mesh, c)?;
        }
        // The flatness rule of a concave corner's spoke needs the corner's whole sector.
        let around_corners = self.vertices();
        for i in 0..around_corners {
            if self.concave[i] {
                self.push_fan(mesh, self.origin[i])?;
            }
        }
        Ok(())
    }

    /// Adds every face around global vertex `v` that the region does not hold yet.
    fn push_fan<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        v: u32,
    ) -> Result<(), RegionOverflow> {
        let mut overflow = false;
        mesh.for_each_outgoing(v, |m, h| {
            let f = h / 3;
            if !self.has_global_face(m, f) && self.push_face(m, 3 * f).is_err() {
                overflow = true;
            }
        });
        if overflow {
            return Err(RegionOverflow);
        }
        Ok(())
    }

    fn has_global_face<I: MeshIndex>(&self, _mesh: &ControlMesh<'_, T, I>, f: u32) -> bool {
        self.face_origin[..self.face_slots()].contains(&f)
    }

    fn local_vertex<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        g: u32,
    ) -> Result<u8, RegionOverflow> {
        let nv = self.nv;
        if let Some(i) = self.origin[..self.vertices()].iter().position(|&o| o == g) {
            return Ok(i as u8);
        }
        if nv >= REGION_VERTICES {
            return Err(RegionOverflow);
        }
        self.origin[nv] = g;
        self.tag[nv] = mesh.tag(g);
        self.concave[nv] = mesh.is_concave_corner(g);
        self.nv = nv + 1;
        Ok(nv as u8)
    }

    fn push_face<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        h0: u32,
    ) -> Result<(), RegionOverflow> {
        let nf = self.nf;
        if nf >= REGION_FACES {
            return Err(RegionOverflow);
        }
        let g = mesh.face((h0 / 3) as usize);
        let mut l = [0u8; 3];
        let mut bits = 0u8;
        let mut gam = [T::ZERO; 3];
        for k in 0..3 {
            l[k] = self.local_vertex(mesh, g[k])?;
            if mesh.is_crease(h0 + k as u32) {
                bits |= 1 << k;
            }
            gam[k] = mesh.corner_gamma(h0 + k as u32);
        }
        // `local_vertex` leaves `nf` as it is.
        self.faces[nf] = l;
        self.crease[nf] = bits;
        self.gamma[nf] = gam;
        self.face_origin[nf] = h0 / 3;
        self.nf = nf + 1;
        Ok(())
    }

    /// Number of local vertices.
    pub fn vertex_count(&self) -> usize {
        self.nv
    }
    /// Global control vertex of local vertex `i` (meaningful at level 0).
    pub fn origin(&self, i: usize) -> u32 {
        self.origin[i]
    }
    /// The global control vertex of each local vertex (meaningful at level 0).
    pub fn origins(&self) -> &[u32] {
        &self.origin[..self.vertices()]
    }

    /// The vertex `z` of the face `(x, y, z)` holding the directed edge `x -> y`.
    pub(crate) fn opp(&self, x: u8, y: u8) -> Option<u8> {
        for f in &self.faces[..self.face_slots()] {
            for k in 0..3 {
                if f[k] == x && f[(k + 1) % 3] == y {
                    return Some(f[(k + 2) % 3]);
                }
            }
        }
        None
    }

    /// The face holding the directed edge `x -> y`: its crease bits, its corners'
    /// gammas, and the corner slot of `x`.
    fn find_directed(&self, x: u8, y: u8) -> Option<(u8, [T; 3], usize)> {
        let nf = self.face_slots();
        let faces = self.faces[..nf].iter().zip(&self.crease[..nf]);
        for ((f, &crease), gamma) in faces.zip(&self.gamma[..nf]) {
            for k in 0..3 {
                if f[k] == x && f[(k + 1) % 3] == y {
                    return Some((crease, *gamma, k));
                }
            }
        }
        None
    }

    /// Whether edge `{x, y}` is a crease (false if it is not in the region).
    pub(crate) fn is_crease(&self, x: u8, y: u8) -> bool {
        if let Some((crease, _, k)) = self
            .find_directed(x, y)
            .or_else(|| self.find_directed(y, x))
        {
            crease & (1 << k) != 0
        } else {
            false
        }
    }

    /// Gamma of the sector of `x` holding edge `{x, y}`.
    pub(crate) fn gamma_at(&self, x: u8, y: u8) -> T {
        if let Some((_, gamma, k)) = self.find_directed(x, y) {
            return gamma[k % 3];
        }
        if let Some((_, gamma, k)) = self.find_directed(y, x) {
            return gamma[(k + 1) % 3];
        }
        T::from_f64(REGULAR_GAMMA)
    }

    /// The one-ring of `x` in counter-clockwise order, starting for a vertex on a crease
    /// or boundary at the first neighbour of the fan (for a crease vertex inside the
    /// mesh, at a crease edge). Returns `(ring, len, faces)`; `faces == len` when closed.
    pub(crate) fn ring(&self, x: u8) -> ([u8; MAX_VALENCE + 1], usize, usize) {
        let mut ring = [0u8; MAX_VALENCE + 1];
        // Any neighbour to begin with.
        let mut first = None;
        for f in &self.faces[..self.face_slots()] {
            for k in 0..3 {
                if f[k] == x {
                    first = Some(f[(k + 1) % 3]);
                }
            }
        }
        let Some(mut y) = first else {
            return (ring, 0, 0);
        };
        // Walk clockwise to the start of the fan (or once around).
        let y0 = y;
        for _ in 0..=MAX_VALENCE {
            match self.opp(y, x) {
                Some(w) if w != y0 => y = w,
                Some(_) => {
                    // Closed fan: begin at a crease edge if there is one, for sectors.
                    y = y0;
                    let mut c = y0;
                    for _ in 0..=MAX_VALENCE {
                        if self.is_crease(x, c) {
                            y = c;
                            break;
                        }
                        match self.opp(x, c) {
                            Some(n) if n != y0 => c = n,
                            _ => break,
                        }
                    }
                    break;
                }
                None => break,
            }
        }
        let start = y;
        let mut len = 0;
        let mut faces = 0;
        ring[0] = start;
        len += 1;
        let mut cur = start;
        for _ in 0..=MAX_VALENCE {
            match self.opp(x, cur) {
                Some(n) => {
                    faces += 1;
                    if n == start {
                        break;
                    }
                    if len > MAX_VALENCE {
                        break;
                    }
                    ring[len] = n;
                    len += 1;
                    cur = n;
                }
                None => break,
            }
        }
        (ring, len, faces)
    }

    /// The edge rule for `{a, b}`: weights of `a`, `b` and of the two opposite vertices.
    pub(crate) fn edge_rule(&self, a: u8, b: u8) -> (T, T, Option<u8>, Option<u8>) {
        let c = self.opp(a, b);
        let d = self.opp(b, a);
        if self.is_crease(a, b) || c.is_none() || d.is_none() {
            let h = T::from_f64(0.5);
            return (h, h, None, None);
        }
        let ta = self.vertex_tag(a).is_tagged();
        let tb = self.vertex_tag(b).is_tagged();
        let (wa, wb) = interior_edge_weights(ta, self.gamma_at(a, b), tb, self.gamma_at(b, a));
        (wa, wb, c, d)
    }

    /// Whether the edge rule of `{a, b}` is Loop's `3/8, 3/8, 1/8, 1/8`.
    pub(crate) fn edge_is_standard(&self, a: u8, b: u8) -> bool {
        if self.flat_spoke(a, b).is_some() || self.flat_spoke(b, a).is_some() {
            return false;
        }
        let (wa, wb, c, d) = self.edge_rule(a, b);
        let s = T::from_f64(0.375);
        c.is_some() && d.is_some() && wa == s && wb == s
    }

    /// If `x` is a concave corner and `{x, y}` an interior spoke of a concave sector of
    /// it: how the spoke's edge point is flattened.
    pub(crate) fn flat_spoke(&self, x: u8, y: u8) -> Option<FlatSpoke> {
        if !self.is_concave(x) || self.is_crease(x, y) {
            return None;
        }
        let (p, k, i) = self.sector_at(x, y);
        let gamma = self.gamma_at(x, y).to_f64();
        if i == 0 || i >= k || !is_concave_sector(k, gamma) {
            return None;
        }
        Some(FlatSpoke {
            flatness: CONCAVE_FLATNESS,
            weights: concave_flat_weights(k, i, gamma),
            p0: p[0],
            // `k <= MAX_VALENCE` (`sector_at` caps it): the `min` only spares the check.
            pk: p[k.min(MAX_VALENCE)],
        })
    }

    /// The sector of `x` holding spoke `y`: its spokes `p_0 .. p_k` counter-clockwise,
    /// `k`, and the index of `y` (of the face `(x, y, next)` when `y` is a crease spoke).
    pub(crate) fn sector_at(&self, x: u8, y: u8) -> ([u8; MAX_VALENCE + 1], usize, usize) {
        let (ring, len, faces) = self.ring(x);
        // `len <= MAX_VALENCE + 1` (the ring's size): the `min` only spares the checks.
        let len = len.min(MAX_VALENCE + 1);
        // The fan as a list of `faces + 1` spokes (a closed fan repeats its first spoke).
        let mut e = [0u8; MAX_VALENCE + 2];
        e[..len].copy_from_slice(&ring[..len]);
        let mut ne = len;
        if faces == len && len > 0 {
            e[len] = ring[0];
            ne += 1;
        }
        let face_at = e[..ne.saturating_sub(1)]
            .iter()
            .position(|&p| p == y)
            .unwrap_or(0);
        let mut s = face_at;
        while s > 0 && !self.is_crease(x, e[s]) {
            s -= 1;
        }
        let mut t = face_at + 1;
        while t + 1 < ne && !self.is_crease(x, e[t]) {
            t += 1;
        }
        let t = t.min(ne.saturating_sub(1)).max(s);
        let k = (t - s).min(MAX_VALENCE);
        let mut out = [0u8; MAX_VALENCE + 1];
        // `s + k <= t < ne`: the `k + 1` spokes from `s` are all in `e`.
        for (o, &p) in out.iter_mut().zip(e.iter().skip(s)).take(k + 1) {
            *o = p;
        }
        (out, k, face_at - s)
    }

    /// Refines toward child `child` of face 0 (0, 1, 2: the corner children at local
    /// vertices 0, 1, 2; 3: the middle child) into `out` (overwritten), returning what its
    /// vertices are; [`Self::rule`] and [`Self::apply`] give their weights over this
    /// region's vertices.
    pub fn refine_into(
        &self,
        child: usize,
        out: &mut Region<T>,
    ) -> Result<Children, RegionOverflow> {
        let target: [ChildVertex; 3] = match child {
            0 => [vp(0), ep(0, 1), ep(0, 2)],
            1 => [ep(0, 1), vp(1), ep(1, 2)],
            2 => [ep(0, 2), ep(1, 2), vp(2)],
            _ => [ep(1, 2), ep(0, 2), ep(0, 1)],
        };
        out.reset(self.beta);
        let out = &mut *out;
        let mut ids = [vp(0); REGION_VERTICES];
        // The target child first, so that its corners become local vertices 0, 1, 2.
        let (vs, cbits, gam) = child_face(self, 0, child);
        // Rotate the target child so that its corners come in `target` order.
        let r = (0..3).find(|&r| vs[r] == target[0]).unwrap_or(0);
        let rot = |i: usize| (i + r) % 3;
        let vs = [vs[rot(0)], vs[rot(1)], vs[rot(2)]];
        let cbits = (0..3).fold(0u8, |acc, i| acc | (((cbits >> rot(i)) & 1) << i));
        let gam = [gam[rot(0)], gam[rot(1)], gam[rot(2)]];
        push_child(self, out, &mut ids, vs, cbits, gam)?;
        let mut pushed = [0u8; REGION_FACES];
        pushed[0] = 1 << child;
        for fi in 0..self.face_slots() {
            for ci in 0..4 {
                if fi == 0 && ci == child {
                    continue;
                }
                let (vs, cbits, gam) = child_face(self, fi, ci);
                if vs.iter().any(|v| target.contains(v)) {
                    push_child(self, out, &mut ids, vs, cbits, gam)?;
                    pushed[fi] |= 1 << ci;
                }
            }
        }
        // A concave corner that made it into the child brings its whole fan (its corner
        // children), so that its spokes' flatness rule can be formed at the next level.
        for z in 0..self.vertices() {
            if !self.concave[z] || !ids[..out.vertices()].contains(&vp(z as u8)) {
                continue;
            }
            for fi in 0..self.face_slots() {
                for ci in 0..3 {
                    if self.faces[fi][ci] as usize != z || pushed[fi] & (1 << ci) != 0 {
                        continue;
                    }
                    let (vs, cbits, gam) = child_face(self, fi, ci);
                    push_child(self, out, &mut ids, vs, cbits, gam)?;
                    pushed[fi] |= 1 << ci;
                }
            }
        }
        Ok(Children { n: out.nv, ids })
    }

    /// Applies the rules of `children` to per-vertex data of `dim` scalars each:
    /// `new[i] = sum w old[j]` for every child vertex `i` ([`RegionOverflow`] where `old`
    /// does not hold this region's vertices or `new` the children's).
    pub fn apply(
        &self,
        children: &Children,
        old: &[T],
        new: &mut [T],
        dim: usize,
    ) -> Result<(), RegionOverflow> {
        if dim == 0 {
            return Ok(());
        }
        // `n <= REGION_VERTICES` (every push checks): the `min` only spares the check.
        let ids = &children.ids[..children.n.min(REGION_VERTICES)];
        let rows = new.get_mut(..ids.len() * dim).ok_or(RegionOverflow)?;
        for (&cv, row) in ids.iter().zip(rows.chunks_exact_mut(dim)) {
            let rule = self.rule_of(cv);
            for x in row.iter_mut() {
                *x = T::ZERO;
            }
            for (&j, &w) in rule.idx.iter().zip(&rule.w).take(rule.len) {
                let j = j as usize;
                let src = old.get(j * dim..(j + 1) * dim).ok_or(RegionOverflow)?;
                for (x, &s) in row.iter_mut().zip(src) {
                    *x += w * s;
                }
            }
        }
        Ok(())
    }

    /// The rule of child vertex `cv` over this region's vertices.
    fn rule_of(&self, cv: ChildVertex) -> Rule<T> {
        let mut rule = Rule {
            len: 0,
            idx: [0; MAX_RULE],
            w: [T::ZERO; MAX_RULE],
        };
        self.rule_for(cv, &mut rule);
        rule
    }

    /// The rule of child vertex `i` of `children` over this region's vertices.
    pub fn rule(&self, children: &Children, i: usize) -> Rule<T> {
        self.rule_of(children.ids[i])
    }

    fn rule_for(&self, cv: ChildVertex, rules: &mut Rule<T>) {
        let push = |rules: &mut Rule<T>, j: u8, w: T| {
            let n = rules.len;
            let parents = rules.idx.iter().zip(rules.w.iter_mut()).take(n);
            if let Some((_, wm)) = parents.into_iter().find(|(&i, _)| i == j) {
                *wm += w;
            } else if n < MAX_RULE {
                rules.idx[n] = j;
                rules.w[n] = w;
                rules.len += 1;
            }
        };
        if cv.a == cv.b {
            let a = cv.a;
            match self.vertex_tag(a) {
                VertexTag::Corner => push(rules, a, T::ONE),
                VertexTag::Crease => {
                    let (ring, len, _) = self.ring(a);
                    // `len <= MAX_VALENCE + 1` (the ring's size): the `min` spares the check.
                    let len = len.min(MAX_VALENCE + 1);
                    let mut ends = [a; 2];
                    let mut m = 0;
                    for &p in &ring[..len] {
                        if self.is_crease(a, p) && m < 2 {
                            ends[m] = p;
                            m += 1;
                        }
                    }
                    push(rules, a, T::from_f64(0.75));
                    push(rules, ends[0], T::from_f64(0.125));
                    push(rules, ends[1], T::from_f64(0.125));
                }
                VertexTag::Smooth | VertexTag::Dart => {
                    let (ring, len, _) = self.ring(a);
                    let len = len.min(MAX_VALENCE + 1);
                    let beta: T = self.beta.weight(len);
                    push(rules, a, T::ONE - T::from_usize(len) * beta);
                    for &p in &ring[..len] {
                        push(rules, p, beta);
                    }
                }
            }
        } else {
            let (wa, wb, c, d) = self.edge_rule(cv.a, cv.b);
            // Biermann's flatness modification on the spokes of a concave corner; an edge
            // joining two concave corners keeps the plain rule (as in `refine`).
            let flat = match (self.flat_spoke(cv.a, cv.b), self.flat_spoke(cv.b, cv.a)) {
                (Some(f), None) => Some((cv.a, f)),
                (None, Some(f)) => Some((cv.b, f)),
                _ => None,
            };
            let keep = match flat {
                Some((_, f)) => T::ONE - T::from_f64(f.flatness),
                None => T::ONE,
            };
            let sc = |w: T| if flat.is_some() { keep * w } else { w };
            push(rules, cv.a, sc(wa));
            push(rules, cv.b, sc(wb));
            if let (Some(c), Some(d)) = (c, d) {
                push(rules, c, sc(T::from_f64(0.125)));
                push(rules, d, sc(T::from_f64(0.125)));
            }
            if let Some((x, f)) = flat {
                let s = T::from_f64(f.flatness);
                let (wc, w0, wk) = f.weights;
                push(rules, x, s * T::from_f64(wc));
                push(rules, f.p0, s * T::from_f64(w0));
                push(rules, f.pk, s * T::from_f64(wk));
            }
        }
    }
}

fn child_face<T: Scalar>(
    parent: &Region<T>,
    fi: usize,
    ci: usize,
) -> ([ChildVertex; 3], u8, [T; 3]) {
    // Face numbers come from loops below `nf`: the `min` only spares the checks.
    let fi = fi.min(REGION_FACES - 1);
    let f = parent.faces[fi];
    let bits = parent.crease[fi];
    let cr = |k: usize| (bits >> k) & 1;
    let g = T::from_f64(REGULAR_GAMMA);
    match ci {
        0..=2 => {
            let k = ci;
            let a = f[k];
            let b = f[(k + 1) % 3];
            let c = f[(k + 2) % 3];
            // Child (VP a, EP ab, EP ca): its edges lie on ab, inside, on ca.
            (
                [vp(a), ep(a, b), ep(c, a)],
                cr(k) | (cr((k + 2) % 3) << 2),
                [parent.gamma[fi][k], g, g],
            )
        }
        _ => ([ep(f[1], f[2]), ep(f[2], f[0]), ep(f[0], f[1])], 0, [g; 3]),
    }
}

fn push_child<T: Scalar>(
    parent: &Region<T>,
    out: &mut Region<T>,
    ids: &mut [ChildVertex; REGION_VERTICES],
    vs: [ChildVertex; 3],
    cbits: u8,
    gam: [T; 3],
) -> Result<(), RegionOverflow> {
    let nf = out.nf;
    if nf >= REGION_FACES {
        return Err(RegionOverflow);
    }
    let mut l = [0u8; 3];
    for k in 0..3 {
        l[k] = out_vertex(out, ids, vs[k], parent)?;
    }
    // `out_vertex` leaves `nf` as it is.
    out.faces[nf] = l;
    out.crease[nf] = cbits;
    out.gamma[nf] = gam;
    out.face_origin[nf] = u32::MAX;
    out.nf = nf + 1;
    Ok(())
}

fn out_vertex<T: Scalar>(
    out: &mut Region<T>,
    ids: &mut [ChildVertex; REGION_VERTICES],
    cv: ChildVertex,
    parent: &Region<T>,
) -> Result<u8, RegionOverflow> {
    let nv = out.nv;
    if let Some(i) = ids[..out.vertices()].iter().position(|&c| c == cv) {
        return Ok(i as u8);
    }
    if nv >= REGION_VERTICES {
        return Err(RegionOverflow);
    }
    ids[nv] = cv;
    out.tag[nv] = if cv.a == cv.b {
        parent.vertex_tag(cv.a)
    } else if parent.is_crease(cv.a, cv.b) {
        VertexTag::Crease
    } else {
        VertexTag::Smooth
    };
    out.concave[nv] = cv.a == cv.b && parent.is_concave(cv.a);
    out.origin[nv] = u32::MAX;
    out.nv = nv + 1;
    Ok(nv as u8)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::mesh::{MeshLayout, TagOptions};
    use std::vec;
    use std::vec::Vec;

    /// Data too short for the region or its children is an error, not a panic.
    #[test]
    fn apply_reports_short_data() {
        let n = 4;
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut p: Vec<[f64; 3]> = vec![];
        for j in 0..=n {
            for i in 0..=n {
                p.push([i as f64, j as f64, 0.0]);
            }
        }
        let mut f = vec![];
        for j in 0..n {
            for i in 0..n {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let l = MeshLayout::new(p.len(), f.len());
        let (mut w, mut b) = (vec![0u32; l.words()], vec![0u8; l.bytes()]);
        let mut s = vec![0.0f64; l.scalars()];
        let tags = TagOptions::default();
        let mesh = ControlMesh::new(&mut p, &f, &mut w, &mut b, &mut s, &tags).unwrap();
        let region = Region::from_mesh(&mesh, 12).unwrap();
        let mut child = Region::empty(mesh.beta());
        let children = region.refine_into(3, &mut child).unwrap();
        let (nv, nc) = (region.vertex_count(), child.vertex_count());
        let old: Vec<f64> = (0..3 * nv).map(|i| i as f64).collect();
        let mut new = vec![0.0; 3 * nc];
        assert_eq!(region.apply(&children, &old, &mut new, 3), Ok(()));
        assert_eq!(
            region.apply(&children, &old, &mut new[..3 * nc - 1], 3),
            Err(RegionOverflow)
        );
        assert_eq!(
            region.apply(&children, &old[..3], &mut new, 3),
            Err(RegionOverflow)
        );
    }
}
