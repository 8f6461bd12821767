//! Subdivision rules (the Sdc layer): Loop's and Warren's interior weights, Biermann's
//! crease/corner weights, and the vertex limit masks. Pure functions of valences and angles.

use crate::scalar::Scalar;

/// The largest number of edges at a vertex that the engine supports.
///
/// Interior vertices of valence 3..=16 and crease/corner vertices with up to 15 faces
/// (16 edges) are accepted; anything above is [`crate::MeshError::UnsupportedValence`].
pub const MAX_VALENCE: usize = 16;

/// Which interior vertex weight `beta(n)` the refinement uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Beta {
    /// Loop's `beta(n) = (5/8 - (3/8 + cos(2 pi / n) / 4)^2) / n`, the default: it is what
    /// Stam's evaluation and OpenSubdiv use.
    #[default]
    Loop,
    /// Warren's `3 / (8 n)` for `n > 3` and `3/16` for `n = 3`.
    Warren,
}

impl Beta {
    /// `beta(n)` for an interior vertex of valence `n`.
    pub fn weight<T: Scalar>(self, n: usize) -> T {
        let nf = n as f64;
        let b = match self {
            Beta::Loop => {
                let c = 0.375 + 0.25 * libm::cos(2.0 * core::f64::consts::PI / nf);
                (0.625 - c * c) / nf
            }
            Beta::Warren => {
                if n == 3 {
                    3.0 / 16.0
                } else {
                    3.0 / (8.0 * nf)
                }
            }
        };
        T::from_f64(b)
    }

    /// Weight `w` of each ring vertex in the limit position mask `(1 - n w) c + w sum p_i`,
    /// `w = 1 / (n + 3 / (8 beta))`.
    pub fn limit_ring_weight<T: Scalar>(self, n: usize) -> T {
        let b: f64 = self.weight::<f64>(n);
        T::from_f64(1.0 / (n as f64 + 3.0 / (8.0 * b)))
    }
}

/// The vertex classes of a tagged mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VertexTag {
    /// No crease edge: Loop's interior rule.
    #[default]
    Smooth,
    /// Exactly one crease edge ends here: the interior rule applies to the vertex.
    Dart,
    /// Exactly two crease edges: the cubic B-spline rule `3/4 c + 1/8 (a + b)`.
    Crease,
    /// A kink: the vertex stays where it is.
    Corner,
}

impl VertexTag {
    /// Crease and corner vertices change the edge rules around them (Biermann's gamma).
    pub fn is_tagged(self) -> bool {
        matches!(self, VertexTag::Crease | VertexTag::Corner)
    }
}

/// Biermann's `gamma = 1/2 - cos(theta) / 4` for the sector angle parameter `theta`.
pub fn gamma_of_theta(theta: f64) -> f64 {
    0.5 - 0.25 * libm::cos(theta)
}

/// `theta_k` for a sector of `k` faces: `pi / k` at a crease vertex, `alpha / k` at a
/// corner with sector angle `alpha`.
pub fn sector_theta(tag: VertexTag, k: usize, alpha: f64) -> f64 {
    match tag {
        VertexTag::Corner => alpha / k as f64,
        _ => core::f64::consts::PI / k as f64,
    }
}

/// The gamma of a regular crease sector (`k = 3`), which reproduces Loop's edge rule.
pub const REGULAR_GAMMA: f64 = 0.375;

/// Weights `(w_a, w_b)` of the two end points of an interior (non-crease) edge; the two
/// opposite vertices always get `1/8` each.
///
/// `gamma_a` is the gamma of the sector of `a` that holds the edge, used only when `a`
/// is tagged; the same for `b`. Untagged ends give Loop's `3/8, 3/8`; one tagged end
/// `c` gives `(3/4 - gamma) c + gamma p`; two tagged ends the average of both one-sided
/// rules.
pub fn interior_edge_weights<T: Scalar>(
    a_tagged: bool,
    gamma_a: T,
    b_tagged: bool,
    gamma_b: T,
) -> (T, T) {
    let q = T::from_f64(0.75);
    let half = T::from_f64(0.5);
    match (a_tagged, b_tagged) {
        (false, false) => (T::from_f64(0.375), T::from_f64(0.375)),
        (true, false) => (q - gamma_a, gamma_a),
        (false, true) => (gamma_b, q - gamma_b),
        (true, true) => (
            half * ((q - gamma_a) + gamma_b),
            half * (gamma_a + (q - gamma_b)),
        ),
    }
}

