//! The physics side of the sandbox: a [`Sim`] owns the world and its
//! session, obeys [`Command`]s, advances the simulation frame by frame and
//! publishes [`Frame`]s (what the window draws) and [`Sample`]s (what the
//! plots show).
//!
//! In the window the `Sim` lives on its own thread ([`SimThread`]): the UI
//! sends commands over a channel and picks up the latest frame, so the
//! window stays responsive whatever the physics costs. Tests drive the same
//! `Sim` synchronously ([`SimHandle::Inline`]), one simulation frame per UI
//! frame, which makes them deterministic.
//!
//! Each simulation frame advances `sim_per_frame` seconds of simulated time
//! (the speed control). Frames are paced to at most [`MAX_FPS`] a second
//! unless "max speed" is on; a frame that takes longer simply takes longer
//! (slow motion), and an intermediate frame is published every
//! [`PUBLISH_EVERY`] so that the view keeps moving.

use crate::session::{SceneSource, Session};
use houle_core::fields::{FieldKind, field};
use houle_core::probes::{Probe, ProbeKind};
use houle_core::{Domain, ModelKind, ParamKind, ParamSet, ParamValue, Real, State, Vec2, World};
use houle_io::Colormap;
use houle_validate::live::LiveReference;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Most simulation frames per wall-clock second when not at max speed.
pub const MAX_FPS: f64 = 60.0;
/// An intermediate frame is published this often while a long frame runs
/// (at the first step that ends after it): at the pace of [`MAX_FPS`], so
/// that a scene whose steps take up to a thirtieth of a second still shows
/// 30 new pictures a second (100k particles on 2 cores: about 28 with the
/// window redrawn at 52 fps under a software renderer, which takes a core).
pub const PUBLISH_EVERY: Duration = Duration::from_millis(16);
/// Simulated time between two checkpoints of the last good state (s).
pub const CHECKPOINT_EVERY: Real = 0.25;
/// Relaxation rate of the drag brush (1/s).
pub const STIR_RATE: Real = 20.0;
/// Angular frequency of the spring that moves the tank towards the mouse
/// when shaking by hand (rad/s; critically damped).
pub const SHAKE_OMEGA: Real = 2.0 * std::f64::consts::PI * 1.5;
/// Largest tank acceleration the shake tool applies (m/s²).
pub const SHAKE_MAX_ACCEL: Real = 30.0;

/// What a mouse brush is doing, held until released.
#[derive(Clone, Debug, PartialEq)]
pub enum Brush {
    /// Nothing held.
    None,
    /// Drag the fluid with the pointer (`velocity`, m/s) and push it
    /// radially (`radial` m/s²: > 0 outward, < 0 pull inward).
    Push {
        /// Brush centre (m, tank frame).
        at: Vec2,
        /// Brush radius (m).
        radius: Real,
        /// Pointer velocity (m/s).
        velocity: Vec2,
        /// Radial acceleration (m/s²).
        radial: Real,
    },
}

/// A request from the UI to the simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Run or pause.
    Play(bool),
    /// Advance by one simulation frame, then pause.
    StepFrame,
    /// Back to t = 0 of the scene, keeping parameters and drawn walls.
    Reset,
    /// Back to the last state that was healthy (after an instability).
    RestoreLastGood,
    /// Load another scene (a preset or a file), with overrides.
    Load(SceneSource, Vec<String>),
    /// Switch the model on the running scene.
    SetModel(ModelKind),
    /// Set a model parameter (clamped to its declared range). Parameters
    /// marked `rebuild` rebuild the walls and keep the fluid.
    SetParam(String, ParamValue),
    /// Set a scene parameter (see [`crate::params::SCENE_PARAMS`]).
    SetScene(String, Real),
    /// Rebuild the scene from its file at another particle spacing (m).
    SetDx(Real),
    /// Simulated seconds per frame, and whether to run unpaced.
    Speed(Real, bool),
    /// Field and colormap of published frames and recordings.
    Coloring(FieldKind, Colormap, Option<(Real, Real)>),
    /// Hold (or release) a mouse brush.
    Brush(Brush),
    /// Pour particles in a disc (m): centre, radius, velocity.
    Pour(Vec2, Real, Vec2),
    /// Erase fluid (`false`) or drawn walls and obstacles (`true`) in a disc.
    Erase(Vec2, Real, bool),
    /// Start a wall stroke.
    WallBegin,
    /// Add a wall segment from, to, half width (m).
    WallSegment(Vec2, Vec2, Real),
    /// Finish a wall stroke.
    WallEnd,
    /// Where the hand holds the tank (offset from rest, m), or released.
    Shake(Option<Vec2>),
    /// Save the state as a scenario file.
    Save(PathBuf),
    /// Start recording PNG frames into a folder, or stop.
    Record(Option<PathBuf>),
    /// Pause when the simulated time reaches this (s), or never.
    PauseAt(Option<Real>),
    /// Stop the simulation thread.
    Quit,
}

