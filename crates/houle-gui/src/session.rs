//! The scene behind the running world: where it came from, its current
//! definition (a [`Scenario`] kept in step with the live parameters and the
//! drawn walls), and the conversions world → scenario used to save the
//! state, switch models and rebuild.

use houle_core::probes::Probe;
use houle_core::{ModelKind, ParamSet, ParamValue, Real, Vec2, World};
use houle_scene::scenario::{FluidBlock, ObstacleSpec, ProbeSpec, Scenario};
use houle_scene::{Built, SceneError};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// Where a scene comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSource {
    /// A bundled preset, by name (see [`houle_scene::PRESETS`]).
    Preset(String),
    /// A scenario file on disk.
    File(PathBuf),
}

impl SceneSource {
    /// A preset name or a path: presets win, as with `houle run`.
    pub fn parse(s: &str) -> Self {
        if houle_scene::preset(s).is_some() {
            SceneSource::Preset(s.to_string())
        } else {
            SceneSource::File(PathBuf::from(s))
        }
    }
    /// The argument `houle run` takes for it.
    pub fn arg(&self) -> String {
        match self {
            SceneSource::Preset(n) => n.clone(),
            SceneSource::File(p) => p.display().to_string(),
        }
    }
}

/// The current scene definition next to the world.
#[derive(Clone, Debug)]
pub struct Session {
    /// Where it was loaded from.
    pub source: SceneSource,
    /// The scenario, updated as parameters change and walls are drawn.
    pub scenario: Scenario,
    /// The probes of the scene, as built.
    pub probes: Vec<Probe>,
    /// Parameter values chosen for each model in this session, so that
    /// switching back to a model restores them.
    pub model_params: HashMap<&'static str, ParamSet>,
    /// Obstacle numbers whose wall particles were changed by hand (they are
    /// saved as explicit particles).
    pub modified_bodies: BTreeSet<u16>,
}

/// The `[model]` table for a model and its parameter values.
pub fn model_table(kind: ModelKind, params: &ParamSet) -> toml::Table {
    let mut t = toml::Table::new();
    t.insert("kind".into(), toml::Value::String(kind.name().into()));
    for (d, v) in params.decls().iter().zip(params.values()) {
        let value = match v {
            ParamValue::Real(x) => toml::Value::Float(*x),
            ParamValue::Choice(c) => toml::Value::String((*c).to_string()),
        };
        t.insert(d.key.into(), value);
    }
    t
}

fn v2(p: Vec2) -> [f64; 2] {
    [p.x, p.y]
}

/// Smallest distance between two particles of a scenario file, in
/// particle spacings (the scenario check refuses closer ones: they blow the
/// run up), with a little margin.
pub const SAVE_SEPARATION: Real = 0.5 * 1.01;

/// Whether `p` lies inside an obstacle described by its shape, or within
/// `margin` of its outline (explicit particle obstacles: within `margin` of
/// one of them).
fn in_obstacle(o: &ObstacleSpec, p: Vec2, margin: Real) -> bool {
    use houle_scene::geometry::{naca4_polygon, point_in_polygon, polygon_boundary_distance};
    let v = |a: [f64; 2]| Vec2::new(a[0], a[1]);
    let poly =
        |pts: &[Vec2]| point_in_polygon(p, pts) || polygon_boundary_distance(p, pts) < margin;
    match o {
        ObstacleSpec::Circle { center, radius } => (p - v(*center)).length() < radius + margin,
        ObstacleSpec::Rectangle { min, max } => {
            p.x > min[0] - margin
                && p.x < max[0] + margin
                && p.y > min[1] - margin
                && p.y < max[1] + margin
        }
        ObstacleSpec::Polygon { points } => {
            let pts: Vec<Vec2> = points.iter().map(|q| v(*q)).collect();
            pts.len() >= 3 && poly(&pts)
        }
        ObstacleSpec::Naca {
            code,
            chord,
            leading_edge,
            angle,
        } => naca4_polygon(code, *chord, v(*leading_edge), *angle, 200)
            .map(|pts| poly(&pts))
            .unwrap_or(false),
        ObstacleSpec::Particles { positions } => positions
            .iter()
            .any(|q| (p - v(*q)).length_squared() < margin * margin),
    }
}