/// Biermann's flatness weight `s` at concave corners: after each refinement the interior
/// points of a concave corner's one-ring move the fraction `s` of the way to their
/// tangent-plane part (the value of the authors' code).
pub const CONCAVE_FLATNESS: f64 = 0.5;

/// Sectors of a corner wider than this (radians) are concave and get the flatness
/// modification: `pi` plus 10 degrees, so that `1 / sin(alpha)` in the tangent-plane
/// projection stays below 6 and a corner on a nearly straight boundary keeps the plain
/// rules (its extra eigenvalue exceeds `1/2` by less than `0.01`).
pub const CONCAVE_MIN_ANGLE: f64 = core::f64::consts::PI * (1.0 + 1.0 / 18.0);

/// The sector angle parameter `theta` recovered from a sector's `gamma`
/// (`gamma = 1/2 - cos(theta) / 4`, so `theta = acos(2 - 4 gamma)`).
pub fn theta_of_gamma(gamma: f64) -> f64 {
    libm::acos((2.0 - 4.0 * gamma).clamp(-1.0, 1.0))
}

/// Whether the sector of `k` faces with gamma `gamma` at a corner vertex is concave:
/// `alpha = k theta` above [`CONCAVE_MIN_ANGLE`], with at least one interior spoke.
///
/// Biermann's rules alone give such a sector an eigenvalue above the tangent pair's `1/2`
/// (`1/2 + (cos(pi/k) - cos(alpha/k)) / 4`, on the interior spokes with the corner and
/// both crease spokes at rest), so its limit has no tangent plane; the flatness
/// modification ([`concave_flat_weights`]) damps that eigenvalue by `1 - s`.
pub fn is_concave_sector(k: usize, gamma: f64) -> bool {
    k >= 2 && k as f64 * theta_of_gamma(gamma) > CONCAVE_MIN_ANGLE
}

/// The tangent-plane part of spoke `i` (`0 < i < k`) of a concave corner sector, as
/// weights `(corner, p_0, p_k)` of the corner and the two crease spokes of the *parent*
/// level: `c + A (p_0 - c) / 2 + B (p_k - c) / 2` with `A = sin(alpha - i theta) /
/// sin(alpha)`, `B = sin(i theta) / sin(alpha)`.
///
/// After one refinement the corner stays, the crease spokes become `(c + p_0) / 2` and
/// `(c + p_k) / 2`, and the sector's tangent eigenvectors are `cos(i theta)` and
/// `sin(i theta)` on the spokes (eigenvalue `1/2`); the other eigenvectors vanish at the
/// corner and the crease spokes. So this is the projection of the new one-ring onto the
/// tangent modes, evaluated at spoke `i`, and the modified edge point is
/// `(1 - s) e_i + s P_i` with `s` = [`CONCAVE_FLATNESS`]. The corner and the crease
/// spokes do not move: the boundary stays the cubic B-spline of its control polygon.
pub fn concave_flat_weights(k: usize, i: usize, gamma: f64) -> (f64, f64, f64) {
    let theta = theta_of_gamma(gamma);
    let alpha = k as f64 * theta;
    let phi = i as f64 * theta;
    let sa = libm::sin(alpha);
    let a = libm::sin(alpha - phi) / sa;
    let b = libm::sin(phi) / sa;
    (1.0 - 0.5 * (a + b), 0.5 * a, 0.5 * b)
}
