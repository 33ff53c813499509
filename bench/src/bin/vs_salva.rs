//! `vs-salva`: the standard dam break (water column 1 × 2 m in a 4 × 3 m
//! closed tank) simulated to t = 1 s by houle and by salva2d 0.11 in one
//! run, each at its own stable time step, with the same fluid particles
//! (salva's fluid starts from houle's lattice: same N, same spacing dx).
//!
//! Printed per code and thread count: the mean time step, the steps, the
//! wall time to simulate `--t-end` seconds, particle-steps per second, and
//! the accuracy of the surge front against Martin & Moyce (1952): the mean
//! |ΔZ| over T ≤ 3 (the metric of `houle validate`'s dam-break case), Z at
//! T = 3, and the front at the end time.
//!
//! The salva2d setup: DFSPH (its default solver, default tolerances: 5 %
//! mean density error, 10 % divergence error, 50 iterations at most),
//! cubic-spline kernel, particle radius dx/2 and smoothing factor 2 (kernel
//! radius 2·dx, as in salva's examples), fluid rest density 1000, no
//! non-pressure force, the tank walls two layers of boundary particles
//! spaced dx/2 (salva samples collider surfaces at the particle radius; with
//! one layer, as salva samples a collider, a few particles leak through the
//! walls at the impact: `--salva-wall-layers 1`).
//! salva2d 0.11 leaves the choice of the time step to the caller (its CFL
//! rule is commented out in `TimestepManager`): this driver applies that
//! rule, `dt = cfl·2r/max|v|` with salva's `cfl = 0.4`, capped at `--salva-dt-max`.
//!
//! Front: the rightmost fluid particle within 2·dx of the floor, centre +
//! dx/2 (houle's `Front` probe), for both codes.

use clap::Parser;
use houle_core::probes::{Probe, ProbeKind};
use houle_core::{ModelKind, World};
use houle_scene::standard::spacing_for;
use houle_validate::cases::{best_delay, mean_abs_dz};
use houle_validate::refdata::{self, interpolate, points};
use salva2d::LiquidWorld;
use salva2d::math::Vector;
use salva2d::object::interaction_groups::InteractionGroups;
use salva2d::object::{Boundary, Fluid};
use salva2d::solver::DFSPHSolver;
use serde_json::{Value, json};
use std::process::ExitCode;
use std::time::Instant;

/// Tank width and height (m) of the dam-break preset.
const TANK: (f64, f64) = (4.0, 3.0);
/// Column width a (m): the length scale of Martin & Moyce's Z and T.
const A: f64 = 1.0;
const G: f64 = 9.81;

/// houle and salva2d side by side on the standard dam break.
#[derive(Parser, Debug)]
#[command(name = "vs-salva", about)]
struct Args {
    /// Fluid particle count (about; `k` and `M` suffixes allowed).
    #[arg(long, default_value = "10k", value_parser = count)]
    n: usize,
    /// Simulated time (s).
    #[arg(long, default_value_t = 1.0)]
    t_end: f64,
    /// Thread counts, comma-separated (each in its own rayon pool); salva2d
    /// runs once, serial, unless built with `--features salva-parallel`.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// houle models, comma-separated (those not in this build are skipped).
    #[arg(long, value_delimiter = ',', default_value = "wcsph,dfsph")]
    models: Vec<String>,
    /// salva2d CFL number of `dt = cfl·2r/max|v|` (its own value is 0.4).
    #[arg(long, default_value_t = 0.4)]
    salva_cfl: f64,
    /// Largest salva2d time step (s).
    #[arg(long, default_value_t = 1.0 / 60.0)]
    salva_dt_max: f64,
    /// salva2d DFSPH mean density error tolerance (its default 0.05).
    #[arg(long)]
    salva_density_error: Option<f64>,
    /// Layers of salva2d wall particles (spaced dx/2; extra layers go outward).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=8))]
    salva_wall_layers: u32,
    /// Extra `key=value` settings for houle's scene (as `houle run --set`),
    /// e.g. `model.max_density_error=0.5`; repeatable.
    #[arg(long = "houle-set")]
    houle_set: Vec<String>,
    /// Skip salva2d (houle only).
    #[arg(long)]
    no_salva: bool,
    /// Skip houle (salva2d only).
    #[arg(long)]
    no_houle: bool,
    /// Run every configuration R times, in interleaved rounds (each code
    /// once per round), and report the fastest wall time of each: on a
    /// shared machine the fastest run is the least disturbed, and
    /// interleaving lets both codes see the same load. The simulations
    /// are deterministic, so the runs differ in wall time only.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=20))]
    repeat: u32,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// The dam-break scene of `model` (tuned parameters): the `dam-break`
/// preset for wcsph, scenes/dam-break-dfsph.toml for dfsph.
const DFSPH_SCENE: &str = include_str!("../../../scenes/dam-break-dfsph.toml");

/// The dam-break scene at spacing `dx` with `model` (its own scene file's
/// parameters where it has one, else the model's defaults).
fn houle_world(model: ModelKind, dx: f64, set: &[String]) -> Result<World, String> {
    let (file, text) = if model == ModelKind::Dfsph {
        ("scenes/dam-break-dfsph.toml", DFSPH_SCENE)
    } else {
        let preset = houle_scene::preset("dam-break").ok_or("no dam-break preset")?;
        ("preset dam-break", preset.toml)
    };
    let mut over = vec![format!("domain.dx={dx}")];
    over.extend(set.iter().cloned());
    let mut sc = houle_scene::load_str(file, text, &over).map_err(|e| e.to_string())?;
    if sc.model.get("kind").and_then(|v| v.as_str()) != Some(model.name()) {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(model.name().into()));
        sc.model = t;
    }
    Ok(sc.build(file).map_err(|e| e.to_string())?.world)
}

