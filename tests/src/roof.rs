//! The firmware's roof job on the host: run in f32 exactly as on the device, and the
//! references it is judged by: the same job and grid solved in f64, and a much finer f64
//! solve of the same boundary (its control loop refined, which keeps the limit curve).

use soapfilm_core::classes::{ClassBuilder, ClassCounts, ClassStorage, StencilClasses, WEIGHTS};
use soapfilm_core::grid::Grid;
use soapfilm_core::panel::{
    add_panel_classes, panel_class_bound, Panel, PanelError, PanelLayout, PanelStorage,
    SQUARE_CLASS_GRIDS,
};
use soapfilm_core::quadrature::QuadratureOptions;
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::Scalar;
use soapfilm_firmware_example::panel::{pin_coordinate, Quiet, HEIGHT_OPTIONS};
use soapfilm_firmware_example::{layout, run_job, JobError, PanelSummary, RoofJob, PINS};

/// What the firmware's job gives: its summary, pin heights and control points.
pub type F32Run = (PanelSummary, Vec<f32>, Vec<[f32; 3]>);

/// The job in f32 through the firmware's own code.
pub fn run_f32(job: &RoofJob) -> Result<F32Run, JobError> {
    let l = layout(job.grid);
    let (mut a, mut b, mut c, mut d) = (
        vec![0u16; l.u16s()],
        vec![0u8; l.u8s()],
        vec![0u32; l.u32s()],
        vec![0.0f32; l.scalars()],
    );
    let mut pins = vec![0.0f32; PINS];
    let storage = PanelStorage {
        u16s: &mut a,
        u8s: &mut b,
        u32s: &mut c,
        scalars: &mut d,
    };
    let s = run_job(job, storage, &mut pins, &mut Quiet)?;
    pins.truncate(job.pins * job.pins);
    // The control points lead the scalar arena (PanelLayout::scalars).
    let positions = d[..3 * job.control_vertices()]
        .chunks(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((s, pins, positions))
}

/// The panel classes (right-angled corners) in owned storage, for any scalar type.
pub struct OwnedClasses<T> {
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

impl<T: Scalar> OwnedClasses<T> {
    /// The classes of every square panel, built on the host in `T`.
    pub fn panels() -> Self {
        let q = QuadratureOptions::default();
        let c = panel_class_bound::<T>(&SQUARE_CLASS_GRIDS, q).expect("panel classes");
        let mut t = OwnedClasses {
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
        for g in SQUARE_CLASS_GRIDS {
            add_panel_classes(&mut b, &mut ws, g).expect("panel classes");
        }
        t.counts = b.counts();
        t
    }

    /// The table.
    pub fn table(&self) -> StencilClasses<'_, T> {
        let n = self.counts;
        StencilClasses::from_parts(
            &self.hashes[..n.classes],
            &self.key_offsets[..n.classes + 1],
            &self.keys[..n.key_bytes],
            QuadratureOptions::default().grading,
            &self.point_offsets[..n.classes + 1],
            &self.point_weights[..n.points],
            &self.entry_offsets[..n.points + 1],
            &self.entry_local[..n.entries],
            &self.entry_weights[..n.entries],
        )
    }
}

/// A reference solve in f64.
pub struct Reference {
    /// The grid solved on.
    pub grid: Grid,
    /// Steps taken.
    pub steps: u32,
    /// Pin heights, row by row (the job's pin bed).
    pub pins: Vec<f64>,
    /// Control points.
    pub positions: Vec<[f64; 3]>,
    /// The boundary's size (its bounding box's diagonal).
    pub size: f64,
}

/// Solves the panel on `grid` spanning `boundary` (its loop of control points) in f64,
/// with the firmware's options, and samples `job`'s pin bed.
pub fn solve_f64(
    job: &RoofJob,
    grid: Grid,
    boundary: &[[f64; 3]],
    classes: &StencilClasses<'_, f64>,
) -> Result<Reference, PanelError> {
    let l = PanelLayout::new(grid);
    let (mut a, mut b, mut c, mut d) = (
        vec![0u16; l.u16s()],
        vec![0u8; l.u8s()],
        vec![0u32; l.u32s()],
        vec![0.0f64; l.scalars()],
    );
    let storage = PanelStorage {
        u16s: &mut a,
        u8s: &mut b,
        u32s: &mut c,
        scalars: &mut d,
    };
    let mut panel = Panel::new(grid, |k| boundary[k], classes, HEIGHT_OPTIONS, storage)?;
    let steps = panel.solve(HEIGHT_OPTIONS.max_steps, |_| {})?;
    let p = job.pins;
    let mut pins = Vec::with_capacity(p * p);
    for row in 0..p {
        let y = f64::from(pin_coordinate(row, p, job.size[1]));
        for column in 0..p {
            let x = f64::from(pin_coordinate(column, p, job.size[0]));
            pins.push(panel.height_at(x, y)?);
        }
    }
    Ok(Reference {
        grid,
        steps,
        pins,
        positions: panel.mesh().positions().to_vec(),
        size: panel.flow().boundary_size(),
    })
}

/// The job's boundary control loop, as the firmware builds it (f32), in f64.
pub fn job_loop(job: &RoofJob) -> Vec<[f64; 3]> {
    let g = job.control_grid();
    (0..g.boundary_points())
        .map(|k| job.boundary_point(k).map(f64::from))
        .collect()
}

/// One cubic B-spline subdivision of a panel's boundary loop (the core's
/// [`soapfilm_core::grid::refine_loop`]), so the limit curve is the same: the loop of the
/// grid with twice the squares.
pub fn refine_loop(g: Grid, boundary: &[[f64; 3]]) -> (Grid, Vec<[f64; 3]>) {
    let mut out = vec![[0.0; 3]; 2 * boundary.len()];
    let fine = soapfilm_core::grid::refine_loop(g, boundary, &mut out).expect("a panel's loop");
    (fine, out)
}

/// Largest difference over two lists.
pub fn max_gap(a: impl IntoIterator<Item = f64>, b: impl IntoIterator<Item = f64>) -> f64 {
    a.into_iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
