//! `houle run`: the headless run loop and its outputs.
//!
//! Writes, all atomically (temporary file, then rename):
//! `particles_NNNNN.vtp` + `particles.pvd` (ParaView time series),
//! `probes.csv`, optional `frames/NNNNN.png`, `run.json` (the resolved
//! scenario, versions and run statistics) and, with `--checkpoint-every T`
//! or on Ctrl-C, `checkpoint.bin` (see [`crate::resume`]). `probes.csv`,
//! `particles.pvd` and `run.json` are rewritten at every output, so an
//! interrupted run leaves a consistent set of files up to its last output.
//!
//! The schedule: probe rows at `k·probe_every`, particle outputs at
//! `k·output_every` (k = 1, 2, …; computed from k, never accumulated) and
//! at `t_end`; the model's steps are shortened to land on each of these
//! times. A checkpoint is written at the first scheduled time at or after
//! each multiple of the checkpoint interval (and, on Ctrl-C, between two
//! steps), so checkpointing never changes the steps a run takes: a resumed
//! run is bit-identical to one that was never interrupted.
//!
//! Exit codes: 0 done, 1 an output could not be written, 2 bad input,
//! 3 the run went unstable (the last good state is written to
//! `last_good.vtp`), 130 interrupted by Ctrl-C or SIGTERM (a checkpoint is
//! written first; `houle resume DIR` continues).

use crate::RunArgs;
use crate::resume;
use houle_core::fields::{FieldKind, field};
use houle_core::probes::Probe;
use houle_core::{Fluid, Real, World};
use houle_io::{Colormap, CsvTable, Field, FieldData, FrameSpec, PvdSeries, VtpFrame};
use houle_scene::Scenario;
use houle_scene::scenario::RunSpec;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Exit code of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Validated configuration of a run.
pub(crate) struct Config {
    pub(crate) run: RunSpec,
    pub(crate) scenario: Scenario,
    pub(crate) out: PathBuf,
    pub(crate) t_end: Real,
    pub(crate) frames: bool,
    pub(crate) field: FieldKind,
    pub(crate) colormap: Colormap,
    pub(crate) quiet: bool,
    pub(crate) source: String,
    /// Simulated time between checkpoints (s), if any.
    pub(crate) checkpoint_every: Option<Real>,
}

impl Config {
    /// Interval between probe rows (s).
    pub(crate) fn probe_every(&self) -> Real {
        self.run.probe_every.unwrap_or(self.run.output_every / 4.0)
    }
}

/// Where a run is in its schedule: what a checkpoint stores besides the world.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Progress {
    /// Number of `.vtp` outputs written.
    pub(crate) frame_no: u64,
    /// The next particle output is at `k_out·output_every`.
    pub(crate) k_out: u64,
    /// The next probe row is at `k_probe·probe_every`.
    pub(crate) k_probe: u64,
    /// The next checkpoint is due at `k_ckpt·checkpoint_every`.
    pub(crate) k_ckpt: u64,
    /// Wall-clock seconds spent before this process (earlier legs).
    pub(crate) wall_before: f64,
    /// The `.pvd` entries so far: (time, file).
    pub(crate) pvd: Vec<(f64, String)>,
    /// The probe rows so far.
    pub(crate) rows: Vec<Vec<f64>>,
}

fn fail(code: u8, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(code)
}

/// Sizes the global thread pool (`--threads N`) and runs `job` on one of
/// its workers. A job started from the main thread would hand every
/// parallel loop to the pool and sleep until it ends: two thread switches
/// per loop, which cost `dfsph` (tens of short loops per step) a fifth of
/// its time at 10k particles on one thread. A bad `--threads` is bad input
/// (exit code 2).
pub fn on_pool(threads: Option<usize>, job: impl FnOnce() -> ExitCode + Send) -> ExitCode {
    if let Err(e) = set_threads(threads) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    rayon::scope(|_| job())
}

/// Sizes the global thread pool (`--threads N`, 1 ≤ N ≤ 1024).
fn set_threads(threads: Option<usize>) -> Result<(), String> {
    if let Some(n) = threads {
        if n == 0 || n > 1024 {
            return Err(format!(
                "--threads {n} is not accepted: expected an integer in [1, 1024]"
            ));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| format!("--threads {n}: {e}"))?;
    }
    Ok(())
}