/// One code's run to `t_end`.
struct Run {
    code: String,
    threads: usize,
    n: usize,
    steps: u64,
    sim_time: f64,
    wall_s: f64,
    dt_min: f64,
    dt_max: f64,
    /// `(T, Z)` samples of the surge front.
    front: Vec<(f64, f64)>,
    /// Fluid particles outside the tank (more than dx past a wall) or
    /// non-finite at the end.
    escaped: usize,
    note: String,
    /// Wall times of every repetition (s); `wall_s` is the least.
    walls: Vec<f64>,
}

impl Run {
    fn rate(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.wall_s
    }
    fn mean_dt(&self) -> f64 {
        self.sim_time / self.steps.max(1) as f64
    }
}

/// The front (m): rightmost point within `band` of the floor, + dx/2.
fn front_of(x: impl Iterator<Item = (f64, f64)>, dx: f64) -> f64 {
    let band = 2.0 * dx;
    let f = x
        .filter(|p| p.1 <= band)
        .map(|p| p.0 + 0.5 * dx)
        .fold(f64::NEG_INFINITY, f64::max);
    if f.is_finite() { f } else { 0.0 }
}

fn escaped(x: impl Iterator<Item = (f64, f64)>, dx: f64) -> usize {
    x.filter(|p| {
        !(p.0.is_finite()
            && p.1.is_finite()
            && p.0 >= -dx
            && p.0 <= TANK.0 + dx
            && p.1 >= -dx
            && p.1 <= TANK.1 + dx)
    })
    .count()
}

/// Time between front samples (s).
const SAMPLE_DT: f64 = 0.005;

fn run_houle(
    model: ModelKind,
    dx: f64,
    t_end: f64,
    threads: usize,
    set: &[String],
) -> Result<Run, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let mut w = houle_world(model, dx, set)?;
        let probe = Probe {
            name: "front".into(),
            kind: ProbeKind::Front { band: 2.0 * dx },
        };
        let t_scale = (2.0 * G / A).sqrt();
        let mut front = vec![(0.0, probe.sample(&w)[0] / A)];
        let (mut dt_min, mut dt_max) = (f64::INFINITY, 0.0f64);
        let mut wall = 0.0;
        let mut next = SAMPLE_DT;
        while w.state.time < t_end - 1e-12 {
            let start = Instant::now();
            let dt = w
                .step(t_end - w.state.time)
                .map_err(|e| format!("houle {}: {e}", model.name()))?;
            wall += start.elapsed().as_secs_f64();
            if w.state.time < t_end - 1e-12 {
                dt_min = dt_min.min(dt);
            }
            dt_max = dt_max.max(dt);
            if w.state.time >= next - 1e-12 {
                front.push((w.state.time * t_scale, probe.sample(&w)[0] / A));
                next += SAMPLE_DT;
            }
        }
        let f = &w.state.fluid;
        Ok(Run {
            code: format!("houle {}", model.name()),
            threads,
            n: f.len(),
            steps: w.state.steps,
            sim_time: w.state.time,
            wall_s: wall,
            dt_min,
            dt_max,
            front,
            escaped: escaped(f.x.iter().map(|p| (p.x, p.y)), dx),
            note: format!("{} wall clamps", w.state.wall_clamps),
            walls: Vec::new(),
        })
    })
}

