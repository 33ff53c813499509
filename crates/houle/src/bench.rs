//! `houle bench`: the standard dam break (water column 1 × 2 m in a 4 × 3 m
//! tank) at several fluid particle counts N, per model and thread count:
//! particle-steps per second, nanoseconds per particle-step in each stage
//! of the step (neighbours, density, forces, integration; from
//! [`houle_core::world::StageTimes`]) and heap bytes per fluid particle.
//!
//! Each measurement builds its own world at the spacing
//! `dx = 1/round(sqrt(N/2))` (so that the column holds about N particles),
//! runs a few untimed warm-up steps, then times a fixed number of steps,
//! `--repeat` times in a row, and keeps the fastest of these runs.
//! `dfsph` takes its largest step scaled with dx below the 10k spacing
//! ([`dfsph_dt_max`]): with the default, its start from rest fails at
//! 100k particles.
//! Thread counts run in separate rayon pools of this process
//! (`ThreadPool::install`), so `--threads 1,2` compares the two in one run.
//!
//! Bytes per particle are counted by the process's global allocator: the
//! heap held by the world after the warm-up (fluid and wall particle arrays,
//! grids, permutation scratch, the model's scratch: everything the world
//! owns) minus what was held before building it, divided by the number of
//! fluid particles. Vector capacities count, not only lengths.

use clap::Args;
use houle_core::world::StageTimes;
use houle_core::{ModelKind, World};
use serde_json::{Value, json};
use std::alloc::System;
use std::process::ExitCode;
use std::time::Instant;

/// Counts the heap bytes held by the process, for the bytes-per-particle
/// figure (one atomic add per allocation; no limit is set).
#[global_allocator]
static HEAP: cap::Cap<System> = cap::Cap::new(System, usize::MAX);

/// Arguments of `houle bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Fluid particle counts, comma-separated; `k` and `M` suffixes allowed
    /// (e.g. `10k,100k,1M`).
    #[arg(long, value_name = "N,...", value_delimiter = ',', value_parser = parse_count,
          default_value = "10k,100k,1M")]
    pub sizes: Vec<usize>,
    /// Models, comma-separated, or `all` (see `houle scenes` presets for what
    /// each is); the default is every model.
    #[arg(
        long,
        value_name = "MODEL,...",
        value_delimiter = ',',
        default_value = "all"
    )]
    pub models: Vec<String>,
    /// Thread counts to measure, comma-separated (each in its own pool).
    #[arg(long, value_name = "T,...", value_delimiter = ',', value_parser = parse_threads,
          default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Timed steps per run (default: about 2·10⁶ particle-steps, at least
    /// 5 steps, at most 500).
    #[arg(long, value_name = "S", value_parser = parse_steps)]
    pub steps: Option<u64>,
    /// Untimed warm-up steps before each measurement (default: a tenth of
    /// the timed steps, at least 2).
    #[arg(long, value_name = "S")]
    pub warmup: Option<u64>,
    /// Time the steps in R consecutive runs and report the fastest (R ≥ 1):
    /// on a shared machine the fastest run is the least disturbed.
    #[arg(long, value_name = "R", default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub repeat: u64,
    /// Print one JSON document instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `10000`, `10k`, `1.5M` → a particle count in [1, 10⁸].
fn parse_count(s: &str) -> Result<usize, String> {
    houle_scene::standard::parse_count(s, 1, 100_000_000)
}

fn parse_threads(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a thread count: expected an integer in [1, 1024]"
        )),
    }
}

fn parse_steps(s: &str) -> Result<u64, String> {
    match s.trim().parse::<u64>() {
        Ok(n) if (1..=1_000_000).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a step count: expected an integer in [1, 1000000]"
        )),
    }
}

/// A validated `houle bench` configuration.
#[derive(Debug, Clone)]
struct Config {
    sizes: Vec<usize>,
    models: Vec<ModelKind>,
    threads: Vec<usize>,
    steps: Option<u64>,
    warmup: Option<u64>,
    repeat: u64,
}

