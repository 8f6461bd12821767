//! The minimal-surface flow: a flat boundary gives a flat surface, the area never grows,
//! the catenoid converges to the analytic one as the level rises, f32 follows f64, and
//! bad inputs are errors.

use soapfilm_core::flow::{
    Flow, FlowLayout, FlowOptions, LayoutError, MeasureError, Measures, StepError,
};
use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::{evaluate, Buffer, ControlMesh, Scalar};
use soapfilm_models::paper::catenoid_a;
use soapfilm_tests::*;

/// A triangulated cylinder band: `n` points per ring, `rings` interior rings, every
/// boundary vertex on 3 faces.
fn band(n: usize, rings: usize, radius: f64, h: f64) -> MeshData {
    band_turned(n, rings, radius, h, 0.5)
}

/// [`band`] with each ring turned by `turn` spacings against the one below.
fn band_turned(n: usize, rings: usize, radius: f64, h: f64, turn: f64) -> MeshData {
    let mut positions = vec![];
    for j in 0..=rings + 1 {
        let z = -h + 2.0 * h * j as f64 / (rings + 1) as f64;
        for i in 0..n {
            let a = 2.0 * std::f64::consts::PI * (i as f64 + turn * j as f64) / n as f64;
            positions.push([radius * a.cos(), radius * a.sin(), z]);
        }
    }
    let id = |i: usize, j: usize| (j * n + i % n) as u32;
    let mut faces = vec![];
    for j in 0..=rings {
        for i in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
            faces.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    MeshData { positions, faces }
}

/// The flow without Anderson acceleration, to a normal change of 1e-7: the iteration
/// itself, which the tests of monotone area and of the conjugate rows are about (the
/// defaults accelerate it and stop at 1e-6).
fn plain() -> FlowOptions {
    FlowOptions {
        tol: 1e-7,
        anderson: 0,
        ..Default::default()
    }
}

/// Why [`run`] failed: the operation and its error.
#[derive(Debug)]
#[allow(dead_code)] // read through Debug
enum RunError {
    Layout(LayoutError),
    Step(StepError),
    Measure(MeasureError),
}

impl From<LayoutError> for RunError {
    fn from(e: LayoutError) -> Self {
        RunError::Layout(e)
    }
}
impl From<StepError> for RunError {
    fn from(e: StepError) -> Self {
        RunError::Step(e)
    }
}
impl From<MeasureError> for RunError {
    fn from(e: MeasureError) -> Self {
        RunError::Measure(e)
    }
}

/// Runs the flow to convergence; returns the measures and the areas along the way.
fn run<T: Scalar>(
    mesh: &mut ControlMesh<'_, T>,
    opts: FlowOptions,
) -> Result<(Measures<T>, Vec<f64>, u32), RunError> {
    let mut ws = StencilWorkspace::new();
    let layout = FlowLayout::new(mesh, &opts, &mut ws)?;
    let mut words = vec![0u32; layout.words];
    let mut scalars = vec![T::ZERO; layout.scalars];
    let mut flow = Flow::new(mesh, layout, opts, &mut words, &mut scalars, &mut ws)?;
    let mut areas = vec![];
    let mut steps = 0;
    for _ in 0..opts.max_steps {
        let r = flow.step()?;
        areas.push(r.area.to_f64());
        steps = r.step;
        if flow.converged(&r) {
            break;
        }
    }
    let m = flow.measures()?;
    areas.push(m.area.to_f64());
    Ok((m, areas, steps))
}

#[test]
fn flat_boundary_gives_a_flat_surface() {
    let mut data = grid(5, 5, |_, _| 0.0);
    // Lift the interior: the flow must bring it back to the plane of the boundary.
    for (i, p) in data.positions.iter_mut().enumerate() {
        let (x, y) = (i % 6, i / 6);
        if x > 0 && x < 5 && y > 0 && y < 5 {
            p[2] = 0.3 * ((x * y) as f64).sin();
        }
    }
    let mut store = Store::<f64>::new(&data);
    let mut mesh = store
        .mesh(&TagOptions {
            corners: &[0, 5, 30, 35],
            ..Default::default()
        })
        .unwrap();
    let (m, _, steps) = run(&mut mesh, FlowOptions::default()).unwrap();
    let zmax = mesh
        .positions()
        .iter()
        .map(|p| p[2].abs())
        .fold(0.0, f64::max);
    println!(
        "flat: {steps} steps, max |z| {zmax:e}, max|H| {:e}",
        m.max_abs_h
    );
    assert!(zmax < 1e-12, "control points off the plane by {zmax}");
    assert!(m.max_abs_h < 1e-10);
}

#[test]
fn area_never_increases() {
    for tau in [None, Some(0.05)] {
        let data = band(24, 5, 1.0, 0.5);
        let mut store = Store::<f64>::new(&data);
        let mut mesh = store.mesh(&TagOptions::default()).unwrap();
        let opts = FlowOptions {
            tau,
            max_steps: 40,
            ..plain()
        };
        let (_, areas, _) = run(&mut mesh, opts).unwrap();
        println!("tau {tau:?}: areas {:?}", &areas[..areas.len().min(6)]);
        for w in areas.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12),
                "area grew from {} to {}",
                w[0],
                w[1]
            );
        }
        assert!(areas.last().unwrap() < &(areas[0] * 0.96));
    }
}

