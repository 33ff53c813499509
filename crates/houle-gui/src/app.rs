//! The sandbox window: controls on top, parameters and tools on the left,
//! live plots at the bottom, the fluid in the middle.

use crate::params::{self, DX_PARAM, SCENE_PARAMS, SPEED_PARAM};
use crate::plots::{self, History, PlotChoice};
use crate::session::SceneSource;
use crate::sim::{Brush, Command, Frame, Notice, RunState, Sim, SimHandle, SimThread};
use crate::view::{self, View};
use egui::{Color32, Key, PointerButton, Pos2, Rect, RichText, Sense, Stroke, vec2};
use houle_core::fields::FieldKind;
use houle_core::{ModelKind, ParamDecl, ParamKind, ParamValue, Real, Vec2};
use houle_io::Colormap;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The mouse tools.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tool {
    /// Drag to pan (scroll zooms with every tool).
    Pan,
    /// Left: push the fluid away and drag it along; right: pull it in.
    Push,
    /// Pour particles (never closer than a safe spacing to others).
    Pour,
    /// Left: erase fluid; right: erase drawn walls and obstacles.
    Erase,
    /// Draw a wall or obstacle.
    Wall,
    /// Grab the tank and shake it.
    Shake,
}

impl Tool {
    /// Every tool, in toolbar order (keys 1–6).
    pub const ALL: [Tool; 6] = [
        Tool::Pan,
        Tool::Push,
        Tool::Pour,
        Tool::Erase,
        Tool::Wall,
        Tool::Shake,
    ];
    /// Button label.
    pub fn label(self) -> &'static str {
        match self {
            Tool::Pan => "Pan",
            Tool::Push => "Push",
            Tool::Pour => "Pour",
            Tool::Erase => "Erase",
            Tool::Wall => "Wall",
            Tool::Shake => "Shake",
        }
    }
    /// What it does.
    pub fn help(self) -> &'static str {
        match self {
            Tool::Pan => "drag to pan the view; the wheel zooms with every tool",
            Tool::Push => {
                "left: push the fluid away and drag it along with the pointer; right: pull it in"
            }
            Tool::Pour => {
                "pour particles at the pointer (never closer than a safe spacing to others); move to throw"
            }
            Tool::Erase => {
                "left: erase fluid; right: erase drawn walls and obstacles (not the tank)"
            }
            Tool::Wall => "drag to draw a wall or obstacle of wall particles (wcsph)",
            Tool::Shake => "grab the tank and shake it: the fluid feels the tank's acceleration",
        }
    }
}

/// How the sandbox starts.
#[derive(Clone, Debug)]
pub struct Options {
    /// Scene: a preset name or a scenario file.
    pub scene: String,
    /// `--set key=value` overrides.
    pub overrides: Vec<String>,
    /// Start playing.
    pub play: bool,
    /// Run the simulation on a thread (the window) or inline, one frame per
    /// UI frame (tests).
    pub threaded: bool,
    /// Hide wall-clock numbers (fps, steps/s) so that pictures are
    /// reproducible (tests).
    pub frozen_clock: bool,
    /// Colour field at start.
    pub field: FieldKind,
    /// Measure this many frames, print the frame times and close.
    pub bench_frames: Option<usize>,
    /// Where screenshots, recordings and saved states go.
    pub out_dir: PathBuf,
    /// How particles are drawn.
    pub render: view::Render,
    /// Pause when the simulated time reaches this (s).
    pub pause_at: Option<Real>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scene: "dam-break".into(),
            overrides: vec![],
            play: false,
            threaded: true,
            frozen_clock: false,
            field: FieldKind::KineticEnergy,
            bench_frames: None,
            out_dir: PathBuf::from("out"),
            render: view::Render::Image,
            pause_at: None,
        }
    }
}

/// A change that needs a rebuild, waiting for the user's yes.
#[derive(Clone, Debug, PartialEq)]
enum Pending {
    Param(String, ParamValue),
    Dx(Real),
    Model(ModelKind),
}

#[derive(Clone, Copy, Debug)]
struct Held {
    tool: Tool,
    secondary: bool,
    start: Vec2,
    last: Vec2,
}

/// Frame-time measurement of `--bench-frames`.
#[derive(Clone, Debug, Default)]
pub struct Bench {
    /// Frames to measure.
    pub frames: usize,
    /// Measured frame intervals (s).
    pub intervals: Vec<f64>,
    /// Time to build the particle mesh per frame (s).
    pub mesh: Vec<f64>,
    /// Time spent laying out the whole UI per frame, mesh included (s).
    pub ui: Vec<f64>,
    /// Particles in the measured frames.
    pub particles: usize,
    /// The serial and simulated time of the simulation frame drawn in
    /// each measured frame.
    pub serials: Vec<(u64, f64)>,
}

impl Bench {
    /// One line: particles, mean and percentiles of the frame time, fps.
    pub fn summary(&self) -> String {
        let mut v = self.intervals.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len().max(1);
        let mean = v.iter().sum::<f64>() / n as f64;
        let q = |f: f64| v.get(((n - 1) as f64 * f) as usize).copied().unwrap_or(0.0);
        let mean_of = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (mesh, ui) = (mean_of(&self.mesh), mean_of(&self.ui));
        // new pictures of the simulation a second: the frames drawn that
        // show a simulation frame the one before did not
        let fresh = self.serials.windows(2).filter(|w| w[0].0 != w[1].0).count();
        let span = mean * self.serials.len().saturating_sub(1) as f64;
        let simulated = match (self.serials.first(), self.serials.last()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0.0,
        };
        format!(
            "bench: {} particles, {} frames: frame time mean {:.1} ms, median {:.1} ms, p95 {:.1} ms ({:.1} fps); {:.1} new simulation pictures a second, {:.4} simulated seconds a second; UI layout {:.1} ms, of which mesh build {:.2} ms",
            self.particles,
            v.len(),
            mean * 1e3,
            q(0.5) * 1e3,
            q(0.95) * 1e3,
            1.0 / mean.max(1e-9),
            fresh as f64 / span.max(1e-9),
            simulated / span.max(1e-9),
            ui * 1e3,
            mesh * 1e3
        )
    }
}