/// Run state shown in the window.
#[derive(Clone, Debug, PartialEq)]
pub enum RunState {
    /// Not advancing.
    Paused,
    /// Advancing.
    Playing,
    /// Stopped by a health check; says what happened.
    Unstable(String),
}

/// Timing statistics over the last second or so.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Steps per wall-clock second.
    pub steps_per_s: f64,
    /// Simulated seconds per wall-clock second.
    pub sim_rate: f64,
    /// Mean wall time per step in each stage (ms): neighbours, density,
    /// forces, integration.
    pub stage_ms: [f64; 4],
}

/// One published picture of the simulation.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Scene name.
    pub scene: String,
    /// Where the scene came from (a preset name or a path).
    pub source: String,
    /// Model in use.
    pub model: ModelKind,
    /// Its parameter values.
    pub params: ParamSet,
    /// Gravity (m/s²).
    pub gravity: Vec2,
    /// Speed of sound c0 (m/s).
    pub c0: Real,
    /// Kinematic viscosity (m²/s).
    pub nu: Real,
    /// Particle spacing (m).
    pub dx: Real,
    /// Fluid particle positions (m, tank frame).
    pub fluid: Vec<[f32; 2]>,
    /// The colour field, one value per fluid particle.
    pub values: Vec<f32>,
    /// Which field `values` holds.
    pub field: FieldKind,
    /// Wall and obstacle particles (m); shared between frames until they change.
    pub walls: Arc<Vec<[f32; 2]>>,
    /// The tank.
    pub domain: Domain,
    /// Where the hand has moved the tank (m), drawn as an offset.
    pub tank_offset: Vec2,
    /// Radius to draw a particle with (m).
    pub draw_radius: Real,
    /// Simulated time (s).
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Last time step (s).
    pub dt: Real,
    /// Run state.
    pub state: RunState,
    /// Timing statistics.
    pub stats: Stats,
    /// Incremented when the scene is rebuilt from t = 0 (plots restart).
    pub epoch: u64,
    /// Whether a last good state can be restored.
    pub has_last_good: bool,
    /// Folder being recorded into and frames written so far.
    pub recording: Option<(PathBuf, u64)>,
    /// Simulated seconds per frame, and max speed.
    pub speed: (Real, bool),
    /// Particles drained through openings.
    pub drained: u64,
    /// Reference curves for the scene's probes, computed from the scene as
    /// built (shared between frames of an epoch).
    pub references: Arc<Vec<LiveReference>>,
    /// Counter of published frames.
    pub serial: u64,
}

/// One row of plot data.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Scene epoch the row belongs to.
    pub epoch: u64,
    /// Simulated time (s).
    pub t: Real,
    /// Wall-clock seconds since the sandbox started.
    pub wall: f64,
    /// One value per column of [`Shared::columns`].
    pub values: Vec<Real>,
}

/// A message for the status line.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    /// The text.
    pub text: String,
    /// An error (shown in red) rather than information.
    pub error: bool,
}

/// What the simulation hands to the UI.
#[derive(Debug, Default)]
pub struct Shared {
    /// The latest frame.
    pub frame: Option<Arc<Frame>>,
    /// Plot rows not yet taken by the UI.
    pub samples: Vec<Sample>,
    /// Column names of the plot rows, per epoch.
    pub columns: Vec<String>,
    /// Messages not yet taken by the UI.
    pub notices: Vec<Notice>,
}

/// Names of the always-present plot columns.
pub const BASE_COLUMNS: [&str; 6] = [
    "kinetic",
    "potential",
    "stored",
    "total",
    "particles",
    "density error",
];

/// The simulation: world, session, controls.
pub struct Sim {
    /// The world.
    pub world: World,
    /// The scene behind it.
    pub session: Session,
    state: RunState,
    step_once: bool,
    sim_per_frame: Real,
    max_speed: bool,
    field: FieldKind,
    colormap: Colormap,
    range: Option<(Real, Real)>,
    brush: Brush,
    wall_body: Option<u16>,
    shake_target: Option<Vec2>,
    shake_pos: Vec2,
    shake_vel: Vec2,
    frame_target: Real,
    epoch: u64,
    serial: u64,
    walls: Arc<Vec<[f32; 2]>>,
    walls_dirty: bool,
    /// The epoch the reference curves were computed for, and the curves.
    references: (u64, Arc<Vec<LiveReference>>),
    last_good: Option<(State, ModelKind, ParamSet)>,
    next_checkpoint: Real,
    recording: Option<(PathBuf, u64)>,
    pause_at: Option<Real>,
    probes: Vec<Probe>,
    started: Instant,
    stats: Stats,
    stats_at: (Instant, u64, Real, [f64; 4]),
    /// Set when something changed that the UI should see.
    pub dirty: bool,
    out: Shared,
}

fn stage_array(w: &World) -> [f64; 4] {
    let t = &w.state.timers;
    [t.neighbors, t.density, t.forces, t.integrate]
}

