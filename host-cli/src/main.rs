//! The `soapfilm` command: a thin binary over `soapfilm-core` (the engine),
//! `soapfilm-io` (files) and `soapfilm-models` (boundaries, the paper's models).
//!
//! The data flow, module by module: [`args`] turns the command line into a job;
//! [`solve`] refines its control mesh and runs the core's flow, [`progress`] reporting
//! each step; [`report`] writes the summary, pictures ([`preview`], [`plot`]) and the
//! f32/f64 comparison; [`table`] runs the paper's models; [`evaluation`] answers `limit`
//! and `eval`; [`exit`] gives every failure its class and code.

mod args;
mod checks;
mod evaluation;
mod exit;
mod jsonl;
mod plot;
mod preview;
mod progress;
mod report;
mod solve;
mod table;

use anyhow::Result;
use args::{Cli, Command, PointsMeaning};
use clap::Parser;
use solve::Precision;
use std::process::ExitCode;

fn run(cli: Cli) -> Result<()> {
    // `compare INPUT ...` is `solve INPUT ... --compare` reporting only the comparison.
    let command = match cli.command {
        Command::Compare {
            input,
            kink,
            points,
            disk,
            outer_loop,
            corner,
            crease,
            mut flow,
        } => {
            flow.compare_only = true;
            Command::Solve {
                input,
                kink,
                points,
                disk,
                outer_loop,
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
            disk,
            outer_loop,
            corner,
            crease,
            flow,
        } => {
            let read = soapfilm_io::input::read_input(&input).map_err(exit::input)?;
            flow.check_outputs(&read.sources).map_err(exit::usage)?;
            let file = read.file;
            let name = input.display().to_string();
            let notes = args::welding_note(&name, read.dropped_vertices)
                .into_iter()
                .chain(
                    file.notes
                        .iter()
                        .map(|n| format!("soapfilm: note: {name}: {n}")),
                )
                .collect();
            // The option, else the file's `# points:` line, else points on the curve (a
            // file of faces has no loops to fit).
            let points = points.unwrap_or(match file.points {
                Some(soapfilm_io::obj::Points::Control) => PointsMeaning::Control,
                Some(soapfilm_io::obj::Points::OnCurve) => PointsMeaning::OnCurve,
                None if !file.faces.is_empty() => PointsMeaning::Control,
                None => PointsMeaning::OnCurve,
            });
            // Points on the curve: fit the control points; corners are decided on the
            // points (kinks included), so none are looked for on the fitted polygon.
            let (file, kink) = match points {
                PointsMeaning::Control => (file, kink),
                PointsMeaning::OnCurve => (
                    soapfilm_models::on_curve::fit_file(&file, kink, &name).map_err(exit::input)?,
                    0.0,
                ),
            };
            let init = soapfilm_models::initial::build_with_corners(
                &file,
                kink,
                &name,
                flow.max_vertices,
                disk.mesh(),
                outer_loop.map(|n| n as usize - 1),
                &corner,
            )
            .map_err(exit::input)?;
            let creases = [
                read.creases,
                args::parse_creases(&crease).map_err(exit::usage)?,
            ]
            .concat();
            let job = flow.job(name, init, None, creases, &corner, notes)?;
            report::run_job(job, flow.precision, &flow.extras(vec![input.clone()])?)
        }
        Command::Example {
            name,
            segments,
            spacing,
            flow,
        } => {
            flow.check_outputs(&[]).map_err(exit::usage)?;
            let segments = args::resolution(
                segments,
                spacing,
                table::Resolution::Segments(soapfilm_models::paper::DEFAULT_SEGMENTS),
            )?
            .segments(&name)
            .map_err(exit::usage)?;
            let m = soapfilm_models::model(&name, segments.unwrap_or(0)).map_err(exit::usage)?;
            let init = soapfilm_models::initial::build(&m.file, m.kink_degrees(), &name)
                .map_err(exit::input)?;
            let job = flow.job(name.clone(), init, m.exact, vec![], &[], vec![])?;
            report::run_job(job, flow.precision, &flow.extras(vec![])?)?;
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
            let resolution = args::resolution(segments, spacing, default)?;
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
            let flow = soapfilm_core::flow::FlowOptions::default();
            let resolution = table::Resolution::Segments(segments);
            table::run(&models, max_level, resolution, flow, false, json).map(|_| ())
        }
        Command::Compare { .. } => unreachable!("`compare` was rewritten to `solve` above"),
        Command::Limit { mesh } => match mesh.precision {
            Precision::F64 => evaluation::with_mesh::<f64>(&mesh, evaluation::run_limit),
            Precision::F32 => evaluation::with_mesh::<f32>(&mesh, evaluation::run_limit),
        },
        Command::Eval {
            mesh,
            points,
            second,
        } => match mesh.precision {
            Precision::F64 => {
                evaluation::with_mesh::<f64>(&mesh, |m| evaluation::run_eval(m, &points, second))
            }
            Precision::F32 => {
                evaluation::with_mesh::<f32>(&mesh, |m| evaluation::run_eval(m, &points, second))
            }
        }
        // A points file that cannot be read or names no point of the mesh.
        .map_err(exit::input),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    exit::on_interrupt_clean_up();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("soapfilm: error: {e:#}");
            ExitCode::from(exit::code(&e))
        }
    }
}
