//! `frozen-step`: one step of the standard wcsph dam break (the `dam-break`
//! preset at the spacing of `houle bench` for `--n` particles), timed again
//! and again from one saved state, on a pool of `--threads` threads. After
//! `--warm` steps from rest the state is saved; then each of `--reps` rounds
//! restores it and times one step. Printed: the fastest round's ns per
//! fluid particle for the whole step, and the fastest density and force
//! stages (`StageTimes`).
//!
//! Every round does the same work from the same state, so two builds can be
//! compared within 1–3 % on a shared machine (pin it to a core, e.g.
//! `taskset -c 1`). A build that breaks the physics still does the same
//! work from the saved state, so "what if" builds (a term left out, a load
//! replaced) measure what a part of a loop costs (docs/performance.md).

use clap::Parser;
use houle_scene::standard::spacing_for;
use std::process::ExitCode;
use std::time::Instant;

/// One wcsph dam-break step from a saved state, timed `--reps` times.
#[derive(Parser, Debug)]
#[command(name = "frozen-step", about)]
struct Args {
    /// Fluid particle count (about; `k` and `M` suffixes allowed).
    #[arg(long, default_value = "100k", value_parser = count)]
    n: usize,
    /// Timed rounds (the fastest is printed).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    reps: u32,
    /// Steps from rest before the state is saved.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(0..=100_000))]
    warm: u32,
    /// Threads of the pool.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: u32,
}

/// A particle count in [100, 10M] (`10k`, `1M` allowed).
fn count(s: &str) -> Result<usize, String> {
    houle_scene::standard::parse_count(s, 100, 10_000_000)
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("frozen-step: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The fastest round's "step density forces" ns per fluid particle.
fn run(args: &Args) -> Result<String, String> {
    let dx = spacing_for(args.n);
    let mut world = houle_scene::load("dam-break", &[format!("domain.dx={dx}")])
        .map_err(|e| e.to_string())?
        .world;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads as usize)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        for _ in 0..args.warm {
            world.step(f64::INFINITY).map_err(|e| e.to_string())?;
        }
        let saved = world.state.clone();
        let (mut step, mut density, mut forces) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for _ in 0..args.reps {
            world.state = saved.clone();
            world.state.timers = Default::default();
            let t0 = Instant::now();
            // (a what-if build may break the physics: its step's outcome
            // is not the point, its work is)
            let _ = world.step(f64::INFINITY);
            step = step.min(t0.elapsed().as_secs_f64());
            density = density.min(world.state.timers.density);
            forces = forces.min(world.state.timers.forces);
        }
        let n = world.state.fluid.len() as f64;
        Ok(format!(
            "{:.1} {:.1} {:.1}",
            1e9 * step / n,
            1e9 * density / n,
            1e9 * forces / n
        ))
    })
}
