//! Checkpoints of `houle run` and `houle resume DIR`.
//!
//! A checkpoint (`DIR/checkpoint.bin`, a [`houle_io::Checkpoint`]) holds:
//!
//! - a JSON header: the format name and version, the houle version, the
//!   resolved scenario as TOML (every `--set` applied), the run options
//!   (`--frames`, the source), the model's name, the probe columns and the
//!   `.pvd` file names;
//! - the fluid arrays (`x`, `v`, `a`, `x0`, `rho`, `drho`, `p`, `m`, `id`) in
//!   their current order (the neighbour grid's cell order: the order of the
//!   sums, so it matters for bit-identical results), the wall particles,
//!   the counters (time, steps, last dt, outflow, wall clamps), the model's
//!   internal state ([`houle_core::Model::internal_state`], e.g. the next
//!   adaptive time step), the output schedule and the probe rows so far.
//!
//! Every number is stored as its bits, so `houle resume` continues exactly
//! where the run was: the scenario is rebuilt from the stored TOML (the
//! tank, material, forcing and model parameters), then every array and
//! counter is overwritten from the checkpoint and the neighbour grids are
//! rebuilt without reordering. The particle outputs, `particles.pvd` and
//! `probes.csv` continue the same series; outputs the killed run wrote past
//! its last checkpoint are rewritten with identical content.

use crate::run::{self, Config, Progress};
use houle_core::fields::FieldKind;
use houle_core::{Real, Vec2, World};
use houle_io::{Checkpoint, Colormap, Section};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Name of the format in the header.
const FORMAT: &str = "houle-run-checkpoint";
/// Version of the header and sections written here (the container has its
/// own, [`houle_io::checkpoint::VERSION`]).
const VERSION: u64 = 1;

/// Arguments of `houle resume`.
#[derive(clap::Args, Debug, Clone)]
pub struct ResumeArgs {
    /// The output directory of the interrupted run (it holds checkpoint.bin).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// End time in seconds (default: the interrupted run's).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Simulated seconds between checkpoints (default: the interrupted run's).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub checkpoint_every: Option<f64>,
    /// Number of worker threads (default: all cores); results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The checkpoint file of an output directory.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join("checkpoint.bin")
}

fn vec2s(v: &[Vec2]) -> Section {
    Section::F64(v.iter().flat_map(|p| [p.x, p.y]).collect())
}

/// The checkpoint of a run: its configuration, world and progress.
pub(crate) fn save(cfg: &Config, w: &World, p: &Progress) -> Checkpoint {
    let s = &w.state;
    let scenario = toml::to_string(&cfg.scenario).unwrap_or_default();
    let meta = json!({
        "format": FORMAT,
        "version": VERSION,
        "houle_version": env!("CARGO_PKG_VERSION"),
        "source": cfg.source,
        "scenario": scenario,
        "frames": cfg.frames,
        "model": w.model.kind().name(),
        "pvd_files": p.pvd.iter().map(|e| e.1.clone()).collect::<Vec<_>>(),
        "time": s.time,
        "steps": s.steps,
    });
    let mut c = Checkpoint::new(serde_json::to_string_pretty(&meta).unwrap_or_default());
    let f = &s.fluid;
    c.push("fluid.x", vec2s(&f.x));
    c.push("fluid.v", vec2s(&f.v));
    c.push("fluid.a", vec2s(&f.a));
    c.push("fluid.y0", Section::F64(f.y0.clone()));
    c.push("fluid.rho", Section::F64(f.rho.clone()));
    c.push("fluid.drho", Section::F64(f.drho.clone()));
    c.push("fluid.p", Section::F64(f.p.clone()));
    c.push("fluid.m", Section::F64(f.m.clone()));
    c.push("fluid.id", Section::U32(f.id.clone()));
    let b = &s.boundary;
    c.push("boundary.x", vec2s(&b.x));
    c.push("boundary.vw", vec2s(&b.vw));
    c.push("boundary.v_ghost", vec2s(&b.v_ghost));
    c.push("boundary.p", Section::F64(b.p.clone()));
    c.push("boundary.rho", Section::F64(b.rho.clone()));
    c.push("boundary.m", Section::F64(b.m.clone()));
    c.push("boundary.body", Section::U16(b.body.clone()));
    let t = s.timers;
    c.push(
        "run",
        Section::F64(vec![
            s.time,
            s.dt,
            s.outflow.mass,
            cfg.t_end,
            cfg.checkpoint_every.unwrap_or(0.0),
            p.wall_before,
            t.neighbors,
            t.density,
            t.forces,
            t.integrate,
        ]),
    );
    c.push(
        "counters",
        Section::U64(vec![
            s.steps,
            s.outflow.count,
            s.wall_clamps,
            p.frame_no,
            p.k_out,
            p.k_probe,
            p.k_ckpt,
            f.next_id() as u64,
        ]),
    );
    c.push("model", Section::F64(w.model.internal_state()));
    c.push(
        "pvd.time",
        Section::F64(p.pvd.iter().map(|e| e.0).collect()),
    );
    let cols = p.rows.first().map_or(0, |r| r.len());
    c.push("probes.columns", Section::U64(vec![cols as u64]));
    c.push("probes.rows", Section::F64(p.rows.concat()));
    c
}