impl Sim {
    /// A simulation of a loaded scene, paused at t = 0.
    pub fn new(session: Session, world: World) -> Self {
        let probes = session.probes.clone();
        let mut sim = Sim {
            world,
            session,
            state: RunState::Paused,
            step_once: false,
            sim_per_frame: 1.0 / 60.0,
            max_speed: false,
            field: FieldKind::KineticEnergy,
            colormap: Colormap::Viridis,
            range: None,
            brush: Brush::None,
            wall_body: None,
            shake_target: None,
            shake_pos: Vec2::ZERO,
            shake_vel: Vec2::ZERO,
            frame_target: 0.0,
            epoch: 0,
            serial: 0,
            walls: Arc::new(Vec::new()),
            walls_dirty: true,
            references: (u64::MAX, Arc::default()),
            last_good: None,
            next_checkpoint: 0.0,
            recording: None,
            pause_at: None,
            probes,
            started: Instant::now(),
            stats: Stats::default(),
            stats_at: (Instant::now(), 0, 0.0, [0.0; 4]),
            dirty: true,
            out: Shared::default(),
        };
        sim.restart_plots();
        sim
    }

    /// Load a scene and make a paused simulation of it.
    pub fn load(source: SceneSource, overrides: &[String]) -> Result<Self, String> {
        let (session, built) = Session::load(source, overrides).map_err(|e| e.to_string())?;
        let mut sim = Sim::new(session, built.world);
        let k = sim.world.model.kind();
        let p = sim.world.model.params().clone();
        sim.session.set_model(k, &p);
        Ok(sim)
    }

    /// The run state.
    pub fn state(&self) -> &RunState {
        &self.state
    }

    /// Whether it is advancing.
    pub fn is_playing(&self) -> bool {
        self.state == RunState::Playing || self.step_once
    }

    fn notice(&mut self, text: impl Into<String>, error: bool) {
        self.out.notices.push(Notice {
            text: text.into(),
            error,
        });
        self.dirty = true;
    }

    fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = BASE_COLUMNS.iter().map(|s| s.to_string()).collect();
        for p in self.plotted_probes() {
            c.extend(p.columns());
        }
        c
    }

    fn plotted_probes(&self) -> impl Iterator<Item = &Probe> {
        self.probes.iter().filter(|p| {
            !matches!(
                p.kind,
                ProbeKind::Energy | ProbeKind::Count | ProbeKind::DensityError
            )
        })
    }

    /// Start the plots over (new scene or reset) and take a first sample.
    fn restart_plots(&mut self) {
        self.epoch += 1;
        self.out.columns = self.columns();
        self.frame_target = self.world.state.time;
        self.next_checkpoint = self.world.state.time;
        self.walls_dirty = true;
        self.shake_pos = Vec2::ZERO;
        self.shake_vel = Vec2::ZERO;
        self.world.set_shake(Vec2::ZERO);
        self.sample();
        self.dirty = true;
    }

    fn sample(&mut self) {
        // probes that search neighbours need a grid matching the particles
        self.world.state.rebuild_fluid_grid();
        let w = &self.world;
        let s = &w.state;
        let f = &s.fluid;
        let g = s.forcing.gravity;
        let (mut ke, mut pe) = (0.0, 0.0);
        for i in 0..f.len() {
            ke += 0.5 * f.m[i] * f.v[i].length_squared();
            pe -= f.m[i] * g.dot(f.x[i]);
        }
        let st = w.model.stored_energy(s);
        let r0 = s.material.rho0;
        let derr = f
            .rho
            .iter()
            .map(|r| (r / r0 - 1.0).abs())
            .fold(0.0, Real::max);
        let mut values = vec![ke, pe, st, ke + pe + st, f.len() as Real, derr];
        for p in self.plotted_probes() {
            values.extend(p.sample(w));
        }
        self.out.samples.push(Sample {
            epoch: self.epoch,
            t: s.time,
            wall: self.started.elapsed().as_secs_f64(),
            values,
        });
    }

    fn kind(&self) -> ModelKind {
        self.world.model.kind()
    }

    /// Spacing below which a poured particle would be too close to another.
    pub fn pour_spacing(&self) -> Real {
        let s = &self.world.state;
        match self.kind() {
            ModelKind::SeedSpring => self.world.model.radius(s).max(s.dx),
            _ => s.dx,
        }
    }

    /// Largest speed the mouse tools give (m/s): 0.3·c0, at least 1 m/s.
    pub fn tool_max_speed(&self) -> Real {
        (0.3 * self.world.state.material.c0).max(1.0)
    }

    fn draw_radius(&self) -> Real {
        let s = &self.world.state;
        match self.kind() {
            ModelKind::SeedParticle | ModelKind::SeedSpring => 0.5 * self.world.model.radius(s),
            _ => 0.5 * s.dx,
        }
    }

    fn replace_world(&mut self, world: World) {
        self.world = world;
        self.walls_dirty = true;
        self.dirty = true;
    }

    fn reset(&mut self) {
        match self.session.build() {
            Ok(b) => {
                self.probes = b.probes.clone();
                self.session.probes = b.probes;
                self.replace_world(b.world);
                self.last_good = None;
                self.state = RunState::Paused;
                self.restart_plots();
                self.notice("reset to t = 0", false);
            }
            Err(e) => self.notice(format!("cannot reset: {e}"), true),
        }
    }

    /// Rebuild under `kind` with `params`, keeping the fluid.
    fn rebuild(&mut self, kind: ModelKind, params: ParamSet, what: &str) {
        if let RunState::Unstable(_) = self.state {
            self.notice(
                "the state is unstable: reset or restore the last good state first",
                true,
            );
            return;
        }
        let had_obstacles = !self.session.scenario.obstacle.is_empty();
        match self.session.rebuild_from(&self.world, kind, &params) {
            Ok((b, dropped)) => {
                self.probes = b.probes.clone();
                self.replace_world(b.world);
                self.epoch += 1;
                self.out.columns = self.columns();
                self.sample();
                let mut msg = what.to_string();
                if dropped > 0 {
                    msg.push_str(&format!(
                        " ({dropped} particles closer than half a spacing to another or to a wall were removed)"
                    ));
                }
                if had_obstacles && !kind.uses_wall_particles() {
                    msg.push_str(&format!(
                        " ({} has no wall particles: obstacles hidden until a model with walls is chosen)",
                        kind.name()
                    ));
                }
                self.notice(msg, false);
            }
            Err(e) => self.notice(format!("cannot rebuild: {e}"), true),
        }
    }

    fn set_param(&mut self, key: &str, value: ParamValue) {
        let Some(decl) = self
            .world
            .model
            .params()
            .decls()
            .iter()
            .find(|d| d.key == key)
            .copied()
        else {
            self.notice(
                format!("`{key}` is not a parameter of {}", self.kind().name()),
                true,
            );
            return;
        };
        let mut params = self.world.model.params().clone();
        let r = match (decl.kind, &value) {
            (ParamKind::Real { min, max, .. }, ParamValue::Real(x)) => {
                let x = if x.is_finite() {
                    x.clamp(min, max)
                } else {
                    min
                };
                params.set_real(key, x)
            }
            (ParamKind::Choice(_), ParamValue::Choice(c)) => params.set_choice(key, c),
            _ => {
                self.notice(format!("`{key}`: wrong kind of value"), true);
                return;
            }
        };
        if let Err(e) = r {
            self.notice(e.to_string(), true);
            return;
        }
        if decl.rebuild {
            let kind = self.kind();
            self.rebuild(kind, params, &format!("rebuilt with {key} changed"));
        } else {
            *self.world.model.params_mut() = params.clone();
            self.world.reinit();
            self.session.set_model(self.kind(), &params);
        }
        self.dirty = true;
    }

    fn set_scene(&mut self, key: &str, value: Real) {
        let Some(decl) = crate::params::scene_decl(key) else {
            self.notice(format!("unknown scene parameter `{key}`"), true);
            return;
        };
        let ParamKind::Real { min, max, .. } = decl.kind else {
            return;
        };
        let x = if value.is_finite() {
            value.clamp(min, max)
        } else {
            min
        };
        let s = &mut self.world.state;
        match key {
            "gravity.x" => s.forcing.gravity.x = x,
            "gravity.y" => s.forcing.gravity.y = x,
            "c0" => s.material.c0 = x,
            "nu" => s.material.nu = x,
            _ => {
                self.notice(format!("unknown scene parameter `{key}`"), true);
                return;
            }
        }
        // the time step limits depend on c0 and ν
        self.world.reinit();
        self.session.sync_physics(&self.world);
        self.dirty = true;
    }

    fn set_dx(&mut self, dx: Real) {
        let (lo, hi) = crate::params::dx_range(&self.session.scenario.domain);
        if !dx.is_finite() {
            self.notice("dx must be a finite number", true);
            return;
        }
        let dx = dx.clamp(lo, hi);
        let mut sc = self.session.scenario.clone();
        sc.domain.dx = dx;
        // drawn walls sit on the old lattice: drop them
        let n_spec = sc.obstacle.len();
        sc.obstacle
            .retain(|o| !matches!(o, houle_scene::scenario::ObstacleSpec::Particles { .. }));
        let dropped = n_spec - sc.obstacle.len();
        if dropped > 0 {
            sc.probe
                .retain(|p| !matches!(p, houle_scene::scenario::ProbeSpec::Force { .. }));
        }
        let mut session = self.session.clone();
        session.scenario = sc;
        session.modified_bodies.clear();
        match session.build() {
            Ok(b) => {
                self.session = session;
                self.probes = b.probes.clone();
                self.session.probes = b.probes;
                self.replace_world(b.world);
                self.last_good = None;
                if matches!(self.state, RunState::Unstable(_)) {
                    self.state = RunState::Paused;
                }
                self.restart_plots();
                let n = self.world.state.fluid.len();
                let mut msg = format!("rebuilt at dx = {dx} m: {n} fluid particles");
                if dropped > 0 {
                    msg.push_str(&format!(" ({dropped} drawn walls removed)"));
                }
                self.notice(msg, false);
            }
            Err(e) => self.notice(format!("cannot rebuild at dx = {dx}: {e}"), true),
        }
    }

    fn load_scene(&mut self, source: SceneSource, overrides: &[String]) {
        match Sim::load(source, overrides) {
            Ok(new) => {
                let keep = (
                    self.sim_per_frame,
                    self.max_speed,
                    self.field,
                    self.colormap,
                    self.range,
                    self.epoch,
                    self.started,
                );
                let recording = self.recording.take();
                *self = new;
                (
                    self.sim_per_frame,
                    self.max_speed,
                    self.field,
                    self.colormap,
                    self.range,
                    self.epoch,
                    self.started,
                ) = keep;
                self.recording = recording;
                self.restart_plots();
                let msg = format!(
                    "loaded {} ({} fluid particles, model {})",
                    self.session.file_label(),
                    self.world.state.fluid.len(),
                    self.kind().name()
                );
                self.notice(msg, false);
            }
            Err(e) => self.notice(e, true),
        }
    }

    /// Obey one command.
    pub fn handle(&mut self, cmd: Command) {
        self.dirty = true;
        let unstable = matches!(self.state, RunState::Unstable(_));
        match cmd {
            Command::Play(on) => {
                if unstable {
                    if on {
                        self.notice("unstable: press Reset or Restore last good state", true);
                    }
                } else {
                    self.state = if on {
                        RunState::Playing
                    } else {
                        RunState::Paused
                    };
                    self.frame_target = self.world.state.time;
                }
            }
            Command::StepFrame => {
                if !unstable {
                    self.state = RunState::Paused;
                    self.step_once = true;
                    self.frame_target = self.world.state.time;
                }
            }
            Command::Reset => self.reset(),
            Command::RestoreLastGood => match self.last_good.clone() {
                Some((state, kind, params)) => {
                    let w = World::new(state, kind.build(params.clone()));
                    self.replace_world(w);
                    self.session.set_model(kind, &params);
                    self.state = RunState::Paused;
                    self.frame_target = self.world.state.time;
                    let t = self.world.state.time;
                    self.notice(format!("restored the state at t = {t:.3} s"), false);
                }
                None => self.notice("no good state kept yet: use Reset", true),
            },
            Command::Load(src, ov) => self.load_scene(src, &ov),
            Command::SetModel(kind) => {
                if kind != self.kind() {
                    let params = self.session.params_for(kind, self.world.state.dx);
                    self.rebuild(kind, params, &format!("model switched to {}", kind.name()));
                }
            }
            Command::SetParam(k, v) => self.set_param(&k, v),
            Command::SetScene(k, v) => self.set_scene(&k, v),
            Command::SetDx(dx) => self.set_dx(dx),
            Command::Speed(s, max) => {
                self.sim_per_frame = if s.is_finite() {
                    s.clamp(1e-5, 1.0)
                } else {
                    1.0 / 60.0
                };
                self.max_speed = max;
            }
            Command::Coloring(f, c, r) => {
                self.field = f;
                self.colormap = c;
                self.range = r.filter(|(a, b)| a.is_finite() && b.is_finite() && a != b);
            }
            Command::Brush(b) => self.brush = b,
            Command::Pour(at, r, v) => {
                if !unstable {
                    let sp = self.pour_spacing();
                    let v = v.clamp_length_max(self.tool_max_speed());
                    self.world.pour(at, r, v, sp);
                }
            }
            Command::Erase(at, r, walls) => {
                if !unstable {
                    if walls {
                        let touched = self.world.erase_walls(at, r);
                        if !touched.is_empty() {
                            self.session.modified_bodies.extend(touched);
                            self.session.sync_obstacles(&mut self.world);
                            self.walls_dirty = true;
                        }
                    } else {
                        self.world.erase_fluid(at, r);
                    }
                }
            }
            Command::WallBegin => {
                if !self.kind().uses_wall_particles() {
                    self.notice(
                        format!(
                            "{} has no wall particles (its walls only reflect): drawn walls need wcsph",
                            self.kind().name()
                        ),
                        true,
                    );
                    self.wall_body = None;
                } else if !unstable {
                    self.wall_body = Some(self.world.next_body());
                }
            }
            Command::WallSegment(a, b, hw) => {
                if let Some(body) = self.wall_body
                    && self.world.add_wall_segment(a, b, hw, body) > 0
                {
                    self.walls_dirty = true;
                }
            }
            Command::WallEnd => {
                if let Some(body) = self.wall_body.take() {
                    self.session.modified_bodies.insert(body);
                    self.session.sync_obstacles(&mut self.world);
                    self.walls_dirty = true;
                }
            }
            Command::Shake(t) => self.shake_target = t.filter(|p| p.is_finite()),
            Command::Save(path) => match self.session.save(&self.world, &path) {
                Ok(dropped) => {
                    let mut msg = format!(
                        "saved {} (run it with: houle run {})",
                        path.display(),
                        path.display()
                    );
                    if dropped > 0 {
                        msg.push_str(&format!(
                            "; {dropped} particles closer than half a spacing to another or to a wall were left out"
                        ));
                    }
                    self.notice(msg, false)
                }
                Err(e) => self.notice(format!("cannot save: {e}"), true),
            },
            Command::Record(dir) => match dir {
                Some(d) => match std::fs::create_dir_all(&d) {
                    Ok(()) => {
                        self.notice(format!("recording frames into {}", d.display()), false);
                        self.recording = Some((d, 0));
                    }
                    Err(e) => self.notice(format!("cannot record into {}: {e}", d.display()), true),
                },
                None => {
                    if let Some((d, n)) = self.recording.take() {
                        self.notice(format!("recorded {n} frames in {}", d.display()), false);
                    }
                }
            },
            Command::PauseAt(t) => self.pause_at = t.filter(|t| t.is_finite()),
            Command::Quit => {}
        }
    }

    /// Apply the held brush and the shake spring for a step of `dt`.
    fn apply_held(&mut self, dt: Real) {
        let vmax = self.tool_max_speed();
        if let Brush::Push {
            at,
            radius,
            velocity,
            radial,
        } = self.brush
        {
            self.world.stir(at, radius, velocity, STIR_RATE, dt, vmax);
            if radial != 0.0 {
                self.world.push_radial(at, radius, radial, dt, vmax);
            }
        }
        // critically damped spring from the tank's position to the hand
        let target = self.shake_target.unwrap_or(Vec2::ZERO);
        if self.shake_target.is_some()
            || self.shake_pos.length() > 1e-6
            || self.shake_vel.length() > 1e-6
        {
            let w = SHAKE_OMEGA;
            let a = ((target - self.shake_pos) * (w * w) - self.shake_vel * (2.0 * w))
                .clamp_length_max(SHAKE_MAX_ACCEL);
            self.shake_vel += a * dt;
            self.shake_pos += self.shake_vel * dt;
            self.world.set_shake(a);
        } else {
            self.world.set_shake(Vec2::ZERO);
        }
    }

    /// Advance towards the end of the current simulation frame until it is
    /// reached or `deadline` passes. Returns true when the frame is complete.
    pub fn advance(&mut self, deadline: Option<Instant>) -> bool {
        if !self.is_playing() {
            return false;
        }
        if self.frame_target <= self.world.state.time + 1e-12 {
            self.frame_target = self.world.state.time + self.sim_per_frame;
        }
        loop {
            let remaining = self.frame_target - self.world.state.time;
            if remaining <= 1e-9 {
                break;
            }
            let dt_guess = self.world.state.dt.max(1e-9).min(remaining);
            self.apply_held(dt_guess);
            match self.world.step(remaining) {
                Ok(dt) => {
                    if dt.is_nan() || dt <= 1e-10 {
                        self.fail(format!(
                            "the time step collapsed to {dt:.3e} s at t = {:.4} s (forces too large): reduce c0 or the stiffness, or reset",
                            self.world.state.time
                        ));
                        return false;
                    }
                }
                Err(e) => {
                    self.fail(format!(
                        "{e}. Paused: lower the parameter you changed, then Reset or Restore last good state"
                    ));
                    return false;
                }
            }
            // out of time, unless this step completed the frame (else the
            // next call would start a new frame and this one would never be
            // sampled, recorded or checked for a pause)
            if let Some(d) = deadline
                && Instant::now() >= d
                && self.frame_target - self.world.state.time > 1e-9
            {
                return false;
            }
        }
        // frame complete
        self.step_once = false;
        let t = self.world.state.time;
        if let Some(tp) = self.pause_at
            && t >= tp - 1e-9
        {
            self.state = RunState::Paused;
            self.pause_at = None;
        }
        if t >= self.next_checkpoint {
            let w = &self.world;
            self.last_good = Some((w.state.clone(), w.model.kind(), w.model.params().clone()));
            self.next_checkpoint = t + CHECKPOINT_EVERY;
        }
        self.sample();
        if let Err(e) = self.record_frame() {
            self.notice(format!("recording stopped: {e}"), true);
            self.recording = None;
        }
        self.dirty = true;
        true
    }

    fn fail(&mut self, msg: String) {
        self.state = RunState::Unstable(msg.clone());
        self.step_once = false;
        self.brush = Brush::None;
        self.notice(format!("unstable: {msg}"), true);
    }

    fn record_frame(&mut self) -> Result<(), String> {
        let radius = self.draw_radius();
        let Some((dir, n)) = self.recording.as_mut() else {
            return Ok(());
        };
        let w = &self.world;
        let s = &w.state;
        let values = field(w, self.field);
        let pos: Vec<[f64; 2]> = s.fluid.x.iter().map(|p| [p.x, p.y]).collect();
        let solid: Vec<[f64; 2]> = s.boundary.x.iter().map(|p| [p.x, p.y]).collect();
        let t = s.domain.wall_thickness;
        let wmin = s.domain.min - Vec2::splat(t + 0.5 * s.dx);
        let wmax = s.domain.max + Vec2::splat(t + 0.5 * s.dx);
        let width = 1280u32;
        let plot_w = width as f64 * 0.82;
        let height =
            ((plot_w * (wmax.y - wmin.y) / (wmax.x - wmin.x)).round() as u32).clamp(240, 4 * width);
        let spec = houle_io::FrameSpec {
            width,
            height,
            world_min: [wmin.x, wmin.y],
            world_max: [wmax.x, wmax.y],
            fluid: &pos,
            values: &values,
            solid: &solid,
            radius,
            colormap: self.colormap,
            range: self.range,
            title: self.field.label(),
            time: s.time,
        };
        let img = houle_io::render(&spec);
        let path = dir.join(format!("{:05}.png", *n));
        img.write_png(&path).map_err(|e| e.to_string())?;
        *n += 1;
        Ok(())
    }

    fn update_stats(&mut self) {
        let (at, steps, time, stages) = self.stats_at;
        let el = at.elapsed().as_secs_f64();
        if el < 0.5 {
            return;
        }
        let s = &self.world.state;
        let now = stage_array(&self.world);
        let dn = s.steps.saturating_sub(steps);
        let mut stage_ms = [0.0; 4];
        if dn > 0 {
            for k in 0..4 {
                stage_ms[k] = (now[k] - stages[k]).max(0.0) * 1e3 / dn as f64;
            }
        } else {
            stage_ms = self.stats.stage_ms;
        }
        self.stats = Stats {
            steps_per_s: dn as f64 / el,
            sim_rate: (s.time - time).max(0.0) / el,
            stage_ms,
        };
        self.stats_at = (Instant::now(), s.steps, s.time, now);
    }

    /// Make a frame of the current state (and mark it published).
    pub fn frame(&mut self) -> Frame {
        self.update_stats();
        if self.walls_dirty {
            let b = &self.world.state.boundary;
            self.walls = Arc::new(b.x.iter().map(|p| [p.x as f32, p.y as f32]).collect());
            self.walls_dirty = false;
        }
        if self.field == FieldKind::Vorticity {
            self.world.state.rebuild_fluid_grid();
        }
        let w = &self.world;
        let s = &w.state;
        let values: Vec<f32> = field(w, self.field).iter().map(|v| *v as f32).collect();
        self.serial += 1;
        self.dirty = false;
        if self.references.0 != self.epoch {
            self.references = (
                self.epoch,
                Arc::new(houle_validate::live::for_scenario(&self.session.scenario)),
            );
        }
        Frame {
            scene: self.session.name().to_string(),
            source: self.session.source.arg(),
            model: w.model.kind(),
            params: w.model.params().clone(),
            gravity: s.forcing.gravity,
            c0: s.material.c0,
            nu: s.material.nu,
            dx: s.dx,
            fluid: s.fluid.x.iter().map(|p| [p.x as f32, p.y as f32]).collect(),
            values,
            field: self.field,
            walls: self.walls.clone(),
            domain: s.domain.clone(),
            tank_offset: self.shake_pos,
            draw_radius: self.draw_radius(),
            time: s.time,
            steps: s.steps,
            dt: s.dt,
            state: if self.step_once {
                RunState::Playing
            } else {
                self.state.clone()
            },
            stats: self.stats,
            epoch: self.epoch,
            has_last_good: self.last_good.is_some(),
            recording: self.recording.clone(),
            speed: (self.sim_per_frame, self.max_speed),
            drained: s.outflow.count,
            references: self.references.1.clone(),
            serial: self.serial,
        }
    }

    /// Move what accumulated for the UI into `shared`, with a new frame.
    pub fn publish(&mut self, shared: &mut Shared) {
        let f = self.frame();
        shared.frame = Some(Arc::new(f));
        shared.samples.append(&mut self.out.samples);
        shared.notices.append(&mut self.out.notices);
        shared.columns = self.out.columns.clone();
    }

    /// Simulated seconds per frame and max speed.
    pub fn speed(&self) -> (Real, bool) {
        (self.sim_per_frame, self.max_speed)
    }
}

