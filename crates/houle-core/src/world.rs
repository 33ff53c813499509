//! The simulation state and [`World::step`].
//!
//! One step, whatever the model:
//! 1. the model advances the particles by one time step with its own
//!    integrator and passes (neighbour rebuild, density, forces, …), calling
//!    [`State::apply_domain`] after each drift: periodic wrap, removal of
//!    particles drained through an opening (counted), wall clamping;
//! 2. cheap health checks: any non-finite position, velocity or density, or a
//!    particle outside the walls, stops the run with a [`StepError`] that
//!    names the step, time, particle, field and value.
//!
//! The simulation runs in the tank's frame: a prescribed tank acceleration
//! `a(t)` enters as the fictitious body force `−a(t)`.

use crate::domain::{Domain, Placed, Placement, TankMotion};
use crate::model::Model;
use crate::neighbors::Grid;
use crate::particles::{Boundary, Fluid, PermuteScratch};
use crate::simd::{flat, flat_mut};
use crate::{Real, Vec2, par};
use std::time::Instant;

/// Material constants of the fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Rest density ρ0 (kg/m³). Default 1000.
    pub rho0: Real,
    /// Numerical speed of sound c0 (m/s) of the Tait equation of state.
    pub c0: Real,
    /// Tait exponent γ (-). Default 7.
    pub gamma: Real,
    /// Kinematic viscosity ν (m²/s). Default 0 (artificial viscosity only).
    pub nu: Real,
    /// Background pressure added to the equation of state (Pa). Default 0;
    /// used in flows without a free surface against tensile instability.
    pub p_background: Real,
}

impl Material {
    /// Tait stiffness `B = ρ0·c0²/γ` (Pa).
    #[inline]
    pub fn b(&self) -> Real {
        self.rho0 * self.c0 * self.c0 / self.gamma
    }
    /// Tait equation of state `p = B·((ρ/ρ0)^γ − 1) + p_b` (Pa).
    #[inline]
    pub fn pressure(&self, rho: Real) -> Real {
        let r = rho / self.rho0;
        let rg = if self.gamma == 7.0 {
            r.powi(7)
        } else {
            r.powf(self.gamma)
        };
        self.b() * (rg - 1.0) + self.p_background
    }
    /// Inverse of [`Material::pressure`] (kg/m³).
    #[inline]
    pub fn density(&self, p: Real) -> Real {
        let s = ((p - self.p_background) / self.b() + 1.0).max(1e-6);
        self.rho0 * s.powf(1.0 / self.gamma)
    }
    /// Elastic energy per unit mass, `e(ρ) = ∫_{ρ0}^{ρ} p/ρ'² dρ'` (J/kg):
    /// the work of compression, so that kinetic + potential + `Σ m·e` is the
    /// total energy of the weakly compressible fluid.
    pub fn elastic_energy(&self, rho: Real) -> Real {
        let g = self.gamma;
        let b = self.b();
        let r0 = self.rho0;
        b / r0 * ((rho / r0).powf(g - 1.0) - 1.0) / (g - 1.0)
            + (b - self.p_background) * (1.0 / rho - 1.0 / r0)
    }
}

/// Body forces acting on the fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct Forcing {
    /// Gravity (m/s²). Default (0, −9.81).
    pub gravity: Vec2,
    /// Extra body acceleration, e.g. the driving force of a Poiseuille flow (m/s²).
    pub body: Vec2,
    /// Prescribed tank motion.
    pub motion: TankMotion,
    /// Tank acceleration applied by hand (the sandbox's shake tool), m/s².
    pub shake: Vec2,
}

impl Default for Forcing {
    fn default() -> Self {
        Forcing {
            gravity: Vec2::new(0.0, -9.81),
            body: Vec2::ZERO,
            motion: TankMotion::None,
            shake: Vec2::ZERO,
        }
    }
}

impl Forcing {
    /// Effective gravity in the tank frame at time `t`: `g − a_tank(t)` (m/s²).
    #[inline]
    pub fn g_eff(&self, t: Real) -> Vec2 {
        self.gravity - Vec2::new(self.motion.accel(t), 0.0) - self.shake
    }
    /// Total body acceleration on the fluid: `g_eff + body` (m/s²).
    #[inline]
    pub fn total(&self, t: Real) -> Vec2 {
        self.g_eff(t) + self.body
    }
}

/// Accumulated wall-clock time per stage, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Neighbour-grid rebuild and particle reordering.
    pub neighbors: f64,
    /// Density (summation or wall extrapolation) and equation of state.
    pub density: f64,
    /// Force (and density-rate) pass.
    pub forces: f64,
    /// Integration, domain and health checks.
    pub integrate: f64,
}

