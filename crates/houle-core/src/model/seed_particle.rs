//! The seed's part I: independent particles of mass `m` and radius `h` under
//! gravity and linear air drag `−β·v`, advanced by explicit Euler exactly as
//! written,
//!
//! ```text
//! a(t)   = g − (β/m)·v(t)
//! v(t+τ) = v(t) + τ·a(t)
//! r(t+τ) = r(t) + τ·v(t)
//! ```
//!
//! and bouncing off the walls: when `x + h > x_max`, `v ← α·(−v_x, v_y)` and
//! the particle is put back inside (likewise for every wall).

use super::{Model, ModelKind};
use crate::params::{ParamDecl, ParamSet};
use crate::world::{Lap, State};
use crate::{Real, Vec2};

/// Parameters of `seed-particle`.
pub static PARAMS: [ParamDecl; 5] = [
    ParamDecl::real("mass", "kg", 1.0, 1e-6, 1e6, "particle mass m"),
    ParamDecl::real("radius", "m", 0.05, 1e-4, 10.0, "particle radius h"),
    ParamDecl::real(
        "beta",
        "kg/s",
        0.1,
        0.0,
        1e6,
        "linear air drag coefficient β (force −β·v)",
    ),
    ParamDecl::real("alpha", "-", 0.8, 0.0, 1.0, "wall reflection coefficient α"),
    ParamDecl::real("tau", "s", 1e-3, 1e-7, 1.0, "time step τ"),
];

/// Explicit-Euler particles with drag and bouncing walls.
pub struct SeedParticle {
    params: ParamSet,
}

impl SeedParticle {
    /// With parameters from [`PARAMS`].
    pub fn new(params: ParamSet) -> Self {
        SeedParticle { params }
    }
}

impl Model for SeedParticle {
    fn kind(&self) -> ModelKind {
        ModelKind::SeedParticle
    }
    fn params(&self) -> &ParamSet {
        &self.params
    }
    fn params_mut(&mut self) -> &mut ParamSet {
        &mut self.params
    }
    fn radius(&self, _s: &State) -> Real {
        2.0 * self.params.real("radius")
    }
    fn init(&mut self, s: &mut State) {
        let m = self.params.real("mass");
        s.fluid.m.iter_mut().for_each(|mi| *mi = m);
        s.dt = self.params.real("tau");
    }
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real {
        let mut lap = Lap::start();
        let m = self.params.real("mass");
        let beta = self.params.real("beta");
        let tau = self.params.real("tau").min(dt_max);
        let g = s.forcing.total(s.time);
        for i in 0..s.fluid.len() {
            let v = s.fluid.v[i];
            let a: Vec2 = g - v * (beta / m);
            s.fluid.m[i] = m;
            s.fluid.a[i] = a;
            s.fluid.v[i] = v + a * tau;
            s.fluid.x[i] += v * tau;
        }
        super::bounce(s, self.params.real("alpha"), self.params.real("radius"));
        lap.lap(&mut s.timers.integrate);
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::box_state;

    fn world(v0: Vec2, tau: Real, beta: Real) -> crate::World {
        let mut p = ParamSet::new(&PARAMS);
        p.set_real("tau", tau).unwrap();
        p.set_real("beta", beta).unwrap();
        p.set_real("mass", 2.0).unwrap();
        let s = box_state(&[Vec2::new(5.0, 500.0)], &[v0], 10.0, 1000.0, 0.1);
        crate::World::new(s, ModelKind::SeedParticle.build(p))
    }

    /// Free fall with linear drag: v(t) = v∞ + (v0 − v∞)·e^(−βt/m),
    /// v∞ = m·g/β. Explicit Euler is first order, so the error at t = 1 s
    /// must halve with τ (observed order 1 ± 0.1).
    #[test]
    fn free_fall_with_drag_first_order() {
        let (m, beta, g) = (2.0, 0.5, -9.81);
        let vinf = m * g / beta;
        let exact = |t: Real| vinf + (0.0 - vinf) * (-beta * t / m).exp();
        let err = |tau: Real| {
            let mut w = world(Vec2::ZERO, tau, beta);
            w.advance_to(1.0).unwrap();
            (w.state.fluid.v[0].y - exact(1.0)).abs()
        };
        let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
        let o1 = (e1 / e2).log2();
        let o2 = (e2 / e3).log2();
        assert!(
            (o1 - 1.0).abs() < 0.1 && (o2 - 1.0).abs() < 0.1,
            "{o1} {o2}"
        );
        assert!(e3 < 1e-2, "{e3}");
    }

    /// A bounce scales the kinetic energy by α² (no drag, no gravity).
    #[test]
    fn bounce_scales_kinetic_energy() {
        let mut p = ParamSet::new(&PARAMS);
        p.set_real("beta", 0.0).unwrap();
        p.set_real("alpha", 0.7).unwrap();
        let mut s = box_state(
            &[Vec2::new(9.0, 5.0)],
            &[Vec2::new(3.0, 1.0)],
            10.0,
            10.0,
            0.1,
        );
        s.forcing.gravity = Vec2::ZERO;
        let mut w = crate::World::new(s, ModelKind::SeedParticle.build(p));
        let ke = |w: &crate::World| 0.5 * w.state.fluid.v[0].length_squared();
        let k0 = ke(&w);
        // 1 m to the wall at 3 m/s with τ = 1 ms: the bounce happens by t = 0.4 s.
        w.advance_to(0.4).unwrap();
        assert!(w.state.fluid.v[0].x < 0.0);
        assert!((ke(&w) / k0 - 0.49).abs() < 1e-12);
        assert!(w.state.fluid.x[0].x <= 10.0 - 0.05);
    }
}
