//! The firmware's job on the host: the same bits as on the Cortex-M4F (the constants the
//! on-target tests assert too), exact arena sizes, rejected jobs and capacity errors.

use soapfilm_core::flow::{FlowError, FlowLayout};
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_firmware_example::job::{Key, Problem, MAX_PINS};
use soapfilm_firmware_example::panel::{
    flow_layout, flow_scalars, flow_words, panel_faces, panel_mesh_layout, panel_vertices, Quiet,
    ARENA_TABLE_GRID,
};
use soapfilm_firmware_example::{run_job, JobError, PanelBuffers, RoofJob};

include!("../../firmware-example/tests/expected.rs");

/// Host buffers for grids up to `grid` (at most [`ARENA_TABLE_GRID`]), with the flow
/// arenas shortened by `short`.
struct Host {
    positions: Vec<[f32; 3]>,
    faces: Vec<[u32; 3]>,
    mesh_words: Vec<u32>,
    mesh_bytes: Vec<u8>,
    mesh_scalars: Vec<f32>,
    words: Vec<u32>,
    scalars: Vec<f32>,
    workspace: Box<StencilWorkspace<f32>>,
    pins: Vec<f32>,
}

impl Host {
    fn new(grid: usize, short: usize) -> Host {
        let l = panel_mesh_layout(grid);
        Host {
            positions: vec![[0.0; 3]; panel_vertices(grid)],
            faces: vec![[0; 3]; panel_faces(grid)],
            mesh_words: vec![0; l.words()],
            mesh_bytes: vec![0; l.bytes()],
            mesh_scalars: vec![0.0; l.scalars()],
            words: vec![0; flow_words(grid)],
            scalars: vec![0.0; flow_scalars(grid) - short],
            workspace: Box::new(StencilWorkspace::new()),
            pins: vec![0.0; MAX_PINS * MAX_PINS],
        }
    }
    fn buffers(&mut self) -> PanelBuffers<'_> {
        PanelBuffers {
            positions: &mut self.positions,
            faces: &mut self.faces,
            mesh_words: &mut self.mesh_words,
            mesh_bytes: &mut self.mesh_bytes,
            mesh_scalars: &mut self.mesh_scalars,
            flow_words: &mut self.words,
            flow_scalars: &mut self.scalars,
            workspace: &mut self.workspace,
            pins: &mut self.pins,
        }
    }
}

#[test]
fn builtin_job_gives_the_bits_the_firmware_asserts() {
    let job = RoofJob::builtin(6);
    let mut host = Host::new(6, 0);
    let s = run_job(&job, &mut host.buffers(), &mut Quiet).unwrap();
    assert_eq!(s.hash, BUILTIN_6_HASH, "hash {:016x}", s.hash);
    assert_eq!(
        s.pins_hash, BUILTIN_6_PINS_HASH,
        "pins {:016x}",
        s.pins_hash
    );
    assert_eq!(s.steps, BUILTIN_6_STEPS);
}

#[test]
fn build_time_arenas_are_what_any_job_on_the_grid_needs() {
    // build.rs counts each grid's arenas on the job compiled in; a job with other corners,
    // size and sag on the same grid needs exactly as much (counts follow the topology).
    for grid in 2..=ARENA_TABLE_GRID {
        for job in [
            RoofJob::builtin(grid),
            RoofJob {
                grid,
                size: [1.2, 0.8],
                corners: [0.0, 0.3, 0.1, 0.2],
                sag: -0.04,
                pins: 5,
            },
        ] {
            let mut host = Host::new(grid, 0);
            let l: FlowLayout = flow_layout(&job, &mut host.buffers()).unwrap();
            assert_eq!(
                (flow_words(grid), flow_scalars(grid)),
                (l.words, l.scalars),
                "{job:?}"
            );
        }
    }
}

#[test]
fn pins_lie_between_the_panel_heights_and_are_symmetric() {
    // The builtin roof is symmetric under (x, y) -> (y, x) and under the half turn.
    let job = RoofJob::builtin(6);
    let mut host = Host::new(6, 0);
    run_job(&job, &mut host.buffers(), &mut Quiet).unwrap();
    let p = job.pins;
    let z = &host.pins[..p * p];
    for r in 0..p {
        for c in 0..p {
            let (a, b) = (z[r * p + c], z[c * p + r]);
            assert!((a - b).abs() < 1e-5, "({r},{c}): {a} vs {b}");
            let h = z[(p - 1 - r) * p + (p - 1 - c)];
            assert!((a - h).abs() < 1e-5, "({r},{c}): {a} vs {h}");
            assert!((-0.05..=0.25).contains(&a), "({r},{c}): {a}");
        }
    }
}

#[test]
fn too_small_buffers_are_capacity_errors() {
    let mut host = Host::new(4, 0);
    let err = run_job(&RoofJob::builtin(6), &mut host.buffers(), &mut Quiet).unwrap_err();
    assert_eq!(
        err,
        JobError::Capacity {
            buffer: "positions",
            needed: 49,
            provided: 25
        }
    );
    let mut host = Host::new(6, 1);
    let err = run_job(&RoofJob::builtin(6), &mut host.buffers(), &mut Quiet).unwrap_err();
    assert!(
        matches!(
            err,
            JobError::Flow(FlowError::Capacity {
                buffer: "scalars",
                ..
            })
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("capacity exceeded"), "{err}");
}

#[test]
fn a_job_file_parses_and_bad_ones_name_their_line() {
    let job = RoofJob::parse(
        "# roof\ngrid 4\nsize 1.2 0.8\ncorners 0 0.3 0.1 0.2 # heights\nsag 0.04\npins 6\nend\n",
        6,
    )
    .unwrap();
    assert_eq!(
        job,
        RoofJob {
            grid: 4,
            size: [1.2, 0.8],
            corners: [0.0, 0.3, 0.1, 0.2],
            sag: 0.04,
            pins: 6
        }
    );
    let bad = [
        (
            "grid 4\ncorners 0 0 0\nsag 0\nend\n",
            2,
            Problem::WrongCount {
                key: Key::Corners,
                want: 4,
            },
        ),
        ("grid 4\ncorners 0 0 0 0\nsag 0\n", 3, Problem::NoEnd),
        (
            "grid 9\ncorners 0 0 0 0\nsag 0\nend\n",
            1,
            Problem::GridTooLarge { grid: 9, max: 6 },
        ),
        (
            "grid 2.5\ncorners 0 0 0 0\nsag 0\nend\n",
            1,
            Problem::BadGrid { max: 6 },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag nan\nend\n",
            3,
            Problem::NotANumber { key: Key::Sag },
        ),
        ("grid 4\nroof 1\nend\n", 2, Problem::UnknownKey),
        (
            "grid 4\ngrid 4\nend\n",
            2,
            Problem::Repeated { key: Key::Grid },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nend\n",
            0,
            Problem::Missing { key: Key::Sag },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag 0\npins 17\nend\n",
            4,
            Problem::BadPins,
        ),
        (
            "grid 4\nsize 1 0\ncorners 0 0 0 0\nsag 0\nend\n",
            2,
            Problem::SizeNotPositive,
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag 0\nend\ngrid 5\n",
            5,
            Problem::AfterEnd,
        ),
    ];
    for (text, line, problem) in bad {
        let e = RoofJob::parse(text, 6).unwrap_err();
        assert_eq!((e.line, e.problem), (line, problem), "{text:?}: {e}");
        assert!(e.to_string().starts_with("job"), "{e}");
    }
}
