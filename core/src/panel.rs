//! A panel job end to end, in caller storage: a four-sided boundary loop, its grid
//! control mesh, the minimal graph spanning it, and heights sampled from the limit surface.
//!
//! This is the storage story of a device: [`PanelLayout::new`] is a `const fn` of the
//! grid alone, so firmware declares four arrays (`u16`, `u8`, `u32` and scalars) of the
//! sizes it gives; [`Panel::new`] lays everything out in them; [`Panel::step`] (or
//! [`Panel::solve`]) runs Newton's method on the heights; [`Panel::height_at`] samples
//! the limit surface for pin beds and moulds. The stencils of the faces at the panel's
//! four corners come from a [`StencilClasses`] table that the caller holds: built once
//! at start-up, or generated on the host into flash (see [`add_panel_classes`]), since
//! with the corners' sector angles fixed to right angles they depend on topology alone.
//!
//! | call | does | errors |
//! |---|---|---|
//! | [`PanelLayout::new`] | sizes the four arenas (`const`) | — |
//! | [`Panel::new`] | boundary loop, grid, tagged mesh, Hessian pattern | [`PanelError::Grid`], [`PanelError::Mesh`], [`PanelError::Capacity`], [`PanelError::Height`] |
//! | [`Panel::step`] | one Newton step (or one halving of the last) | [`PanelError::Height`] |
//! | [`Panel::solve`] | steps until converged | the above, [`PanelError::NotConverged`] |
//! | [`Panel::measures`] | area and `max |H|` | [`PanelError::Height`] |
//! | [`Panel::height_at`] | the surface's height over `(x, y)` | [`PanelError::Eval`], [`PanelError::NoPoint`] |
//! | [`PanelJob::start`] | the storage checked and laid out, the grid built | as [`Panel::new`] |
//! | [`PanelJob::advance`] | about a [`Budget`]'s work of the rest: mesh, pattern, steps, measures | as [`Panel::new`], [`Panel::solve`], [`Panel::measures`] |
//!
//! [`PanelJob`] is the same job in slices of bounded work, for a PLC scan or a
//! low-priority task (the C interface's `step`); it ends on the same bits.

use crate::buffer::Buffer;
use crate::classes::{ClassBuilder, ClassCounts, ClassError, StencilClasses};
use crate::eval::{evaluate, EvalError};
use crate::grid::{grid_from, Grid, GridError, MIN_SQUARES};
use crate::height::{
    HeightError, HeightFlow, HeightLayout, HeightMeasures, HeightMeasuring, HeightOptions,
    HeightSetup, HeightStep, HeightStorage,
};
use crate::mesh::{ControlMesh, MeshBuild, MeshError, MeshLayout, TagOptions};
use crate::scalar::{Scalar, Vec3};
use crate::tables::StencilWorkspace;
use crate::work::Budget;

/// The sector angle of a panel's corners: the rectangle's right angle (what the class
/// tables of [`add_panel_classes`] are made for).
pub const RIGHT_ANGLE: f64 = core::f64::consts::FRAC_PI_2;

/// Newton iterations allowed per sampled height.
pub const SAMPLE_ITERATIONS: u32 = 16;

/// Why a panel job failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PanelError {
    /// The grid could not be built (too small, a non-finite boundary point).
    Grid(GridError),
    /// The control mesh was rejected.
    Mesh(MeshError),
    /// An arena is shorter than [`PanelLayout`] says.
    Capacity {
        /// Which arena: [`Buffer::U16s`], [`Buffer::U8s`], [`Buffer::U32s`] or
        /// [`Buffer::Scalars`].
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// The minimal-graph solve failed.
    Height(HeightError),
    /// The solve did not converge within its steps.
    NotConverged {
        /// Steps taken.
        steps: u32,
    },
    /// A limit point could not be evaluated.
    Eval(EvalError),
    /// No point of the limit surface lies over `(x, y)` (outside the panel's outline,
    /// or Newton did not settle there).
    NoPoint,
}

impl From<HeightError> for PanelError {
    fn from(e: HeightError) -> Self {
        PanelError::Height(e)
    }
}

impl core::fmt::Display for PanelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            PanelError::Grid(e) => write!(f, "grid: {e}"),
            PanelError::Mesh(e) => write!(f, "control mesh: {e}"),
            PanelError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} arena holds {provided} elements, {needed} are needed"
            ),
            PanelError::Height(e) => write!(f, "solve: {e}"),
            PanelError::NotConverged { steps } => {
                write!(f, "solve: not converged after {steps} steps")
            }
            PanelError::Eval(e) => write!(f, "evaluation: {e}"),
            PanelError::NoPoint => write!(f, "no point of the limit surface lies over it"),
        }
    }
}

/// The storage of a panel job on a [`Grid`], in four arenas by element type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PanelLayout {
    /// The grid.
    pub grid: Grid,
    /// The control mesh's buffers.
    pub mesh: MeshLayout,
    /// The solve's buffers.
    pub height: HeightLayout,
}