fn config(args: &BenchArgs) -> Result<Config, String> {
    let mut models = Vec::new();
    for m in &args.models {
        let m = m.trim();
        if m == "all" {
            models.extend(ModelKind::ALL);
        } else {
            match ModelKind::from_name(m) {
                Some(k) => models.push(k),
                None => {
                    let names: Vec<&str> = ModelKind::ALL.iter().map(|k| k.name()).collect();
                    return Err(format!(
                        "--models: no model named `{m}`; models are {} (or all)",
                        names.join(", ")
                    ));
                }
            }
        }
    }
    let mut seen = Vec::new();
    models.retain(|k| {
        let new = !seen.contains(k);
        seen.push(*k);
        new
    });
    if models.is_empty() || args.sizes.is_empty() || args.threads.is_empty() {
        return Err("--models, --sizes and --threads each need at least one value".into());
    }
    Ok(Config {
        sizes: args.sizes.clone(),
        models,
        threads: args.threads.clone(),
        steps: args.steps,
        warmup: args.warmup,
        repeat: args.repeat,
    })
}

pub use houle_scene::standard::spacing_for;

/// The largest `dfsph` time step at spacing `dx`: the model's default
/// (0.005 s, the step of the fluid at rest) at the 10k spacing, scaled
/// with dx below it. With the default at every spacing the column's
/// start from rest fails within 8 steps at 100k particles (the Jacobi
/// solve's limit at fine resolution, docs/validation.md §9); the scaled
/// step keeps the acoustic-free first steps as hard to solve as at 10k.
pub fn dfsph_dt_max(dx: f64) -> f64 {
    0.005 * (dx / spacing_for(10_000)).min(1.0)
}

/// The dam-break world for `model` at spacing `dx`: the preset's `[model]`
/// table for `wcsph`, the model's defaults otherwise (for `dfsph`,
/// `dt_max` from [`dfsph_dt_max`]).
fn dam_break(model: ModelKind, dx: f64) -> Result<World, String> {
    let preset = houle_scene::preset("dam-break").ok_or("the dam-break preset is missing")?;
    let file = "preset dam-break";
    let mut sc = houle_scene::load_str(file, preset.toml, &[format!("domain.dx={dx}")])
        .map_err(|e| e.to_string())?;
    let preset_kind = sc.model.get("kind").and_then(|v| v.as_str()).unwrap_or("");
    if preset_kind != model.name() {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(model.name().into()));
        if model == ModelKind::Dfsph {
            t.insert("dt_max".into(), toml::Value::Float(dfsph_dt_max(dx)));
        }
        sc.model = t;
    }
    let built = sc.build(file).map_err(|e| e.to_string())?;
    Ok(built.world)
}

/// One timed measurement.
#[derive(Debug, Clone)]
struct Sample {
    model: ModelKind,
    n_target: usize,
    n: usize,
    n_boundary: usize,
    dx: f64,
    threads: usize,
    /// Timed steps of the fastest run.
    steps: u64,
    /// Runs timed.
    repeat: u64,
    /// Wall time of the fastest run (s).
    wall_s: f64,
    /// Seconds per stage over the timed steps.
    stages: [f64; 4],
    heap_bytes: usize,
    sim_time: f64,
}

const STAGES: [&str; 4] = ["neighbors", "density", "forces", "integrate"];

impl Sample {
    fn particle_steps(&self) -> f64 {
        self.n as f64 * self.steps as f64
    }
    fn rate(&self) -> f64 {
        self.particle_steps() / self.wall_s
    }
    fn ns(&self, seconds: f64) -> f64 {
        1e9 * seconds / self.particle_steps()
    }
    fn bytes_per_particle(&self) -> f64 {
        self.heap_bytes as f64 / self.n.max(1) as f64
    }
}

fn default_steps(n: usize) -> u64 {
    ((2e6 / n.max(1) as f64).round() as u64).clamp(5, 500)
}