/// The simulation on its own thread.
pub struct SimThread {
    tx: Sender<Command>,
    shared: Arc<Mutex<Shared>>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl SimThread {
    /// Start the thread; `repaint` is called after each published frame.
    pub fn spawn(sim: Sim, repaint: Box<dyn Fn() + Send>) -> Self {
        let (tx, rx) = channel();
        let shared = Arc::new(Mutex::new(Shared::default()));
        let sh = shared.clone();
        let handle = std::thread::Builder::new()
            .name("houle-sim".into())
            .spawn(move || {
                // Leave a core to the window (egui and a software OpenGL
                // driver share it): the physics gets the others, at least one.
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                let threads = cores.saturating_sub(1).max(1);
                let run = move || supervise(sim, rx, sh, repaint);
                match rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|k| format!("houle-physics-{k}"))
                    .build()
                {
                    Ok(pool) => pool.install(run),
                    Err(_) => run(),
                }
            })
            .ok();
        SimThread { tx, shared, handle }
    }
}

impl Drop for SimThread {
    fn drop(&mut self) {
        let _ = self.tx.send(Command::Quit);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Run the simulation loop; should it ever panic (a bug, not bad input:
/// input errors are values), say so in the window and start the scene
/// over, so that the sandbox keeps working.
fn supervise(
    sim: Sim,
    rx: Receiver<Command>,
    shared: Arc<Mutex<Shared>>,
    repaint: Box<dyn Fn() + Send>,
) {
    let mut sim = Some(sim);
    loop {
        let Some(s) = sim.take() else {
            return;
        };
        let source = s.session.source.clone();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            thread_main(s, &rx, &shared, &*repaint)
        }));
        let why = match r {
            Ok(()) => return,
            Err(e) => e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into()),
        };
        match Sim::load(source.clone(), &[]) {
            Ok(mut fresh) => {
                fresh.notice(
                    format!("internal error in the simulation ({why}); the scene was reloaded"),
                    true,
                );
                sim = Some(fresh);
            }
            Err(e) => {
                if let Ok(mut sh) = shared.lock() {
                    sh.notices.push(Notice {
                        text: format!("internal error in the simulation ({why}), and the scene cannot be reloaded: {e}"),
                        error: true,
                    });
                }
                repaint();
                return;
            }
        }
    }
}