impl PanelLayout {
    /// The layout of a panel job on `grid`.
    pub const fn new(grid: Grid) -> Self {
        PanelLayout {
            grid,
            mesh: grid.mesh_layout(),
            height: HeightLayout::of_grid(grid),
        }
    }
    /// `u16`s: the faces (`3 F`), the mesh's index words, the solve's index words.
    pub const fn u16s(&self) -> usize {
        3 * self.grid.faces() + self.mesh.words() + self.height.indices()
    }
    /// Bytes: the mesh's tags, flags and face classes.
    pub const fn u8s(&self) -> usize {
        self.mesh.bytes()
    }
    /// `u32`s: the Hessian's row offsets.
    pub const fn u32s(&self) -> usize {
        self.height.offsets()
    }
    /// Scalars: the control points (`3 V`, first: the caller can read the solved panel's
    /// control points there), the mesh's gammas, the solve's matrix and vectors.
    pub const fn scalars(&self) -> usize {
        3 * self.grid.vertices() + self.mesh.scalars() + self.height.scalars()
    }
    /// Bytes of all four arenas for scalar type `T`.
    pub const fn bytes<T>(&self) -> usize {
        2 * self.u16s() + self.u8s() + 4 * self.u32s() + core::mem::size_of::<T>() * self.scalars()
    }
}

/// The four arenas of a panel job ([`PanelLayout`] sizes them; longer is fine).
pub struct PanelStorage<'a, T> {
    /// [`PanelLayout::u16s`] elements.
    pub u16s: &'a mut [u16],
    /// [`PanelLayout::u8s`] elements.
    pub u8s: &'a mut [u8],
    /// [`PanelLayout::u32s`] elements.
    pub u32s: &'a mut [u32],
    /// [`PanelLayout::scalars`] elements.
    pub scalars: &'a mut [T],
}

/// A panel job: its grid and the solve over its control mesh.
pub struct Panel<'a, T: Scalar> {
    grid: Grid,
    flow: HeightFlow<'a, 'a, 'a, T, u16>,
}

/// The first `n` elements of `buf`, cut off (`None` if it is shorter).
fn split<'b, X>(buf: &mut &'b mut [X], n: usize) -> Option<&'b mut [X]> {
    let b = core::mem::take(buf);
    let (head, tail) = b.split_at_mut_checked(n)?;
    *buf = tail;
    Some(head)
}

impl<'a, T: Scalar> Panel<'a, T> {
    /// Builds the panel spanning the loop `boundary(k)`, `k` in `0..2 (m + n)` (the
    /// order of [`Grid::boundary_coordinates`]), in `storage`: the grid (interior: the
    /// Coons patch of the loop), the mesh with its corners tagged at right angles, and
    /// the solve with `classes` (which must hold the corners' neighbourhoods, made with
    /// `opts.quadrature`). A [`PanelJob`] run to the end of its setup in one call.
    pub fn new(
        grid: Grid,
        boundary: impl Fn(usize) -> Vec3<T>,
        classes: &'a StencilClasses<'a, T>,
        opts: HeightOptions,
        storage: PanelStorage<'a, T>,
    ) -> Result<Self, PanelError> {
        let mut job = PanelJob::start(grid, boundary, classes, opts, storage)?;
        job.run(&mut Budget::unlimited(), JobPhase::Solve)?;
        match job.state {
            JobState::Solve(panel) => Ok(panel),
            // Unreachable: the setup ran to its end or failed (returned above).
            _ => Err(PanelError::Height(HeightError::Unfinished)),
        }
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }
    /// The solve (its layout, steps, boundary size).
    pub fn flow(&self) -> &HeightFlow<'a, 'a, 'a, T, u16> {
        &self.flow
    }
    /// The control mesh (heights move with the solve).
    pub fn mesh(&self) -> &ControlMesh<'a, T, u16> {
        self.flow.mesh()
    }
    /// One step of the solve.
    pub fn step(&mut self) -> Result<HeightStep<T>, PanelError> {
        Ok(self.flow.step()?)
    }
    /// Whether the last step met the tolerance.
    pub fn converged(&self) -> bool {
        self.flow.converged()
    }
    /// Steps until the solve converges (calling `each` after every step); returns the
    /// steps taken, or [`PanelError::NotConverged`] after `max_steps`.
    pub fn solve(
        &mut self,
        max_steps: u32,
        mut each: impl FnMut(&HeightStep<T>),
    ) -> Result<u32, PanelError> {
        for _ in 0..max_steps {
            let r = self.step()?;
            each(&r);
            if self.converged() {
                return Ok(self.flow.steps());
            }
        }
        Err(PanelError::NotConverged {
            steps: self.flow.steps(),
        })
    }
    /// Area and `max |H|` of the current surface.
    pub fn measures(&self) -> Result<HeightMeasures<T>, PanelError> {
        Ok(self.flow.measures()?)
    }

    /// The height of the limit surface over `(x, y)`: Newton on the grid parameter from
    /// the bilinear inverse of the corners' `xy`, each iterate located in its face and
    /// evaluated exactly, until the limit's `x, y` are within `16` ulps of the panel's
    /// size of the target.
    pub fn height_at(&self, x: T, y: T) -> Result<T, PanelError> {
        let mesh = self.mesh();
        let g = self.grid;
        let pos = mesh.positions();
        let [c0, c1, c2, c3] = g.corners().map(|c| pos[c as usize]);
        let (m, n) = (T::from_usize(g.m), T::from_usize(g.n));
        let size = self.flow.boundary_size();
        let tol = T::from_f64(16.0) * T::EPSILON * size;
        // The bilinear map of the corners' xy, inverted by Newton from the middle.
        let bilinear = |a: T, b: T| {
            let (ra, rb) = (T::ONE - a, T::ONE - b);
            let p = |k: usize| rb * (ra * c0[k] + a * c1[k]) + b * (ra * c3[k] + a * c2[k]);
            let da = |k: usize| rb * (c1[k] - c0[k]) + b * (c2[k] - c3[k]);
            let db = |k: usize| ra * (c3[k] - c0[k]) + a * (c2[k] - c1[k]);
            ([p(0), p(1)], [da(0), da(1)], [db(0), db(1)])
        };
        let half = T::from_f64(0.5);
        let (mut a, mut b) = (half, half);
        for _ in 0..8 {
            let (p, da, db) = bilinear(a, b);
            let (rx, ry) = (x - p[0], y - p[1]);
            let det = da[0] * db[1] - db[0] * da[1];
            if det == T::ZERO || !det.is_finite() {
                break;
            }
            a += (rx * db[1] - db[0] * ry) / det;
            b += (da[0] * ry - rx * da[1]) / det;
        }
        let (mut s, mut t) = (a * m, b * n);
        for _ in 0..SAMPLE_ITERATIONS {
            let (face, u, v, lower) = g.locate(s, t);
            let p = evaluate(mesh, face, u, v).map_err(PanelError::Eval)?;
            // d/ds and d/dt in the face's (u, v).
            let (ps, pt) = if lower {
                ([p.du[0], p.du[1]], [p.dv[0] - p.du[0], p.dv[1] - p.du[1]])
            } else {
                ([p.du[0] - p.dv[0], p.du[1] - p.dv[1]], [p.dv[0], p.dv[1]])
            };
            let (rx, ry) = (x - p.position[0], y - p.position[1]);
            if rx.abs() <= tol && ry.abs() <= tol {
                return Ok(p.position[2]);
            }
            let det = ps[0] * pt[1] - pt[0] * ps[1];
            if det == T::ZERO || !det.is_finite() {
                return Err(PanelError::NoPoint);
            }
            let clamp = |x: T, hi: T| {
                if x < T::ZERO {
                    T::ZERO
                } else if x > hi {
                    hi
                } else {
                    x
                }
            };
            s = clamp(s + (rx * pt[1] - pt[0] * ry) / det, m);
            t = clamp(t + (ps[0] * ry - rx * ps[1]) / det, n);
        }
        Err(PanelError::NoPoint)
    }
}