/// `--checkpoint-every T`: a finite number of seconds > 0.
pub(crate) fn check_interval(t: Option<f64>) -> Result<Option<Real>, String> {
    match t {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(format!(
            "--checkpoint-every {t} is not accepted: expected a number of seconds > 0"
        )),
        t => Ok(t),
    }
}

/// `--t-end T`: a finite number of seconds > 0.
pub(crate) fn check_t_end(t: Option<f64>) -> Result<(), String> {
    match t {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(format!(
            "--t-end {t} is not accepted: expected a number of seconds > 0"
        )),
        _ => Ok(()),
    }
}

fn configure(args: RunArgs) -> Result<(Config, World, Vec<Probe>), String> {
    check_t_end(args.t_end)?;
    let checkpoint_every = check_interval(args.checkpoint_every)?;
    let mut overrides = args.set.clone();
    if let Some(f) = &args.field {
        if FieldKind::from_name(f).is_none() {
            let names: Vec<&str> = FieldKind::ALL.iter().map(|k| k.name()).collect();
            return Err(format!(
                "--field {f} is not accepted: expected one of {}",
                names.join(", ")
            ));
        }
        overrides.push(format!("run.frame_field=\"{f}\""));
    }
    let built = houle_scene::load(&args.scene, &overrides).map_err(|e| e.to_string())?;
    let run = &built.run;
    let t_end = args.t_end.unwrap_or(run.t_end);
    houle_scene::check_schedule(&args.scene, &built.run, t_end).map_err(|e| e.to_string())?;
    let field = FieldKind::from_name(&run.frame_field).unwrap_or(FieldKind::KineticEnergy);
    let colormap = Colormap::from_name(&run.colormap).unwrap_or(Colormap::Viridis);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&built.scenario.scene.name));
    let cfg = Config {
        t_end,
        frames: args.frames || run.frames,
        field,
        colormap,
        quiet: args.quiet,
        source: args.scene.clone(),
        out,
        run: built.run,
        scenario: built.scenario,
        checkpoint_every,
    };
    Ok((cfg, built.world, built.probes))
}

/// A flag set by the first Ctrl-C (SIGINT) or SIGTERM; a second one ends
/// the process at once (exit code 130).
pub(crate) fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Order matters: the conditional shutdown sees the flag set by an
        // earlier signal, then the flag is set for this one.
        let _ = signal_hook::flag::register_conditional_shutdown(
            sig,
            EXIT_INTERRUPTED as i32,
            Arc::clone(&flag),
        );
        let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
    }
    flag
}

/// Create the output directory (and `frames/`); exit code 2 on failure.
pub(crate) fn prepare_dir(cfg: &Config) -> Result<(), String> {
    std::fs::create_dir_all(&cfg.out)
        .map_err(|e| format!("cannot create output directory {}: {e}", cfg.out.display()))?;
    if cfg.frames {
        let f = cfg.out.join("frames");
        std::fs::create_dir_all(&f).map_err(|e| format!("cannot create {}: {e}", f.display()))?;
    }
    Ok(())
}

/// Map the outcome of [`execute`] to an exit code and a message.
pub(crate) fn finish(r: Result<Outcome, String>) -> ExitCode {
    match r {
        Ok(Outcome::Completed) => ExitCode::SUCCESS,
        Ok(Outcome::Unstable(msg)) => fail(3, msg),
        Ok(Outcome::Interrupted(msg)) => {
            eprintln!("{msg}");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => fail(1, e),
    }
}

/// Entry point of `houle run`.
pub fn main(args: RunArgs) -> ExitCode {
    let (cfg, world, probes) = match configure(args) {
        Ok(c) => c,
        Err(e) => return fail(2, e),
    };
    if let Err(e) = prepare_dir(&cfg) {
        return fail(2, e);
    }
    // A fresh run: a checkpoint left by an earlier run here is stale.
    let _ = std::fs::remove_file(resume::checkpoint_path(&cfg.out));
    let stop = interrupt_flag();
    finish(execute(cfg, world, probes, Progress::default(), &stop))
}

/// How a run ended.
pub(crate) enum Outcome {
    /// Reached t_end.
    Completed,
    /// A health check failed; the message says where and what was written.
    Unstable(String),
    /// Stopped by a signal after writing a checkpoint.
    Interrupted(String),
}

/// Writes the outputs of one run.
struct Outputs {
    dir: PathBuf,
    pvd: PvdSeries,
    probes: CsvTable,
    frame_no: u64,
}

fn particle_fields<'a>(
    vel: &'a [[f64; 2]],
    f: &'a Fluid,
    id: &'a [i32],
    kind: &'a [i32],
) -> Vec<Field<'a>> {
    vec![
        Field {
            name: "velocity",
            data: FieldData::Vector(vel),
        },
        Field {
            name: "density",
            data: FieldData::Scalar(&f.rho),
        },
        Field {
            name: "pressure",
            data: FieldData::Scalar(&f.p),
        },
        Field {
            name: "id",
            data: FieldData::Int(id),
        },
        Field {
            name: "kind",
            data: FieldData::Int(kind),
        },
    ]
}