fn pairs(v: &[f64], what: &str, n: usize) -> Result<Vec<Vec2>, String> {
    if v.len() != 2 * n {
        return Err(format!(
            "{what} holds {} values, expected {}",
            v.len(),
            2 * n
        ));
    }
    Ok(v.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect())
}

fn exact<T: Clone>(v: &[T], what: &str, n: usize) -> Result<Vec<T>, String> {
    if v.len() != n {
        return Err(format!("{what} holds {} values, expected {n}", v.len()));
    }
    Ok(v.to_vec())
}

/// What [`restore`] gives back.
pub(crate) struct Restored {
    pub(crate) world: World,
    pub(crate) probes: Vec<houle_core::probes::Probe>,
    pub(crate) cfg: Config,
    pub(crate) progress: Progress,
}

/// Rebuild the run from a checkpoint read from `dir`; every inconsistency
/// is an error message.
pub(crate) fn restore(c: &Checkpoint, dir: &Path) -> Result<Restored, String> {
    let e = |x: houle_io::IoError| x.to_string();
    let meta: serde_json::Value =
        serde_json::from_str(&c.meta).map_err(|x| format!("header is not JSON: {x}"))?;
    if meta["format"] != FORMAT || meta["version"] != VERSION {
        return Err(format!(
            "header says format {} version {}; this houle reads {FORMAT} version {VERSION}",
            meta["format"], meta["version"]
        ));
    }
    let text = meta["scenario"]
        .as_str()
        .ok_or("the header has no scenario")?;
    let file = format!("{} (scenario)", checkpoint_path(dir).display());
    let sc = houle_scene::load_str(&file, text, &[]).map_err(|x| x.to_string())?;
    let built = sc.build(&file).map_err(|x| x.to_string())?;
    let mut world = built.world;
    if meta["model"] != world.model.kind().name() {
        return Err(format!(
            "the checkpoint is of model {}, its scenario builds {}",
            meta["model"],
            world.model.kind().name()
        ));
    }
    {
        let s = &mut world.state;
        let id = c.u32("fluid.id").map_err(e)?;
        let n = id.len();
        let f = &mut s.fluid;
        f.x = pairs(c.f64("fluid.x").map_err(e)?, "fluid.x", n)?;
        f.v = pairs(c.f64("fluid.v").map_err(e)?, "fluid.v", n)?;
        f.a = pairs(c.f64("fluid.a").map_err(e)?, "fluid.a", n)?;
        // (checkpoints before the dye kept only the initial height hold
        // the initial positions, "fluid.x0")
        f.y0 = if c.get("fluid.y0").is_some() {
            exact(c.f64("fluid.y0").map_err(e)?, "fluid.y0", n)?
        } else {
            let x0 = pairs(c.f64("fluid.x0").map_err(e)?, "fluid.x0", n)?;
            x0.iter().map(|x| x.y).collect()
        };
        f.rho = exact(c.f64("fluid.rho").map_err(e)?, "fluid.rho", n)?;
        f.drho = exact(c.f64("fluid.drho").map_err(e)?, "fluid.drho", n)?;
        f.p = exact(c.f64("fluid.p").map_err(e)?, "fluid.p", n)?;
        f.m = exact(c.f64("fluid.m").map_err(e)?, "fluid.m", n)?;
        f.id = id.to_vec();
        let b = &mut s.boundary;
        let body = c.u16("boundary.body").map_err(e)?;
        let nb = body.len();
        b.x = pairs(c.f64("boundary.x").map_err(e)?, "boundary.x", nb)?;
        b.vw = pairs(c.f64("boundary.vw").map_err(e)?, "boundary.vw", nb)?;
        b.v_ghost = pairs(
            c.f64("boundary.v_ghost").map_err(e)?,
            "boundary.v_ghost",
            nb,
        )?;
        b.p = exact(c.f64("boundary.p").map_err(e)?, "boundary.p", nb)?;
        b.rho = exact(c.f64("boundary.rho").map_err(e)?, "boundary.rho", nb)?;
        b.m = exact(c.f64("boundary.m").map_err(e)?, "boundary.m", nb)?;
        b.body = body.to_vec();
        let r = exact(c.f64("run").map_err(e)?, "run", 10)?;
        let k = exact(c.u64("counters").map_err(e)?, "counters", 8)?;
        s.time = r[0];
        s.dt = r[1];
        s.outflow.mass = r[2];
        s.timers.neighbors = r[6];
        s.timers.density = r[7];
        s.timers.forces = r[8];
        s.timers.integrate = r[9];
        s.steps = k[0];
        s.outflow.count = k[1];
        s.wall_clamps = k[2];
        s.fluid.set_next_id(u32::try_from(k[7]).unwrap_or(u32::MAX));
        // The grids index the arrays as they are: rebuilt, not reordered.
        s.grid.rebuild(&s.fluid.x);
        s.bgrid.rebuild(&s.boundary.x);
        s.bgrid.mark_near();
        s.check()
            .map_err(|x| format!("the stored state fails the health check: {x}"))?;
    }
    world.model.set_internal_state(c.f64("model").map_err(e)?)?;
    let r = c.f64("run").map_err(e)?;
    let k = c.u64("counters").map_err(e)?;
    let times = c.f64("pvd.time").map_err(e)?;
    let names = meta["pvd_files"]
        .as_array()
        .ok_or("the header has no pvd_files")?;
    if names.len() != times.len() {
        return Err("the .pvd entries and their times differ in number".into());
    }
    let pvd = times
        .iter()
        .zip(names)
        .map(|(t, n)| {
            n.as_str()
                .map(|n| (*t, n.to_string()))
                .ok_or_else(|| "a .pvd file name is not a string".to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    let cols = c
        .u64("probes.columns")
        .map_err(e)?
        .first()
        .copied()
        .unwrap_or(0) as usize;
    let flat = c.f64("probes.rows").map_err(e)?;
    let rows = if cols == 0 {
        Vec::new()
    } else {
        if flat.len() % cols != 0 {
            return Err("the probe rows are not a whole number of rows".into());
        }
        flat.chunks_exact(cols).map(|r| r.to_vec()).collect()
    };
    let run = built.run;
    let cfg = Config {
        field: FieldKind::from_name(&run.frame_field).unwrap_or(FieldKind::KineticEnergy),
        colormap: Colormap::from_name(&run.colormap).unwrap_or(Colormap::Viridis),
        frames: meta["frames"].as_bool().unwrap_or(false),
        quiet: false,
        source: meta["source"].as_str().unwrap_or("").to_string(),
        out: dir.to_path_buf(),
        t_end: r[3],
        checkpoint_every: (r[4] > 0.0).then_some(r[4]),
        run,
        scenario: built.scenario,
    };
    let progress = Progress {
        frame_no: k[3],
        k_out: k[4],
        k_probe: k[5],
        k_ckpt: k[6],
        wall_before: r[5],
        pvd,
        rows,
    };
    Ok(Restored {
        world,
        probes: built.probes,
        cfg,
        progress,
    })
}

/// Remove temporary files that a killed run's atomic writes left behind
/// (`.NAME.tmp-PID-N`, see [`houle_io::atomic`]) in `dir` and `dir/frames`.
fn remove_temporaries(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("frames")] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Entry point of `houle resume DIR`. Exit codes as for `houle run`; a
/// missing or damaged checkpoint is bad input (2).
pub fn main(args: ResumeArgs) -> ExitCode {
    let fail = |code: u8, msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(code)
    };
    if let Err(e) = run::check_t_end(args.t_end)
        .and_then(|()| run::check_interval(args.checkpoint_every).map(|_| ()))
    {
        return fail(2, e);
    }
    let path = checkpoint_path(&args.dir);
    let c = match Checkpoint::read(&path) {
        Ok(c) => c,
        Err(e) => {
            return fail(
                2,
                format!(
                    "cannot resume from {}: {e} (a run writes it with --checkpoint-every T, or when interrupted by Ctrl-C)",
                    args.dir.display()
                ),
            );
        }
    };
    let mut r = match restore(&c, &args.dir) {
        Ok(r) => r,
        Err(e) => return fail(2, format!("cannot resume from {}: {e}", path.display())),
    };
    r.cfg.quiet = args.quiet;
    if let Some(t) = args.t_end {
        r.cfg.t_end = t;
    }
    if let Some(t) = args.checkpoint_every {
        r.cfg.checkpoint_every = Some(t);
    }
    if let Err(e) =
        houle_scene::check_schedule(&path.display().to_string(), &r.cfg.run, r.cfg.t_end)
    {
        return fail(2, e.to_string());
    }
    if let Err(e) = run::prepare_dir(&r.cfg) {
        return fail(2, e);
    }
    remove_temporaries(&args.dir);
    let time: Real = r.world.state.time;
    if !args.quiet && time >= r.cfg.t_end {
        eprintln!(
            "the checkpoint is at t = {time} s, already at t_end = {} s: nothing to do (give a later --t-end)",
            r.cfg.t_end
        );
    }
    let stop = run::interrupt_flag();
    run::finish(run::execute(r.cfg, r.world, r.probes, r.progress, &stop))
}

#[cfg(test)]
mod tests {
    /// Every preset's scenario survives the TOML round trip that a
    /// checkpoint relies on, to the bit.
    #[test]
    fn scenarios_round_trip_through_toml() {
        for p in houle_scene::PRESETS {
            let sc = houle_scene::load_str(p.name, p.toml, &[]).unwrap();
            let text = toml::to_string(&sc).unwrap();
            let back = houle_scene::load_str(p.name, &text, &[]).unwrap();
            assert_eq!(back, sc, "{}:\n{text}", p.name);
        }
    }
}
