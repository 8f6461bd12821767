//! The `soapfilm` command: a thin layer over `soapfilm-core` that reads meshes, tags them,
//! and prints limit points, vertex limits and normals.

mod exit;
mod gltf_out;
mod initial;
mod input;
mod jsonl;
mod models;
mod obj;
mod output;
mod plot;
mod points;
mod preview;
mod progress;
mod report;
mod solve;
mod surface;
mod table;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::{evaluate, vertex_limit, Beta, Scalar};
use std::fmt::Display;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "soapfilm",
    version,
    about = "Minimal subdivision surfaces with fixed B-spline boundaries"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Precision {
    F32,
    F64,
}

#[derive(Clone, Copy, ValueEnum)]
enum BetaArg {
    Loop,
    Warren,
}

#[derive(clap::Args)]
struct MeshArgs {
    /// Control mesh, read as `solve` reads it: OBJ or glTF (`.gltf`, `.glb`), polygons
    /// fan-triangulated in file order, equal vertices welded; the file's crease chains,
    /// `# corners:`, `# corner-angles:` and `# concave-flatness:` apply.
    mesh: PathBuf,
    /// Scalar type of the computation.
    #[arg(long, value_enum, default_value = "f64")]
    precision: Precision,
    /// Extra corner vertices (0-based), comma separated.
    #[arg(long, value_delimiter = ',')]
    corner: Vec<u32>,
    /// Extra crease edges as `a-b` pairs of 0-based vertices, comma separated.
    #[arg(long, value_delimiter = ',')]
    crease: Vec<String>,
    /// Corner sector angles as `vertex:degrees` pairs (see `solve --corner-angle`).
    #[arg(long, value_delimiter = ',')]
    corner_angle: Vec<String>,
    /// Biermann's flatness modification at concave corners (see `solve --concave-flatness`).
    #[arg(long)]
    concave_flatness: bool,
    /// Interior vertex weight.
    #[arg(long, value_enum, default_value = "loop")]
    beta: BetaArg,
}

