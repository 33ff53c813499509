//! Numerical schemes. Each model owns its parameters and scratch arrays and
//! its step order; the world calls [`Model::step`].
//!
//! | model | what | paper |
//! |---|---|---|
//! | [`seed_particle::SeedParticle`] | independent particles, gravity, linear drag, explicit Euler, bouncing walls | the seed, part I |
//! | [`seed_spring::SeedSpring`] | spring contacts `f = −k(2h − d)·u` | the seed, part II |
//! | [`seed_sph::SeedSph`] | summation-density SPH, cubic spline, Tait EOS, Monaghan viscosity | the seed, part IV; Monaghan 1992 |
//! | [`wcsph::Wcsph`] | δ-SPH weakly compressible, Wendland C2, Adami walls, KDK, adaptive dt | Molteni & Colagrossi 2009, Fourtakas et al. 2019, Adami et al. 2012, Morris et al. 1997 |
//! | [`dfsph::Dfsph`] | divergence-free SPH, incompressible: constant-density and divergence-free solvers, Akinci walls, velocity-CFL dt | Bender & Koschier 2015, 2017; Akinci et al. 2012 |

pub mod dfsph;
pub mod seed_particle;
pub mod seed_sph;
pub mod seed_spring;
pub mod wcsph;

use crate::kernel::Kernel;
use crate::params::{ParamDecl, ParamSet};
use crate::world::State;
use crate::{Real, Vec2};

/// The models a scenario can select.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// The seed's single particle.
    SeedParticle,
    /// The seed's spring cloud.
    SeedSpring,
    /// The seed's SPH.
    SeedSph,
    /// Engineering-grade δ-SPH.
    Wcsph,
    /// Incompressible divergence-free SPH.
    Dfsph,
}

impl ModelKind {
    /// Every model, in the order shown to users.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::SeedParticle,
        ModelKind::SeedSpring,
        ModelKind::SeedSph,
        ModelKind::Wcsph,
        ModelKind::Dfsph,
    ];
    /// Scenario-file name.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::SeedParticle => "seed-particle",
            ModelKind::SeedSpring => "seed-spring",
            ModelKind::SeedSph => "seed-sph",
            ModelKind::Wcsph => "wcsph",
            ModelKind::Dfsph => "dfsph",
        }
    }
    /// Parse a scenario-file name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
    /// One-line description.
    pub fn describe(self) -> &'static str {
        match self {
            ModelKind::SeedParticle => {
                "independent particles: gravity, air drag, explicit Euler, bouncing walls"
            }
            ModelKind::SeedSpring => "particles with spring contacts f = -k(2h - d)u",
            ModelKind::SeedSph => "the seed's SPH: cubic spline, summation density, Tait EOS",
            ModelKind::Wcsph => "weakly compressible delta-SPH with Adami walls (default)",
            ModelKind::Dfsph => {
                "incompressible divergence-free SPH (DFSPH): large time steps, Akinci walls"
            }
        }
    }
    /// The parameter declarations of this model's `[model]` table.
    pub fn params(self) -> &'static [ParamDecl] {
        match self {
            ModelKind::SeedParticle => &seed_particle::PARAMS,
            ModelKind::SeedSpring => &seed_spring::PARAMS,
            ModelKind::SeedSph => &seed_sph::PARAMS,
            ModelKind::Wcsph => &wcsph::PARAMS,
            ModelKind::Dfsph => &dfsph::PARAMS,
        }
    }
    /// Whether the model uses wall particles (else walls reflect particles).
    pub fn uses_wall_particles(self) -> bool {
        matches!(self, ModelKind::Wcsph | ModelKind::Dfsph)
    }
    /// Build the model with the given parameters (from [`ModelKind::params`]).
    pub fn build(self, params: ParamSet) -> Box<dyn Model> {
        match self {
            ModelKind::SeedParticle => Box::new(seed_particle::SeedParticle::new(params)),
            ModelKind::SeedSpring => Box::new(seed_spring::SeedSpring::new(params)),
            ModelKind::SeedSph => Box::new(seed_sph::SeedSph::new(params)),
            ModelKind::Wcsph => Box::new(wcsph::Wcsph::new(params)),
            ModelKind::Dfsph => Box::new(dfsph::Dfsph::new(params)),
        }
    }
}

/// Pressure and viscous force on a body (N per metre of depth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyForce {
    /// Pressure part.
    pub pressure: Vec2,
    /// Viscous part (laminar and artificial).
    pub viscous: Vec2,
}

/// A numerical scheme that advances a [`State`].
pub trait Model: Send {
    /// Which model this is.
    fn kind(&self) -> ModelKind;
    /// Current parameter values.
    fn params(&self) -> &ParamSet;
    /// Mutable parameters; call [`crate::World::reinit`] after changing one
    /// marked `rebuild`.
    fn params_mut(&mut self) -> &mut ParamSet;
    /// Interaction (neighbour-search) radius for this state (m).
    fn radius(&self, s: &State) -> Real;
    /// Prepare for stepping: first force evaluation and time step.
    fn init(&mut self, s: &mut State);
    /// Advance by one time step of at most `dt_max` (s); returns the step.
    /// Does not advance `s.time`: the world does.
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real;
    /// The SPH kernel, for models that have one (used by probes).
    fn kernel(&self, _s: &State) -> Option<Kernel> {
        None
    }
    /// Energy stored in the model's potentials: elastic compression energy
    /// of the fluid, or spring energy (J per metre of depth).
    fn stored_energy(&self, _s: &State) -> Real {
        0.0
    }
    /// Force on boundary body `body` (1-based obstacle index), if the model
    /// has wall particles.
    fn body_force(&self, _s: &State, _body: u16) -> Option<BodyForce> {
        None
    }
    /// State the model keeps between steps beyond its parameters and the
    /// particle arrays (e.g. the next adaptive time step), as numbers, so
    /// that a checkpoint can restore it and a resumed run is bit-identical
    /// to an uninterrupted one. Empty for models that keep none.
    fn internal_state(&self) -> Vec<Real> {
        Vec::new()
    }
    /// Restore what [`Model::internal_state`] returned. Call it after
    /// [`crate::World::new`] (whose first evaluation recomputes it) and
    /// after the particle arrays are restored. Errors when `data` has the
    /// wrong length or a value the model cannot take.
    fn set_internal_state(&mut self, data: &[Real]) -> Result<(), String> {
        if data.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "model `{}` keeps no internal state, got {} values",
                self.kind().name(),
                data.len()
            ))
        }
    }
    /// Range `[lo, hi]` (kg/m³) the fluid densities of a healthy run stay
    /// within; a density outside it stops the run (a health check of
    /// [`crate::World::step`]). `None`: the model's densities are not
    /// checked against ρ0 (summation density at a free surface, models
    /// without a density).
    fn density_range(&self, _s: &State) -> Option<(Real, Real)> {
        None
    }
    /// What most likely drove the densities out of [`Model::density_range`]
    /// and what to change, for the health check's message; `None`: the
    /// generic text (an unstable run, or a speed of sound too small for the
    /// flow).
    fn instability_hint(&self, _s: &State) -> Option<String> {
        None
    }
}

/// Reflective walls of the seed: a particle of radius `radius` that crosses a
/// wall is put back inside and its velocity becomes `α·(−v_n, v_t)`.
pub(crate) fn bounce(s: &mut State, alpha: Real, radius: Real) {
    s.apply_domain(Some((alpha, alpha)), radius);
}