/// The sandbox application.
pub struct SandboxApp {
    sim: SimHandle,
    opts: Options,
    frame: Option<Arc<Frame>>,
    history: History,
    columns: Vec<String>,
    notices: Vec<(Notice, Instant)>,
    view: View,
    last_fit: Option<(Rect, u64, String)>,
    texture: Option<egui::TextureHandle>,
    canvas_tex: Option<egui::TextureHandle>,
    canvas_px: Vec<Color32>,
    canvas_key: Option<(u64, [usize; 2], [u64; 4], Colormap)>,
    lut: (Colormap, Vec<Color32>),
    field: FieldKind,
    colormap: Colormap,
    auto_range: bool,
    fixed_range: (Real, Real),
    last_range: (Real, Real),
    tool: Tool,
    brush_dx: f64,
    push_accel: f64,
    wall_width_dx: f64,
    held: Option<Held>,
    playing_wanted: bool,
    speed: f64,
    max_speed: bool,
    edits: HashMap<String, (f64, u64)>,
    pending: Option<Pending>,
    show_help: bool,
    show_open: bool,
    show_save: bool,
    path_text: String,
    save_text: String,
    plot_choice: PlotChoice,
    show_plots: bool,
    shots: Arc<Mutex<Vec<Notice>>>,
    shot_no: u32,
    record_no: u32,
    fps: f64,
    frame_times: std::collections::VecDeque<Instant>,
    /// New simulation pictures drawn in the last second, and when each
    /// came (with its serial).
    pictures_fps: f64,
    picture_times: std::collections::VecDeque<(Instant, u64)>,
    layout_ms: f64,
    last_frame_at: Option<Instant>,
    canvas: Rect,
    /// Frame-time measurement, when asked for.
    pub bench: Option<Bench>,
    bench_done: bool,
}

impl SandboxApp {
    /// Start the sandbox; `repaint` is how the simulation thread wakes the
    /// window. Fails when the scene cannot be loaded.
    pub fn new(opts: Options, repaint: Box<dyn Fn() + Send>) -> Result<Self, String> {
        let mut sim = Sim::load(SceneSource::parse(&opts.scene), &opts.overrides)?;
        let cmap = if opts.field == FieldKind::Vorticity {
            Colormap::Coolwarm
        } else {
            Colormap::Viridis
        };
        sim.handle(Command::Coloring(opts.field, cmap, None));
        sim.handle(Command::PauseAt(opts.pause_at));
        if opts.play {
            sim.handle(Command::Play(true));
        }
        let handle = if opts.threaded {
            SimHandle::Threaded(SimThread::spawn(sim, repaint))
        } else {
            SimHandle::Inline(Box::new(sim), Default::default())
        };
        let bench = opts.bench_frames.map(|frames| Bench {
            frames,
            ..Default::default()
        });
        Ok(SandboxApp {
            sim: handle,
            field: opts.field,
            playing_wanted: opts.play,
            opts,
            frame: None,
            history: History::default(),
            columns: vec![],
            notices: vec![],
            view: View::default(),
            last_fit: None,
            texture: None,
            canvas_tex: None,
            canvas_px: Vec::new(),
            canvas_key: None,
            lut: (cmap, view::lut(cmap)),
            colormap: cmap,
            auto_range: true,
            fixed_range: (0.0, 1.0),
            last_range: (0.0, 1.0),
            tool: Tool::Push,
            brush_dx: 6.0,
            push_accel: 60.0,
            wall_width_dx: 3.0,
            held: None,
            speed: 1.0 / 60.0,
            max_speed: false,
            edits: HashMap::new(),
            pending: None,
            show_help: false,
            show_open: false,
            show_save: false,
            path_text: String::new(),
            save_text: String::new(),
            plot_choice: PlotChoice::default(),
            show_plots: true,
            shots: Arc::new(Mutex::new(vec![])),
            shot_no: 0,
            record_no: 0,
            fps: 0.0,
            pictures_fps: 0.0,
            picture_times: Default::default(),
            frame_times: Default::default(),
            layout_ms: 0.0,
            last_frame_at: None,
            canvas: Rect::NOTHING,
            bench,
            bench_done: false,
        })
    }

    /// The latest frame shown.
    pub fn frame(&self) -> Option<&Frame> {
        self.frame.as_deref()
    }

    /// The plot history.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The simulation, when it runs inline (tests).
    pub fn sim(&self) -> Option<&Sim> {
        self.sim.inline()
    }

    /// The simulation, mutable, when it runs inline (tests).
    pub fn sim_mut(&mut self) -> Option<&mut Sim> {
        self.sim.inline_mut()
    }

    /// Screen position (points) of a world point in the tank frame, as last drawn.
    pub fn screen_of(&self, p: Vec2) -> Pos2 {
        let off = self
            .frame
            .as_ref()
            .map(|f| f.tank_offset)
            .unwrap_or_default();
        self.view.to_screen(self.canvas, p + off)
    }

    /// The canvas rectangle, as last drawn.
    pub fn canvas(&self) -> Rect {
        self.canvas
    }

    /// The colour field and colormap chosen.
    pub fn coloring(&self) -> (FieldKind, Colormap) {
        (self.field, self.colormap)
    }

    /// The current tool.
    pub fn tool(&self) -> Tool {
        self.tool
    }

    /// Messages shown in the status line (latest last).
    pub fn notices(&self) -> Vec<Notice> {
        self.notices.iter().map(|(n, _)| n.clone()).collect()
    }

    fn send(&mut self, c: Command) {
        self.sim.send(c);
    }

    fn poll(&mut self) {
        let mut frame = None;
        let mut samples = vec![];
        let mut notices = vec![];
        let mut columns = None;
        self.sim.poll(|sh| {
            frame = sh.frame.clone();
            samples = std::mem::take(&mut sh.samples);
            notices = std::mem::take(&mut sh.notices);
            columns = Some(sh.columns.clone());
        });
        if let Some(c) = columns {
            self.columns = c;
        }
        self.history.extend(&self.columns, samples);
        let now = Instant::now();
        for n in notices {
            self.notices.push((n, now));
        }
        if let Ok(mut s) = self.shots.lock() {
            for n in s.drain(..) {
                self.notices.push((n, now));
            }
        }
        if self.notices.len() > 20 {
            let k = self.notices.len() - 20;
            self.notices.drain(..k);
        }
        if let Some(f) = frame {
            // edits are shown until a frame that certainly reflects them
            self.edits.retain(|_, (_, serial)| f.serial < *serial + 2);
            if matches!(f.state, RunState::Unstable(_)) {
                self.playing_wanted = false;
                self.held = None;
            }
            self.frame = Some(f);
        }
    }