impl Outputs {
    fn write_frame(&mut self, w: &World, cfg: &Config) -> Result<String, String> {
        let s = &w.state;
        let f = &s.fluid;
        let pos: Vec<[f64; 2]> = f.x.iter().map(|p| [p.x, p.y]).collect();
        let vel: Vec<[f64; 2]> = f.v.iter().map(|p| [p.x, p.y]).collect();
        let ke = field(w, FieldKind::KineticEnergy);
        let vort = field(w, FieldKind::Vorticity);
        let id: Vec<i32> = f.id.iter().map(|&k| k as i32).collect();
        let kind = vec![0i32; f.len()];
        let name = format!("particles_{:05}.vtp", self.frame_no);
        let mut fields = particle_fields(&vel, f, &id, &kind);
        fields.insert(
            3,
            Field {
                name: "kinetic_energy",
                data: FieldData::Scalar(&ke),
            },
        );
        fields.insert(
            4,
            Field {
                name: "vorticity",
                data: FieldData::Scalar(&vort),
            },
        );
        let frame = VtpFrame {
            time: s.time,
            positions: &pos,
            fields,
        };
        houle_io::write_vtp(&self.dir.join(&name), &frame).map_err(|e| e.to_string())?;
        if self.frame_no == 0 && !s.boundary.is_empty() {
            let b = &s.boundary;
            let bpos: Vec<[f64; 2]> = b.x.iter().map(|p| [p.x, p.y]).collect();
            let body: Vec<i32> = b.body.iter().map(|&k| k as i32).collect();
            let bkind: Vec<i32> = b.body.iter().map(|&k| if k == 0 { 1 } else { 2 }).collect();
            let bf = VtpFrame {
                time: s.time,
                positions: &bpos,
                fields: vec![
                    Field {
                        name: "body",
                        data: FieldData::Int(&body),
                    },
                    Field {
                        name: "kind",
                        data: FieldData::Int(&bkind),
                    },
                ],
            };
            houle_io::write_vtp(&self.dir.join("boundary.vtp"), &bf).map_err(|e| e.to_string())?;
        }
        self.pvd.push(s.time, &name).map_err(|e| e.to_string())?;
        if cfg.frames {
            let values = field(w, cfg.field);
            let solid: Vec<[f64; 2]> = s.boundary.x.iter().map(|p| [p.x, p.y]).collect();
            let t = s.domain.wall_thickness;
            let wmin = s.domain.min - houle_core::Vec2::splat(t + 0.5 * s.dx);
            let wmax = s.domain.max + houle_core::Vec2::splat(t + 0.5 * s.dx);
            let width = cfg.run.frame_width;
            let plot_w = (width as f64 * 0.82).max(32.0);
            let height = ((plot_w * (wmax.y - wmin.y) / (wmax.x - wmin.x)).round() as u32)
                .clamp(240, 4 * width);
            let radius = match w.model.kind() {
                houle_core::ModelKind::SeedParticle | houle_core::ModelKind::SeedSpring => {
                    w.model.radius(s) * 0.5
                }
                _ => 0.5 * s.dx,
            };
            let spec = FrameSpec {
                width,
                height,
                world_min: [wmin.x, wmin.y],
                world_max: [wmax.x, wmax.y],
                fluid: &pos,
                values: &values,
                solid: &solid,
                radius,
                colormap: cfg.colormap,
                range: None,
                title: cfg.field.label(),
                time: s.time,
            };
            let img = houle_io::render(&spec);
            let path = self
                .dir
                .join("frames")
                .join(format!("{:05}.png", self.frame_no));
            img.write_png(&path).map_err(|e| e.to_string())?;
        }
        self.frame_no += 1;
        Ok(name)
    }
}