fn measure(
    cfg: &Config,
    model: ModelKind,
    n_target: usize,
    threads: usize,
) -> Result<Sample, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
    pool.install(|| {
        let dx = spacing_for(n_target);
        let steps = cfg.steps.unwrap_or_else(|| default_steps(n_target));
        let warmup = cfg.warmup.unwrap_or((steps / 10).max(2));
        let before = HEAP.allocated();
        let mut w = dam_break(model, dx)?;
        let step_err =
            |e: houle_core::StepError| format!("{} at N = {n_target}: {e}", model.name());
        for _ in 0..warmup {
            w.step(f64::INFINITY).map_err(step_err)?;
        }
        let heap_bytes = HEAP.allocated().saturating_sub(before);
        let mut best: Option<(f64, StageTimes, f64)> = None;
        for _ in 0..cfg.repeat {
            w.state.timers = StageTimes::default();
            let t0 = w.state.time;
            let start = Instant::now();
            for _ in 0..steps {
                w.step(f64::INFINITY).map_err(step_err)?;
            }
            let wall_s = start.elapsed().as_secs_f64();
            if best.is_none_or(|b| wall_s < b.0) {
                best = Some((wall_s, w.state.timers, w.state.time - t0));
            }
        }
        let (wall_s, t, sim_time) = best.unwrap_or_default();
        Ok(Sample {
            model,
            n_target,
            n: w.state.fluid.len(),
            n_boundary: w.state.boundary.len(),
            dx,
            threads,
            steps,
            repeat: cfg.repeat,
            wall_s,
            stages: [t.neighbors, t.density, t.forces, t.integrate],
            heap_bytes,
            sim_time,
        })
    })
}