    /// Draw the whole window into `ui` (the root of eframe, or a test harness).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let now = Instant::now();
        if let Some(t) = self.last_frame_at {
            let dt = (now - t).as_secs_f64();
            // frames drawn in the last second (the window repaints on
            // input and when the simulation publishes a frame)
            self.frame_times.push_back(now);
            while self
                .frame_times
                .front()
                .is_some_and(|t| (now - *t).as_secs_f64() > 1.0)
            {
                self.frame_times.pop_front();
            }
            self.fps = self.frame_times.len() as f64;
            let _ = dt;
            if let Some(b) = self.bench.as_mut()
                && !self.bench_done
            {
                b.intervals.push(dt);
            }
        }
        self.last_frame_at = Some(now);
        self.poll();
        if let Some(serial) = self.frame.as_ref().map(|f| f.serial)
            && self.picture_times.back().is_none_or(|&(_, s)| s != serial)
        {
            self.picture_times.push_back((now, serial));
        }
        while self
            .picture_times
            .front()
            .is_some_and(|(t, _)| (now - *t).as_secs_f64() > 1.0)
        {
            self.picture_times.pop_front();
        }
        self.pictures_fps = self.picture_times.len() as f64;
        if self.texture.is_none() {
            self.texture = Some(view::disc_texture(&ctx));
        }
        self.shortcuts(&ctx);

