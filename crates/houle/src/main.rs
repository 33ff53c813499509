//! The `houle` command line: a thin layer over the library crates. Raw
//! arguments are validated into a typed configuration before anything runs;
//! errors in input exit with code 2, an unstable run with code 3, a run
//! interrupted by Ctrl-C with code 130 after writing a checkpoint.

mod bench;
mod gui;
mod resume;
mod run;
mod validate;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// houle — a 2D free-surface fluid simulator with particles (SPH).
#[derive(Parser, Debug)]
#[command(name = "houle", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario headless and write ParaView files, probes and frames.
    Run(RunArgs),
    /// Open the interactive sandbox (what `houle` with no arguments does).
    Gui(gui::GuiArgs),
    /// Continue an interrupted run from its checkpoint (DIR/checkpoint.bin).
    Resume(resume::ResumeArgs),
    /// Run validation cases against experiments and exact solutions; write a report.
    Validate(validate::ValidateArgs),
    /// Measure speed: the dam break at N = 10k, 100k, 1M, per model and thread count.
    Bench(bench::BenchArgs),
    /// List the bundled presets (or print one's scenario file).
    Scenes {
        /// Print this preset's TOML instead of the list.
        #[arg(long, value_name = "PRESET")]
        show: Option<String>,
    },
}

/// Arguments of `houle run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// A scenario file (.toml) or the name of a bundled preset (see `houle scenes`).
    #[arg(value_name = "SCENE_OR_PRESET")]
    pub scene: String,
    /// Override a scenario key, e.g. `--set domain.dx=0.01` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output directory (default: out/<scene name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// End time in seconds (overrides run.t_end).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Also write PNG frames to DIR/frames/.
    #[arg(long)]
    pub frames: bool,
    /// Field coloured in frames: kinetic-energy, speed, pressure, density, vorticity, dye.
    #[arg(long, value_name = "FIELD")]
    pub field: Option<String>,
    /// Number of worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Write DIR/checkpoint.bin every T simulated seconds (and at the end),
    /// for `houle resume DIR`.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub checkpoint_every: Option<f64>,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.command {
        None => gui::main(gui::GuiArgs::default()),
        Some(Command::Scenes { show }) => match show {
            Some(name) => match houle_scene::preset(&name) {
                Some(p) => {
                    print!("{}", p.toml);
                    ExitCode::SUCCESS
                }
                None => {
                    let names: Vec<&str> = houle_scene::PRESETS.iter().map(|p| p.name).collect();
                    eprintln!(
                        "error: no preset named `{name}`; presets are {}",
                        names.join(", ")
                    );
                    ExitCode::from(2)
                }
            },
            None => {
                for p in houle_scene::PRESETS {
                    println!("{:<18} {}", p.name, p.summary);
                }
                ExitCode::SUCCESS
            }
        },
        Some(Command::Run(args)) => run::on_pool(args.threads, || run::main(args)),
        Some(Command::Resume(args)) => run::on_pool(args.threads, || resume::main(args)),
        Some(Command::Gui(args)) => gui::main(args),
        Some(Command::Validate(args)) => run::on_pool(args.threads, || validate::main(args)),
        Some(Command::Bench(args)) => bench::main(args),
    }
}
