//! The command line: every subcommand's arguments (clap), and the one step that turns
//! them into a configuration: a flow job, its options and outputs, a mesh's tags.

use crate::exit;
use crate::report;
use crate::solve::{Job, Precision};
use crate::table;
use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use soapfilm_core::flow::FlowOptions;
use soapfilm_io::obj::ObjMesh;
use soapfilm_models::initial::{CornerFrom, FoundCorner, Initial};
use soapfilm_models::Exact;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "soapfilm",
    version,
    about = "Minimal subdivision surfaces with fixed B-spline boundaries"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// What the points of `l` loops are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PointsMeaning {
    /// Cubic B-spline control points of the boundary (the limit boundary passes near
    /// them, through the corners only).
    Control,
    /// Points on the wanted boundary curve: control points are fitted so that the limit
    /// boundary passes through every point.
    OnCurve,
}

/// How a disk spans one boundary loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DiskArg {
    /// `lattice` when the loop's count is not a multiple of 6 (the sectors' centre would
    /// be irregular) and its projection is convex; `sectors` otherwise.
    Auto,
    /// 3 to 6 lattice sectors around one centre vertex of that valence (when the loop's
    /// count divides into them), else concentric rings.
    Sectors,
    /// A convex piece of the triangle lattice: every interior vertex regular, the
    /// lattice's six turns on the boundary (sectors when no such piece fits the loop).
    Lattice,
}