/// The fluid particles a scenario file can hold, in id order: a particle
/// closer than [`SAVE_SEPARATION`]·dx to an earlier one or to a wall
/// particle is left out (the seed models can stack particles in a corner),
/// as is one inside an obstacle hidden while a model without wall particles
/// ran; positions are kept a hair inside the tank walls. Returns the
/// indices, positions, and how many were left out.
fn savable(w: &World, sc: &Scenario) -> (Vec<usize>, Vec<Vec2>, usize) {
    let s = &w.state;
    let f = &s.fluid;
    let dx = s.dx;
    let d = SAVE_SEPARATION * dx;
    let d2 = d * d;
    let dom = &s.domain;
    let cell = |p: Vec2| ((p.x / d).floor() as i64, (p.y / d).floor() as i64);
    let mut hash: HashMap<(i64, i64), Vec<Vec2>> = HashMap::new();
    let near = |hash: &HashMap<(i64, i64), Vec<Vec2>>, p: Vec2| {
        let (cx, cy) = cell(p);
        (cx - 1..=cx + 1).any(|i| {
            (cy - 1..=cy + 1).any(|j| {
                hash.get(&(i, j)).is_some_and(|v| {
                    v.iter()
                        .any(|q| w.state.grid.delta(p, *q).length_squared() < d2)
                })
            })
        })
    };
    let mut walls: HashMap<(i64, i64), Vec<Vec2>> = HashMap::new();
    for &q in &s.boundary.x {
        walls.entry(cell(q)).or_default().push(q);
    }
    let hidden: Vec<&ObstacleSpec> = if w.model.kind().uses_wall_particles() {
        vec![]
    } else {
        sc.obstacle.iter().collect()
    };
    let inset = 0.01 * dx;
    let mut order: Vec<usize> = (0..f.len()).collect();
    order.sort_by_key(|&i| f.id[i]);
    let (mut kept, mut pos, mut dropped) = (vec![], vec![], 0);
    for i in order {
        let mut p = f.x[i];
        if !dom.periodic_x {
            p.x = p.x.clamp(dom.min.x + inset, dom.max.x - inset);
        }
        p.y = p.y.max(dom.min.y + inset);
        if dom.closed_top {
            p.y = p.y.min(dom.max.y - inset);
        }
        let bad = !p.is_finite()
            || near(&hash, p)
            || near(&walls, p)
            || hidden.iter().any(|o| in_obstacle(o, p, d));
        if bad {
            dropped += 1;
            continue;
        }
        hash.entry(cell(p)).or_default().push(p);
        kept.push(i);
        pos.push(p);
    }
    (kept, pos, dropped)
}

impl Session {
    /// Load a scene: a preset or a file, with `--set` style overrides.
    pub fn load(source: SceneSource, overrides: &[String]) -> Result<(Session, Built), SceneError> {
        let built = houle_scene::load(&source.arg(), overrides)?;
        let session = Session {
            source,
            scenario: built.scenario.clone(),
            probes: built.probes.clone(),
            model_params: HashMap::new(),
            modified_bodies: BTreeSet::new(),
        };
        Ok((session, built))
    }

    /// Name used in errors for this scene.
    pub fn file_label(&self) -> String {
        match &self.source {
            SceneSource::Preset(n) => format!("preset {n}"),
            SceneSource::File(p) => p.display().to_string(),
        }
    }

    /// The scene's short name (`[scene] name`).
    pub fn name(&self) -> &str {
        &self.scenario.scene.name
    }