/// What the machine is: CPU model, logical CPUs, the vector paths taken.
fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    json!({
        "cpu": cpu,
        "logical_cpus": cpus,
        "simd": houle_core::simd::isa(),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

/// The 1-, 5- and 15-minute load averages (Linux), or `None`.
fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|x| x.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

fn sample_json(s: &Sample, speedup: Option<f64>) -> Value {
    let mut ns = serde_json::Map::new();
    for (k, name) in STAGES.iter().enumerate() {
        ns.insert((*name).into(), json!(s.ns(s.stages[k])));
    }
    ns.insert("total".into(), json!(s.ns(s.wall_s)));
    json!({
        "model": s.model.name(),
        "n_target": s.n_target,
        "n_fluid": s.n,
        "n_boundary": s.n_boundary,
        "dx": s.dx,
        "threads": s.threads,
        "steps": s.steps,
        "repeat": s.repeat,
        "wall_s": s.wall_s,
        "sim_time_s": s.sim_time,
        "particle_steps_per_s": s.rate(),
        "ns_per_particle_step": Value::Object(ns),
        "heap_bytes": s.heap_bytes,
        "bytes_per_particle": s.bytes_per_particle(),
        "speedup_vs_1_thread": speedup,
    })
}

/// Rate of this sample over the 1-thread sample of the same model and size.
fn speedup(all: &[Sample], s: &Sample) -> Option<f64> {
    if s.threads == 1 {
        return None;
    }
    all.iter()
        .find(|o| o.model == s.model && o.n_target == s.n_target && o.threads == 1)
        .map(|o| s.rate() / o.rate())
}

fn print_row(s: &Sample, speedup: Option<f64>) {
    let ns = |k: usize| s.ns(s.stages[k]);
    println!(
        "{:<14} {:>9} {:>3} {:>5} {:>10.3e} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>7.0} {:>7}",
        s.model.name(),
        s.n,
        s.threads,
        s.steps,
        s.rate(),
        ns(0),
        ns(1),
        ns(2),
        ns(3),
        s.ns(s.wall_s),
        s.bytes_per_particle(),
        speedup.map_or(String::new(), |x| format!("{x:.2}x")),
    );
}

/// Run `houle bench`.
pub fn main(args: BenchArgs) -> ExitCode {
    let cfg = match config(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let load_start = load_average();
    if !args.json {
        let m = machine();
        println!(
            "houle bench: dam break (column 1 x 2 m, tank 4 x 3 m); {} ({} logical CPUs, {} paths); load average at start {}",
            m["cpu"].as_str().unwrap_or("?"),
            m["logical_cpus"],
            m["simd"].as_str().unwrap_or("?"),
            load_start.map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        );
        println!(
            "{:<14} {:>9} {:>3} {:>5} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7}",
            "model",
            "N",
            "thr",
            "steps",
            "p-steps/s",
            "ns:neigh",
            "density",
            "forces",
            "integr",
            "total",
            "B/part",
            "speedup"
        );
    }
    let mut samples: Vec<Sample> = Vec::new();
    // measurements that failed (a run gone unstable): reported, and the
    // others still run; the exit code is 3 if there is any
    let mut failed: Vec<Value> = Vec::new();
    for &model in &cfg.models {
        for &n in &cfg.sizes {
            for &t in &cfg.threads {
                match measure(&cfg, model, n, t) {
                    Ok(s) => {
                        if !args.json {
                            print_row(&s, speedup(&samples, &s));
                        }
                        samples.push(s);
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        if !args.json {
                            println!("{:<14} {:>9} {:>3}   failed: {e}", model.name(), n, t);
                        }
                        failed.push(json!({
                            "model": model.name(),
                            "n_target": n,
                            "threads": t,
                            "error": e,
                        }));
                    }
                }
            }
        }
    }
    let load_end = load_average();
    if args.json {
        let results: Vec<Value> = samples
            .iter()
            .map(|s| sample_json(s, speedup(&samples, s)))
            .collect();
        let doc = json!({
            "bench": "dam-break",
            "scene": "column 1 x 2 m in a 4 x 3 m tank (preset dam-break), dx = 1/round(sqrt(N/2)); dfsph: model.dt_max = 0.005 s x dx/dx(10k), at most 0.005 s",
            "houle_version": env!("CARGO_PKG_VERSION"),
            "machine": machine(),
            "load_average_start": load_start,
            "load_average_end": load_end,
            "stages": STAGES,
            "stage_note": "wcsph between about 75k and 170k particles (2 threads) runs its continuity and momentum pairs in one sweep; that sweep's time is shared between density and forces in proportion to the time its threads spent on each",
            "bytes_counted": "heap held by the world (all particle arrays, grids, scratch; capacities) after the warm-up, per fluid particle",
            "results": results,
            "failed": failed,
        });
        match serde_json::to_string_pretty(&doc) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    } else if let Some(l) = load_end {
        println!(
            "load average at end {:.2} (1 min), {:.2} (5 min)",
            l[0], l[1]
        );
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// dfsph's largest step: the model's default at the 10k spacing and
    /// coarser, proportional to dx below it, and what the world gets.
    #[test]
    fn dfsph_dt_max_scales_with_dx() {
        let dx10k = spacing_for(10_000);
        assert_eq!(dfsph_dt_max(dx10k), 0.005);
        assert_eq!(dfsph_dt_max(0.1), 0.005);
        let dx100k = spacing_for(100_000);
        assert!((dfsph_dt_max(dx100k) - 0.005 * dx100k / dx10k).abs() < 1e-15);
        let w = dam_break(ModelKind::Dfsph, dx100k).unwrap();
        assert_eq!(w.model.params().real("dt_max"), dfsph_dt_max(dx100k));
        let w = dam_break(ModelKind::Dfsph, 0.05).unwrap();
        assert_eq!(w.model.params().real("dt_max"), 0.005);
    }

    #[test]
    fn counts_parse_with_suffixes() {
        assert_eq!(parse_count("10k"), Ok(10_000));
        assert_eq!(parse_count("1M"), Ok(1_000_000));
        assert_eq!(parse_count("2500"), Ok(2500));
        assert_eq!(parse_count("1.5k"), Ok(1500));
        assert!(parse_count("ten").is_err());
        assert!(parse_count("0").is_err());
        assert!(parse_count("1e9").is_err());
        assert!(parse_threads("0").is_err());
        assert!(parse_steps("-3").is_err());
    }

    #[test]
    fn unknown_model_is_an_error() {
        let args = BenchArgs {
            sizes: vec![1000],
            models: vec!["nope".into()],
            threads: vec![1],
            steps: None,
            warmup: None,
            repeat: 1,
            json: false,
        };
        let e = config(&args).unwrap_err();
        assert!(e.contains("nope") && e.contains("wcsph"), "{e}");
    }
}