fn thread_main(
    mut sim: Sim,
    rx: &Receiver<Command>,
    shared: &Arc<Mutex<Shared>>,
    repaint: &dyn Fn(),
) {
    let publish = |sim: &mut Sim| {
        // build the frame (colour field, positions) outside the lock, so
        // that the window never waits for it
        let mut out = Shared::default();
        sim.publish(&mut out);
        if let Ok(mut sh) = shared.lock() {
            sh.frame = out.frame;
            sh.samples.append(&mut out.samples);
            sh.notices.append(&mut out.notices);
            sh.columns = out.columns;
        }
        repaint();
    };
    publish(&mut sim);
    let mut last_pub = Instant::now();
    let mut frame_start = Instant::now();
    loop {
        // commands: wait for one when idle, else take what is there
        loop {
            let cmd = if sim.is_playing() {
                match rx.try_recv() {
                    Ok(c) => c,
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => return,
                }
            } else {
                match rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(c) => c,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => break,
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return,
                }
            };
            if cmd == Command::Quit {
                return;
            }
            sim.handle(cmd);
            if !sim.is_playing() {
                // apply a burst of edits before drawing
                while let Ok(c) = rx.try_recv() {
                    if c == Command::Quit {
                        return;
                    }
                    sim.handle(c);
                }
                break;
            }
        }
        if sim.is_playing() {
            let done = sim.advance(Some(Instant::now() + Duration::from_millis(20)));
            if done {
                publish(&mut sim);
                last_pub = Instant::now();
                let (_, max) = sim.speed();
                if !max {
                    let next = frame_start + Duration::from_secs_f64(1.0 / MAX_FPS);
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    }
                }
                frame_start = Instant::now();
            } else if last_pub.elapsed() >= PUBLISH_EVERY {
                publish(&mut sim);
                last_pub = Instant::now();
            }
        } else if sim.dirty {
            publish(&mut sim);
            last_pub = Instant::now();
            frame_start = Instant::now();
        }
    }
}