/// Largest radial distance of the limit surface from the catenoid, at 7 points per face.
fn catenoid_error(mesh: &ControlMesh<'_, f64>, a: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for f in 0..mesh.face_count() {
        for (u, v) in [
            (1.0 / 3.0, 1.0 / 3.0),
            (0.1, 0.1),
            (0.8, 0.1),
            (0.1, 0.8),
            (0.45, 0.1),
            (0.1, 0.45),
            (0.45, 0.45),
        ] {
            let p = evaluate(mesh, f, u, v).unwrap().position;
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            worst = worst.max((r - a * (p[2] / a).cosh()).abs());
        }
    }
    worst
}

#[test]
fn catenoid_error_shrinks_with_level() {
    // Control rings scaled so that the B-spline boundary passes through radius 1 at the
    // control points; with 48 segments it stays within 1e-6 of the circle in between.
    let n = 48;
    let rho = 3.0 / (2.0 + (2.0 * std::f64::consts::PI / n as f64).cos());
    let data = band(n, 3, rho, 0.5);
    let mut store = Store::<f64>::new(&data);
    let base = store.mesh(&TagOptions::default()).unwrap();
    let a = catenoid_a();
    let mut errors = vec![];
    for level in 0..=2 {
        let e = with_refined(&base, Refinement::Loop, level, |m| {
            let data = MeshData::of(m);
            let mut s = Store::<f64>::new(&data);
            let mut mesh = s.mesh(&TagOptions::default()).unwrap();
            let (m, _, steps) = run(
                &mut mesh,
                FlowOptions {
                    tol: 1e-8,
                    normal_only: true,
                    ..Default::default()
                },
            )
            .unwrap();
            let e = catenoid_error(&mesh, a);
            println!(
                "level {level}: {} vertices, {steps} steps, max|H| {:.2e} (interior {:.2e}), area {:.8}, error {e:.2e}",
                mesh.vertex_count(),
                m.max_abs_h,
                m.max_abs_h_interior,
                m.area
            );
            (e, m.max_abs_h, m.max_abs_h_interior)
        });
        errors.push(e);
    }
    for w in errors.windows(2) {
        assert!(
            w[1].0 < 0.6 * w[0].0,
            "catenoid error did not shrink: {errors:?}"
        );
        // max|H| sits in the boundary layer, where the scheme forces the cross-boundary
        // second derivative to zero: it stays near half the boundary's normal curvature.
        assert!(w[1].1 < 0.45, "max|H| grew: {errors:?}");
        // Away from the boundary it falls with the level.
        assert!(
            w[1].2 < w[0].2,
            "interior max|H| did not shrink: {errors:?}"
        );
    }
}