/// The phases of a [`PanelJob`], in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum JobPhase {
    /// Validating, linking and tagging the control mesh.
    Mesh,
    /// Building the Hessian's pattern.
    Pattern,
    /// Newton's steps.
    Solve,
    /// Area and curvature of the solved surface.
    Measures,
    /// Solved and measured.
    Done,
    /// Stopped by an error (every later call returns it again).
    Failed,
}

/// What a call of [`PanelJob::advance`] left.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobStatus {
    /// More work remains: call again.
    Running,
    /// The panel is solved and measured.
    Done,
}

enum JobState<'a, T: Scalar> {
    Mesh {
        build: MeshBuild<'a, T, u16>,
        classes: &'a StencilClasses<'a, T>,
        opts: HeightOptions,
        storage: HeightStorage<'a, T, u16>,
    },
    Pattern(HeightSetup<'a, 'a, 'a, T, u16>),
    Solve(Panel<'a, T>),
    Measures(Panel<'a, T>, HeightMeasuring<T>),
    Done(Panel<'a, T>, HeightMeasures<T>),
    Failed(Option<Panel<'a, T>>, PanelError),
}

/// A panel job that runs in slices: each call of [`Self::advance`] does about as much
/// work as its [`Budget`] allows (every phase is sliced: the mesh's tagging, the
/// Hessian's pattern, each face's assembly, each conjugate-gradient iteration, each
/// measured face and knot) and the next call resumes where it stopped. However the work
/// is sliced, the job ends on the bits of one unlimited call, which are those of
/// [`Panel::new`], [`Panel::solve`] and [`Panel::measures`].
pub struct PanelJob<'a, T: Scalar> {
    grid: Grid,
    state: JobState<'a, T>,
    max_steps: u32,
    last: Option<HeightStep<T>>,
}

impl<'a, T: Scalar> PanelJob<'a, T> {
    /// Checks the storage, lays the job out in it and builds the grid's control points
    /// (the Coons patch of `boundary`, as [`Panel::new`]); the rest is
    /// [`Self::advance`]'s. The solve takes at most `opts.max_steps` steps.
    pub fn start(
        grid: Grid,
        boundary: impl Fn(usize) -> Vec3<T>,
        classes: &'a StencilClasses<'a, T>,
        opts: HeightOptions,
        storage: PanelStorage<'a, T>,
    ) -> Result<Self, PanelError> {
        if grid.m < MIN_SQUARES || grid.n < MIN_SQUARES {
            return Err(PanelError::Grid(GridError::TooSmall));
        }
        if !grid.mesh_layout().fits::<u16>() {
            return Err(PanelError::Grid(GridError::TooLarge));
        }
        let l = PanelLayout::new(grid);
        let PanelStorage {
            u16s,
            u8s,
            u32s,
            scalars,
        } = storage;
        for (buffer, needed, provided) in [
            (Buffer::U16s, l.u16s(), u16s.len()),
            (Buffer::U8s, l.u8s(), u8s.len()),
            (Buffer::U32s, l.u32s(), u32s.len()),
            (Buffer::Scalars, l.scalars(), scalars.len()),
        ] {
            if provided < needed {
                return Err(PanelError::Capacity {
                    buffer,
                    needed,
                    provided,
                });
            }
        }
        // The arenas were checked above: a `short` error is not reached.
        let short = |buffer, needed, provided| PanelError::Capacity {
            buffer,
            needed,
            provided,
        };
        let e16 = short(Buffer::U16s, l.u16s(), u16s.len());
        let e8 = short(Buffer::U8s, l.u8s(), u8s.len());
        let e32 = short(Buffer::U32s, l.u32s(), u32s.len());
        let es = short(Buffer::Scalars, l.scalars(), scalars.len());
        let mut w: &mut [u16] = u16s;
        let faces = split(&mut w, 3 * grid.faces()).ok_or(e16)?;
        let mesh_words = split(&mut w, l.mesh.words()).ok_or(e16)?;
        let height_indices = split(&mut w, l.height.indices()).ok_or(e16)?;
        let mut b: &mut [u8] = u8s;
        let mesh_bytes = split(&mut b, l.mesh.bytes()).ok_or(e8)?;
        let mut o: &mut [u32] = u32s;
        let height_offsets = split(&mut o, l.height.offsets()).ok_or(e32)?;
        let mut s: &mut [T] = scalars;
        let positions = split(&mut s, 3 * grid.vertices()).ok_or(es)?;
        let mesh_scalars = split(&mut s, l.mesh.scalars()).ok_or(es)?;
        let height_scalars = split(&mut s, l.height.scalars()).ok_or(es)?;
        let (positions, _) = positions.as_chunks_mut::<3>();
        let (faces, _) = faces.as_chunks_mut::<3>();
        grid_from(grid, boundary, positions, faces).map_err(PanelError::Grid)?;
        let faces: &'a [[u16; 3]] = faces;
        let build = MeshBuild::start(
            positions,
            faces,
            mesh_words,
            mesh_bytes,
            mesh_scalars,
            &corner_tags(grid, &mut [0; 4], &mut [(0, 0.0); 4]),
        )
        .map_err(PanelError::Mesh)?;
        let storage = HeightStorage {
            indices: height_indices,
            offsets: height_offsets,
            scalars: height_scalars,
        };
        Ok(PanelJob {
            grid,
            state: JobState::Mesh {
                build,
                classes,
                opts,
                storage,
            },
            max_steps: opts.max_steps,
            last: None,
        })
    }

    /// Works on the job while `budget` lasts: [`JobStatus::Done`] once the panel is
    /// solved and measured (later calls do nothing). An error stops the job for good:
    /// this call and every later one return it.
    pub fn advance(&mut self, budget: &mut Budget) -> Result<JobStatus, PanelError> {
        self.run(budget, JobPhase::Done)?;
        Ok(if self.phase() == JobPhase::Done {
            JobStatus::Done
        } else {
            JobStatus::Running
        })
    }

    /// Works until the job reaches phase `stop` or `budget` runs out.
    fn run(&mut self, budget: &mut Budget, stop: JobPhase) -> Result<(), PanelError> {
        while self.phase() < stop {
            let state = core::mem::replace(
                &mut self.state,
                JobState::Failed(None, PanelError::Height(HeightError::Unfinished)),
            );
            let (state, more) = self.next(state, budget);
            self.state = state;
            if let JobState::Failed(_, e) = &self.state {
                return Err(*e);
            }
            if !more {
                break;
            }
        }
        if let JobState::Failed(_, e) = &self.state {
            return Err(*e);
        }
        Ok(())
    }

    /// One phase's work from `state` within `budget`: the state after it, and whether
    /// the phase ended (so the next may start in this call).
    fn next(&mut self, state: JobState<'a, T>, budget: &mut Budget) -> (JobState<'a, T>, bool) {
        let fail = |panel, e| (JobState::Failed(panel, e), false);
        match state {
            JobState::Mesh {
                mut build,
                classes,
                opts,
                storage,
            } => {
                let (mut corners, mut angles) = ([0; 4], [(0, 0.0); 4]);
                let tags = corner_tags(self.grid, &mut corners, &mut angles);
                match build.advance(budget, &tags) {
                    Ok(false) => (
                        JobState::Mesh {
                            build,
                            classes,
                            opts,
                            storage,
                        },
                        false,
                    ),
                    Ok(true) => match build.finish() {
                        Ok(mesh) => match HeightSetup::start(mesh, classes, opts, storage) {
                            Ok(setup) => (JobState::Pattern(setup), true),
                            Err(e) => fail(None, e.into()),
                        },
                        Err(e) => fail(None, PanelError::Mesh(e)),
                    },
                    Err(e) => fail(None, PanelError::Mesh(e)),
                }
            }
            JobState::Pattern(mut setup) => match setup.advance(budget) {
                Ok(false) => (JobState::Pattern(setup), false),
                Ok(true) => match setup.finish() {
                    Ok(flow) => (
                        JobState::Solve(Panel {
                            grid: self.grid,
                            flow,
                        }),
                        true,
                    ),
                    Err(e) => fail(None, e.into()),
                },
                Err(e) => fail(None, e.into()),
            },
            JobState::Solve(mut panel) => match panel.flow.advance(budget) {
                Ok(None) => (JobState::Solve(panel), false),
                Ok(Some(step)) => {
                    self.last = Some(step);
                    if panel.converged() {
                        (JobState::Measures(panel, HeightMeasuring::new()), true)
                    } else if panel.flow.steps() >= self.max_steps {
                        let steps = panel.flow.steps();
                        fail(Some(panel), PanelError::NotConverged { steps })
                    } else {
                        (JobState::Solve(panel), true)
                    }
                }
                Err(e) => fail(Some(panel), e.into()),
            },
            JobState::Measures(mut panel, mut m) => match panel.flow.measure(&mut m, budget) {
                Ok(None) => (JobState::Measures(panel, m), false),
                Ok(Some(measures)) => (JobState::Done(panel, measures), true),
                Err(e) => fail(Some(panel), e.into()),
            },
            done @ (JobState::Done(..) | JobState::Failed(..)) => (done, false),
        }
    }

    /// The phase the job is in.
    pub fn phase(&self) -> JobPhase {
        match self.state {
            JobState::Mesh { .. } => JobPhase::Mesh,
            JobState::Pattern(_) => JobPhase::Pattern,
            JobState::Solve(_) => JobPhase::Solve,
            JobState::Measures(..) => JobPhase::Measures,
            JobState::Done(..) => JobPhase::Done,
            JobState::Failed(..) => JobPhase::Failed,
        }
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The panel, once its setup is done (from [`JobPhase::Solve`] on; after a failure of
    /// the solve too, as the solve left it).
    pub fn panel(&self) -> Option<&Panel<'a, T>> {
        match &self.state {
            JobState::Solve(p) | JobState::Measures(p, _) | JobState::Done(p, _) => Some(p),
            JobState::Failed(p, _) => p.as_ref(),
            _ => None,
        }
    }

    /// Area and curvature of the solved surface, once [`JobPhase::Done`].
    pub fn measures(&self) -> Option<HeightMeasures<T>> {
        match &self.state {
            JobState::Done(_, m) => Some(*m),
            _ => None,
        }
    }

    /// The last step taken, if any.
    pub fn last_step(&self) -> Option<HeightStep<T>> {
        self.last
    }

    /// The error that stopped the job, if one did.
    pub fn error(&self) -> Option<PanelError> {
        match &self.state {
            JobState::Failed(_, e) => Some(*e),
            _ => None,
        }
    }
}

/// The tags of a panel: its four corners, at right angles (the arrays are the caller's,
/// for the options to borrow).
fn corner_tags<'t>(
    grid: Grid,
    corners: &'t mut [u32; 4],
    angles: &'t mut [(u32, f64); 4],
) -> TagOptions<'t> {
    *corners = grid.corners();
    *angles = corners.map(|c| (c, RIGHT_ANGLE));
    TagOptions {
        corners: &corners[..],
        corner_angles: &angles[..],
        ..TagOptions::default()
    }
}

/// The grids whose corner neighbourhoods make a panel class table: with right-angled
/// corners the classes depend on topology only, and from 4 squares per side on the
/// corners share no face, so any such grid has the same 16 classes. A side of 2 or 3
/// squares makes its own: the square grids `2..=4` give the classes of every square
/// grid; `m x n` with `m, n` in `2..=5` those of every grid (both tested).
pub const SQUARE_CLASS_GRIDS: [Grid; 3] = [Grid::new(2, 2), Grid::new(3, 3), Grid::new(4, 4)];

/// Adds the stencil classes of panels on `grid` with right-angled corners to `builder`
/// (see [`SQUARE_CLASS_GRIDS`]); for build scripts that write them into flash.
pub fn add_panel_classes<T: Scalar>(
    builder: &mut ClassBuilder<'_, T>,
    ws: &mut StencilWorkspace<T>,
    grid: Grid,
) -> Result<(), ClassError> {
    with_flat_panel::<T, _>(grid, |mesh| builder.add_mesh(mesh, ws))
}

/// Enough storage for [`add_panel_classes`] of every grid in `grids` (the sum of their
/// bounds).
pub fn panel_class_bound<T: Scalar>(
    grids: &[Grid],
    quadrature: crate::quadrature::QuadratureOptions,
) -> Result<ClassCounts, ClassError> {
    let mut c = ClassCounts::default();
    for &g in grids {
        let b = with_flat_panel::<T, _>(g, |mesh| ClassCounts::bound(mesh, quadrature))?;
        c.classes += b.classes;
        c.key_bytes += b.key_bytes;
        c.points += b.points;
        c.entries += b.entries;
    }
    Ok(c)
}

/// Largest grid side [`add_panel_classes`] takes (its mesh lives on the stack).
pub const CLASS_GRID_MAX: usize = 6;

/// Calls `f` with the tagged control mesh of a flat unit panel on grid `g` (the classes
/// depend on its topology and tags only), in storage on the stack for sides up to
/// [`CLASS_GRID_MAX`] (a larger grid is [`ClassError::Capacity`]).
fn with_flat_panel<T: Scalar, R>(
    g: Grid,
    f: impl FnOnce(&ControlMesh<'_, T, u16>) -> Result<R, ClassError>,
) -> Result<R, ClassError> {
    if g.m > CLASS_GRID_MAX || g.n > CLASS_GRID_MAX {
        return Err(ClassError::Capacity {
            buffer: Buffer::GridSide,
            needed: g.m.max(g.n),
            provided: CLASS_GRID_MAX,
        });
    }
    const MAX: Grid = Grid::new(CLASS_GRID_MAX, CLASS_GRID_MAX);
    const L: MeshLayout = MAX.mesh_layout();
    let mut positions = [[T::ZERO; 3]; MAX.vertices()];
    let mut faces = [[0u16; 3]; MAX.faces()];
    let mut words = [0u16; L.words()];
    let mut bytes = [0u8; L.bytes()];
    let mut scalars = [T::ZERO; L.scalars()];
    let (m, n) = (T::from_usize(g.m), T::from_usize(g.n));
    let point = |k: usize| {
        let (i, j) = g.boundary_coordinates(k);
        [T::from_usize(i) / m, T::from_usize(j) / n, T::ZERO]
    };
    let (nv, nf) = (g.vertices(), g.faces());
    grid_from(g, point, &mut positions[..nv], &mut faces[..nf])
        .map_err(|_| ClassError::Eval(EvalError::RegionOverflow))?;
    let corners = g.corners();
    let angles = corners.map(|c| (c, RIGHT_ANGLE));
    let tags = TagOptions {
        corners: &corners,
        corner_angles: &angles,
        ..TagOptions::default()
    };
    let lv = g.mesh_layout();
    let mesh = ControlMesh::new(
        &mut positions[..nv],
        &faces[..nf],
        &mut words[..lv.words()],
        &mut bytes[..lv.bytes()],
        &mut scalars[..lv.scalars()],
        &tags,
    )
    .map_err(|_| ClassError::Eval(EvalError::RegionOverflow))?;
    f(&mesh)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::classes::{ClassStorage, WEIGHTS};
    use crate::quadrature::QuadratureOptions;
    use crate::region::Region;
    use std::boxed::Box;
    use std::vec;
    use std::vec::Vec;

    /// The panel classes in owned storage.
    struct Table<T> {
        hashes: Vec<u64>,
        key_offsets: Vec<u32>,
        keys: Vec<u8>,
        point_offsets: Vec<u32>,
        point_weights: Vec<T>,
        entry_offsets: Vec<u32>,
        entry_local: Vec<u8>,
        entry_weights: Vec<[T; WEIGHTS]>,
        counts: ClassCounts,
    }

    impl<T: Scalar> Table<T> {
        fn new() -> Self {
            Self::of(&SQUARE_CLASS_GRIDS)
        }
        fn of(grids: &[Grid]) -> Self {
            let q = QuadratureOptions::default();
            let c = panel_class_bound::<T>(grids, q).unwrap();
            let mut t = Table {
                hashes: vec![0; c.classes],
                key_offsets: vec![0; c.classes + 1],
                keys: vec![0; c.key_bytes],
                point_offsets: vec![0; c.classes + 1],
                point_weights: vec![T::ZERO; c.points],
                entry_offsets: vec![0; c.points + 1],
                entry_local: vec![0; c.entries],
                entry_weights: vec![[T::ZERO; WEIGHTS]; c.entries],
                counts: c,
            };
            let mut ws = Box::new(StencilWorkspace::<T>::new());
            let storage = ClassStorage {
                hashes: &mut t.hashes,
                key_offsets: &mut t.key_offsets,
                keys: &mut t.keys,
                point_offsets: &mut t.point_offsets,
                point_weights: &mut t.point_weights,
                entry_offsets: &mut t.entry_offsets,
                entry_local: &mut t.entry_local,
                entry_weights: &mut t.entry_weights,
            };
            let mut b = ClassBuilder::new(storage, q);
            for &g in grids {
                add_panel_classes(&mut b, &mut ws, g).unwrap();
            }
            t.counts = b.counts();
            t
        }
        fn table(&self) -> StencilClasses<'_, T> {
            let n = self.counts;
            StencilClasses::from_parts(
                &self.hashes[..n.classes],
                &self.key_offsets[..n.classes + 1],
                &self.keys[..n.key_bytes],
                2,
                &self.point_offsets[..n.classes + 1],
                &self.point_weights[..n.points],
                &self.entry_offsets[..n.points + 1],
                &self.entry_local[..n.entries],
                &self.entry_weights[..n.entries],
            )
        }
    }

    /// The four arenas of a panel job on a grid, owned.
    struct Arenas<T>(Vec<u16>, Vec<u8>, Vec<u32>, Vec<T>);

    impl<T: Scalar> Arenas<T> {
        fn new(g: Grid) -> Self {
            let l = PanelLayout::new(g);
            Arenas(
                vec![0; l.u16s()],
                vec![0; l.u8s()],
                vec![0; l.u32s()],
                vec![T::ZERO; l.scalars()],
            )
        }
        fn storage(&mut self) -> PanelStorage<'_, T> {
            PanelStorage {
                u16s: &mut self.0,
                u8s: &mut self.1,
                u32s: &mut self.2,
                scalars: &mut self.3,
            }
        }
    }

    /// Whether `table` holds every corner neighbourhood of the `m x n` panel.
    fn covers(table: &StencilClasses<'_, f32>, m: usize, n: usize) -> bool {
        let g = Grid::new(m, n);
        let l = g.mesh_layout();
        let mut p = vec![[0.0f32; 3]; g.vertices()];
        let mut f = vec![[0u16; 3]; g.faces()];
        let pt = |k: usize| {
            let (i, j) = g.boundary_coordinates(k);
            [i as f32, j as f32, 0.0]
        };
        grid_from(g, pt, &mut p, &mut f).unwrap();
        let (mut w, mut b, mut s) = (
            vec![0u16; l.words()],
            vec![0; l.bytes()],
            vec![0.0f32; l.scalars()],
        );
        let corners = g.corners();
        let angles = corners.map(|c| (c, RIGHT_ANGLE));
        let tags = TagOptions {
            corners: &corners,
            corner_angles: &angles,
            ..Default::default()
        };
        let mesh = ControlMesh::new(&mut p, &f, &mut w, &mut b, &mut s, &tags).unwrap();
        (0..mesh.face_count()).all(|face| {
            mesh.is_lattice_face(face)
                || table
                    .find(&Region::from_mesh(&mesh, face).unwrap())
                    .is_some()
        })
    }

    #[test]
    fn the_panel_classes_cover_every_grid() {
        let squares = Table::<f32>::new();
        assert_eq!(squares.counts.classes, 30);
        for g in 2..=40 {
            assert!(covers(&squares.table(), g, g), "{g} x {g}");
        }
        assert!(
            !covers(&squares.table(), 2, 5),
            "2 x 5 has corners of its own"
        );
        let grids: Vec<Grid> = (2..=5)
            .flat_map(|m| (2..=5).map(move |n| Grid::new(m, n)))
            .collect();
        let all = Table::<f32>::of(&grids);
        for m in 2..=14 {
            for n in 2..=14 {
                assert!(covers(&all.table(), m, n), "{m} x {n}");
            }
        }
    }

    fn roof(k: usize, g: Grid) -> [f64; 3] {
        let (i, j) = g.boundary_coordinates(k);
        let (x, y) = (i as f64 / g.m as f64, j as f64 / g.n as f64);
        let bil = 0.25 * (x + y - 2.0 * x * y);
        let sag = if j == 0 || j == g.n {
            0.2 * x * (1.0 - x)
        } else {
            0.2 * y * (1.0 - y)
        };
        [1.2 * x, 0.8 * y, bil - sag]
    }

    fn run<T: Scalar>(g: Grid, table: &StencilClasses<'_, T>) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut arenas = Arenas::<T>::new(g);
        let storage = arenas.storage();
        let mut panel = Panel::new(
            g,
            |k| roof(k, g).map(T::from_f64),
            table,
            HeightOptions::default(),
            storage,
        )
        .unwrap();
        let steps = panel.solve(30, |_| {}).unwrap();
        assert!(steps <= 4, "{steps} steps");
        let m = panel.measures().unwrap();
        assert!(m.max_abs_h_interior.to_f64() < 1.0);
        let pins: Vec<f64> = (0..5)
            .flat_map(|r| {
                (0..5).map(move |c| ((c as f64 + 0.5) / 5.0 * 1.2, (r as f64 + 0.5) / 5.0 * 0.8))
            })
            .map(|(x, y)| {
                panel
                    .height_at(T::from_f64(x), T::from_f64(y))
                    .unwrap()
                    .to_f64()
            })
            .collect();
        let pos = panel
            .mesh()
            .positions()
            .iter()
            .map(|p| p.map(|x| x.to_f64()))
            .collect();
        (pos, pins)
    }

    #[test]
    fn a_roof_panel_solves_and_samples_in_f32_as_in_f64() {
        let grids: Vec<Grid> = (2..=5)
            .flat_map(|m| (2..=5).map(move |n| Grid::new(m, n)))
            .collect();
        let (t32, t64) = (Table::<f32>::of(&grids), Table::<f64>::of(&grids));
        for g in [Grid::new(6, 6), Grid::new(9, 5)] {
            let (a, b) = (t32.table(), t64.table());
            let (p32, z32) = run::<f32>(g, &a);
            let (p64, z64) = run::<f64>(g, &b);
            let d = p32
                .iter()
                .zip(&p64)
                .map(|(a, b)| (a[2] - b[2]).abs())
                .fold(0.0, f64::max);
            assert!(d < 2e-6, "control points: {d:e}");
            let d = z32
                .iter()
                .zip(&z64)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(d < 2e-6, "pins: {d:e}");
            // x and y never move.
            let grid_xy = |i: usize| {
                let (x, y) = (
                    (i % (g.m + 1)) as f64 / g.m as f64,
                    (i / (g.m + 1)) as f64 / g.n as f64,
                );
                [1.2 * x, 0.8 * y]
            };
            for (i, p) in p64.iter().enumerate() {
                let want = grid_xy(i);
                assert!((p[0] - want[0]).abs() < 1e-15 && (p[1] - want[1]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn short_storage_is_a_capacity_error() {
        let t = Table::<f64>::new();
        let g = Grid::new(5, 5);
        let mut arenas = Arenas::<f64>::new(g);
        arenas.3.pop();
        let storage = arenas.storage();
        let table = t.table();
        let r = Panel::new(g, |k| roof(k, g), &table, HeightOptions::default(), storage);
        assert!(matches!(
            r.err(),
            Some(PanelError::Capacity {
                buffer: Buffer::Scalars,
                ..
            })
        ));
    }

    /// A job's end: control points, measures and steps, as bits.
    type Ends = (Vec<u64>, [u64; 3], u32);

    fn ends<T: Scalar>(positions: &[Vec3<T>], m: HeightMeasures<T>, steps: u32) -> Ends {
        let bits = |x: T| x.to_f64().to_bits();
        (
            positions.iter().flatten().map(|&x| bits(x)).collect(),
            [bits(m.area), bits(m.max_abs_h), bits(m.max_abs_h_interior)],
            steps,
        )
    }

    /// The roof `scale` times as steep, solved in one go (`units` `None`) or with `units`
    /// per call; the ends, the calls taken, and the steps seen end (as bits).
    fn sliced<T: Scalar>(
        g: Grid,
        table: &StencilClasses<'_, T>,
        scale: f64,
        units: Option<u32>,
    ) -> (Ends, usize, Vec<[u64; 5]>) {
        let bits = |s: &HeightStep<T>| {
            [
                u64::from(s.step),
                s.area.to_f64().to_bits(),
                s.max_change.to_f64().to_bits(),
                u64::from(s.cg_iterations),
                u64::from(s.halved),
            ]
        };
        let mut arenas = Arenas::<T>::new(g);
        let storage = arenas.storage();
        let boundary = |k: usize| {
            let p = roof(k, g);
            [p[0], p[1], scale * p[2]].map(T::from_f64)
        };
        let opts = HeightOptions::default();
        let Some(units) = units else {
            let mut panel = Panel::new(g, boundary, table, opts, storage).unwrap();
            let mut seen = Vec::new();
            let steps = panel.solve(opts.max_steps, |s| seen.push(bits(s))).unwrap();
            let m = panel.measures().unwrap();
            return (ends(panel.mesh().positions(), m, steps), 1, seen);
        };
        let mut job = PanelJob::start(g, boundary, table, opts, storage).unwrap();
        let (mut calls, mut seen, mut last) = (0, Vec::new(), None);
        let mut phases = Vec::new();
        loop {
            calls += 1;
            let status = job.advance(&mut Budget::units(units)).unwrap();
            if job.last_step() != last {
                last = job.last_step();
                seen.push(bits(&last.unwrap()));
            }
            if phases.last() != Some(&job.phase()) {
                phases.push(job.phase());
            }
            if status == JobStatus::Done {
                break;
            }
            assert!(calls < 1_000_000);
        }
        // Done is for good.
        assert_eq!(job.advance(&mut Budget::units(units)), Ok(JobStatus::Done));
        let panel = job.panel().unwrap();
        let steps = panel.flow().steps();
        assert!(phases.windows(2).all(|w| w[0] < w[1]), "{phases:?}");
        (
            ends(panel.mesh().positions(), job.measures().unwrap(), steps),
            calls,
            seen,
        )
    }

    #[test]
    fn a_job_in_slices_ends_on_the_one_shot_bits() {
        let (t32, t64) = (Table::<f32>::new(), Table::<f64>::new());
        let (a, b) = (t32.table(), t64.table());
        // The roof, and one steep enough to halve steps (the Armijo path resumes too).
        for (g, scale) in [(Grid::new(6, 6), 1.0), (Grid::new(8, 8), 40.0)] {
            let (one32, _, steps32) = sliced::<f32>(g, &a, scale, None);
            let (one64, _, steps64) = sliced::<f64>(g, &b, scale, None);
            for steps in [&steps32, &steps64] {
                let halved = steps.iter().any(|s| s[4] == 1);
                assert_eq!(halved, scale > 1.0, "scale {scale}: {steps:?}");
            }
            let mut calls = Vec::new();
            for units in [0, 3, 40, 400, u32::MAX / 1000] {
                let (e32, c32, h32) = sliced::<f32>(g, &a, scale, Some(units));
                assert!(e32 == one32, "f32, {units} units: other bits");
                let (e64, _, h64) = sliced::<f64>(g, &b, scale, Some(units));
                assert!(e64 == one64, "f64, {units} units: other bits");
                // A call short of a step's work sees every step end.
                if units <= 400 {
                    assert!(
                        h32 == steps32 && h64 == steps64,
                        "{units} units: other steps"
                    );
                }
                calls.push(c32);
            }
            // Smaller slices, more calls; the largest budget does it all in one.
            assert!(calls.windows(2).all(|w| w[0] > w[1]), "{calls:?}");
            assert_eq!(calls.last(), Some(&1));
        }
    }

    #[test]
    fn a_failed_job_stays_failed() {
        let t = Table::<f64>::new();
        let table = t.table();
        let g = Grid::new(4, 4);
        let mut arenas = Arenas::<f64>::new(g);
        let storage = arenas.storage();
        let opts = HeightOptions {
            max_steps: 1,
            ..HeightOptions::default()
        };
        let mut job = PanelJob::start(g, |k| roof(k, g), &table, opts, storage).unwrap();
        let e = Err(PanelError::NotConverged { steps: 1 });
        assert_eq!(job.advance(&mut Budget::unlimited()), e);
        assert_eq!(job.phase(), JobPhase::Failed);
        assert_eq!(job.advance(&mut Budget::unlimited()), e);
        // The solve's state is still there to inspect.
        assert_eq!(job.panel().map(|p| p.flow().steps()), Some(1));
        assert_eq!(job.measures(), None);
    }
}