/// How the UI reaches the simulation: on a thread (the window) or inline
/// (tests: one simulation frame per UI frame, deterministic).
pub enum SimHandle {
    /// On its own thread.
    Threaded(SimThread),
    /// Driven from the UI thread.
    Inline(Box<Sim>, Shared),
}

impl SimHandle {
    /// Send a command.
    pub fn send(&mut self, cmd: Command) {
        match self {
            SimHandle::Threaded(t) => {
                let _ = t.tx.send(cmd);
            }
            SimHandle::Inline(sim, _) => sim.handle(cmd),
        }
    }

    /// Take what the simulation published since the last call: the latest
    /// frame, new plot rows and messages (the inline simulation first
    /// advances one frame if it is playing).
    pub fn poll(&mut self, f: impl FnOnce(&mut Shared)) {
        match self {
            SimHandle::Threaded(t) => {
                if let Ok(mut sh) = t.shared.lock() {
                    f(&mut sh);
                }
            }
            SimHandle::Inline(sim, sh) => {
                if sim.is_playing() {
                    sim.advance(None);
                }
                if sim.dirty || sh.frame.is_none() {
                    sim.publish(sh);
                }
                f(sh);
            }
        }
    }

    /// The inline simulation, for tests.
    pub fn inline(&self) -> Option<&Sim> {
        match self {
            SimHandle::Inline(s, _) => Some(s),
            SimHandle::Threaded(_) => None,
        }
    }

    /// The inline simulation, mutable, for tests.
    pub fn inline_mut(&mut self) -> Option<&mut Sim> {
        match self {
            SimHandle::Inline(s, _) => Some(s),
            SimHandle::Threaded(_) => None,
        }
    }
}
