//! `tmpd`: tangle-free path planning for tethered robots — the command-line tool.
//!
//! A thin layer over the library crates: argument parsing, file I/O and output.

mod commands;
mod model;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Tangle-free path planning for tethered robots (TMPD).
#[derive(Parser)]
#[command(name = "tmpd", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The quick-start job: one lifelong tethered-navigation trial with TMPD on the shipped model.
    Demo(commands::demo::Args),
    /// Generate the expert dataset (RRTConnect → B-spline → GPMP).
    Data(commands::data::Args),
    /// Plan a path with a planner (RRTConnect, Topo-RRT, Topo-A*, Topo-VG, MPD, TMPD).
    Plan(commands::plan::Args),
    /// Print (or write) a random benchmark scene as JSON.
    Scene(commands::scene::Args),
    /// Winding numbers, taut tether and tangle test of a path.
    Topo(commands::topo::Args),
    /// Simulate the physical cable along an executed path and check it against the tether model.
    TetherSim(commands::tether_sim::Args),
    /// Train the diffusion model on an expert dataset.
    Train(commands::train::Args),
    /// Draw a scene, paths and their taut tethers to SVG or PNG.
    Render(commands::render::Args),
    /// Benchmarks: lifelong navigation (Table II), tether-free queries (Table I), ablation (Table III).
    Bench(commands::bench::Args),
}

/// candle's own CPU thread pool (used by its element-wise ops, not by our kernels or the GEMMs,
/// which run on rayon) spin-waits after every op: on few cores its spinning only steals cycles
/// from the GEMM threads, the more so next to another job. One candle thread unless the user chose
/// otherwise.
fn single_candle_thread() {
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        // SAFETY: called first thing in `main`, before any other thread exists.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("CANDLE_NUM_THREADS", "1");
        }
    }
}

fn main() -> ExitCode {
    single_candle_thread();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Data(a) => commands::data::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Scene(a) => commands::scene::run(a),
        Command::Topo(a) => commands::topo::run(a),
        Command::Train(a) => commands::train::run(a),
        Command::TetherSim(a) => commands::tether_sim::run(a),
        Command::Plan(a) => commands::plan::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
