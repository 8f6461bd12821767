//! # soapfilm-core
//!
//! The engine of soapfilm: extended Loop subdivision surfaces (Biermann, Levin & Zorin
//! 2000) with fixed B-spline boundaries, evaluated exactly, in `#![no_std]` Rust with no
//! heap. Every buffer is the caller's, sized by functions that say how much a mesh of a
//! given size needs; every failure is a small `Copy` error naming the element at fault
//! (a storage too small: the one [`Buffer`] enum names which).
//!
//! ## Layers, in the order data flows through them
//!
//! | module | owns | OpenSubdiv's analogue |
//! |---|---|---|
//! | [`scalar`] | `f32`/`f64` behind one trait, math through `libm` | — |
//! | [`rules`] | Loop/Warren `beta`, Biermann's `gamma`, limit-mask weights | Sdc |
//! | [`fit`] | boundary control polygons whose limit passes through given points | — |
//! | [`boundary`] | initial disk and annulus control meshes spanning boundary control polygons | — |
//! | [`grid`] | grid control meshes spanning a four-sided loop (panels), `const` sizes | — |
//! | [`mesh`] | validated triangles, half-edges, crease edges, vertex tags, sector gammas | Vtr (topology) |
//! | [`refine`] | one level of extended Loop or midpoint refinement of a whole mesh | Vtr (refinement) |
//! | [`region`] | a face's neighbourhood and its refinement toward one child | — |
//! | [`boxspline`] | the twelve quartic box-spline basis functions | Far patch basis |
//! | [`eval`] | exact limit points and derivatives, vertex limit masks | Bfr |
//! | [`tables`] | stencil tables: weights over control vertices at fixed parameter points | Far stencil tables |
//! | [`quadrature`] | degree-5 points per face, graded sub-triangles at irregular corners | — |
//! | [`classes`] | stencils of the faces that are not one box-spline patch, one per neighbourhood | Far stencil tables |
//! | [`sparse`] | symmetric sparse matrices in caller storage, conjugate gradients | — |
//! | [`flow`] | mass/stiffness assembly on the limit surface, the semi-implicit step, CG | — |
//! | [`height`] | minimal graphs: Newton's method on the heights of the control points | — |
//! | [`panel`] | a panel job end to end in four `const`-sized caller arrays | — |
//! | [`work`] | work budgets: computations that stop after so much work and resume | — |
//!
//! ## Exactness
//!
//! A face is evaluated by refining its neighbourhood (only the faces touching its corners)
//! until the parameter point lies in a sub-patch that is a quartic box spline: regular
//! interior, a regular crease edge, or a regular crease vertex (the last two with phantom
//! vertices reflected across the crease). A point at distance `d` from an irregular
//! vertex needs about `log2(1/d)` levels; a point on an irregular vertex (or within
//! `2^-(mantissa bits + 4)` of it) is evaluated by that vertex's limit masks.
//!
//! ## Reproducibility
//!
//! All transcendental functions come from `libm`; arithmetic is plain IEEE-754 in a fixed
//! order, so `f32` results are the same bits on x86-64 and on Cortex-M.
#![no_std]
#![forbid(unsafe_code)]

pub mod boundary;
pub mod boxspline;
pub mod buffer;
pub mod classes;
pub mod eval;
pub mod fit;
pub mod flow;
pub mod grid;
pub mod height;
pub mod mesh;
pub mod panel;
pub mod quadrature;
pub mod refine;
pub mod region;
pub mod rules;
pub mod scalar;
pub mod sparse;
pub mod tables;
pub mod work;

pub use buffer::Buffer;
pub use eval::{evaluate, vertex_limit, EvalError, LimitPoint};
pub use mesh::{ControlMesh, LatticePoint, MeshError, MeshIndex, MeshLayout, TagOptions};
pub use rules::{Beta, VertexTag, MAX_VALENCE};
pub use scalar::{Scalar, Vec3};

#[cfg(test)]
mod tests;