impl StageTimes {
    /// Sum of all stages (s).
    pub fn total(&self) -> f64 {
        self.neighbors + self.density + self.forces + self.integrate
    }
}

/// A stopwatch that adds into one [`StageTimes`] field.
pub(crate) struct Lap(Instant);
impl Lap {
    pub(crate) fn start() -> Self {
        Lap(Instant::now())
    }
    pub(crate) fn lap(&mut self, into: &mut f64) {
        let now = Instant::now();
        *into += (now - self.0).as_secs_f64();
        self.0 = now;
    }
    /// The time since the last lap, `frac` of it into `a` and the rest
    /// into `b` (a pass that does two stages' work at once).
    pub(crate) fn lap_split(&mut self, a: &mut f64, b: &mut f64, frac: f64) {
        let now = Instant::now();
        let t = (now - self.0).as_secs_f64();
        *a += t * frac;
        *b += t * (1.0 - frac);
        self.0 = now;
    }
}

/// Particles removed through openings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outflow {
    /// Number removed so far.
    pub count: u64,
    /// Mass removed so far (kg per metre of depth).
    pub mass: Real,
}

/// Why a step was refused: the run has gone unstable.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unstable at step {step}, t = {time:.6} s: particle {particle} {field} = {value}")]
pub struct StepError {
    /// Step number.
    pub step: u64,
    /// Simulated time (s).
    pub time: Real,
    /// Particle id.
    pub particle: u32,
    /// Which field went bad ("position", "velocity", "density", "escaped").
    pub field: &'static str,
    /// The offending value, as text.
    pub value: String,
}

/// Particles per block of the health checks ([`State::check`]).
const CHECK_BLOCK: usize = 64;

/// Blocks per task of the health checks.
const CHECK_TASK: usize = 64;

/// Particles per task of [`State::apply_domain`].
const DOMAIN_CHUNK: usize = 512;

crate::simd::multiversion! {
    /// The first block of [`CHECK_BLOCK`] particles from block `from` on
    /// that holds one failing the test without branches of
    /// [`State::check`] (finite velocity, positive finite density, inside
    /// `[lo, hi]`), or the number of blocks; compiled for AVX-512 where
    /// the CPU has it.
    fn first_unfit_block(x: &[Vec2], v: &[Vec2], rho: &[Real], lo: Vec2, hi: Vec2, from: usize) -> usize {
        let blocks = x.chunks(CHECK_BLOCK).zip(v.chunks(CHECK_BLOCK)).zip(rho.chunks(CHECK_BLOCK));
        for (b, ((xs, vs), rs)) in blocks.enumerate().skip(from) {
            let fine = xs.iter().zip(vs).zip(rs).fold(true, |ok, ((x, v), &r)| {
                ok & (v.x.abs() < Real::INFINITY)
                    & (v.y.abs() < Real::INFINITY)
                    & (r > 0.0)
                    & (r < Real::INFINITY)
                    & (x.x >= lo.x)
                    & (x.x <= hi.x)
                    & (x.y >= lo.y)
                    & (x.y <= hi.y)
            });
            if !fine {
                return b;
            }
        }
        x.len().div_ceil(CHECK_BLOCK)
    }
}

crate::simd::multiversion! {
    /// `v ← v + half·a`, then `x ← x + dt·v`, component by component, for
    /// a chunk of particles as flat arrays ([`crate::simd::flat`]): the kick
    /// and drift of [`State::kick_drift_domain`], the same operations on
    /// every path, 4 components a vector with AVX2.
    fn kick_drift_flat(x: &mut [Real], v: &mut [Real], a: &[Real], half: Real, dt: Real) -> () {
        for ((x, v), a) in x.iter_mut().zip(v.iter_mut()).zip(a) {
            *v += *a * half;
            *x += *v * dt;
        }
    }
}

/// Everything but the model: particles, domain, forcing, grids, counters.
#[derive(Clone, Debug)]
pub struct State {
    /// Fluid particles (reordered by cell as the run goes).
    pub fluid: Fluid,
    /// Wall and obstacle particles.
    pub boundary: Boundary,
    /// The tank.
    pub domain: Domain,
    /// Fluid constants.
    pub material: Material,
    /// Body forces.
    pub forcing: Forcing,
    /// Initial particle spacing dx (m).
    pub dx: Real,
    /// Simulated time (s).
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Last time step (s).
    pub dt: Real,
    /// Outflow through openings.
    pub outflow: Outflow,
    /// Times fluid particles were put back at a tank wall plane.
    pub wall_clamps: u64,
    /// Wall-clock time per stage.
    pub timers: StageTimes,
    /// Neighbour grid over the fluid.
    pub grid: Grid,
    /// Neighbour grid over the boundary particles (static).
    pub bgrid: Grid,
    permute: PermuteScratch,
    keep: Vec<bool>,
    /// Per chunk of [`State::apply_domain`]: (a particle drained, clamps).
    domain_chunks: Vec<(bool, u64)>,
}