    /// The scenario as the given model can build it: models without wall
    /// particles get no obstacles (and no force probes).
    pub fn for_model(&self, kind: ModelKind, scenario: &Scenario) -> Scenario {
        let mut sc = scenario.clone();
        if !kind.uses_wall_particles() {
            sc.obstacle.clear();
            sc.probe.retain(|p| !matches!(p, ProbeSpec::Force { .. }));
        }
        sc
    }

    /// Build the scene from its definition (fluid as in the file): reset.
    pub fn build(&self) -> Result<Built, SceneError> {
        let kind = self.kind()?;
        self.for_model(kind, &self.scenario)
            .build(&self.file_label())
    }

    /// The model kind of the definition.
    pub fn kind(&self) -> Result<ModelKind, SceneError> {
        houle_scene::build::model_params(&self.file_label(), &self.scenario.model).map(|(k, _)| k)
    }

    /// Record the running model and its parameters in the definition.
    pub fn set_model(&mut self, kind: ModelKind, params: &ParamSet) {
        self.scenario.model = model_table(kind, params);
        self.model_params.insert(kind.name(), params.clone());
    }

    /// Record the live physical parameters (c0, ν, gravity) of a world.
    pub fn sync_physics(&mut self, w: &World) {
        let s = &w.state;
        self.scenario.material.c0 = Some(s.material.c0);
        self.scenario.material.nu = s.material.nu;
        self.scenario.physics.gravity = v2(s.forcing.gravity);
        self.set_model(w.model.kind(), w.model.params());
    }

    /// Bring the obstacle list in step with the world's wall particles after
    /// walls were drawn or erased: obstacles left untouched keep their
    /// description, changed or new ones become explicit particles, emptied
    /// ones are dropped and the later ones renumbered (in the world too);
    /// force probes follow their obstacle or are dropped with it.
    pub fn sync_obstacles(&mut self, w: &mut World) {
        if !w.model.kind().uses_wall_particles() {
            return;
        }
        let b = &w.state.boundary;
        let max_body = b.body.iter().copied().max().unwrap_or(0);
        let n_spec = self.scenario.obstacle.len() as u16;
        let mut new_specs = Vec::new();
        let mut renumber: HashMap<u16, u16> = HashMap::new();
        for body in 1..=max_body.max(n_spec) {
            let pts: Vec<[f64; 2]> = (0..b.len())
                .filter(|&k| b.body[k] == body)
                .map(|k| v2(b.x[k]))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let spec = if body <= n_spec && !self.modified_bodies.contains(&body) {
                self.scenario.obstacle[body as usize - 1].clone()
            } else {
                ObstacleSpec::Particles { positions: pts }
            };
            new_specs.push(spec);
            renumber.insert(body, new_specs.len() as u16);
        }
        for body in w.state.boundary.body.iter_mut() {
            if *body != 0 {
                *body = renumber.get(body).copied().unwrap_or(*body);
            }
        }
        self.modified_bodies = self
            .modified_bodies
            .iter()
            .filter_map(|b| renumber.get(b).copied())
            .collect();
        self.scenario.probe.retain_mut(|p| match p {
            ProbeSpec::Force { obstacle, .. } => match renumber.get(&(*obstacle as u16)) {
                Some(n) => {
                    *obstacle = *n as usize;
                    true
                }
                None => false,
            },
            _ => true,
        });
        self.scenario.obstacle = new_specs;
    }

    /// The current state as a scenario file that `houle run` accepts: the
    /// definition with the model and parameters in use, the speed of sound
    /// written out, and the fluid as explicit particles (positions,
    /// velocities, densities). Distance probes follow their particles (or
    /// are dropped when one has left). Time restarts at 0.
    pub fn snapshot(&self, w: &World) -> Scenario {
        self.snapshot_counted(w).0
    }

