//! The tank: a rectangle with walls, optional periodic x, openings in the
//! walls through which fluid leaves (and is counted), and the tank's motion.

use crate::{Real, Vec2};

/// What [`Domain::place`] did with a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placed {
    /// Left where it was (wrapped along a periodic x).
    Kept,
    /// Put back inside a tank wall plane.
    Clamped,
    /// Drained through an opening: to be removed.
    Drained,
}

/// A side of the rectangular tank.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// x = min.x
    Left,
    /// x = max.x
    Right,
    /// y = min.y
    Bottom,
    /// y = max.y
    Top,
}

impl Side {
    /// Scenario-file name.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
            Side::Bottom => "bottom",
            Side::Top => "top",
        }
    }
    /// Parse a scenario-file name.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "left" => Some(Side::Left),
            "right" => Some(Side::Right),
            "bottom" => Some(Side::Bottom),
            "top" => Some(Side::Top),
            _ => None,
        }
    }
}

/// How far past a wall plane a particle centre may go, as a fraction of the
/// particle spacing dx, before it counts as having crossed the wall.
///
/// A particle stands for a cell of side dx around its centre and the wall
/// particles sit at −dx/2, −3dx/2, … behind the plane, so the wall surface
/// is defined to within a fraction of dx. A tenth of dx keeps grazing
/// contacts at sharp edges (a slot's corner, where the wall's kernel support
/// is cut) from counting as leaks, while any real penetration (a particle
/// between the wall layers) does.
pub const WALL_TOLERANCE: crate::Real = 0.1;

/// A gap in one wall: fluid that passes through it and goes `sink` metres
/// beyond the wall plane is removed and counted as outflow.
#[derive(Clone, Debug, PartialEq)]
pub struct Opening {
    /// Wall holding the gap.
    pub side: Side,
    /// Start of the gap along the wall (x for bottom/top, y for left/right), m.
    pub from: Real,
    /// End of the gap, m (> from).
    pub to: Real,
    /// Distance beyond the wall plane at which particles are removed, m.
    pub sink: Real,
    /// Half a particle spacing (m): a particle centre this close to the
    /// gap's edge, past the wall plane, is passing through the gap (its
    /// cell overlaps the gap) rather than crossing the wall's corner.
    pub edge: Real,
}

/// The rectangular tank.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    /// Lower-left corner of the fluid region (inner wall surfaces), m.
    pub min: Vec2,
    /// Upper-right corner, m.
    pub max: Vec2,
    /// Whether the top is closed by a wall.
    pub closed_top: bool,
    /// Periodic along x (no left/right walls), period `max.x − min.x`.
    pub periodic_x: bool,
    /// Gaps in the walls.
    pub openings: Vec<Opening>,
    /// Thickness of the wall-particle layers outside the fluid region, m.
    pub wall_thickness: Real,
}

/// Where a particle is with respect to the tank.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// Inside the fluid region (or above an open top).
    Inside,
    /// Inside an opening's channel, not yet at its sink.
    InOpening,
    /// Past an opening's sink: remove and count.
    Drained,
    /// Outside the walls, not through an opening: a leak.
    Escaped,
}

impl Domain {
    /// Periodic length along x, if periodic.
    pub fn period_x(&self) -> Option<Real> {
        self.periodic_x.then_some(self.max.x - self.min.x)
    }

    /// Wrap a position into the periodic range.
    #[inline]
    pub fn wrap(&self, mut x: Vec2) -> Vec2 {
        if self.periodic_x {
            let l = self.max.x - self.min.x;
            x.x = self.min.x + (x.x - self.min.x).rem_euclid(l);
        }
        x
    }

    /// The opening on `side` at wall coordinate `along`, for a particle
    /// `depth` metres beyond the wall plane: past the plane the gap widens
    /// by `edge + depth` on each side (a 45° cone from the corners rounded
    /// by half a particle), since fluid spreads as it leaves.
    fn opening_at(&self, side: Side, along: Real, depth: Real) -> Option<&Opening> {
        let d = depth.max(0.0);
        self.openings.iter().find(|o| {
            let e = if depth > 0.0 { d + o.edge } else { 0.0 };
            o.side == side && along >= o.from - e && along <= o.to + e
        })
    }