/// `layers` layers of boundary particles spaced `r` along the four walls,
/// the first on the wall planes, the others outward.
fn tank_walls(r: f64, layers: u32) -> Vec<Vector<f32>> {
    let (w, h) = TANK;
    let (nx, ny) = ((w / r).round() as i64, (h / r).round() as i64);
    let (sx, sy) = (w / nx as f64, h / ny as f64);
    let mut pts = Vec::new();
    for l in 0..layers as i64 {
        // Bottom and top rows, corners included.
        for i in -l..=nx + l {
            let x = i as f64 * sx;
            pts.push(Vector::new(x as f32, (-l as f64 * sy) as f32));
            pts.push(Vector::new(x as f32, (h + l as f64 * sy) as f32));
        }
        for j in (1 - l)..(ny + l) {
            let y = j as f64 * sy;
            pts.push(Vector::new((-l as f64 * sx) as f32, y as f32));
            pts.push(Vector::new((w + l as f64 * sx) as f32, y as f32));
        }
    }
    pts
}

fn run_salva(args: &Args, dx: f64, threads: usize) -> Result<Run, String> {
    // The very same initial particles as houle's.
    let x0: Vec<Vector<f32>> = houle_world(ModelKind::Wcsph, dx, &[])?
        .state
        .fluid
        .x
        .iter()
        .map(|p| Vector::new(p.x as f32, p.y as f32))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let r = 0.5 * dx;
        let mut solver: DFSPHSolver = DFSPHSolver::new();
        if let Some(e) = args.salva_density_error {
            let mut p = solver.parameters();
            p.max_density_error = e as f32;
            solver.set_parameters(p);
        }
        let mut lw = LiquidWorld::new(solver, r as f32, 2.0, 1.0);
        let fh = lw.add_fluid(Fluid::new(
            x0,
            r as f32,
            1000.0,
            InteractionGroups::default(),
        ));
        let _ = lw.add_boundary(Boundary::new(
            tank_walls(r, args.salva_wall_layers),
            InteractionGroups::default(),
        ));
        let gravity = Vector::new(0.0, -G as f32);
        let t_scale = (2.0 * G / A).sqrt();
        let fluid_xy = |lw: &LiquidWorld| -> Vec<(f64, f64)> {
            lw.fluids()
                .get(fh)
                .map(|f| {
                    f.positions
                        .iter()
                        .map(|p| (p.x as f64, p.y as f64))
                        .collect()
                })
                .unwrap_or_default()
        };
        let mut front = vec![(0.0, front_of(fluid_xy(&lw).into_iter(), dx) / A)];
        let (mut t, mut steps) = (0.0f64, 0u64);
        let (mut dt_min, mut dt_max) = (f64::INFINITY, 0.0f64);
        let mut wall = 0.0;
        let mut next = SAMPLE_DT;
        while t < args.t_end - 1e-12 {
            let start = Instant::now();
            let vmax = lw
                .fluids()
                .get(fh)
                .map(|f| f.velocities.iter().map(|v| v.norm()).fold(0.0f32, f32::max))
                .unwrap_or(0.0) as f64;
            let mut dt = if vmax > 0.0 {
                args.salva_cfl * 2.0 * r / vmax
            } else {
                f64::INFINITY
            };
            dt = dt.min(args.salva_dt_max);
            let last = dt >= args.t_end - t;
            dt = dt.min(args.t_end - t);
            lw.step(dt as f32, &gravity);
            wall += start.elapsed().as_secs_f64();
            t += dt;
            steps += 1;
            if !last {
                dt_min = dt_min.min(dt);
            }
            dt_max = dt_max.max(dt);
            if t >= next - 1e-12 {
                front.push((t * t_scale, front_of(fluid_xy(&lw).into_iter(), dx) / A));
                next += SAMPLE_DT;
            }
        }
        let xy = fluid_xy(&lw);
        Ok(Run {
            code: "salva2d DFSPH".into(),
            threads: if cfg!(feature = "salva-parallel") {
                threads
            } else {
                1
            },
            n: xy.len(),
            steps,
            sim_time: t,
            wall_s: wall,
            dt_min,
            dt_max,
            front,
            escaped: escaped(xy.into_iter(), dx),
            note: format!(
                "f32; {} wall layer(s); cfl {}, dt <= {:.4} s; density error tolerance {}",
                args.salva_wall_layers,
                args.salva_cfl,
                args.salva_dt_max,
                args.salva_density_error.unwrap_or(0.05)
            ),
            walls: Vec::new(),
        })
    })
}

fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// A particle count in [100, 10M] (`10k`, `1M` allowed).
fn count(s: &str) -> Result<usize, String> {
    houle_scene::standard::parse_count(s, 100, 10_000_000)
}

fn main() -> ExitCode {
    let args = Args::parse();
    if !(args.t_end > 0.0 && args.t_end <= 10.0) {
        eprintln!(
            "error: --t-end {}: expected a time in (0, 10] s",
            args.t_end
        );
        return ExitCode::from(2);
    }
    if args.threads.iter().any(|&t| !(1..=1024).contains(&t)) {
        eprintln!("error: --threads: expected integers in [1, 1024]");
        return ExitCode::from(2);
    }
    if !(args.salva_cfl > 0.0 && args.salva_cfl <= 2.0 && args.salva_dt_max > 0.0) {
        eprintln!("error: --salva-cfl in (0, 2] and --salva-dt-max > 0 expected");
        return ExitCode::from(2);
    }
    let models: Vec<ModelKind> = args
        .models
        .iter()
        .filter_map(|m| ModelKind::from_name(m.trim()))
        .collect();
    let dx = spacing_for(args.n);
    let load_start = load_average();
    // one slot per configuration, filled by the first successful run and
    // kept at the fastest wall time of the rounds
    let mut slots: Vec<Option<Run>> = Vec::new();
    let keep = |k: usize, res: Result<Run, String>, slots: &mut Vec<Option<Run>>| {
        if slots.len() <= k {
            slots.resize_with(k + 1, || None);
        }
        match (res, &mut slots[k]) {
            (Ok(r), slot @ None) => {
                let mut r = r;
                r.walls = vec![r.wall_s];
                *slot = Some(r);
            }
            (Ok(r), Some(best)) => {
                best.walls.push(r.wall_s);
                best.wall_s = best.wall_s.min(r.wall_s);
            }
            (Err(e), _) => eprintln!("error: {e}"),
        }
    };
    let salva_threads: Vec<usize> = if cfg!(feature = "salva-parallel") {
        args.threads.clone()
    } else {
        vec![1]
    };
    for _ in 0..args.repeat {
        let mut k = 0;
        if !args.no_houle {
            for &m in &models {
                for &t in &args.threads {
                    keep(
                        k,
                        run_houle(m, dx, args.t_end, t, &args.houle_set),
                        &mut slots,
                    );
                    k += 1;
                }
            }
        }
        if !args.no_salva {
            for &t in &salva_threads {
                keep(k, run_salva(&args, dx, t), &mut slots);
                k += 1;
            }
        }
    }
    let runs: Vec<Run> = slots.into_iter().flatten().collect();
    // wall time of salva2d's fastest run over each houle run's
    let salva_best = runs
        .iter()
        .filter(|r| r.code.starts_with("salva2d"))
        .map(|r| r.wall_s)
        .reduce(f64::min);
    let ratio = |r: &Run| salva_best.map(|s| s / r.wall_s);
    let load_end = load_average();
    let mm = points(refdata::MM1952_A225);
    let t_scale = (2.0 * G / A).sqrt();
    let t_end_scaled = args.t_end * t_scale;
    let z_mm_end = interpolate(&mm, t_end_scaled);
    let z_mm_3 = interpolate(&mm, 3.0);
    let rows: Vec<Value> = runs
        .iter()
        .map(|r| {
            json!({
                "code": r.code,
                "threads": r.threads,
                "n_fluid": r.n,
                "steps": r.steps,
                "sim_time_s": r.sim_time,
                "dt_mean_s": r.mean_dt(),
                "dt_min_s": r.dt_min,
                "dt_max_s": r.dt_max,
                "wall_s": r.wall_s,
                "wall_s_runs": r.walls,
                "salva_wall_over_this": ratio(r),
                "particle_steps_per_s": r.rate(),
                "front_end_m": r.front.last().map(|p| p.1 * A),
                "z_at_t3": interpolate(&r.front, 3.0),
                "mean_abs_dz_mm1952_t_le_3": mean_abs_dz(&r.front, &mm, 3.0),
                "release_delay_t": best_delay(&r.front, &mm, 3.0, 1.0).0,
                "mean_abs_dz_mm1952_t_le_3_after_delay": best_delay(&r.front, &mm, 3.0, 1.0).1,
                "escaped": r.escaped,
                "note": r.note,
            })
        })
        .collect();
    if args.json {
        let doc = json!({
            "bench": "dam-break side by side",
            "dx": dx,
            "t_end_s": args.t_end,
            "salva_parallel_build": cfg!(feature = "salva-parallel"),
            "martin_moyce_1952": {"z_at_t3": z_mm_3, "z_at_t_end": z_mm_end, "t_end_scaled": t_end_scaled},
            "load_average_start": load_start,
            "load_average_end": load_end,
            "repeat": args.repeat,
            "runs": rows,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).unwrap_or_else(|e| e.to_string())
        );
    } else {
        println!(
            "dam break, column 1 x 2 m in a 4 x 3 m tank, dx = {dx:.6} m, to t = {} s (T = {:.2}); load average {} -> {}",
            args.t_end,
            t_end_scaled,
            load_start.map_or("?".into(), |l| format!("{l:.2}")),
            load_end.map_or("?".into(), |l| format!("{l:.2}")),
        );
        println!(
            "Martin & Moyce 1952 (a = 2.25 in): Z(T = 3) = {:.3}; Z(T = {:.2}) = {} (the tank wall is at Z = 4)",
            z_mm_3.unwrap_or(f64::NAN),
            t_end_scaled,
            z_mm_end.map_or("n/a".into(), |z| format!("{z:.3}")),
        );
        println!(
            "{:<16} {:>3} {:>7} {:>7} {:>10} {:>9} {:>11} {:>8} {:>8} {:>10} {:>13} {:>5}",
            "code",
            "thr",
            "N",
            "steps",
            "dt mean",
            "wall (s)",
            "p-steps/s",
            "Z(T=3)",
            "front",
            "|dZ| T<=3",
            "delayed (dT)",
            "esc"
        );
        for r in &runs {
            let (delay, dz_delayed) = best_delay(&r.front, &mm, 3.0, 1.0);
            println!(
                "{:<16} {:>3} {:>7} {:>7} {:>10.3e} {:>9.2} {:>11.3e} {:>8.3} {:>8.3} {:>10.3} {:>6.3} ({:.3}) {:>5}",
                r.code,
                r.threads,
                r.n,
                r.steps,
                r.mean_dt(),
                r.wall_s,
                r.rate(),
                interpolate(&r.front, 3.0).unwrap_or(f64::NAN),
                r.front.last().map_or(f64::NAN, |p| p.1 * A),
                mean_abs_dz(&r.front, &mm, 3.0),
                dz_delayed,
                delay,
                r.escaped,
            );
        }
        for r in &runs {
            let walls: Vec<String> = r.walls.iter().map(|w| format!("{w:.2}")).collect();
            println!(
                "  {} ({} thr): {}; wall times {} s{}",
                r.code,
                r.threads,
                r.note,
                walls.join(", "),
                match ratio(r) {
                    Some(q) if !r.code.starts_with("salva2d") => {
                        format!("; salva2d's fastest wall time is {q:.2} times this")
                    }
                    _ => String::new(),
                }
            );
        }
    }
    if runs.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