/// Write the fluid of the last good state (before a failed step) to `path`.
fn write_last_good(path: &Path, f: &Fluid, time: Real) -> Result<(), String> {
    let pos: Vec<[f64; 2]> = f.x.iter().map(|p| [p.x, p.y]).collect();
    let vel: Vec<[f64; 2]> = f.v.iter().map(|p| [p.x, p.y]).collect();
    let id: Vec<i32> = f.id.iter().map(|&k| k as i32).collect();
    let kind = vec![0i32; f.len()];
    let frame = VtpFrame {
        time,
        positions: &pos,
        fields: particle_fields(&vel, f, &id, &kind),
    };
    houle_io::write_vtp(path, &frame).map_err(|e| e.to_string())
}

fn sample(w: &World, probes: &[Probe]) -> Vec<f64> {
    let mut row = vec![w.state.time];
    for p in probes {
        row.extend(p.sample(w));
    }
    row
}

fn run_json(cfg: &Config, w: &World, wall: f64, status: &str) -> serde_json::Value {
    let s = &w.state;
    let t = s.timers;
    let n = s.fluid.len().max(1) as f64;
    let steps = s.steps.max(1) as f64;
    json!({
        "houle_version": env!("CARGO_PKG_VERSION"),
        "source": cfg.source,
        "status": status,
        "scenario": cfg.scenario,
        "resolved": {
            "model": w.model.kind().name(),
            "model_params": w.model.params().decls().iter().zip(w.model.params().values()).map(|(d, v)| {
                (d.key.to_string(), match v {
                    houle_core::ParamValue::Real(x) => json!(x),
                    houle_core::ParamValue::Choice(c) => json!(c),
                })
            }).collect::<serde_json::Map<_, _>>(),
            "dx": s.dx,
            "c0": s.material.c0,
            "rho0": s.material.rho0,
            "nu": s.material.nu,
            "gamma": s.material.gamma,
            "p_background": s.material.p_background,
            "support_radius": s.grid.radius(),
            "wall_thickness": s.domain.wall_thickness,
            "t_end": cfg.t_end,
            "checkpoint_every": cfg.checkpoint_every,
        },
        "stats": {
            "time": s.time,
            "steps": s.steps,
            "fluid_particles": s.fluid.len(),
            "boundary_particles": s.boundary.len(),
            "drained_particles": s.outflow.count,
            "wall_clamps": s.wall_clamps,
            "wall_seconds": wall,
            "mean_dt": if s.steps > 0 { s.time / steps } else { 0.0 },
            "last_dt": s.dt,
            "particle_steps_per_second": if wall > 0.0 { n * steps / wall } else { 0.0 },
            "threads": rayon::current_num_threads(),
            "stage_seconds": {
                "neighbors": t.neighbors, "density": t.density, "forces": t.forces, "integrate": t.integrate
            },
            "stage_ns_per_particle_step": {
                "neighbors": t.neighbors / (n * steps) * 1e9,
                "density": t.density / (n * steps) * 1e9,
                "forces": t.forces / (n * steps) * 1e9,
                "integrate": t.integrate / (n * steps) * 1e9,
            },
        }
    })
}

fn write_json(path: &Path, v: &serde_json::Value) -> Result<(), String> {
    let text = serde_json::to_string_pretty(v).map_err(|e| e.to_string())?;
    houle_io::atomic::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}

/// Whether `t` has reached the scheduled time `at` (to round-off).
fn reached(t: Real, at: Real) -> bool {
    t >= at - 1e-12 * at.abs().max(1.0)
}

/// The first index k ≥ `k` with `k·every` not yet reached at time `t`.
fn next_index(mut k: u64, every: Real, t: Real) -> u64 {
    while reached(t, k as Real * every) {
        k += 1;
    }
    k
}

/// The time to advance to next: the earlier of the next probe row and the
/// next output, or `t_end` when it comes first. A `t_end` within round-off
/// of a scheduled time is that time, so that a run stopped at `t_end` and
/// resumed passes through the same times as one that never stopped.
fn next_target(next_probe: Real, next_out: Real, t_end: Real) -> Real {
    let target = next_probe.min(next_out);
    if t_end < target && !reached(t_end, target) {
        t_end
    } else {
        target
    }
}

