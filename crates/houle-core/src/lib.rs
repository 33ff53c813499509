//! houle-core: the physics of houle, a 2D free-surface SPH simulator.
//!
//! A [`World`] is a [`State`] (fluid particles, wall particles, the tank,
//! material, body forces, neighbour grids) and a [`Model`] that advances it.
//! Each call of [`World::step`]:
//!
//! 1. the model integrates one time step. For the default `wcsph` model this
//!    is kick-drift-kick: half-kick velocities and densities with the last
//!    accelerations, drift positions, apply the tank (periodic wrap,
//!    outflow through openings), rebuild the neighbour grid by counting sort
//!    and reorder particles by cell, evaluate the equation of state, the
//!    wall-particle pressures (Adami et al. 2012) and the forces and density
//!    rates, then half-kick again and choose the next time step;
//! 2. the world runs cheap health checks and returns a [`StepError`] when a
//!    value is not finite or a particle has left the tank.
//!
//! Every per-particle pass is a gather over neighbours in a fixed order, so
//! results are bit-identical whatever the number of threads.
//!
//! The seed's teaching models (`seed-particle`, `seed-spring`, `seed-sph`)
//! are models like any other; see [`model`].

pub mod bands;
pub mod domain;
pub mod edit;
pub mod fields;
pub mod kernel;
pub mod model;
pub mod neighbors;
pub mod pairs;
pub mod par;
pub mod params;
pub mod particles;
pub mod probes;
pub mod relax;
pub mod simd;
pub mod world;

/// Floating-point type of the simulation (f64: validation needs it).
pub type Real = f64;
/// 2D vector of [`Real`].
pub type Vec2 = glam::DVec2;

pub use domain::{Domain, Opening, Side, TankMotion};
pub use kernel::{Kernel, KernelKind};
pub use model::{Model, ModelKind};
pub use params::{ParamDecl, ParamKind, ParamSet, ParamValue};
pub use particles::{Boundary, Fluid};
pub use world::{Forcing, Material, State, StepError, World};

#[cfg(test)]
pub(crate) mod testing {
    use super::*;

    /// A `cols × rows` block of fluid at rest (spacing `dx`, from
    /// `(dx/2, dx/2)`) under gravity in the box `[0, w] × [0, h]` of
    /// [`box_state`], on a floor of `layers` rows of `floor` wall
    /// particles below y = 0.
    pub fn block_on_floor(
        (cols, rows): (usize, usize),
        (floor, layers): (usize, usize),
        w: Real,
        h: Real,
        dx: Real,
    ) -> State {
        let mut x = Vec::new();
        for j in 0..rows {
            for i in 0..cols {
                x.push(Vec2::new(
                    0.5 * dx + i as Real * dx,
                    0.5 * dx + j as Real * dx,
                ));
            }
        }
        let v = vec![Vec2::ZERO; x.len()];
        let mut s = box_state(&x, &v, w, h, dx);
        s.forcing.gravity = Vec2::new(0.0, -9.81);
        for l in 0..layers {
            for i in 0..floor {
                let p = Vec2::new(0.5 * dx + i as Real * dx, -0.5 * dx - l as Real * dx);
                s.boundary.push(p, Vec2::ZERO, 1000.0 * dx * dx, 1000.0, 0);
            }
        }
        s
    }

    /// A closed box `[0, w] × [0, h]` without wall particles holding the
    /// given particles, spacing `dx`, water-like material.
    pub fn box_state(x: &[Vec2], v: &[Vec2], w: Real, h: Real, dx: Real) -> State {
        let mut fluid = Fluid::default();
        for (p, u) in x.iter().zip(v) {
            fluid.push(*p, *u, 1000.0 * dx * dx, 1000.0);
        }
        let domain = Domain {
            min: Vec2::ZERO,
            max: Vec2::new(w, h),
            closed_top: true,
            periodic_x: false,
            openings: vec![],
            wall_thickness: 0.0,
        };
        let material = Material {
            rho0: 1000.0,
            c0: 20.0,
            gamma: 7.0,
            nu: 0.0,
            p_background: 0.0,
        };
        State::new(
            fluid,
            Boundary::default(),
            domain,
            material,
            Forcing::default(),
            dx,
            2.0 * dx,
        )
    }
}