        // Panels are not filled: the window is cleared to the panel colour
        // (see `clear_color`), which saves a software renderer from filling
        // half the window once more every frame.
        let panel = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
        egui::Panel::top("houle-top")
            .frame(panel)
            .show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("houle-status")
            .frame(panel)
            .show(ui, |ui| self.status_bar(ui));
        if self.show_plots {
            egui::Panel::bottom("houle-plots")
                .frame(panel)
                .resizable(true)
                .default_size(210.0)
                .show(ui, |ui| {
                    self.plot_bar(ui);
                    plots::show(ui, &self.history, self.frame.as_deref(), &self.plot_choice);
                });
        }
        egui::Panel::left("houle-left")
            .frame(panel)
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.left_panel(ui));
            });
        egui::CentralPanel::no_frame().show(ui, |ui| self.canvas_ui(ui));

        self.dialogs(&ctx);
        let layout = now.elapsed().as_secs_f64();
        self.layout_ms = 0.9 * self.layout_ms + 0.1 * layout * 1e3;
        if let Some(b) = self.bench.as_mut()
            && !self.bench_done
        {
            b.ui.push(layout);
            b.serials
                .push(self.frame.as_ref().map_or((0, 0.0), |f| (f.serial, f.time)));
        }
        // Repaint when the simulation publishes a frame (it wakes the window)
        // or on input; while a tool is held, every frame, so that it keeps
        // acting under a still pointer.
        if self.held.is_some() {
            ctx.request_repaint();
        }
        if self.bench.is_some() {
            ctx.request_repaint();
            self.bench_tick(&ctx);
        }
    }

    fn bench_tick(&mut self, ctx: &egui::Context) {
        let Some(b) = self.bench.as_mut() else {
            return;
        };
        if !self.bench_done && b.intervals.len() >= b.frames + 30 {
            // the first 30 frames warm up (textures, first mesh, window)
            b.intervals.drain(..30.min(b.intervals.len()));
            let k = b.mesh.len().saturating_sub(b.frames);
            b.mesh.drain(..k);
            let k = b.ui.len().saturating_sub(b.frames);
            b.ui.drain(..k);
            let k = b.serials.len().saturating_sub(b.frames);
            b.serials.drain(..k);
            println!("{}", b.summary());
            self.bench_done = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn playing(&self) -> bool {
        self.frame
            .as_ref()
            .map(|f| f.state == RunState::Playing)
            .unwrap_or(self.playing_wanted)
    }

    fn toggle_play(&mut self) {
        let on = !self.playing();
        self.playing_wanted = on;
        self.send(Command::Play(on));
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (keys, mods) = ctx.input(|i| {
            let keys: Vec<Key> = [
                Key::Space,
                Key::S,
                Key::R,
                Key::H,
                Key::F1,
                Key::F,
                Key::C,
                Key::P,
                Key::V,
                Key::O,
                Key::Num0,
                Key::Num1,
                Key::Num2,
                Key::Num3,
                Key::Num4,
                Key::Num5,
                Key::Num6,
                Key::OpenBracket,
                Key::CloseBracket,
                Key::Plus,
                Key::Equals,
                Key::Minus,
                Key::Escape,
                Key::L,
            ]
            .into_iter()
            .filter(|k| i.key_pressed(*k))
            .collect();
            (keys, i.modifiers)
        });
        for k in keys {
            match k {
                Key::S if mods.command => self.open_save(),
                Key::O if mods.command => self.show_open = true,
                Key::Space => self.toggle_play(),
                Key::S => self.send(Command::StepFrame),
                Key::R => self.send(Command::Reset),
                Key::L => self.send(Command::RestoreLastGood),
                Key::H | Key::F1 => self.show_help = !self.show_help,
                Key::Escape => {
                    self.show_help = false;
                    self.show_open = false;
                    self.show_save = false;
                    self.pending = None;
                }
                Key::F => {
                    let i = FieldKind::ALL
                        .iter()
                        .position(|f| *f == self.field)
                        .unwrap_or(0);
                    self.set_field(FieldKind::ALL[(i + 1) % FieldKind::ALL.len()]);
                    self.send_coloring();
                }
                Key::C => {
                    let i = Colormap::ALL
                        .iter()
                        .position(|c| *c == self.colormap)
                        .unwrap_or(0);
                    self.colormap = Colormap::ALL[(i + 1) % Colormap::ALL.len()];
                    self.send_coloring();
                }
                Key::P => self.screenshot(ctx),
                Key::V => self.toggle_record(),
                Key::Num0 => self.view.auto_fit = true,
                Key::Num1 => self.tool = Tool::ALL[0],
                Key::Num2 => self.tool = Tool::ALL[1],
                Key::Num3 => self.tool = Tool::ALL[2],
                Key::Num4 => self.tool = Tool::ALL[3],
                Key::Num5 => self.tool = Tool::ALL[4],
                Key::Num6 => self.tool = Tool::ALL[5],
                Key::OpenBracket => self.brush_dx = (self.brush_dx / 1.25).max(1.0),
                Key::CloseBracket => self.brush_dx = (self.brush_dx * 1.25).min(60.0),
                Key::Plus | Key::Equals => {
                    let c = self.canvas.center();
                    self.view.zoom_at(self.canvas, c, 1.25);
                }
                Key::Minus => {
                    let c = self.canvas.center();
                    self.view.zoom_at(self.canvas, c, 0.8);
                }
                _ => {}
            }
        }
    }

    /// Change the colour field. A signed field (vorticity) gets the
    /// diverging colormap, and leaving it brings back the sequential one.
    fn set_field(&mut self, f: FieldKind) {
        if f == FieldKind::Vorticity && self.field != f {
            self.colormap = Colormap::Coolwarm;
        } else if self.field == FieldKind::Vorticity && self.colormap == Colormap::Coolwarm {
            self.colormap = Colormap::Viridis;
        }
        self.field = f;
    }

    fn send_coloring(&mut self) {
        let range = (!self.auto_range).then_some(self.fixed_range);
        self.send(Command::Coloring(self.field, self.colormap, range));
    }

    fn screenshot(&mut self, ctx: &egui::Context) {
        self.shot_no += 1;
        let scene = self
            .frame
            .as_ref()
            .map(|f| f.scene.clone())
            .unwrap_or_default();
        let path = self
            .opts
            .out_dir
            .join("screenshots")
            .join(format!("{scene}-{:03}.png", self.shot_no));
        let sink = self.shots.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
            egui::ScreenshotCallback::new(move |img| {
                let r = save_color_image(&img, &path);
                let n = match r {
                    Ok(()) => Notice {
                        text: format!("screenshot saved to {}", path.display()),
                        error: false,
                    },
                    Err(e) => Notice {
                        text: format!("cannot save the screenshot: {e}"),
                        error: true,
                    },
                };
                if let Ok(mut s) = sink.lock() {
                    s.push(n);
                }
            }),
        ));
    }

    fn toggle_record(&mut self) {
        let recording = self
            .frame
            .as_ref()
            .map(|f| f.recording.is_some())
            .unwrap_or(false);
        if recording {
            self.send(Command::Record(None));
        } else {
            self.record_no += 1;
            let scene = self
                .frame
                .as_ref()
                .map(|f| f.scene.clone())
                .unwrap_or_default();
            let dir = self
                .opts
                .out_dir
                .join(&scene)
                .join(format!("record-{:03}", self.record_no));
            self.send(Command::Record(Some(dir)));
        }
    }

    fn open_save(&mut self) {
        if let Some(f) = &self.frame {
            self.save_text = self
                .opts
                .out_dir
                .join(format!("{}-t{:.2}.toml", f.scene, f.time))
                .display()
                .to_string();
        }
        self.show_save = true;
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("houle");
            let current = self
                .frame
                .as_ref()
                .map(|f| f.source.clone())
                .unwrap_or_default();
            let mut chosen = None;
            egui::ComboBox::new("scene-picker", "scene")
                .selected_text(current.clone())
                .width(150.0)
                .show_ui(ui, |ui| {
                    for p in houle_scene::PRESETS {
                        if ui
                            .selectable_label(current == p.name, p.name)
                            .on_hover_text(p.summary)
                            .clicked()
                        {
                            chosen = Some(p.name.to_string());
                        }
                    }
                })
                .response
                .on_hover_text("bundled scenes");
            if let Some(name) = chosen {
                self.load(SceneSource::Preset(name));
            }
            if ui
                .button("Open…")
                .on_hover_text("open a scenario file (Ctrl+O)")
                .clicked()
            {
                self.show_open = true;
            }
            if ui
                .button("Save…")
                .on_hover_text(
                    "save the current state as a scenario file that `houle run` accepts (Ctrl+S)",
                )
                .clicked()
            {
                self.open_save();
            }
            ui.separator();
            let label = if self.playing() { "Pause" } else { "Play" };
            if ui
                .button(label)
                .on_hover_text("play / pause (Space)")
                .clicked()
            {
                self.toggle_play();
            }
            if ui
                .button("Step")
                .on_hover_text("one frame, then pause (S)")
                .clicked()
            {
                self.send(Command::StepFrame);
            }
            if ui
                .button("Reset")
                .on_hover_text("back to t = 0, keeping parameters and drawn walls (R)")
                .clicked()
            {
                self.send(Command::Reset);
            }
            let has_good = self
                .frame
                .as_ref()
                .map(|f| f.has_last_good)
                .unwrap_or(false);
            let unstable = self
                .frame
                .as_ref()
                .map(|f| matches!(f.state, RunState::Unstable(_)))
                .unwrap_or(false);
            if unstable
                && has_good
                && ui
                    .button("Restore last good")
                    .on_hover_text("go back to the last healthy state (L)")
                    .clicked()
            {
                self.send(Command::RestoreLastGood);
            }
            ui.separator();
            let mut s = self.speed;
            let resp = ui
                .add(
                    egui::Slider::new(&mut s, 1e-4..=0.2)
                        .logarithmic(true)
                        .text("speed")
                        .suffix(" s/frame"),
                )
                .on_hover_text(params::tooltip(&SPEED_PARAM));
            let mut max = self.max_speed;
            let resp2 = ui
                .checkbox(&mut max, "max")
                .on_hover_text("run as fast as possible (no pacing at 60 frames/s)");
            if resp.changed() || resp2.changed() {
                self.speed = params::clamp_to(&SPEED_PARAM, s);
                self.max_speed = max;
                self.send(Command::Speed(self.speed, max));
            }
            ui.separator();
            let recording = self.frame.as_ref().and_then(|f| f.recording.clone());
            let rec_label = if recording.is_some() {
                "Stop recording"
            } else {
                "Record"
            };
            if ui
                .button(rec_label)
                .on_hover_text(
                    "write a PNG of every simulation frame to out/<scene>/record-NNN/ (V)",
                )
                .clicked()
            {
                self.toggle_record();
            }
            if ui
                .button("Screenshot")
                .on_hover_text("save the window as PNG in out/screenshots/ (P)")
                .clicked()
            {
                let ctx = ui.ctx().clone();
                self.screenshot(&ctx);
            }
            if ui
                .button("Help")
                .on_hover_text("tools and keyboard shortcuts (H)")
                .clicked()
            {
                self.show_help = !self.show_help;
            }
        });
    }

    fn load(&mut self, src: SceneSource) {
        self.view.auto_fit = true;
        self.held = None;
        self.edits.clear();
        self.send(Command::Load(src, vec![]));
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(f) = &self.frame {
                let (txt, col) = match &f.state {
                    RunState::Playing => ("running".to_string(), Color32::LIGHT_GREEN),
                    RunState::Paused => ("paused".to_string(), Color32::LIGHT_GRAY),
                    RunState::Unstable(_) => {
                        ("UNSTABLE".to_string(), Color32::from_rgb(255, 90, 90))
                    }
                };
                ui.colored_label(col, txt);
                ui.label(format!("t = {:.4} s", f.time));
                ui.label(format!("{} fluid", f.fluid.len()));
                if let Some((d, n)) = &f.recording {
                    ui.colored_label(
                        Color32::from_rgb(255, 120, 120),
                        format!("● REC {n} frames → {}", d.display()),
                    );
                }
            }
            ui.separator();
            let fresh = self
                .notices
                .iter()
                .rev()
                .find(|(n, at)| n.error || at.elapsed().as_secs_f64() < 10.0);
            if let Some((n, _)) = fresh {
                let col = if n.error {
                    Color32::from_rgb(255, 110, 110)
                } else {
                    Color32::LIGHT_GRAY
                };
                ui.colored_label(col, &n.text);
            }
        });
    }

    fn plot_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("plots");
            let c = &mut self.plot_choice;
            ui.checkbox(&mut c.energy, "energy");
            ui.checkbox(&mut c.count, "particles");
            ui.checkbox(&mut c.density_error, "density error");
            ui.checkbox(&mut c.probes, "probes");
            ui.checkbox(&mut c.references, "reference data")
                .on_hover_text(
                    "draw experiments over the probes that have them, in their nondimensional axes",
                );
            ui.checkbox(&mut c.time, "sim vs wall time");
        });
    }

    /// A slider for one declared real parameter; returns a new value when
    /// the user changed it (on release for parameters that rebuild).
    fn real_slider(&mut self, ui: &mut egui::Ui, decl: &ParamDecl, current: f64) -> Option<f64> {
        let ParamKind::Real { min, max, .. } = decl.kind else {
            return None;
        };
        let key = decl.key.to_string();
        let mut v = self.edits.get(&key).map(|e| e.0).unwrap_or(current);
        let serial = self.frame.as_ref().map(|f| f.serial).unwrap_or(0);
        let mut slider = egui::Slider::new(&mut v, min..=max)
            .text(decl.key)
            .clamping(egui::SliderClamping::Always)
            .custom_formatter(|v, _| params::format_value(v))
            .custom_parser(|t| t.trim().parse::<f64>().ok());
        if params::logarithmic(decl) {
            slider = slider.logarithmic(true);
            if min == 0.0 {
                slider = slider.smallest_positive((max * 1e-9).max(1e-12));
            }
        }
        if decl.unit != "-" {
            slider = slider.suffix(format!(" {}", decl.unit));
        }
        let resp = ui.add(slider).on_hover_text(params::tooltip(decl));
        let v = params::clamp_to(decl, v);
        if decl.rebuild {
            if resp.changed() {
                self.edits.insert(key.clone(), (v, u64::MAX - 2));
            }
            let released = resp.drag_stopped() || (resp.changed() && !resp.dragged());
            if released && (v - current).abs() > 0.0 {
                return Some(v);
            }
            None
        } else if resp.changed() {
            self.edits.insert(key, (v, serial));
            Some(v)
        } else {
            None
        }
    }

    fn left_panel(&mut self, ui: &mut egui::Ui) {
        let Some(f) = self.frame.clone() else {
            ui.label("loading…");
            return;
        };
        egui::CollapsingHeader::new("Model")
            .default_open(true)
            .show(ui, |ui| {
                let mut kind = f.model;
                egui::ComboBox::new("model-picker", "model")
                    .selected_text(kind.name())
                    .show_ui(ui, |ui| {
                        for k in ModelKind::ALL {
                            ui.selectable_value(&mut kind, k, k.name())
                                .on_hover_text(k.describe());
                        }
                    })
                    .response
                    .on_hover_text(format!("numerical model: {}", f.model.describe()));
                if kind != f.model {
                    self.pending = Some(Pending::Model(kind));
                }
                for (decl, value) in f.params.decls().iter().zip(f.params.values()) {
                    match (decl.kind, value) {
                        (ParamKind::Real { .. }, ParamValue::Real(x)) => {
                            if let Some(nv) = self.real_slider(ui, decl, *x) {
                                let c = (decl.key.to_string(), ParamValue::Real(nv));
                                if decl.rebuild {
                                    self.pending = Some(Pending::Param(c.0, c.1));
                                } else {
                                    self.send(Command::SetParam(c.0, c.1));
                                }
                            }
                        }
                        (ParamKind::Choice(names), ParamValue::Choice(cur)) => {
                            let mut sel = *cur;
                            egui::ComboBox::new(format!("choice-{}", decl.key), decl.key)
                                .selected_text(sel)
                                .show_ui(ui, |ui| {
                                    for n in names {
                                        ui.selectable_value(&mut sel, *n, *n);
                                    }
                                })
                                .response
                                .on_hover_text(params::tooltip(decl));
                            if sel != *cur {
                                let c = (decl.key.to_string(), ParamValue::Choice(sel));
                                if decl.rebuild {
                                    self.pending = Some(Pending::Param(c.0, c.1));
                                } else {
                                    self.send(Command::SetParam(c.0, c.1));
                                }
                            }
                        }
                        _ => {}
                    }
                }
            });
        egui::CollapsingHeader::new("Scene")
            .default_open(true)
            .show(ui, |ui| {
                for decl in &SCENE_PARAMS {
                    let cur = match decl.key {
                        "gravity.x" => f.gravity.x,
                        "gravity.y" => f.gravity.y,
                        "c0" => f.c0,
                        "nu" => f.nu,
                        _ => continue,
                    };
                    if let Some(v) = self.real_slider(ui, decl, cur) {
                        self.send(Command::SetScene(decl.key.to_string(), v));
                    }
                }
                let mut dx_decl = DX_PARAM;
                if let Some(sim_dom) = self.dx_bounds(&f) {
                    dx_decl.kind = ParamKind::Real {
                        min: sim_dom.0,
                        max: sim_dom.1,
                        default: f.dx,
                    };
                }
                if let Some(v) = self.real_slider(ui, &dx_decl, f.dx) {
                    self.pending = Some(Pending::Dx(v));
                }
                ui.label(
                    RichText::new(format!(
                        "{} fluid, {} wall particles",
                        f.fluid.len(),
                        f.walls.len()
                    ))
                    .small(),
                );
            });
        egui::CollapsingHeader::new("Colour")
            .default_open(true)
            .show(ui, |ui| {
                let mut field = self.field;
                let mut cmap = self.colormap;
                egui::ComboBox::new("field-picker", "field")
                    .selected_text(field.name())
                    .show_ui(ui, |ui| {
                        for k in FieldKind::ALL {
                            ui.selectable_value(&mut field, k, k.name())
                                .on_hover_text(k.label());
                        }
                    })
                    .response
                    .on_hover_text("what colours the particles (F cycles)");
                egui::ComboBox::new("cmap-picker", "colormap")
                    .selected_text(cmap.name())
                    .show_ui(ui, |ui| {
                        for c in Colormap::ALL {
                            ui.selectable_value(&mut cmap, c, c.name());
                        }
                    })
                    .response
                    .on_hover_text("perceptual colormap (C cycles)");
                let mut auto = self.auto_range;
                ui.checkbox(&mut auto, "auto range")
                    .on_hover_text("0.5 % to 99.5 % of the values; off: the fixed range below");
                let mut fr = self.fixed_range;
                if !auto {
                    ui.horizontal(|ui| {
                        ui.add(egui::DragValue::new(&mut fr.0).speed(0.01).prefix("min "));
                        ui.add(egui::DragValue::new(&mut fr.1).speed(0.01).prefix("max "));
                    });
                }
                if auto != self.auto_range && !auto {
                    fr = self.last_range;
                }
                if field != self.field
                    || cmap != self.colormap
                    || auto != self.auto_range
                    || fr != self.fixed_range
                {
                    self.colormap = cmap;
                    if field != self.field {
                        self.set_field(field);
                    }
                    self.auto_range = auto;
                    self.fixed_range = fr;
                    self.send_coloring();
                }
            });
        egui::CollapsingHeader::new("Tools")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal_wrapped(|ui| {
                    for (k, t) in Tool::ALL.iter().enumerate() {
                        if ui
                            .selectable_label(self.tool == *t, t.label())
                            .on_hover_text(format!("{} (key {})", t.help(), k + 1))
                            .clicked()
                        {
                            self.tool = *t;
                        }
                    }
                });
                ui.label(RichText::new(self.tool.help()).small());
                ui.add(
                    egui::Slider::new(&mut self.brush_dx, 1.0..=60.0)
                        .logarithmic(true)
                        .text("brush radius")
                        .suffix(" dx"),
                )
                .on_hover_text("brush radius in particle spacings ([ and ] change it)");
                match self.tool {
                    Tool::Push => {
                        ui.add(
                            egui::Slider::new(&mut self.push_accel, 0.0..=1000.0)
                                .logarithmic(true)
                                .smallest_positive(1.0)
                                .text("push strength")
                                .suffix(" m/s²"),
                        )
                        .on_hover_text("radial acceleration of the push (left) and pull (right)");
                    }
                    Tool::Wall => {
                        ui.add(
                            egui::Slider::new(&mut self.wall_width_dx, 1.0..=10.0)
                                .text("wall width")
                                .suffix(" dx"),
                        )
                        .on_hover_text("thickness of a drawn wall; at least the kernel support (3 dx) keeps fluid from leaking through");
                    }
                    _ => {}
                }
            });
        egui::CollapsingHeader::new("Stats")
            .default_open(true)
            .show(ui, |ui| self.stats_ui(ui, &f));
    }

    fn dx_bounds(&self, f: &Frame) -> Option<(f64, f64)> {
        let d = &f.domain;
        let spec = houle_scene::scenario::DomainSpec {
            width: d.max.x - d.min.x,
            height: d.max.y - d.min.y,
            dx: f.dx,
            closed_top: d.closed_top,
            periodic_x: d.periodic_x,
            lid_velocity: [0.0; 2],
            floor_velocity: [0.0; 2],
        };
        Some(params::dx_range(&spec))
    }

    fn stats_ui(&mut self, ui: &mut egui::Ui, f: &Frame) {
        let frozen = self.opts.frozen_clock;
        let num =
            |x: f64, fmt: &dyn Fn(f64) -> String| if frozen { "—".to_string() } else { fmt(x) };
        egui::Grid::new("stats")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                ui.label("window")
                    .on_hover_text("frames drawn in the last second (the window repaints on input and on each simulation frame), and the time to lay one out");
                ui.label(num(self.fps, &|x| format!("{x:.0} frames/s")));
                ui.end_row();
                ui.label("pictures")
                    .on_hover_text("new pictures of the simulation drawn in the last second (a long simulation frame shows intermediate ones)");
                ui.label(num(self.pictures_fps, &|x| format!("{x:.0} /s")));
                ui.end_row();
                ui.label("UI layout");
                ui.label(num(self.layout_ms, &|x| format!("{x:.1} ms/frame")));
                ui.end_row();
                ui.label("steps/s");
                ui.label(num(f.stats.steps_per_s, &|x| format!("{x:.0}")));
                ui.end_row();
                ui.label("sim speed");
                ui.label(num(f.stats.sim_rate, &|x| format!("{x:.3} × real time")));
                ui.end_row();
                ui.label("dt");
                ui.label(format!("{:.3e} s", f.dt));
                ui.end_row();
                ui.label("steps");
                ui.label(format!("{}", f.steps));
                ui.end_row();
                ui.label("particles");
                ui.label(format!("{} + {} wall", f.fluid.len(), f.walls.len()));
                ui.end_row();
                if f.drained > 0 {
                    ui.label("drained");
                    ui.label(format!("{}", f.drained));
                    ui.end_row();
                }
                for (name, ms) in ["neighbours", "density", "forces", "integration"]
                    .iter()
                    .zip(f.stats.stage_ms)
                {
                    ui.label(*name);
                    ui.label(num(ms, &|x| format!("{x:.3} ms/step")));
                    ui.end_row();
                }
            });
    }

    fn canvas_ui(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.canvas = rect;
        let resp = ui.allocate_rect(rect, Sense::click_and_drag());
        let painter = ui.painter_at(rect);
        let Some(f) = self.frame.clone() else {
            return;
        };
        // fit the tank when asked, on a new scene, or when the canvas changes
        let key = (rect, f.epoch, f.scene.clone());
        if self.view.auto_fit && self.last_fit.as_ref().map(|k| k != &key).unwrap_or(true) {
            let (lo, hi) = view::tank_box(&f);
            self.view.fit(rect, lo, hi);
            self.view.auto_fit = true;
            self.last_fit = Some(key);
        }
        self.handle_pointer(ui, &resp, rect, &f);
        view::paint_tank(&painter, &f, &self.view, rect);
        let range = if self.auto_range {
            let (lo, hi) = view::auto_range(&f.values);
            if f.field == FieldKind::Vorticity {
                // signed: symmetric about 0, so that 0 is the middle colour
                let m = lo.abs().max(hi.abs());
                (-m, m)
            } else {
                (lo, hi)
            }
        } else {
            self.fixed_range
        };
        self.last_range = range;
        if self.lut.0 != self.colormap {
            self.lut = (self.colormap, view::lut(self.colormap));
        }
        let t0 = Instant::now();
        match self.opts.render {
            view::Render::Mesh => {
                if let Some(tex) = &self.texture {
                    let mesh = view::particle_mesh(
                        &f,
                        &self.view,
                        rect,
                        rect,
                        tex.id(),
                        &self.lut.1,
                        range,
                    );
                    painter.add(egui::Shape::mesh(mesh));
                }
            }
            view::Render::Image => self.paint_splat(ui, &painter, rect, &f, range),
        }
        if let Some(b) = self.bench.as_mut() {
            b.mesh.push(t0.elapsed().as_secs_f64());
            b.particles = f.fluid.len();
        }
        view::paint_legend(
            &painter,
            rect,
            &self.lut.1,
            range,
            f.field.label(),
            self.auto_range,
        );
        // brush outline
        if let Some(p) = resp.hover_pos()
            && self.tool != Tool::Pan
            && self.tool != Tool::Shake
        {
            let r = self.brush_radius(&f) * self.view.scale;
            let r = if self.tool == Tool::Wall {
                0.5 * self.wall_width_dx * f.dx * self.view.scale
            } else {
                r
            };
            painter.circle_stroke(
                p,
                r as f32,
                Stroke::new(1.0, Color32::from_white_alpha(160)),
            );
        }
        painter.text(
            rect.left_top() + vec2(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            format!("{}   {}   t = {:.3} s", f.scene, f.model.name(), f.time),
            egui::FontId::proportional(14.0),
            Color32::WHITE,
        );
        if let RunState::Unstable(msg) = &f.state {
            let banner = Rect::from_min_size(
                rect.left_top() + vec2(8.0, 28.0),
                vec2((rect.width() - 140.0).max(100.0), 58.0),
            );
            painter.rect_filled(
                banner,
                4.0,
                Color32::from_rgba_unmultiplied(120, 20, 20, 220),
            );
            painter.text(
                banner.left_top() + vec2(8.0, 6.0),
                egui::Align2::LEFT_TOP,
                "The simulation went unstable and was paused.",
                egui::FontId::proportional(14.0),
                Color32::WHITE,
            );
            let galley = painter.layout(
                msg.clone(),
                egui::FontId::proportional(12.0),
                Color32::WHITE,
                banner.width() - 16.0,
            );
            painter.galley(banner.left_top() + vec2(8.0, 26.0), galley, Color32::WHITE);
        }
    }

    /// Splat the particles into the canvas image (again only when the
    /// frame, the view, the size or the colours changed) and draw it.
    fn paint_splat(
        &mut self,
        ui: &egui::Ui,
        painter: &egui::Painter,
        rect: Rect,
        f: &Frame,
        range: (Real, Real),
    ) {
        let ppp = ui.ctx().pixels_per_point();
        let size = [
            (rect.width() * ppp).round().max(1.0) as usize,
            (rect.height() * ppp).round().max(1.0) as usize,
        ];
        let key = (
            f.serial,
            size,
            [
                self.view.center.x.to_bits() ^ self.view.scale.to_bits(),
                self.view.center.y.to_bits(),
                range.0.to_bits(),
                range.1.to_bits(),
            ],
            self.colormap,
        );
        // the frame-time bench redraws every frame: the cost of panning
        let redraw = self.bench.is_some();
        if redraw || self.canvas_key != Some(key) || self.canvas_tex.is_none() {
            view::splat(
                f,
                &self.view,
                rect,
                ppp,
                size,
                (&self.lut.1, range),
                &mut self.canvas_px,
            );
            let img = egui::ColorImage::new(size, std::mem::take(&mut self.canvas_px));
            match self.canvas_tex.as_mut() {
                Some(t) => t.set(img, egui::TextureOptions::NEAREST),
                None => {
                    self.canvas_tex = Some(ui.ctx().load_texture(
                        "houle-canvas",
                        img,
                        egui::TextureOptions::NEAREST,
                    ))
                }
            }
            self.canvas_key = Some(key);
        }
        if let Some(t) = &self.canvas_tex {
            painter.image(
                t.id(),
                rect,
                Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        }
    }

    fn brush_radius(&self, f: &Frame) -> f64 {
        self.brush_dx * f.dx
    }

    fn handle_pointer(&mut self, ui: &egui::Ui, resp: &egui::Response, rect: Rect, f: &Frame) {
        let (scroll, zoom, velocity, sec_down, prim_down, mid_down, ctrl, pos) = ui.input(|i| {
            (
                i.smooth_scroll_delta,
                i.zoom_delta(),
                i.pointer.velocity(),
                i.pointer.button_down(PointerButton::Secondary),
                i.pointer.button_down(PointerButton::Primary),
                i.pointer.button_down(PointerButton::Middle),
                i.modifiers.command,
                i.pointer.latest_pos(),
            )
        });
        if resp.hovered()
            && let Some(p) = pos
        {
            let mut factor = (scroll.y as f64 * 0.0015).exp();
            if zoom != 1.0 {
                factor *= zoom as f64;
            }
            if factor != 1.0 {
                self.view.zoom_at(rect, p, factor);
            }
        }
        let panning = resp.dragged_by(PointerButton::Middle)
            || (resp.dragged_by(PointerButton::Primary) && (self.tool == Tool::Pan || ctrl));
        if panning {
            self.view.pan(resp.drag_delta());
            return;
        }
        let _ = mid_down;
        let down_on = resp.is_pointer_button_down_on() && (prim_down || sec_down);
        let Some(p) = pos else {
            return;
        };
        let world = self.view.to_world(rect, p) - f.tank_offset;
        let vel = Vec2::new(velocity.x as f64, -velocity.y as f64) / self.view.scale;
        let radius = self.brush_radius(f);
        let unstable = matches!(f.state, RunState::Unstable(_));
        if !down_on || unstable {
            if let Some(h) = self.held.take() {
                match h.tool {
                    Tool::Push => self.send(Command::Brush(Brush::None)),
                    Tool::Wall => self.send(Command::WallEnd),
                    Tool::Shake => self.send(Command::Shake(None)),
                    _ => {}
                }
            }
            return;
        }
        let first = self.held.is_none();
        if first {
            self.held = Some(Held {
                tool: self.tool,
                secondary: sec_down && !prim_down,
                start: world,
                last: world,
            });
        }
        let Some(mut h) = self.held else {
            return;
        };
        match h.tool {
            Tool::Pan => {}
            Tool::Push => {
                let radial = if h.secondary {
                    -self.push_accel
                } else {
                    self.push_accel
                };
                self.send(Command::Brush(Brush::Push {
                    at: world,
                    radius,
                    velocity: if h.secondary { Vec2::ZERO } else { vel },
                    radial,
                }));
            }
            Tool::Pour => self.send(Command::Pour(world, radius, vel)),
            Tool::Erase => self.send(Command::Erase(world, radius, h.secondary)),
            Tool::Wall => {
                if first {
                    self.send(Command::WallBegin);
                }
                let hw = 0.5 * self.wall_width_dx * f.dx;
                self.send(Command::WallSegment(h.last, world, hw));
            }
            Tool::Shake => self.send(Command::Shake(Some(world + f.tank_offset - h.start))),
        }
        h.last = world;
        self.held = Some(h);
    }

    fn dialogs(&mut self, ctx: &egui::Context) {
        if self.show_help {
            let mut open = true;
            egui::Window::new("Help")
                .open(&mut open)
                .default_width(460.0)
                .show(ctx, help_ui);
            self.show_help = open && self.show_help;
        }
        if self.show_open {
            let mut open = true;
            let mut load = None;
            egui::Window::new("Open a scenario file")
                .open(&mut open)
                .default_width(420.0)
                .show(ctx, |ui| {
                    ui.horizontal(|ui| {
                        ui.label("path");
                        ui.text_edit_singleline(&mut self.path_text);
                        if ui.button("Open").clicked() {
                            load = Some(self.path_text.clone());
                        }
                    });
                    ui.label(RichText::new("scenario files here:").small());
                    egui::ScrollArea::vertical()
                        .max_height(240.0)
                        .show(ui, |ui| {
                            for p in toml_files() {
                                let s = p.display().to_string();
                                if ui.selectable_label(false, &s).clicked() {
                                    load = Some(s);
                                }
                            }
                        });
                });
            if let Some(p) = load {
                self.load(SceneSource::File(PathBuf::from(p)));
                open = false;
            }
            self.show_open = open;
        }
        if self.show_save {
            let mut open = true;
            let mut save = false;
            egui::Window::new("Save the state as a scenario")
                .open(&mut open)
                .default_width(420.0)
                .show(ctx, |ui| {
                    ui.label("The file holds the particles as they are now (positions, velocities, densities), the model, its parameters and the scene; `houle run FILE` runs it.");
                    ui.horizontal(|ui| {
                        ui.label("path");
                        ui.text_edit_singleline(&mut self.save_text);
                        save = ui.button("Save").clicked();
                    });
                });
            if save {
                let p = PathBuf::from(self.save_text.trim());
                self.send(Command::Save(p));
                open = false;
            }
            self.show_save = open;
        }
        if let Some(p) = self.pending.clone() {
            let (title, text) = match &p {
                Pending::Param(k, v) => (
                    format!("Change {k}?"),
                    format!(
                        "Setting {k} to {} rebuilds the walls for it and keeps the fluid as it is now.",
                        match v {
                            ParamValue::Real(x) => format!("{x:.4}"),
                            ParamValue::Choice(c) => c.to_string(),
                        }
                    ),
                ),
                Pending::Dx(dx) => (
                    "Change the resolution?".to_string(),
                    format!(
                        "Rebuilding at dx = {dx:.4} m restarts the scene from its file at t = 0 (drawn walls are removed). Small spacings give many particles and run slowly."
                    ),
                ),
                Pending::Model(k) => (
                    format!("Switch to {}?", k.name()),
                    format!(
                        "{}. The fluid particles are kept; the walls are rebuilt for the model{}.",
                        k.describe(),
                        if k.uses_wall_particles() {
                            ""
                        } else {
                            " (it has no wall particles: its walls reflect, obstacles are hidden)"
                        }
                    ),
                ),
            };
            let mut answer = None;
            egui::Modal::new(egui::Id::unique("houle-confirm")).show(ctx, |ui| {
                ui.set_max_width(380.0);
                ui.heading(title);
                ui.label(text);
                ui.horizontal(|ui| {
                    if ui.button("Apply").clicked() {
                        answer = Some(true);
                    }
                    if ui.button("Cancel").clicked() {
                        answer = Some(false);
                    }
                });
            });
            match answer {
                Some(true) => {
                    match p {
                        Pending::Param(k, v) => {
                            self.edits.remove(&k);
                            self.send(Command::SetParam(k, v));
                        }
                        Pending::Dx(dx) => {
                            self.edits.remove(DX_PARAM.key);
                            self.view.auto_fit = true;
                            self.send(Command::SetDx(dx));
                        }
                        Pending::Model(k) => self.send(Command::SetModel(k)),
                    }
                    self.pending = None;
                }
                Some(false) => {
                    if let Pending::Param(k, _) = &p {
                        self.edits.remove(k);
                    }
                    if let Pending::Dx(_) = &p {
                        self.edits.remove(DX_PARAM.key);
                    }
                    self.pending = None;
                }
                None => {}
            }
        }
    }
}

/// The keyboard shortcuts, for the help window and the docs.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("Space", "play / pause"),
    ("S", "one frame, then pause"),
    ("R", "reset to t = 0 (parameters and drawn walls kept)"),
    ("L", "restore the last good state (after an instability)"),
    ("1 – 6", "tools: pan, push, pour, erase, wall, shake"),
    ("[  ]", "smaller / larger brush"),
    ("wheel, + −", "zoom (about the pointer)"),
    ("middle drag, Ctrl+drag", "pan with any tool"),
    ("0", "fit the tank"),
    ("F / C", "next colour field / colormap"),
    ("P", "screenshot (out/screenshots/)"),
    ("V", "start / stop recording PNG frames"),
    ("Ctrl+S / Ctrl+O", "save the state / open a scenario"),
    ("H, F1", "this help"),
    ("Esc", "close dialogs"),
];