    /// Classify a position. `tol` (m) is how far past a wall plane a particle
    /// may be before it counts as escaped.
    pub fn placement(&self, x: Vec2, tol: Real) -> Placement {
        if !x.is_finite() {
            return Placement::Escaped;
        }
        // almost every particle: inside the box, past no side (what the
        // checks below conclude when no depth is positive)
        if x.x >= self.min.x && x.x <= self.max.x && x.y >= self.min.y && x.y <= self.max.y {
            return Placement::Inside;
        }
        let checks = [
            (Side::Left, self.min.x - x.x, x.y, !self.periodic_x),
            (Side::Right, x.x - self.max.x, x.y, !self.periodic_x),
            (Side::Bottom, self.min.y - x.y, x.x, true),
            (Side::Top, x.y - self.max.y, x.x, self.closed_top),
        ];
        let mut out = Placement::Inside;
        for (side, depth, along, walled) in checks {
            if depth <= 0.0 {
                continue;
            }
            if let Some(o) = self.opening_at(side, along, depth) {
                if depth >= o.sink {
                    return Placement::Drained;
                }
                out = Placement::InOpening;
            } else if walled && depth > tol {
                return Placement::Escaped;
            }
        }
        out
    }

    /// One particle of [`crate::world::State::apply_domain`] after a drift:
    /// wrap a periodic x; then, unless the particle drained or is in an
    /// opening, and when `clamp = Some((α_n, α_t))`, put it back at `inset`
    /// (m) from a tank wall plane it came closer to than that, with normal
    /// velocity `α_n·|v_n|` pointing inward and tangential velocity scaled
    /// by `α_t`.
    #[inline]
    pub fn place(
        &self,
        x: &mut Vec2,
        v: &mut Vec2,
        clamp: Option<(Real, Real)>,
        inset: Real,
    ) -> Placed {
        *x = self.wrap(*x);
        let Some((an, at)) = clamp else {
            return if self.placement(*x, 0.0) == Placement::Drained {
                Placed::Drained
            } else {
                Placed::Kept
            };
        };
        match self.placement(*x, 0.0) {
            Placement::Drained => return Placed::Drained,
            Placement::InOpening => return Placed::Kept,
            Placement::Escaped | Placement::Inside => {}
        }
        let lo = self.min + Vec2::splat(inset);
        let hi = self.max - Vec2::splat(inset);
        let mut hit = false;
        if !self.periodic_x {
            if x.x < lo.x && !self.in_outflow(Side::Left, x.y, self.min.x - x.x) {
                x.x = lo.x;
                v.x = an * v.x.abs();
                v.y *= at;
                hit = true;
            } else if x.x > hi.x && !self.in_outflow(Side::Right, x.y, x.x - self.max.x) {
                x.x = hi.x;
                v.x = -an * v.x.abs();
                v.y *= at;
                hit = true;
            }
        }
        if x.y < lo.y && !self.in_outflow(Side::Bottom, x.x, self.min.y - x.y) {
            x.y = lo.y;
            v.y = an * v.y.abs();
            v.x *= at;
            hit = true;
        } else if self.closed_top
            && x.y > hi.y
            && !self.in_outflow(Side::Top, x.x, x.y - self.max.y)
        {
            x.y = hi.y;
            v.y = -an * v.y.abs();
            v.x *= at;
            hit = true;
        }
        if hit { Placed::Clamped } else { Placed::Kept }
    }

    /// Where [`Domain::contact`] with `range` is zero without looking at
    /// the sides one by one.
    #[inline]
    pub fn far_box(&self, range: Real) -> crate::simd::FarBox {
        crate::simd::FarBox {
            min: self.min,
            max: self.max,
            range,
            free_x: self.periodic_x,
            open_top: !self.closed_top,
        }
    }

    /// Contact repulsion of the tank walls at `x`, per unit of strength:
    /// `Σ n·(1 − d/range)²` over the walled sides whose plane is closer than
    /// `range` (d the distance from the plane into the fluid, negative past
    /// it, taken ≥ −range), `n` the inward normal; none where the particle
    /// is in an opening or its outflow cone. Zero for every particle farther
    /// than `range` from the walls.
    #[inline]
    pub fn contact(&self, x: Vec2, range: Real) -> Vec2 {
        // nearly every particle: at least `range` from every walled plane
        if self.far_box(range).far(x) {
            return Vec2::ZERO;
        }
        let sides = [
            (Side::Left, x.x - self.min.x, x.y, Vec2::X, !self.periodic_x),
            (
                Side::Right,
                self.max.x - x.x,
                x.y,
                -Vec2::X,
                !self.periodic_x,
            ),
            (Side::Bottom, x.y - self.min.y, x.x, Vec2::Y, true),
            (Side::Top, self.max.y - x.y, x.x, -Vec2::Y, self.closed_top),
        ];
        let mut out = Vec2::ZERO;
        for (side, d, along, n, walled) in sides {
            if walled && d < range && !self.in_outflow(side, along, -d) {
                let q = 1.0 - d.max(-range) / range;
                out += n * (q * q);
            }
        }
        out
    }