impl State {
    /// Assemble a state. Grids are sized for a search radius `radius` (m).
    pub fn new(
        fluid: Fluid,
        boundary: Boundary,
        domain: Domain,
        material: Material,
        forcing: Forcing,
        dx: Real,
        radius: Real,
    ) -> Self {
        let (gmin, gmax) = Self::grid_box(&domain, radius);
        let grid = Grid::new(gmin, gmax, radius, domain.period_x());
        let bgrid = grid.clone();
        // the scene builders push particles one by one: drop the spare
        // capacity (up to as much again) that this leaves (the boundary is
        // reallocated at its length when sorted)
        let mut fluid = fluid;
        fluid.shrink_to_fit();
        let mut s = State {
            fluid,
            boundary,
            domain,
            material,
            forcing,
            dx,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            outflow: Outflow::default(),
            wall_clamps: 0,
            timers: StageTimes::default(),
            grid,
            bgrid,
            permute: PermuteScratch::default(),
            keep: Vec::new(),
            domain_chunks: Vec::new(),
        };
        s.set_radius(radius);
        s
    }

    fn grid_box(domain: &Domain, radius: Real) -> (Vec2, Vec2) {
        let m = domain.wall_thickness + radius;
        let mut gmin = domain.min - Vec2::splat(m);
        let mut gmax = domain.max + Vec2::splat(m);
        if domain.periodic_x {
            gmin.x = domain.min.x;
            gmax.x = domain.max.x;
        }
        (gmin, gmax)
    }

    /// Resize both grids for a new search radius (m) and sort the boundary.
    pub fn set_radius(&mut self, radius: Real) {
        let (gmin, gmax) = Self::grid_box(&self.domain, radius);
        self.grid = Grid::new(gmin, gmax, radius, self.domain.period_x());
        self.bgrid = self.grid.clone();
        self.bgrid.rebuild(&self.boundary.x);
        let order = self.bgrid.order().to_vec();
        self.boundary.permute(&order);
        self.bgrid.mark_sorted();
        // (most fluid particles have no wall near: their wall searches
        // then end at once)
        self.bgrid.mark_near();
        self.grid.rebuild(&self.fluid.x);
    }

    /// Rebuild the fluid grid and reorder the fluid arrays by cell.
    pub fn rebuild_fluid_grid(&mut self) {
        self.rebuild_fluid_grid_kept(true);
    }

    /// [`State::rebuild_fluid_grid`], reordering `a`, `drho` and `p` only
    /// with `derived` ([`Fluid::permute_kept`]): for a step that writes
    /// them for every particle before it reads them.
    pub fn rebuild_fluid_grid_kept(&mut self, derived: bool) {
        self.grid.rebuild(&self.fluid.x);
        let Self {
            grid,
            fluid,
            permute,
            ..
        } = self;
        fluid.permute_kept(grid.order(), permute, derived);
        grid.mark_sorted();
    }

    /// Apply the domain after a drift: wrap periodic x, remove particles that
    /// drained through an opening, and (when `clamp = Some((α_n, α_t))`) put
    /// particles closer than `inset` (m) to a tank wall plane back at that
    /// distance, with normal velocity `α_n·|v_n|` pointing inward and
    /// tangential velocity scaled by `α_t`. The seed's bounce is
    /// `(α, α)` with `inset` = the particle radius; the safety net of the
    /// wall-particle model is `(0, 1)` with a negative `inset`
    /// (−[`WALL_TOLERANCE`](crate::domain::WALL_TOLERANCE)·dx: only
    /// particles that went that far past a wall plane are put back).
    pub fn apply_domain(&mut self, clamp: Option<(Real, Real)>, inset: Real) {
        self.place_fluid(clamp, inset, None);
    }

    /// A kick and a drift, `v ← v + half·a` then `x ← x + dt·v` for every
    /// fluid particle, and then [`State::apply_domain`]: one pass over the
    /// particles instead of two (the same operations on each).
    pub fn kick_drift_domain(
        &mut self,
        half: Real,
        dt: Real,
        clamp: Option<(Real, Real)>,
        inset: Real,
    ) {
        self.place_fluid(clamp, inset, Some((half, dt)));
    }