fn help_ui(ui: &mut egui::Ui) {
    ui.heading("Tools");
    for t in Tool::ALL {
        ui.horizontal_wrapped(|ui| {
            ui.strong(t.label());
            ui.label(t.help());
        });
    }
    ui.separator();
    ui.heading("Keyboard");
    egui::Grid::new("help-keys")
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            for (k, what) in SHORTCUTS {
                ui.strong(*k);
                ui.label(*what);
                ui.end_row();
            }
        });
    ui.separator();
    ui.label("Sliders are made from the parameter declarations of the scenario files: hover one for its unit, range and meaning. Values are clamped to the declared range. Changes that rebuild the scene (resolution, smoothing length, kernel, model) ask first. An unstable run pauses and says why; Reset or Restore brings it back.");
}

fn toml_files() -> Vec<PathBuf> {
    let mut out = vec![];
    for dir in [".", "scenes", "out"] {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let p = e.path();
                if p.extension().map(|x| x == "toml").unwrap_or(false) && p.is_file() {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    out.truncate(200);
    out
}

/// Save an egui image as PNG (atomically), creating the folder.
pub fn save_color_image(img: &egui::ColorImage, path: &std::path::Path) -> Result<(), String> {
    let [w, h] = img.size;
    let mut rgba = Vec::with_capacity(w * h * 4);
    for c in &img.pixels {
        let [r, g, b, a] = c.to_srgba_unmultiplied();
        rgba.extend_from_slice(&[r, g, b, a]);
    }
    let png = crate::raster::encode_png(&crate::raster::Image {
        width: w,
        height: h,
        rgba,
    })?;
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    houle_io::atomic::write_atomic(path, &png).map_err(|e| e.to_string())
}

impl eframe::App for SandboxApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }
    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.send(Command::Quit);
    }
}