/// Run the loop from the world's current time to `cfg.t_end`, continuing
/// the schedule and outputs in `progress` (empty for a fresh run). Polls
/// `stop` between scheduled times.
pub(crate) fn execute(
    cfg: Config,
    mut w: World,
    probes: Vec<Probe>,
    progress: Progress,
    stop: &AtomicBool,
) -> Result<Outcome, String> {
    let mut columns = vec!["time".to_string()];
    for p in &probes {
        columns.extend(p.columns());
    }
    let fresh = progress.pvd.is_empty() && progress.rows.is_empty();
    let mut out = Outputs {
        pvd: PvdSeries::with_entries(cfg.out.join("particles.pvd"), progress.pvd.clone()),
        probes: CsvTable::new(columns),
        dir: cfg.out.clone(),
        frame_no: progress.frame_no,
    };
    if !fresh {
        // entries a killed run wrote past its checkpoint are dropped
        out.pvd.write().map_err(|e| e.to_string())?;
    }
    for row in &progress.rows {
        out.probes.push_row(row.clone()).map_err(|e| {
            format!("the checkpoint's probe rows do not match the scenario's probes: {e}")
        })?;
    }
    let output_every = cfg.run.output_every;
    let probe_every = cfg.probe_every();
    let t_end = cfg.t_end;
    let (mut k_out, mut k_probe, mut k_ckpt) = (
        progress.k_out.max(1),
        progress.k_probe.max(1),
        progress.k_ckpt.max(1),
    );
    if let Some(ce) = cfg.checkpoint_every {
        // after a resume with another interval: the next multiple ahead
        k_ckpt = next_index(k_ckpt, ce, w.state.time);
    }
    let start = Instant::now();
    let wall = |start: &Instant| progress.wall_before + start.elapsed().as_secs_f64();
    let bar = if cfg.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{bar:30}] t = {msg} | {elapsed_precise} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    };
    if !cfg.quiet {
        eprintln!(
            "houle {} {}: model {}, {} fluid + {} wall particles, dx = {}, c0 = {:.3} m/s, {}t_end = {} s -> {}",
            if fresh { "run" } else { "resume" },
            cfg.scenario.scene.name,
            w.model.kind().name(),
            w.state.fluid.len(),
            w.state.boundary.len(),
            w.state.dx,
            w.state.material.c0,
            if fresh {
                String::new()
            } else {
                format!("from t = {} s, ", w.state.time)
            },
            t_end,
            cfg.out.display()
        );
    }
    if fresh {
        out.write_frame(&w, &cfg)?;
        out.probes
            .push_row(sample(&w, &probes))
            .map_err(|e| e.to_string())?;
    }
    let ckpt_path = resume::checkpoint_path(&cfg.out);
    let checkpoint = |w: &World, out: &Outputs, k_out, k_probe, k_ckpt, wall: f64| {
        let p = Progress {
            frame_no: out.frame_no,
            k_out,
            k_probe,
            k_ckpt,
            wall_before: wall,
            pvd: out.pvd.entries().to_vec(),
            rows: out.probes.rows().to_vec(),
        };
        resume::save(&cfg, w, &p)
            .write(&ckpt_path)
            .map_err(|e| e.to_string())
    };
    let mut last_report = Instant::now();
    let mut last_steps = w.state.steps;
    let mut steps_per_s = 0.0;
    let mut last_good = (w.state.fluid.clone(), w.state.time, w.state.steps);
    let outcome = loop {
        if reached(w.state.time, t_end) {
            break Outcome::Completed;
        }
        let next_probe = k_probe as Real * probe_every;
        let next_out = k_out as Real * output_every;
        let target = next_target(next_probe, next_out, t_end);
        last_good.0.clone_from(&w.state.fluid);
        (last_good.1, last_good.2) = (w.state.time, w.state.steps);
        // World::advance_to, polling the interrupt flag between steps. A
        // step depends only on the state and on `target − time`, so a run
        // resumed from a checkpoint taken between two steps takes the same
        // steps as one never stopped.
        let mut advanced = Ok(());
        let mut interrupted = false;
        while w.state.time < target - 1e-12 {
            if stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            if let Err(e) = w.step(target - w.state.time) {
                advanced = Err(e);
                break;
            }
        }
        if interrupted {
            checkpoint(&w, &out, k_out, k_probe, k_ckpt, wall(&start))?;
            break Outcome::Interrupted(format!(
                "interrupted at t = {} s (step {}): wrote {}; continue with `houle resume {}`",
                w.state.time,
                w.state.steps,
                ckpt_path.display(),
                cfg.out.display()
            ));
        }
        if let Err(e) = advanced {
            let path = cfg.out.join("last_good.vtp");
            let wrote = match write_last_good(&path, &last_good.0, last_good.1) {
                Ok(()) => format!(
                    "the last good state (t = {} s, step {}) is in {}",
                    last_good.1,
                    last_good.2,
                    path.display()
                ),
                Err(we) => format!("the last good state could not be written: {we}"),
            };
            break Outcome::Unstable(format!(
                "{e}; {wrote}{}",
                if ckpt_path.exists() {
                    format!(
                        " and the last checkpoint in {} (`houle resume` continues from it)",
                        ckpt_path.display()
                    )
                } else {
                    String::new()
                }
            ));
        }
        let t = w.state.time;
        if reached(t, next_probe) {
            out.probes
                .push_row(sample(&w, &probes))
                .map_err(|e| e.to_string())?;
            k_probe = next_index(k_probe, probe_every, t);
        }
        if reached(t, next_out) || reached(t, t_end) {
            out.write_frame(&w, &cfg)?;
            out.probes
                .write(&cfg.out.join("probes.csv"))
                .map_err(|e| e.to_string())?;
            write_json(
                &cfg.out.join("run.json"),
                &run_json(&cfg, &w, wall(&start), "running"),
            )?;
            k_out = next_index(k_out, output_every, t);
        }
        if let Some(ce) = cfg.checkpoint_every
            && (reached(t, k_ckpt as Real * ce) || reached(t, t_end))
        {
            k_ckpt = next_index(k_ckpt, ce, t);
            out.probes
                .write(&cfg.out.join("probes.csv"))
                .map_err(|e| e.to_string())?;
            checkpoint(&w, &out, k_out, k_probe, k_ckpt, wall(&start))?;
        }
        let dt_wall = last_report.elapsed().as_secs_f64();
        if dt_wall > 0.5 {
            steps_per_s = (w.state.steps - last_steps) as f64 / dt_wall;
            last_steps = w.state.steps;
            last_report = Instant::now();
        }
        bar.set_position((t / t_end * 1000.0) as u64);
        bar.set_message(format!(
            "{t:.4} / {t_end} s | {steps_per_s:.0} steps/s | dt {:.2e} s",
            w.state.dt
        ));
    };
    bar.finish_and_clear();
    if matches!(outcome, Outcome::Completed) && cfg.checkpoint_every.is_none() && ckpt_path.exists()
    {
        // a run resumed from a Ctrl-C checkpoint: keep the checkpoint current
        checkpoint(&w, &out, k_out, k_probe, k_ckpt, wall(&start))?;
    }
    let wall = wall(&start);
    out.probes
        .write(&cfg.out.join("probes.csv"))
        .map_err(|e| e.to_string())?;
    let status = match &outcome {
        Outcome::Completed => "completed".to_string(),
        Outcome::Unstable(m) => format!("unstable: {m}"),
        Outcome::Interrupted(_) => "interrupted".to_string(),
    };
    let summary = run_json(&cfg, &w, wall, &status);
    write_json(&cfg.out.join("run.json"), &summary)?;
    if !cfg.quiet
        && let Outcome::Completed = outcome
    {
        let st = &summary["stats"];
        eprintln!(
            "done: t = {:.4} s in {} steps, {:.1} s wall, {:.3e} particle-steps/s; wrote {} frames to {}",
            w.state.time,
            w.state.steps,
            wall,
            st["particle_steps_per_second"].as_f64().unwrap_or(0.0),
            out.frame_no,
            cfg.out.display()
        );
    }
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scheduled times are k·interval; t_end within round-off of one of
    /// them is that time, else it cuts the interval short.
    #[test]
    fn schedule_snaps_t_end_onto_scheduled_times() {
        let t = 25.0 * 0.02;
        assert_eq!(next_target(t, t, 0.5), t);
        assert_eq!(next_target(0.5 + 1e-15, 0.6, 0.5), 0.5 + 1e-15);
        assert_eq!(next_target(0.6, 0.7, 0.55), 0.55);
        assert_eq!(next_index(1, 0.02, 0.0), 1);
        assert_eq!(next_index(1, 0.02, 0.02), 2);
        assert_eq!(next_index(1, 0.02, 0.1 - 1e-16), 6);
        assert_eq!(next_index(3, 0.1, 0.0), 3);
    }
}