#[test]
fn f32_follows_f64() {
    let data = band(24, 4, 1.0, 0.5);
    let mut s64 = Store::<f64>::new(&data);
    let mut s32 = Store::<f32>::new(&data);
    let mut m64 = s64.mesh(&TagOptions::default()).unwrap();
    let mut m32 = s32.mesh(&TagOptions::default()).unwrap();
    let (a, _, _) = run(
        &mut m64,
        FlowOptions {
            max_steps: 8,
            tol: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let (b, _, _) = run(
        &mut m32,
        FlowOptions {
            max_steps: 8,
            tol: 0.0,
            cg_tol: 1e-6,
            ..Default::default()
        },
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (p, q) in m64.positions().iter().zip(m32.positions()) {
        for d in 0..3 {
            worst = worst.max((p[d] - q[d] as f64).abs());
        }
    }
    println!(
        "f32 vs f64 after 8 steps: positions {worst:.1e}, area {} vs {}",
        a.area, b.area
    );
    assert!(worst < 1e-4, "f32 run drifted from f64 by {worst}");
    assert!((a.area - b.area as f64).abs() < 1e-5 * a.area);
}

#[test]
fn bad_inputs_are_errors() {
    let mut ws = StencilWorkspace::<f64>::new();
    let data = icosahedron();
    let mut store = Store::<f64>::new(&data);
    let mesh = store.mesh(&TagOptions::default()).unwrap();
    assert_eq!(
        FlowLayout::new(&mesh, &FlowOptions::default(), &mut ws),
        Err(LayoutError::NoBoundary)
    );
    let data = grid(1, 1, |_, _| 0.0);
    let mut store = Store::<f64>::new(&data);
    let mesh = store.mesh(&TagOptions::default()).unwrap();
    assert_eq!(
        FlowLayout::new(&mesh, &FlowOptions::default(), &mut ws),
        Err(LayoutError::NoInterior)
    );
    // Arenas too small.
    let data = band(12, 2, 1.0, 0.5);
    let mut store = Store::<f64>::new(&data);
    let mut mesh = store.mesh(&TagOptions::default()).unwrap();
    let layout = FlowLayout::new(&mesh, &FlowOptions::default(), &mut ws).unwrap();
    let mut words = vec![0u32; layout.words - 1];
    let mut scalars = vec![0.0; layout.scalars];
    assert!(matches!(
        Flow::new(
            &mut mesh,
            layout,
            FlowOptions::default(),
            &mut words,
            &mut scalars,
            &mut ws
        ),
        Err(LayoutError::Capacity {
            buffer: Buffer::Words,
            ..
        })
    ));
}

/// Rings of radius 1 at distance 2 span no catenoid (beyond about 1.33 the film breaks):
/// the flow pinches the neck, and the measures report it instead of a "converged"
/// surface with an enormous curvature. At distance 1 the same mesh is fine. (The CLI's
/// exit-code tests cover a pinch that keeps a positive metric.)
#[test]
fn a_breaking_film_is_reported_as_pinched() {
    for (h, pinches) in [(1.0, true), (0.5, false)] {
        let data = band(32, 8, 1.0, h);
        let mut store = Store::<f64>::new(&data);
        let mut mesh = store.mesh(&TagOptions::default()).unwrap();
        let result = run(&mut mesh, FlowOptions::default());
        if pinches {
            // Either the neck's curvature or its collapsed metric gives it away, depending
            // on how far the neck got.
            assert!(
                matches!(
                    result,
                    Err(RunError::Measure(
                        MeasureError::Pinched { .. } | MeasureError::Collapsed { .. }
                    )) | Err(RunError::Step(StepError::Collapsed { .. }))
                ),
                "h = {h}: {result:?}"
            );
        } else {
            let (m, _, _) = result.unwrap();
            assert!(m.max_abs_h * 2.0 < 10.0, "h = {h}: {}", m.max_abs_h);
        }
    }
}

/// Rings turned so that the lattice edges leaving every ring are conjugate directions of
/// the catenoid (`boundary::conjugate_row_shift`) remove the boundary layer that the crease
/// rules leave with the usual half-spacing turn: same mesh size, same flow, a fraction of
/// the error, falling with the level.
#[test]
fn conjugate_rows_remove_the_boundary_layer() {
    let n = 32;
    let rings = 5;
    let rho = 3.0 / (2.0 + (2.0 * std::f64::consts::PI / n as f64).cos());
    let rise = (1.0 / (rings + 1) as f64) / (2.0 * std::f64::consts::PI * rho / n as f64);
    let a = catenoid_a();
    let mut errors = vec![];
    for turn in [0.5, soapfilm_core::boundary::conjugate_row_shift(rise)] {
        let data = band_turned(n, rings, rho, 0.5, turn);
        let mut store = Store::<f64>::new(&data);
        let base = store.mesh(&TagOptions::default()).unwrap();
        let mut row = vec![];
        for level in 0..=1 {
            row.push(with_refined(&base, Refinement::Loop, level, |m| {
                let data = MeshData::of(m);
                let mut s = Store::<f64>::new(&data);
                let mut mesh = s.mesh(&TagOptions::default()).unwrap();
                run(&mut mesh, plain()).unwrap();
                catenoid_error(&mesh, a)
            }));
        }
        println!("turn {turn:.4}: errors at levels 0, 1: {row:?}");
        errors.push(row);
    }
    let (half, conj) = (&errors[0], &errors[1]);
    // Measured: 7.0e-4 -> 1.6e-4 at level 0, 3.1e-4 -> 5.4e-5 at level 1.
    assert!(conj[0] < 0.3 * half[0], "level 0: {errors:?}");
    assert!(conj[1] < 0.3 * half[1], "level 1: {errors:?}");
    assert!(
        conj[1] < 0.4 * conj[0],
        "conjugate rows, level 0 to 1: {errors:?}"
    );
}

#[test]
fn anderson_acceleration_reaches_the_minimum_faster() {
    let n = 32;
    let rho = 3.0 / (2.0 + (2.0 * std::f64::consts::PI / n as f64).cos());
    let data = band(n, 3, rho, 0.5);
    let a = catenoid_a();
    let mut results = vec![];
    for anderson in [0u8, 3] {
        let mut store = Store::<f64>::new(&data);
        let mut mesh = store.mesh(&TagOptions::default()).unwrap();
        let opts = FlowOptions {
            anderson,
            max_steps: 60,
            tol: 0.0,
            ..Default::default()
        };
        let (m, _, _) = run(&mut mesh, opts).unwrap();
        let e = catenoid_error(&mesh, a);
        println!("anderson {anderson}: area {:.10}, error {e:.2e}", m.area);
        results.push((m.area, e));
    }
    assert!(
        results[1].0 < results[0].0,
        "Anderson did not lower the area: {results:?}"
    );
    assert!(
        results[1].1 < 0.7 * results[0].1,
        "Anderson did not reduce the error: {results:?}"
    );
}

/// Area and max |H| by direct evaluation at the flow's quadrature points, face by face.
fn direct_measures(mesh: &ControlMesh<'_, f64>, opts: &FlowOptions) -> (f64, f64) {
    let (mut area, mut hmax) = (0.0f64, 0.0f64);
    for f in 0..mesh.face_count() {
        soapfilm_core::quadrature::for_each_point(mesh, f, opts.quadrature, |u, v, w| {
            let p = evaluate(mesh, f, u, v).unwrap();
            let d = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let (g11, g12, g22) = (d(p.du, p.du), d(p.du, p.dv), d(p.dv, p.dv));
            let det = g11 * g22 - g12 * g12;
            area += w * det.sqrt();
            let n = p.normal();
            let h = (d(p.duu, n) * g22 - 2.0 * d(p.duv, n) * g12 + d(p.dvv, n) * g11) / (2.0 * det);
            hmax = hmax.max(h.abs());
        });
    }
    (area, hmax)
}

/// Faces with the same local configuration share one stencil table (a class): far fewer
/// classes than faces, and the area a step integrates through the shared tables equals a
/// direct evaluation at every quadrature point of every face (as do the measures).
#[test]
fn shared_stencil_tables_give_the_directly_evaluated_surface() {
    // A sagging roof panel (boundary runs of one configuration), a cylinder band (all
    // boundary faces alike), and a refined fan (an extraordinary vertex of valence 5 and
    // a boundary with irregular vertices); interiors perturbed so no two faces have the
    // same geometry.
    let panel = perturb(
        grid(12, 12, |x, y| 0.3 * (x * (1.0 - x) + y * (1.0 - y))),
        0.02,
        7,
    );
    let band = perturb(band(24, 5, 1.0, 0.5), 0.02, 8);
    let fan = {
        let base = open_fan(5, 5);
        let mut store = Store::<f64>::new(&base);
        let mesh = store.mesh(&TagOptions::default()).unwrap();
        with_refined(&mesh, Refinement::Loop, 2, MeshData::of)
    };
    let opts = FlowOptions::default();
    // Least ratio of non-regular faces to classes: the panel's four boundary runs and
    // corners, the band's two alike boundaries, the fan's five-fold symmetry.
    for (name, data, corners, ratio) in [
        ("panel", panel, vec![0u32, 12, 168, 156], 4),
        ("band", band, vec![], 10),
        ("fan", perturb(fan, 0.01, 9), vec![], 3),
    ] {
        let mut store = Store::<f64>::new(&data);
        let mut mesh = store
            .mesh(&TagOptions {
                corners: &corners,
                ..Default::default()
            })
            .unwrap();
        let (area, hmax) = direct_measures(&mesh, &opts);
        let mut ws = StencilWorkspace::new();
        let layout = FlowLayout::new(&mesh, &opts, &mut ws).unwrap();
        assert!(layout.irregular_faces > 0, "{name}");
        assert!(
            layout.classes * ratio <= layout.irregular_faces,
            "{name}: {} classes for {} faces",
            layout.classes,
            layout.irregular_faces
        );
        assert!(
            layout.class_entries * 2 <= layout.irregular_entries,
            "{name}"
        );
        let mut words = vec![0u32; layout.words];
        let mut scalars = vec![0.0f64; layout.scalars];
        let mut flow =
            Flow::new(&mut mesh, layout, opts, &mut words, &mut scalars, &mut ws).unwrap();
        let m = flow.measures().unwrap();
        // A step assembles through the tables and reports the area it integrated.
        let before = flow.step().unwrap().area;
        assert!(
            (before - area).abs() <= 1e-12 * area,
            "{name}: {before} vs {area}"
        );
        assert!(
            (m.area - area).abs() <= 1e-12 * area,
            "{name}: {} vs {area}",
            m.area
        );
        assert!(
            (m.max_abs_h - hmax).abs() <= 1e-9 * hmax,
            "{name}: {} vs {hmax}",
            m.max_abs_h
        );
    }
}