    /// [`State::apply_domain`], each particle first kicked and drifted
    /// where `kick_drift = Some((half, dt))`.
    fn place_fluid(
        &mut self,
        clamp: Option<(Real, Real)>,
        inset: Real,
        kick_drift: Option<(Real, Real)>,
    ) {
        // (every flag is written below: sized, not cleared)
        self.keep.resize(self.fluid.len(), true);
        let Self {
            domain: d,
            fluid,
            keep,
            domain_chunks,
            ..
        } = self;
        let Fluid { x, v, a, .. } = fluid;
        let a = &*a;
        // The box in which `place` changes nothing (no wrap, no opening, no
        // clamp): inside the tank, and at least `inset` from its planes.
        let (lo, hi) = if clamp.is_some() && inset > 0.0 {
            (d.min + Vec2::splat(inset), d.max - Vec2::splat(inset))
        } else {
            (d.min, d.max)
        };
        let untouched = !d.periodic_x;
        // Each particle on its own, in parallel; a chunk returns whether a
        // particle drained and how many were clamped (a count: the same
        // for any split).
        par::map_chunks3(x, v, keep, DOMAIN_CHUNK, domain_chunks, |c, xs, vs, ks| {
            let (mut drained, mut clamps) = (false, 0);
            if let Some((half, dt)) = kick_drift {
                let a = &a[c * DOMAIN_CHUNK..][..xs.len()];
                kick_drift_flat(flat_mut(xs), flat_mut(vs), flat(a), half, dt);
            }
            // almost every chunk: all inside that box (a test without
            // branches; NaN fails it), so every particle is kept as it is
            let inside = |ok: bool, x: &Vec2| {
                ok & (x.x >= lo.x) & (x.x <= hi.x) & (x.y >= lo.y) & (x.y <= hi.y)
            };
            if untouched && xs.iter().fold(true, inside) {
                ks.fill(true);
                return (false, 0);
            }
            for ((x, v), k) in xs.iter_mut().zip(vs.iter_mut()).zip(ks.iter_mut()) {
                let placed = d.place(x, v, clamp, inset);
                *k = placed != Placed::Drained;
                drained |= !*k;
                clamps += u64::from(placed == Placed::Clamped);
            }
            (drained, clamps)
        });
        let mut drained = false;
        for &(dr, c) in domain_chunks.iter() {
            drained |= dr;
            self.wall_clamps += c;
        }
        if drained {
            // in index order, whatever the threads
            for (k, &m) in self.keep.iter().zip(&self.fluid.m) {
                if !k {
                    self.outflow.count += 1;
                    self.outflow.mass += m;
                }
            }
            self.fluid.retain(&self.keep);
        }
    }

    /// Health check: first non-finite field or escaped particle.
    pub fn check(&self) -> Result<(), StepError> {
        let tol = self.domain.wall_thickness.max(self.dx);
        let f = &self.fluid;
        let (lo, hi) = (self.domain.min, self.domain.max);
        // Almost every particle passes a test without branches (finite
        // velocity, positive finite density, inside the box, hence finite
        // and not escaped) that the compiler vectorises; only the blocks
        // holding one that does not are checked particle by particle, in
        // order, so the first bad particle is the one a plain loop finds.
        let n = f.len();
        let blocks = n.div_ceil(CHECK_BLOCK);
        // from block `from` on, in tasks of CHECK_TASK blocks in parallel:
        // the first unfit block of the first task that has one
        let first_unfit = |from: usize| {
            let tasks = (blocks - from).div_ceil(CHECK_TASK);
            par::find_first(tasks, |t| {
                let b0 = from + t * CHECK_TASK;
                let b1 = (b0 + CHECK_TASK).min(blocks);
                let (s, e) = (b0 * CHECK_BLOCK, (b1 * CHECK_BLOCK).min(n));
                let b = first_unfit_block(&f.x[s..e], &f.v[s..e], &f.rho[s..e], lo, hi, 0);
                (b < b1 - b0).then_some(b0 + b)
            })
            .unwrap_or(blocks)
        };
        let mut from = 0;
        loop {
            let b = first_unfit(from);
            let start = b * CHECK_BLOCK;
            if start >= n {
                return Ok(());
            }
            self.check_each(start..(start + CHECK_BLOCK).min(n), tol)?;
            from = b + 1;
        }
    }

