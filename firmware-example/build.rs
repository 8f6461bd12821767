//! Writes `memory.x` from `memory.template.x` (RAM cut to `SOAPFILM_RAM_KIB` if set; the
//! template is not named memory.x because the linker would find it in the package root
//! first), the largest grid the firmware's static storage holds (`SOAPFILM_GRID`,
//! default 6) into `$OUT_DIR/grid.rs`, and the exact flow arenas of every grid up to it
//! (counted by the core on the host, with the firmware's own grid code) into
//! `$OUT_DIR/arenas.rs`.
use std::{env, fs, path::PathBuf};

#[allow(dead_code)]
#[path = "src/grid.rs"]
mod grid;
#[allow(dead_code)]
#[path = "src/job.rs"]
mod job;

/// Grids the on-target tests' storage needs at least.
const TEST_GRID: usize = 6;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    // RAM as memory.x says, or cut to SOAPFILM_RAM_KIB (to prove a job fits a budget).
    println!("cargo:rerun-if-env-changed=SOAPFILM_RAM_KIB");
    let memory = fs::read_to_string("memory.template.x").unwrap();
    let memory = match env::var("SOAPFILM_RAM_KIB") {
        Ok(k) => {
            let kib: usize = k
                .trim()
                .parse()
                .ok()
                .filter(|&k| (16..=4096).contains(&k))
                .unwrap_or_else(|| panic!("SOAPFILM_RAM_KIB must be in 16..=4096, not {k:?}"));
            memory.replace("LENGTH = 4M\n}", &format!("LENGTH = {kib}K\n}}"))
        }
        Err(_) => memory,
    };
    fs::write(out.join("memory.x"), memory).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.template.x");
    println!("cargo:rerun-if-changed=src/grid.rs");
    println!("cargo:rerun-if-changed=src/job.rs");
    println!("cargo:rerun-if-changed=../core/src");
    println!("cargo:rerun-if-env-changed=SOAPFILM_GRID");
    let max = match env::var("SOAPFILM_GRID") {
        Ok(g) => match g.trim().parse::<usize>() {
            Ok(n) if (2..=64).contains(&n) => n,
            _ => panic!("SOAPFILM_GRID must be a whole number in 2..=64, not {g:?}"),
        },
        Err(_) => 6,
    };
    fs::write(
        out.join("grid.rs"),
        format!("/// Largest grid the static storage holds (`SOAPFILM_GRID`).\nconst GRID: usize = {max};\n"),
    )
    .unwrap();
    let top = max.max(TEST_GRID);
    let mut workspace = Box::new(soapfilm_core::tables::StencilWorkspace::<f32>::new());
    let mut table = String::new();
    for g in 0..=top {
        let (w, s) = if g < job::MIN_GRID {
            (0, 0)
        } else {
            let l = grid::panel_mesh_layout(g);
            let mut positions = vec![[0.0f32; 3]; grid::panel_vertices(g)];
            let mut faces = vec![[0u32; 3]; grid::panel_faces(g)];
            let mut words = vec![0u32; l.words()];
            let mut bytes = vec![0u8; l.bytes()];
            let mut scalars = vec![0.0f32; l.scalars()];
            let layout = grid::flow_arenas(
                &job::RoofJob::builtin(g),
                &mut positions,
                &mut faces,
                &mut words,
                &mut bytes,
                &mut scalars,
                &mut workspace,
            )
            .unwrap_or_else(|e| panic!("grid {g}: {e:?}"));
            (layout.words, layout.scalars)
        };
        table.push_str(&format!("    ({w}, {s}),\n"));
    }
    fs::write(
        out.join("arenas.rs"),
        format!(
            "/// Largest grid whose flow arenas were counted at build time.\npub const ARENA_TABLE_GRID: usize = {top};\n\
             /// `(words, scalars)` of the flow arenas per grid (0 and 1 are not jobs).\n\
             const FLOW_ARENAS: [(usize, usize); {}] = [\n{table}];\n",
            top + 1
        ),
    )
    .unwrap();
}