impl DiskArg {
    /// The models' name for it.
    pub fn mesh(self) -> soapfilm_models::initial::DiskMesh {
        match self {
            DiskArg::Auto => soapfilm_models::initial::DiskMesh::Auto,
            DiskArg::Sectors => soapfilm_models::initial::DiskMesh::Sectors,
            DiskArg::Lattice => soapfilm_models::initial::DiskMesh::Lattice,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum BetaArg {
    Loop,
    Warren,
}

#[derive(clap::Args)]
pub struct MeshArgs {
    /// Control mesh, read as `solve` reads it: OBJ or glTF (`.gltf`, `.glb`), polygons
    /// fan-triangulated in file order, equal vertices welded; the file's crease chains,
    /// `# corners:`, `# corner-angles:` and `# concave-flatness:` apply.
    pub mesh: PathBuf,
    /// Scalar type of the computation.
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: Precision,
    /// Extra corner vertices (0-based), comma separated.
    #[arg(long, value_delimiter = ',')]
    pub corner: Vec<u32>,
    /// Extra crease edges as `a-b` pairs of 0-based vertices, comma separated.
    #[arg(long, value_delimiter = ',')]
    pub crease: Vec<String>,
    /// Corner sector angles as `vertex:degrees` pairs (see `solve --corner-angle`).
    #[arg(long, value_delimiter = ',')]
    pub corner_angle: Vec<String>,
    /// Biermann's flatness modification at concave corners (see `solve --concave-flatness`).
    #[arg(long)]
    pub concave_flatness: bool,
    /// Interior vertex weight.
    #[arg(long, value_enum, default_value = "loop")]
    pub beta: BetaArg,
}

#[derive(clap::Args)]
pub struct FlowArgs {
    /// Corner sector angles replacing the ones measured on the control mesh, as
    /// `vertex:degrees` pairs (0-based vertices), comma separated: the angle the surface
    /// makes at that corner (e.g. `0:90` for a square roof's corner).
    #[arg(long, value_delimiter = ',')]
    pub corner_angle: Vec<String>,
    /// Biermann's flatness modification at corners whose sector is wider than 190 degrees
    /// (concave): their limit gets a tangent plane (the plain rules leave it without one),
    /// at the price of signed basis functions there. Off by default: on the umbrella with
    /// the angles measured on its control mesh it helped from level 2 on and broke levels
    /// 0 and 1 (see docs/results.md, Concave corners).
    #[arg(long)]
    pub concave_flatness: bool,
    /// Refine the initial control mesh this many times (extended Loop) before the flow.
    #[arg(long, default_value_t = 0)]
    pub level: u32,
    /// With --level K: run the flow at levels 0, 1, .., K-1 first, each refined solution
    /// the next level's start (instead of refining the initial mesh K times, the paper's
    /// k); the summary's `coarse_steps` lists their steps.
    #[arg(long)]
    pub coarse_to_fine: bool,
    /// Scalar type of the computation.
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: Precision,
    /// Time step of the semi-implicit flow; `inf` (default) is the steady-state iteration.
    #[arg(long, default_value = "inf")]
    pub tau: String,
    /// Stop when the largest change along the normals is below TOL times the boundary's size.
    #[arg(long, default_value_t = FlowOptions::default().tol)]
    pub tol: f64,
    /// Most steps.
    #[arg(long, default_value_t = FlowOptions::default().max_steps)]
    pub max_steps: u32,
    /// Weight of the tangential regularization (0: none).
    #[arg(long, default_value_t = FlowOptions::default().regularize)]
    pub regularize: f64,
    /// Move control points only along their limit normals (drops the tangential part of
    /// each update, which only reparametrizes the surface; more robust on coarse meshes,
    /// less accurate, and can distort fine meshes near corners).
    #[arg(long)]
    pub normal_only: bool,
    /// Quadrature grading toward irregular vertices (levels of sub-triangles; 0: none).
    #[arg(long, default_value_t = FlowOptions::default().quadrature.grading)]
    pub grading: u8,
    /// Anderson acceleration over this many previous steps (0: off; ignored with
    /// --normal-only).
    #[arg(long, default_value_t = FlowOptions::default().anderson)]
    pub anderson: u8,
    /// Write the limit surface here: OBJ (`.obj`, with normals) or glTF 2.0 (`.glb`, or
    /// `.gltf` with a `.bin` beside it; with mean curvature and its colour map).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write the solved control mesh with its tags here (`.obj`, `.glb` or `.gltf`), to
    /// read it back as input.
    #[arg(long, value_name = "FILE")]
    pub control_mesh: Option<PathBuf>,
    /// Samples per control-face edge in the output.
    #[arg(long, default_value_t = 4)]
    pub tessellate: usize,
    /// The most control vertices a job may have: the mesh built from boundary loops, and
    /// the mesh after --level refinements (each about 1.1 KB in f64). Larger jobs are
    /// refused before anything is built.
    #[arg(long, value_name = "N", default_value_t = soapfilm_models::initial::DEFAULT_MAX_VERTICES)]
    pub max_vertices: usize,
    /// Reverse the surface's normals (the control faces' winding). The summary's
    /// `normals` says which way they point.
    #[arg(long)]
    pub flip: bool,
    /// JSON Lines on stdout: one object per step, then the summary.
    #[arg(long)]
    pub json: bool,
    /// No human text on stderr (no step lines, progress bar or summary text); errors
    /// still. JSON Lines on stdout stay with --json.
    #[arg(short, long)]
    pub quiet: bool,
    /// Render the limit surface to this PNG: shaded, mean curvature as colour, boundary
    /// drawn.
    #[arg(long, value_name = "FILE.png")]
    pub preview: Option<PathBuf>,
    /// Size of the --preview picture, pixels.
    #[arg(long, value_name = "WxH", default_value = "640x480")]
    pub preview_size: String,
    /// Plot the convergence of the flow to this file (`.svg` or `.png`): max change and
    /// max normal change per step on a log axis, and the area per step.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Also run the job in the other precision (f32 for f64 and back) and report the
    /// largest differences of the control points and of the limit surface.
    #[arg(long)]
    pub compare: bool,
    /// Set by `soapfilm compare`: report only the comparison.
    #[arg(skip)]
    pub compare_only: bool,
}

#[derive(Subcommand)]
pub enum Command {
    /// Compute the minimal surface spanning the boundary of a control mesh (OBJ); the
    /// boundary control points (and any crease or corner) stay fixed.
    Solve {
        /// Initial control mesh (OBJ triangles), or boundary loops (OBJ `l` records of
        /// points on the boundary, or of its B-spline control points, see `--points`: one
        /// loop spans a disk, two an annulus, more an outer loop around holes).
        input: PathBuf,
        /// Boundary loops, and the boundary of a control mesh: control-polygon turns
        /// sharper than this (degrees) become corners (0: none; `# corners: i j` lines in
        /// the file name corners too; the summary's `corners` lists them).
        #[arg(long, default_value_t = soapfilm_models::initial::DEFAULT_KINK_DEGREES)]
        kink: f64,
        /// What the points of `l` loops are: points on the wanted boundary (`on-curve`,
        /// the default: control points are fitted so that the limit boundary passes
        /// through every point; corners, from `# corners:` lines and from kinks of the
        /// point polyline, split a loop into spans fitted separately), or B-spline
        /// control points (`control`). Default: the file's `# points:` line, else
        /// `on-curve`.
        #[arg(long, value_enum)]
        points: Option<PointsMeaning>,
        /// One boundary loop: how the disk spanning it is made.
        #[arg(long, value_enum, default_value = "auto")]
        disk: DiskArg,
        /// Three or more boundary loops: the outer one, numbered from 1 in file order (the
        /// others are its holes, in its plane's projection). Default: the loop of largest
        /// area (vector area: the area of its projection on its best-fitting plane).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
        outer_loop: Option<u32>,
        /// Extra corner vertices (0-based), comma separated.
        #[arg(long, value_delimiter = ',')]
        corner: Vec<u32>,
        /// Extra crease edges as `a-b` pairs, comma separated.
        #[arg(long, value_delimiter = ',')]
        crease: Vec<String>,
        #[command(flatten)]
        flow: FlowArgs,
    },
    /// Run a job in f32 and in f64 and compare them: largest difference of the control
    /// points and of the limit surface (absolute and relative to the boundary's size),
    /// steps of each, whether the f32 run converged. Input and options as for `solve`.
    Compare {
        /// Initial control mesh, or boundary loops (as for `solve`).
        input: PathBuf,
        /// Boundary loops and a control mesh's boundary: turns sharper than this (degrees)
        /// become corners (0: none).
        #[arg(long, default_value_t = soapfilm_models::initial::DEFAULT_KINK_DEGREES)]
        kink: f64,
        /// What the points of `l` loops are (as for `solve`).
        #[arg(long, value_enum)]
        points: Option<PointsMeaning>,
        /// One boundary loop: how the disk spanning it is made.
        #[arg(long, value_enum, default_value = "auto")]
        disk: DiskArg,
        /// Three or more boundary loops: the outer one (as for `solve`).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
        outer_loop: Option<u32>,
        /// Extra corner vertices (0-based), comma separated.
        #[arg(long, value_delimiter = ',')]
        corner: Vec<u32>,
        /// Extra crease edges as `a-b` pairs, comma separated.
        #[arg(long, value_delimiter = ',')]
        crease: Vec<String>,
        #[command(flatten)]
        flow: FlowArgs,
    },
    /// Reproduce the paper's Table 4.1: max |H| per model and level beside the paper's
    /// values, with steps and time (JSON Lines on stdout with --json, a table on stderr).
    Table {
        /// Models to run (default: all nine).
        #[arg(long, value_delimiter = ',')]
        models: Vec<String>,
        /// Highest level.
        #[arg(long, default_value_t = 3)]
        max_level: u32,
        /// Boundary control spacing of the analytic models: each loop gets its length over
        /// H control points (default 2 pi / 64 = 0.0982: the catenoid's rings 64, Enneper
        /// 84, the helicoid 112; much coarser, the coarsest levels are a few dozen control
        /// points and interior max |H| mostly measures the boundary layer).
        #[arg(long, value_name = "H")]
        spacing: Option<f64>,
        /// Instead of --spacing: the same number of boundary control points per loop for
        /// every analytic model.
        #[arg(long, value_name = "N", conflicts_with = "spacing")]
        segments: Option<usize>,
        /// Stop tolerance (relative normal change).
        #[arg(long, default_value_t = FlowOptions::default().tol)]
        tol: f64,
        /// Most steps per run.
        #[arg(long, default_value_t = FlowOptions::default().max_steps)]
        max_steps: u32,
        /// Move control points only along their normals (see `solve --normal-only`).
        #[arg(long)]
        normal_only: bool,
        /// Anderson acceleration depth (0: off).
        #[arg(long, default_value_t = FlowOptions::default().anderson)]
        anderson: u8,
        /// Each level's run starts from the previous level's solution, refined (see
        /// `solve --coarse-to-fine`), instead of the refined initial mesh.
        #[arg(long)]
        coarse_to_fine: bool,
        /// JSON Lines on stdout.
        #[arg(long)]
        json: bool,
        /// Plot max |H| (interior) against level for the models run, the paper's values
        /// dashed, to this file (`.svg` or `.png`).
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
    },
    /// Benchmark the flow: per model and level, control vertices, time per step, steps,
    /// time to converge and the core's storage (the table's runs, timing columns).
    Bench {
        /// Models (default: catenoid, helicoid, enneper, pavilion).
        #[arg(long, value_delimiter = ',')]
        models: Vec<String>,
        /// Highest level.
        #[arg(long, default_value_t = 3)]
        max_level: u32,
        /// Boundary resolution of the analytic models.
        #[arg(long, default_value_t = soapfilm_models::paper::DEFAULT_SEGMENTS)]
        segments: usize,
        /// JSON Lines on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Run one of the paper's nine models (`soapfilm table` lists them with the paper's values).
    Example {
        /// Model name.
        name: String,
        /// Boundary resolution of the analytic models (control points per boundary loop;
        /// default 32).
        #[arg(long, value_name = "N")]
        segments: Option<usize>,
        /// Instead of --segments: the boundary control spacing, as `table --spacing` (the
        /// table's 0.0982 gives the catenoid 64, Enneper 84, the helicoid 112).
        #[arg(long, value_name = "H", conflicts_with = "segments")]
        spacing: Option<f64>,
        #[command(flatten)]
        flow: FlowArgs,
    },
    /// Print the limit position and normal of every control vertex: `i x y z nx ny nz`.
    Limit {
        #[command(flatten)]
        mesh: MeshArgs,
    },
    /// Evaluate the limit surface at points read from a file of `face u v` lines; print
    /// `face u v px py pz sx sy sz tx ty tz` (position, d/du, d/dv).
    Eval {
        #[command(flatten)]
        mesh: MeshArgs,
        /// File of `face u v` lines (0-based triangles in file order, a polygon's fan
        /// triangles in turn).
        #[arg(long)]
        points: PathBuf,
        /// Also print the second derivatives d2/du2, d2/dudv, d2/dv2 (9 more numbers).
        #[arg(long)]
        second: bool,
    },
}

/// The note a run prints after it succeeded (unless `--quiet`) when reading renumbered the
/// file's vertices (merged or unused ones).
pub fn welding_note(name: &str, dropped_vertices: usize) -> Option<String> {
    (dropped_vertices > 0).then(|| {
        format!(
            "soapfilm: note: {name}: {dropped_vertices} vertices merged into equal ones or on no face; vertex numbers are the welded mesh's"
        )
    })
}

/// The summary's `corners`: each corner's vertex, its position in the initial mesh, how
/// it was found (`file`: a `# corners:` line, `kink`: a boundary turn sharper than
/// `--kink`, with the turn, `option`: `--corner`).
pub fn corners_json(found: &[FoundCorner], mesh: &ObjMesh) -> serde_json::Value {
    found
        .iter()
        .map(|c| {
            let mut o = serde_json::json!({
                "vertex": c.vertex,
                "at": mesh.positions.get(c.vertex as usize),
                "from": match c.from {
                    CornerFrom::File => "file",
                    CornerFrom::Kink(_) => "kink",
                    CornerFrom::Option => "option",
                },
            });
            if let CornerFrom::Kink(turn) = c.from {
                o["turn_degrees"] = serde_json::json!(turn);
            }
            o
        })
        .collect()
}

/// The file's corner angles, with the command line's replacing them vertex by vertex.
pub fn merge_corner_angles(file: &[(u32, f64)], cli: Vec<(u32, f64)>) -> Vec<(u32, f64)> {
    let mut out: Vec<(u32, f64)> = file
        .iter()
        .copied()
        .filter(|(v, _)| !cli.iter().any(|(c, _)| c == v))
        .collect();
    out.extend(cli);
    out
}

/// The analytic models' boundary resolution from `--segments` / `--spacing` (at most one
/// given), else `default`; a spacing that is not a positive number is a usage error.
pub fn resolution(
    segments: Option<usize>,
    spacing: Option<f64>,
    default: table::Resolution,
) -> Result<table::Resolution> {
    match (segments, spacing) {
        (Some(n), _) => Ok(table::Resolution::Segments(n)),
        (None, Some(h)) if !(h.is_finite() && h > 0.0) => Err(exit::usage(anyhow::anyhow!(
            "--spacing {h}: the boundary spacing must be a positive number"
        ))),
        (None, Some(h)) => Ok(table::Resolution::Spacing(h)),
        (None, None) => Ok(default),
    }
}

/// `vertex:degrees` pairs to `(vertex, radians)`.
pub fn parse_corner_angles(list: &[String]) -> Result<Vec<(u32, f64)>> {
    list.iter()
        .map(|s| {
            let (v, d) = s
                .split_once(':')
                .with_context(|| format!("--corner-angle `{s}`: expected `vertex:degrees`"))?;
            let v: u32 = v
                .trim()
                .parse()
                .with_context(|| format!("--corner-angle `{s}`: bad vertex"))?;
            let d: f64 = d
                .trim()
                .parse()
                .with_context(|| format!("--corner-angle `{s}`: bad angle"))?;
            if !soapfilm_io::obj::is_corner_degrees(d) {
                bail!(
                    "--corner-angle `{s}`: the angle must be in (0, {}) degrees",
                    soapfilm_io::obj::MAX_CORNER_DEGREES
                );
            }
            Ok((v, d.to_radians()))
        })
        .collect()
}

pub fn parse_creases(list: &[String]) -> Result<Vec<[u32; 2]>> {
    list.iter()
        .map(|s| {
            let (a, b) = s
                .split_once('-')
                .with_context(|| format!("crease `{s}`: expected `a-b`"))?;
            Ok([
                a.trim()
                    .parse()
                    .with_context(|| format!("crease `{s}`: bad vertex"))?,
                b.trim()
                    .parse()
                    .with_context(|| format!("crease `{s}`: bad vertex"))?,
            ])
        })
        .collect()
}

impl FlowArgs {
    /// The output files asked for (add new output options here: none may overwrite an
    /// input or another output).
    fn outputs(&self) -> Vec<&std::path::Path> {
        [self.output.as_deref(), self.control_mesh.as_deref()]
            .into_iter()
            .flatten()
            .collect()
    }

    /// Checks the output formats, and that no output overwrites one of `inputs` or
    /// another output, before anything runs.
    pub fn check_outputs(&self, inputs: &[PathBuf]) -> Result<()> {
        soapfilm_io::output::check_formats(&self.outputs())?;
        soapfilm_io::output::check_outputs(inputs, &self.outputs())
    }

    /// The flow's options.
    fn flow_options(&self) -> Result<FlowOptions> {
        let tau = match self.tau.as_str() {
            "inf" | "infinity" => None,
            t => {
                let x: f64 = t
                    .parse()
                    .with_context(|| format!("--tau `{t}`: not a number"))?;
                if x.is_nan() || x <= 0.0 || x.is_infinite() {
                    bail!("--tau must be positive (or `inf`)");
                }
                Some(x)
            }
        };
        if self.tol.is_nan() || self.tol < 0.0 {
            bail!("--tol must be >= 0");
        }
        Ok(FlowOptions {
            tau,
            tol: self.tol,
            max_steps: self.max_steps,
            regularize: self.regularize,
            normal_only: self.normal_only,
            anderson: self.anderson,
            quadrature: soapfilm_core::quadrature::QuadratureOptions {
                grading: self.grading,
            },
            ..Default::default()
        })
    }

    /// The job these arguments ask for on the initial mesh `init`: the command line's
    /// creases and corners added to the file's, its corner angles replacing the file's
    /// vertex by vertex (corners and angles numbered as the mesh on the loops as given,
    /// [`Initial::mesh_vertex`]), and the flow's options and outputs. Errors are usage
    /// errors.
    pub fn job(
        &self,
        model: String,
        init: Initial,
        exact: Option<Exact>,
        creases: Vec<[u32; 2]>,
        corners: &[u32],
        notes: Vec<String>,
    ) -> Result<Job> {
        // Numbered as the mesh on the loops as given: onto refined loops' points.
        let corners: Vec<u32> = corners.iter().map(|&v| init.mesh_vertex(v)).collect();
        let angles: Vec<(u32, f64)> = parse_corner_angles(&self.corner_angle)
            .map_err(exit::usage)?
            .into_iter()
            .map(|(v, a)| (init.mesh_vertex(v), a))
            .collect();
        let mut job = Job::new(model, init, exact);
        job.creases = creases;
        job.corners.extend(&corners);
        for &vertex in &corners {
            if !job.found_corners.iter().any(|c| c.vertex == vertex) {
                job.found_corners.push(FoundCorner {
                    vertex,
                    from: CornerFrom::Option,
                });
            }
        }
        job.found_corners.sort_by_key(|c| c.vertex);
        job.corner_angles = merge_corner_angles(&job.corner_angles, angles);
        if self.flip {
            for f in &mut job.mesh.faces {
                f.swap(1, 2);
            }
        }
        job.concave_flatness |= self.concave_flatness;
        job.level = self.level;
        job.coarse_to_fine = self.coarse_to_fine;
        job.flow = self.flow_options().map_err(exit::usage)?;
        job.tessellate = self.tessellate;
        job.output = self.output.clone();
        job.control_mesh = self.control_mesh.clone();
        job.json = self.json;
        job.quiet = false;
        job.max_vertices = self.max_vertices;
        job.notes = notes;
        Ok(job)
    }

    /// What is done around the run: pictures, plots, the comparison; `inputs` are the
    /// files read, which no output may overwrite.
    pub fn extras(&self, inputs: Vec<PathBuf>) -> Result<report::Extras> {
        Ok(report::Extras {
            inputs,
            preview: self.preview.clone(),
            preview_size: crate::preview::parse_size(&self.preview_size).map_err(exit::usage)?,
            plot: self.plot.clone(),
            compare: self.compare || self.compare_only,
            compare_only: self.compare_only,
            quiet: self.quiet,
        })
    }
}