    /// [`State::check`] of the particles `range`, one by one.
    fn check_each(&self, range: std::ops::Range<usize>, tol: Real) -> Result<(), StepError> {
        let f = &self.fluid;
        for i in range {
            let bad = if !f.x[i].is_finite() {
                Some(("position", format!("{}", f.x[i])))
            } else if !f.v[i].is_finite() {
                Some(("velocity", format!("{}", f.v[i])))
            } else if !f.rho[i].is_finite() || f.rho[i] <= 0.0 {
                Some(("density", format!("{}", f.rho[i])))
            } else if self.domain.placement(f.x[i], tol) == Placement::Escaped {
                Some(("escaped", format!("position {}", f.x[i])))
            } else {
                None
            };
            if let Some((field, value)) = bad {
                return Err(StepError {
                    step: self.steps,
                    time: self.time,
                    particle: f.id[i],
                    field,
                    value,
                });
            }
        }
        Ok(())
    }
}

impl State {
    /// Health check: the first fluid density outside `range = Some((lo,
    /// hi))` (kg/m³), from [`Model::density_range`]; `None` checks nothing.
    /// The message ends with `hint` ([`Model::instability_hint`]) where
    /// given, else with the generic causes.
    pub fn check_density(
        &self,
        range: Option<(Real, Real)>,
        hint: Option<String>,
    ) -> Result<(), StepError> {
        let Some((lo, hi)) = range else {
            return Ok(());
        };
        let f = &self.fluid;
        // whole blocks without branches first, as in `check`, in tasks
        // of CHECK_TASK blocks in parallel (the first bad one in order)
        let inside = |r: &[Real]| r.iter().fold(true, |ok, &r| ok & (r >= lo) & (r <= hi));
        let task = CHECK_BLOCK * CHECK_TASK;
        let bad = par::find_first(f.rho.len().div_ceil(task), |t| {
            let rs = &f.rho[t * task..((t + 1) * task).min(f.rho.len())];
            rs.chunks(CHECK_BLOCK).enumerate().find_map(|(b, rs)| {
                if inside(rs) {
                    return None;
                }
                let k = rs.iter().position(|&r| !(r >= lo && r <= hi))?;
                Some(t * task + b * CHECK_BLOCK + k)
            })
        });
        match bad {
            None => Ok(()),
            Some(i) => Err(StepError {
                step: self.steps,
                time: self.time,
                particle: f.id[i],
                field: "density",
                value: format!(
                    "{} kg/m³, outside [{lo}, {hi}] (rho0 = {}: {})",
                    f.rho[i],
                    self.material.rho0,
                    hint.unwrap_or_else(|| format!(
                        "the run is unstable, or c0 = {} m/s is too small for the flow",
                        self.material.c0
                    ))
                ),
            }),
        }
    }
}

/// A state and the model that advances it.
pub struct World {
    /// Particles, domain and counters.
    pub state: State,
    /// The numerical scheme.
    pub model: Box<dyn Model>,
}

impl World {
    /// Pair a state with a model and initialise the model (first force
    /// evaluation, grids sized for the model's interaction radius).
    pub fn new(mut state: State, mut model: Box<dyn Model>) -> Self {
        state.set_radius(model.radius(&state));
        model.init(&mut state);
        World { state, model }
    }

    /// Replace the model (keeps the particles) and initialise it.
    pub fn set_model(&mut self, mut model: Box<dyn Model>) {
        self.state.set_radius(model.radius(&self.state));
        model.init(&mut self.state);
        self.model = model;
    }

    /// Re-initialise the model after parameters or particles changed.
    pub fn reinit(&mut self) {
        let r = self.model.radius(&self.state);
        self.state.set_radius(r);
        self.model.init(&mut self.state);
    }

    /// Advance by one step of at most `dt_max` seconds; returns the step taken.
    pub fn step(&mut self, dt_max: Real) -> Result<Real, StepError> {
        let (model, state) = (&mut self.model, &mut self.state);
        // (the checks inside keep_busy too: they run in parallel)
        par::keep_busy(|| {
            let dt = model.step(state, dt_max);
            state.dt = dt;
            state.time += dt;
            state.steps += 1;
            let mut lap = Lap::start();
            let range = model.density_range(state);
            let r = state.check().and_then(|()| {
                // (the hint only once a check has failed: it may cost a pass)
                state.check_density(range, None).or_else(|_| {
                    let hint = model.instability_hint(state);
                    state.check_density(range, hint)
                })
            });
            lap.lap(&mut state.timers.integrate);
            r.map(|_| dt)
        })
    }

    /// Step until the simulated time reaches `t` (the last step is shortened
    /// to land on it).
    pub fn advance_to(&mut self, t: Real) -> Result<(), StepError> {
        while self.state.time < t - 1e-12 {
            self.step(t - self.state.time)?;
        }
        Ok(())
    }
}