    /// [`Session::snapshot`], and how many particles were left out (too
    /// close to another or to a wall to be written).
    pub fn snapshot_counted(&self, w: &World) -> (Scenario, usize) {
        let mut sc = self.scenario.clone();
        let s = &w.state;
        sc.model = model_table(w.model.kind(), w.model.params());
        sc.material.c0 = Some(s.material.c0);
        sc.material.nu = s.material.nu;
        sc.physics.gravity = v2(s.forcing.gravity);
        let f = &s.fluid;
        // in id order, so that ids (creation order) survive when nothing
        // was added or removed
        let (order, pos, dropped) = savable(w, &sc);
        let new_id: HashMap<u32, u32> = order
            .iter()
            .enumerate()
            .map(|(k, &i)| (f.id[i], k as u32))
            .collect();
        sc.fluid = vec![FluidBlock::Particles {
            positions: pos.iter().map(|p| v2(*p)).collect(),
            velocities: order.iter().map(|&i| v2(f.v[i])).collect(),
            densities: order.iter().map(|&i| f.rho[i]).collect(),
        }];
        sc.probe.retain_mut(|p| match p {
            ProbeSpec::Distance { a, b, .. } => match (new_id.get(a), new_id.get(b)) {
                (Some(na), Some(nb)) => {
                    *a = *na;
                    *b = *nb;
                    true
                }
                _ => false,
            },
            _ => true,
        });
        (sc, dropped)
    }

    /// Rebuild the world from its current state under another model or
    /// changed rebuild-only parameters: the fluid particles are kept (as
    /// in [`Session::snapshot`]) with their dye, the time and the outflow
    /// counters; walls are laid again for the model. Models without wall
    /// particles lose the obstacles (kept in the definition for later).
    pub fn rebuild_from(
        &mut self,
        w: &World,
        kind: ModelKind,
        params: &ParamSet,
    ) -> Result<(Built, usize), SceneError> {
        let (mut sc, dropped) = self.snapshot_counted(w);
        sc.model = model_table(kind, params);
        let sc = self.for_model(kind, &sc);
        let label = format!("{} (rebuilt)", self.file_label());
        let mut built = sc.build(&label)?;
        let s = &w.state;
        let (order, _, _) = savable(w, &self.scenario);
        let nw = &mut built.world.state;
        for k in 0..nw.fluid.len() {
            let old = order[nw.fluid.id[k] as usize];
            nw.fluid.y0[k] = s.fluid.y0[old];
        }
        nw.time = s.time;
        nw.steps = s.steps;
        nw.outflow = s.outflow;
        self.set_model(kind, params);
        self.probes = built.probes.clone();
        Ok((built, dropped))
    }

    /// Parameters to start a model with: those chosen earlier in this
    /// session, else the defaults with the particle radius of the seed
    /// models set to half the spacing (so that springs touch on the lattice).
    pub fn params_for(&self, kind: ModelKind, dx: Real) -> ParamSet {
        if let Some(p) = self.model_params.get(kind.name()) {
            return p.clone();
        }
        let mut p = ParamSet::new(kind.params());
        if matches!(kind, ModelKind::SeedParticle | ModelKind::SeedSpring) {
            let _ = p.set_real("radius", 0.5 * dx);
        }
        p
    }

    /// Write the state as a scenario file (atomically).
    /// Returns how many particles were left out (see [`Session::snapshot_counted`]).
    pub fn save(&self, w: &World, path: &Path) -> Result<usize, String> {
        let (sc, dropped) = self.snapshot_counted(w);
        let text = toml::to_string(&sc).map_err(|e| format!("cannot write the scenario: {e}"))?;
        let header = format!(
            "# Saved by the houle sandbox from {} at t = {:.4} s ({} fluid particles).\n# Run it with: houle run {}\n",
            self.file_label(),
            w.state.time,
            w.state.fluid.len(),
            path.display()
        );
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        houle_io::atomic::write_atomic(path, format!("{header}{text}").as_bytes())
            .map_err(|e| e.to_string())?;
        Ok(dropped)
    }
}