#[derive(clap::Args)]
struct FlowArgs {
    /// Corner sector angles replacing the ones measured on the control mesh, as
    /// `vertex:degrees` pairs (0-based vertices), comma separated: the angle the surface
    /// makes at that corner (e.g. `0:90` for a square roof's corner).
    #[arg(long, value_delimiter = ',')]
    corner_angle: Vec<String>,
    /// Biermann's flatness modification at corners whose sector is wider than 190 degrees
    /// (concave): their limit gets a tangent plane (the plain rules leave it without one),
    /// at the price of signed basis functions there. Off by default: on the umbrella with
    /// the angles measured on its control mesh it helped from level 2 on and broke levels
    /// 0 and 1 (see the README).
    #[arg(long)]
    concave_flatness: bool,
    /// Refine the initial control mesh this many times (extended Loop) before the flow.
    #[arg(long, default_value_t = 0)]
    level: u32,
    /// With --level K: run the flow at levels 0, 1, .., K-1 first, each refined solution
    /// the next level's start (instead of refining the initial mesh K times, the paper's
    /// k); the summary's `coarse_steps` lists their steps.
    #[arg(long)]
    coarse_to_fine: bool,
    /// Scalar type of the computation.
    #[arg(long, value_enum, default_value = "f64")]
    precision: Precision,
    /// Time step of the semi-implicit flow; `inf` (default) is the steady-state iteration.
    #[arg(long, default_value = "inf")]
    tau: String,
    /// Stop when the largest change along the normals is below TOL times the boundary's size.
    #[arg(long, default_value_t = 1e-6)]
    tol: f64,
    /// Most steps.
    #[arg(long, default_value_t = 200)]
    max_steps: u32,
    /// Weight of the tangential regularization (0: none).
    #[arg(long, default_value_t = 0.0)]
    regularize: f64,
    /// Move control points only along their limit normals (drops the tangential part of
    /// each update, which only reparametrizes the surface; more robust on coarse meshes,
    /// less accurate, and can distort fine meshes near corners).
    #[arg(long)]
    normal_only: bool,
    /// Quadrature grading toward irregular vertices (levels of sub-triangles; 0: none).
    #[arg(long, default_value_t = 2)]
    grading: u8,
    /// Anderson acceleration over this many previous steps (0: off; ignored with
    /// --normal-only).
    #[arg(long, default_value_t = 3)]
    anderson: u8,
    /// Write the limit surface here: OBJ (`.obj`, with normals) or glTF 2.0 (`.glb`, or
    /// `.gltf` with a `.bin` beside it; with mean curvature and its colour map).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write the solved control mesh with its tags here (`.obj`, `.glb` or `.gltf`), to
    /// read it back as input.
    #[arg(long, value_name = "FILE")]
    control_mesh: Option<PathBuf>,
    /// Samples per control-face edge in the output.
    #[arg(long, default_value_t = 4)]
    tessellate: usize,
    /// JSON Lines on stdout: one object per step, then the summary.
    #[arg(long)]
    json: bool,
    /// No human text on stderr (no step lines, progress bar or summary text); errors
    /// still. JSON Lines on stdout stay with --json.
    #[arg(short, long)]
    quiet: bool,
    /// Render the limit surface to this PNG: shaded, mean curvature as colour, boundary
    /// drawn.
    #[arg(long, value_name = "FILE.png")]
    preview: Option<PathBuf>,
    /// Size of the --preview picture, pixels.
    #[arg(long, value_name = "WxH", default_value = "640x480")]
    preview_size: String,
    /// Plot the convergence of the flow to this file (`.svg` or `.png`): max change and
    /// max normal change per step on a log axis, and the area per step.
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Also run the job in the other precision (f32 for f64 and back) and report the
    /// largest differences of the control points and of the limit surface.
    #[arg(long)]
    compare: bool,
    /// Set by `soapfilm compare`: report only the comparison.
    #[arg(skip)]
    compare_only: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Compute the minimal surface spanning the boundary of a control mesh (OBJ); the
    /// boundary control points (and any crease or corner) stay fixed.
    Solve {
        /// Initial control mesh (OBJ triangles), or boundary loops (OBJ `l` records of
        /// B-spline control points: one loop spans a disk, two an annulus).
        input: PathBuf,
        /// Boundary loops: control-polygon turns sharper than this (degrees) become corners
        /// (0: none; `# corners: i j` lines in the file name corners too).
        #[arg(long, default_value_t = 40.0)]
        kink: f64,
        /// What the points of `l` loops are: B-spline control points (`control`, the
        /// default), or points on the wanted boundary (`on-curve`: control points are
        /// fitted so that the limit boundary passes through every point; corners, from
        /// `# corners:` lines and from kinks of the point polyline, split a loop into
        /// spans fitted separately).
        #[arg(long, value_enum, default_value = "control")]
        points: points::PointsMeaning,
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
        /// Boundary loops: turns sharper than this (degrees) become corners (0: none).
        #[arg(long, default_value_t = 40.0)]
        kink: f64,
        /// What the points of `l` loops are (as for `solve`).
        #[arg(long, value_enum, default_value = "control")]
        points: points::PointsMeaning,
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
        #[arg(long, default_value_t = 1e-6)]
        tol: f64,
        /// Most steps per run.
        #[arg(long, default_value_t = 200)]
        max_steps: u32,
        /// Move control points only along their normals (see `solve --normal-only`).
        #[arg(long)]
        normal_only: bool,
        /// Anderson acceleration depth (0: off).
        #[arg(long, default_value_t = 3)]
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
        #[arg(long, default_value_t = 32)]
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

/// Says on stderr when reading renumbered the file's vertices (merged or unused ones).
fn note_welding(name: &str, dropped_vertices: usize) {
    if dropped_vertices > 0 {
        eprintln!(
            "{name}: {dropped_vertices} vertices merged into equal ones or on no face; vertex numbers are the welded mesh's"
        );
    }
}

/// The file's corner angles, with the command line's replacing them vertex by vertex.
fn merge_corner_angles(file: &[(u32, f64)], cli: Vec<(u32, f64)>) -> Vec<(u32, f64)> {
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
fn resolution(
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
fn parse_corner_angles(list: &[String]) -> Result<Vec<(u32, f64)>> {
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
            if !obj::is_corner_degrees(d) {
                bail!(
                    "--corner-angle `{s}`: the angle must be in (0, {}) degrees",
                    obj::MAX_CORNER_DEGREES
                );
            }
            Ok((v, d.to_radians()))
        })
        .collect()
}

fn parse_creases(list: &[String]) -> Result<Vec<[u32; 2]>> {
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

/// Owned storage for one control mesh.
struct Storage<T: Scalar> {
    positions: Vec<[T; 3]>,
    faces: Vec<[u32; 3]>,
    words: Vec<u32>,
    bytes: Vec<u8>,
    scalars: Vec<T>,
}

impl<T: Scalar> Storage<T> {
    fn new(m: &obj::ObjMesh) -> Self {
        let l = MeshLayout::new(m.positions.len(), m.faces.len());
        Storage {
            positions: m.positions.iter().map(|p| p.map(T::from_f64)).collect(),
            faces: m.faces.clone(),
            words: vec![0; l.words()],
            bytes: vec![0; l.bytes()],
            scalars: vec![T::ZERO; l.scalars()],
        }
    }
}

fn with_mesh<T: Scalar + Display>(
    args: &MeshArgs,
    f: impl FnOnce(&ControlMesh<'_, T>) -> Result<()>,
) -> Result<()> {
    // The reader `solve` uses: OBJ or glTF, welded, with the file's crease chains,
    // corners and corner angles (the command line adds creases and corners and replaces
    // angles vertex by vertex, as for `solve`).
    let name = args.mesh.display().to_string();
    let read = input::read_input(&args.mesh).map_err(exit::input)?;
    if read.file.faces.is_empty() {
        let loops = if read.file.loops.is_empty() {
            ""
        } else {
            ", only boundary loops"
        };
        return Err(exit::input(anyhow::anyhow!(
            "{name}: no faces{loops}: `limit` and `eval` need a control mesh"
        )));
    }
    note_welding(&name, read.dropped_vertices);
    let creases = [
        read.creases,
        parse_creases(&args.crease).map_err(exit::usage)?,
    ]
    .concat();
    let angles = merge_corner_angles(
        &read.file.corner_angles,
        parse_corner_angles(&args.corner_angle).map_err(exit::usage)?,
    );
    let mut corners = read.file.corners.clone();
    corners.extend(&args.corner);
    let data = obj::ObjMesh {
        positions: read.file.positions,
        faces: read.file.faces,
    };
    let tags = TagOptions {
        creases: &creases,
        corners: &corners,
        corner_angles: &angles,
        concave_flatness: args.concave_flatness || read.file.concave_flatness,
        beta: match args.beta {
            BetaArg::Loop => Beta::Loop,
            BetaArg::Warren => Beta::Warren,
        },
    };
    let mut s = Storage::<T>::new(&data);
    let mesh = ControlMesh::new(
        &mut s.positions,
        &s.faces,
        &mut s.words,
        &mut s.bytes,
        &mut s.scalars,
        &tags,
    )
    .map_err(|e| exit::input(anyhow::anyhow!("{name}: {e}")))?;
    f(&mesh)
}

fn run_limit<T: Scalar + Display>(mesh: &ControlMesh<'_, T>) -> Result<()> {
    let mut lines = Vec::with_capacity(mesh.vertex_count());
    for v in 0..mesh.vertex_count() as u32 {
        let (p, n) = vertex_limit(mesh, v).map_err(|e| anyhow::anyhow!("vertex {v}: {e}"))?;
        lines.push(format!(
            "{v} {} {} {} {} {} {}",
            p[0], p[1], p[2], n[0], n[1], n[2]
        ));
    }
    print_lines(&lines)
}

/// Writes `lines` to stdout; a reader that hangs up early (`| head`) ends the output
/// quietly, as for the flow commands' JSON Lines.
fn print_lines(lines: &[String]) -> Result<()> {
    let mut w = BufWriter::new(std::io::stdout().lock());
    let written = lines
        .iter()
        .try_for_each(|l| writeln!(w, "{l}"))
        .and_then(|()| w.flush());
    match written {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn run_eval<T: Scalar + Display + std::str::FromStr>(
    mesh: &ControlMesh<'_, T>,
    points: &PathBuf,
    second: bool,
) -> Result<()> {
    let text = std::fs::read_to_string(points)
        .with_context(|| format!("{}: cannot read", points.display()))?;
    // Parse everything first: a bad line fails the run before anything is printed.
    let mut pts = vec![];
    for (i, raw) in text.lines().enumerate() {
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let toks: Vec<&str> = l.split_whitespace().collect();
        if toks.len() != 3 {
            bail!("{}:{}: expected `face u v`", points.display(), i + 1);
        }
        let face: usize = toks[0]
            .parse()
            .with_context(|| format!("{}:{}: bad face number", points.display(), i + 1))?;
        let u: T = toks[1]
            .parse()
            .map_err(|_| anyhow::anyhow!("{}:{}: bad u", points.display(), i + 1))?;
        let v: T = toks[2]
            .parse()
            .map_err(|_| anyhow::anyhow!("{}:{}: bad v", points.display(), i + 1))?;
        if face >= mesh.face_count() {
            bail!(
                "{}:{}: face {face} does not exist (the mesh has {} faces)",
                points.display(),
                i + 1,
                mesh.face_count()
            );
        }
        if !(u >= T::ZERO && v >= T::ZERO && u + v <= T::ONE) {
            bail!(
                "{}:{}: point ({}, {}) is outside the face (need u >= 0, v >= 0, u + v <= 1)",
                points.display(),
                i + 1,
                toks[1],
                toks[2]
            );
        }
        pts.push((face, u, v, toks[1].to_string(), toks[2].to_string()));
    }
    let mut lines = Vec::with_capacity(pts.len());
    for (i, (face, u, v, _, _)) in pts.iter().enumerate() {
        let lp = evaluate(mesh, *face, *u, *v)
            .map_err(|e| anyhow::anyhow!("{}: point {}: {e}", points.display(), i + 1))?;
        let mut s = format!("{face} {u} {v}");
        let mut vecs = vec![lp.position, lp.du, lp.dv];
        if second {
            vecs.extend([lp.duu, lp.duv, lp.dvv]);
        }
        for x in vecs {
            s.push_str(&format!(" {} {} {}", x[0], x[1], x[2]));
        }
        lines.push(s);
    }
    print_lines(&lines)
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
    fn check_outputs(&self, inputs: &[PathBuf]) -> Result<()> {
        let meshes: Vec<&std::path::Path> = [self.output.as_deref(), self.control_mesh.as_deref()]
            .into_iter()
            .flatten()
            .collect();
        output::check_formats(&meshes)?;
        output::check_outputs(inputs, &self.outputs())
    }
}

fn flow_options(a: &FlowArgs) -> Result<soapfilm_core::flow::FlowOptions> {
    let tau = match a.tau.as_str() {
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
    if a.tol.is_nan() || a.tol < 0.0 {
        bail!("--tol must be >= 0");
    }
    Ok(soapfilm_core::flow::FlowOptions {
        tau,
        tol: a.tol,
        max_steps: a.max_steps,
        regularize: a.regularize,
        normal_only: a.normal_only,
        anderson: a.anderson,
        quadrature: soapfilm_core::quadrature::QuadratureOptions { grading: a.grading },
        ..Default::default()
    })
}

fn run_job(job: solve::Job, flow: &FlowArgs, inputs: Vec<PathBuf>) -> Result<()> {
    let extras = report::Extras {
        inputs,
        preview: flow.preview.clone(),
        preview_size: preview::parse_size(&flow.preview_size).map_err(exit::usage)?,
        plot: flow.plot.clone(),
        compare: flow.compare || flow.compare_only,
        compare_only: flow.compare_only,
        quiet: flow.quiet,
    };
    report::run_job(job, flow.precision, &extras)
}

fn run(cli: Cli) -> Result<()> {
    // `compare INPUT ...` is `solve INPUT ... --compare` reporting only the comparison.
    let command = match cli.command {
        Command::Compare {
            input,
            kink,
            points,
            corner,
            crease,
            mut flow,
        } => {
            flow.compare_only = true;
            Command::Solve {
                input,
                kink,
                points,
                corner,
                crease,
                flow,
            }
        }
        other => other,
    };
    match command {
        Command::Solve {
            input,
            kink,
            points,
            corner,
            crease,
            flow,
        } => {
            let read = input::read_input(&input).map_err(exit::input)?;
            flow.check_outputs(&read.sources).map_err(exit::usage)?;
            let file = read.file;
            let name = input.display().to_string();
            note_welding(&name, read.dropped_vertices);
            // Points on the curve: fit the control points; corners are decided on the
            // points (kinks included), so none are looked for on the fitted polygon.
            let (file, kink) = match points {
                points::PointsMeaning::Control => (file, kink),
                points::PointsMeaning::OnCurve => (
                    points::fit_file(&file, kink, &name).map_err(exit::input)?,
                    0.0,
                ),
            };
            let init = initial::build(&file, kink, &name).map_err(exit::input)?;
            let mut corners = init.corners;
            corners.extend(corner);
            let job = solve::Job {
                model: name,
                mesh: init.mesh,
                creases: [read.creases, parse_creases(&crease).map_err(exit::usage)?].concat(),
                corners,
                corner_angles: merge_corner_angles(
                    &init.corner_angles,
                    parse_corner_angles(&flow.corner_angle).map_err(exit::usage)?,
                ),
                concave_flatness: flow.concave_flatness || init.concave_flatness,
                level: flow.level,
                coarse_to_fine: flow.coarse_to_fine,
                flow: flow_options(&flow).map_err(exit::usage)?,
                tessellate: flow.tessellate,
                output: flow.output.clone(),
                control_mesh: flow.control_mesh.clone(),
                json: flow.json,
                quiet: false,
                exact: None,
            };
            run_job(job, &flow, vec![input.clone()])
        }
        Command::Example {
            name,
            segments,
            spacing,
            flow,
        } => {
            flow.check_outputs(&[]).map_err(exit::usage)?;
            let segments = resolution(segments, spacing, table::Resolution::Segments(32))?
                .segments(&name)
                .map_err(exit::usage)?;
            let m = models::model(&name, segments.unwrap_or(0)).map_err(exit::usage)?;
            let init = initial::build(&m.file, 40.0, &name).map_err(exit::input)?;
            let exact = m.exact;
            let job = solve::Job {
                model: name.clone(),
                mesh: init.mesh,
                creases: vec![],
                corners: init.corners,
                corner_angles: merge_corner_angles(
                    &init.corner_angles,
                    parse_corner_angles(&flow.corner_angle).map_err(exit::usage)?,
                ),
                concave_flatness: flow.concave_flatness || init.concave_flatness,
                level: flow.level,
                coarse_to_fine: flow.coarse_to_fine,
                flow: flow_options(&flow).map_err(exit::usage)?,
                tessellate: flow.tessellate,
                output: flow.output.clone(),
                control_mesh: flow.control_mesh.clone(),
                json: flow.json,
                quiet: false,
                exact,
            };
            run_job(job, &flow, vec![])?;
            if let Some(h) = m.paper.get(flow.level as usize).filter(|_| !flow.quiet) {
                eprintln!(
                    "{name}: the paper's max |H| at level {} (Table 4.1): {h:.3e}",
                    flow.level
                );
            }
            Ok(())
        }
        Command::Table {
            models,
            max_level,
            spacing,
            segments,
            tol,
            max_steps,
            normal_only,
            anderson,
            coarse_to_fine,
            json,
            plot,
        } => {
            if let Some(p) = &plot {
                plot::check_path(p).map_err(exit::usage)?;
            }
            let flow = soapfilm_core::flow::FlowOptions {
                tol,
                max_steps,
                normal_only,
                anderson,
                ..Default::default()
            };
            let default = table::Resolution::Spacing(table::DEFAULT_SPACING);
            let resolution = resolution(segments, spacing, default)?;
            let rows = table::run(&models, max_level, resolution, flow, coarse_to_fine, json)
                .map_err(exit::solver)?;
            match &plot {
                Some(p) => report::table_plot(p, &rows),
                None => Ok(()),
            }
        }
        Command::Bench {
            models,
            max_level,
            segments,
            json,
        } => {
            let models = if models.is_empty() {
                ["catenoid", "helicoid", "enneper", "pavilion"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            } else {
                models
            };
            let flow = soapfilm_core::flow::FlowOptions {
                anderson: 3,
                tol: 1e-6,
                ..Default::default()
            };
            let resolution = table::Resolution::Segments(segments);
            table::run(&models, max_level, resolution, flow, false, json).map(|_| ())
        }
        Command::Compare { .. } => unreachable!("`compare` was rewritten to `solve` above"),
        Command::Limit { mesh } => match mesh.precision {
            Precision::F64 => with_mesh::<f64>(&mesh, run_limit),
            Precision::F32 => with_mesh::<f32>(&mesh, run_limit),
        },
        Command::Eval {
            mesh,
            points,
            second,
        } => match mesh.precision {
            Precision::F64 => with_mesh::<f64>(&mesh, |m| run_eval(m, &points, second)),
            Precision::F32 => with_mesh::<f32>(&mesh, |m| run_eval(m, &points, second)),
        }
        // A points file that cannot be read or names no point of the mesh.
        .map_err(exit::input),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("soapfilm: error: {e:#}");
            ExitCode::from(exit::code(&e))
        }
    }
}