    /// Whether wall-plane position `along` on `side` is in an opening.
    pub fn is_open(&self, side: Side, along: Real) -> bool {
        self.opening_at(side, along, 0.0).is_some()
    }

    /// Whether a point `depth` metres beyond the wall plane of `side` is in
    /// the outflow cone of an opening.
    pub fn in_outflow(&self, side: Side, along: Real, depth: Real) -> bool {
        self.opening_at(side, along, depth).is_some()
    }
}

/// Prescribed motion of the tank, given as its acceleration `a(t)` along x.
/// The simulation runs in the tank's frame, so the fluid feels `−a(t)`.
#[derive(Clone, Debug, PartialEq)]
pub enum TankMotion {
    /// The tank does not move.
    None,
    /// Displacement `x(t) = A·sin(2πt/T)`.
    Sine {
        /// Amplitude A, m.
        amplitude: Real,
        /// Period T, s.
        period: Real,
    },
    /// A truck moving at `speed` brakes at constant `decel` from `t_start`
    /// until it stops.
    Braking {
        /// Initial speed, m/s.
        speed: Real,
        /// Deceleration, m/s² (> 0).
        decel: Real,
        /// Time braking starts, s.
        t_start: Real,
    },
    /// Acceleration along x tabulated at times `t` (s), linearly
    /// interpolated, held constant outside the table (m/s²).
    Table {
        /// Times, s, increasing.
        t: Vec<Real>,
        /// Accelerations, m/s².
        a: Vec<Real>,
    },
}

impl TankMotion {
    /// Tank acceleration along x at time `t` (m/s²).
    pub fn accel(&self, t: Real) -> Real {
        match self {
            TankMotion::None => 0.0,
            TankMotion::Sine { amplitude, period } => {
                let w = 2.0 * std::f64::consts::PI / period;
                -amplitude * w * w * (w * t).sin()
            }
            TankMotion::Braking {
                speed,
                decel,
                t_start,
            } => {
                if t >= *t_start && t < t_start + speed / decel {
                    -decel
                } else {
                    0.0
                }
            }
            TankMotion::Table { t: ts, a } => {
                if ts.is_empty() {
                    return 0.0;
                }
                if t <= ts[0] {
                    return a[0];
                }
                for k in 1..ts.len() {
                    if t <= ts[k] {
                        let s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                        return a[k - 1] + s * (a[k] - a[k - 1]);
                    }
                }
                a[a.len() - 1]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tank() -> Domain {
        Domain {
            min: Vec2::ZERO,
            max: Vec2::new(2.0, 1.0),
            closed_top: false,
            periodic_x: false,
            openings: vec![Opening {
                side: Side::Bottom,
                from: 0.9,
                to: 1.1,
                sink: 0.1,
                edge: 0.0,
            }],
            wall_thickness: 0.05,
        }
    }

    #[test]
    fn placement_classifies() {
        let d = tank();
        assert_eq!(d.placement(Vec2::new(0.5, 0.5), 0.01), Placement::Inside);
        assert_eq!(d.placement(Vec2::new(0.5, 5.0), 0.01), Placement::Inside);
        assert_eq!(d.placement(Vec2::new(-0.1, 0.5), 0.01), Placement::Escaped);
        assert_eq!(
            d.placement(Vec2::new(1.0, -0.05), 0.01),
            Placement::InOpening
        );
        assert_eq!(d.placement(Vec2::new(1.0, -0.2), 0.01), Placement::Drained);
        assert_eq!(d.placement(Vec2::new(0.5, -0.2), 0.01), Placement::Escaped);
        assert_eq!(
            d.placement(Vec2::new(Real::NAN, 0.5), 0.01),
            Placement::Escaped
        );
    }

    /// Braking: the velocity change integrates to −speed.
    #[test]
    fn braking_stops_the_truck() {
        let m = TankMotion::Braking {
            speed: 10.0,
            decel: 4.0,
            t_start: 0.5,
        };
        let dt = 1e-4;
        let dv: Real = (0..100_000).map(|k| m.accel(k as Real * dt) * dt).sum();
        assert!((dv + 10.0).abs() < 1e-3, "{dv}");
    }

    #[test]
    fn sine_motion_acceleration() {
        let m = TankMotion::Sine {
            amplitude: 0.01,
            period: 1.0,
        };
        let w = 2.0 * std::f64::consts::PI;
        assert!((m.accel(0.25) + 0.01 * w * w).abs() < 1e-12);
    }
}
