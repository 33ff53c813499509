//! The incompressible `dfsph` model on the hydrostatic tank and the dam
//! break (coarse resolutions): rest state, front, determinism and its time
//! step against `wcsph`'s.

use houle_core::probes::{Probe, ProbeKind};
use houle_core::{Real, World};
use houle_scene::{Built, load};

/// The dam break with `dfsph` (a scene file of its own, not a bundled
/// preset).
const DFSPH_SCENE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenes/dam-break-dfsph.toml"
);

fn built(preset: &str, set: &[&str]) -> Built {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    load(preset, &set).unwrap_or_else(|e| panic!("{preset}: {e}"))
}

fn inside(w: &World) -> bool {
    let d = &w.state.domain;
    let tol = houle_core::domain::WALL_TOLERANCE * w.state.dx;
    w.state.fluid.x.iter().all(|p| {
        p.x >= d.min.x - tol && p.x <= d.max.x + tol && p.y >= d.min.y - tol && p.y <= d.max.y + tol
    })
}

fn kinetic(w: &World) -> Real {
    let f = &w.state.fluid;
    (0..f.len())
        .map(|i| 0.5 * f.m[i] * f.v[i].length_squared())
        .sum()
}

/// Water at rest (H = 1 m, H/dx = 20) stays at rest: after 1 s the RMS
/// error of the pressure against ρ0·g·(H − y) is below 2 % of ρ0·g·H
/// (the run gives ~0.6 %; 2 % is one particle spacing of head at this
/// resolution, H/dx = 20, the order of the free-surface layer a summation
/// density leaves unpressurised), the mean compression is at most the
/// solver tolerance (0.1 %, plus 10 % for the last step's residual), the
/// kinetic energy stays below 1e-5 of the potential energy ρ0·g·H²/2·W
/// (4905 J/m: a mean speed of ~1 cm/s), and no particle crosses a wall.
#[test]
fn hydrostatic_tank_stays_at_rest() {
    let mut b = built("hydrostatic", &["model.kind=dfsph", "domain.dx=0.05"]);
    b.world.advance_to(1.0).unwrap();
    let s = &b.world.state;
    let f = &s.fluid;
    let (rho0, g, h) = (1000.0, 9.81, 1.0);
    let se: Real = (0..f.len())
        .map(|i| (f.p[i] - rho0 * g * (h - f.x[i].y)).powi(2))
        .sum();
    let rms = (se / f.len() as Real).sqrt() / (rho0 * g * h);
    assert!(rms < 0.02, "RMS pressure error {rms}");
    let mean_err: Real = f
        .rho
        .iter()
        .map(|r| (r / rho0 - 1.0).max(0.0))
        .sum::<Real>()
        / f.len() as Real;
    assert!(mean_err <= 1.1e-3, "mean compression {mean_err}");
    let ke = kinetic(&b.world);
    assert!(ke < 1e-5 * 0.5 * rho0 * g * h * h, "kinetic energy {ke}");
    assert!(inside(&b.world));
    assert_eq!(s.wall_clamps, 0);
    // the fluid at rest takes the largest step
    assert!((s.dt - 0.005).abs() < 1e-12, "dt {}", s.dt);
}

/// Dam break at H/dx = 40 up to t = 0.4 s (T = 1.8, before the surge
/// reaches the far wall): the front advances monotonically (to within a
/// spacing), ahead of Z = 1.5 at T = 1.8 (Martin & Moyce measured ~2.2,
/// coarse SPH lags a little), never faster than the shallow-water bound of
/// an inviscid dam break, x ≤ a + 2·sqrt(g·H)·t (Ritter 1892: the front
/// speed of an ideal dam break is 2·sqrt(gH)), no particle leaves the tank
/// and none is lost.
#[test]
fn dam_break_front_is_monotone_and_below_the_shallow_water_bound() {
    let mut b = built(DFSPH_SCENE, &["domain.dx=0.05"]);
    let n0 = b.world.state.fluid.len();
    let dx = b.world.state.dx;
    let front = Probe {
        name: "front".into(),
        kind: ProbeKind::Front { band: 2.0 * dx },
    };
    let bound = |t: Real| 1.0 + 2.0 * (9.81 * 2.0 as Real).sqrt() * t + dx;
    let mut last = front.sample(&b.world)[0];
    for k in 1..=20 {
        let t = k as Real * 0.02;
        b.world.advance_to(t).unwrap();
        let z = front.sample(&b.world)[0];
        assert!(z >= last - dx, "front went back at t = {t}: {last} -> {z}");
        assert!(
            z <= bound(t),
            "front {z} ahead of the shallow-water bound at t = {t}"
        );
        assert!(inside(&b.world), "a particle left the tank at t = {t}");
        last = z;
    }
    assert!(last > 1.5, "front at t = 0.4 s: {last}");
    assert_eq!(b.world.state.fluid.len(), n0);
    assert_eq!(b.world.state.wall_clamps, 0);
}

/// Same scenario, 1 and 2 threads: bit-identical particles.
#[test]
fn dfsph_does_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut b = built(DFSPH_SCENE, &["domain.dx=0.05"]);
            for _ in 0..40 {
                b.world.step(Real::INFINITY).unwrap();
            }
            let f = &b.world.state.fluid;
            (
                f.x.clone(),
                f.v.clone(),
                f.rho.clone(),
                f.p.clone(),
                f.id.clone(),
            )
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "results differ between 1 and 2 threads");
}

/// The time step follows the flow speed, not the speed of sound: over the
/// first 0.3 s of the dam break dfsph takes at least 10 times fewer steps
/// than wcsph (c0 = 10·sqrt(2gH) gives wcsph ~0.25·h/(11·u), dfsph takes
/// 0.4·h/u, capped at dt_max).
#[test]
fn dfsph_steps_are_ten_times_longer_than_wcsph_steps() {
    let steps = |preset: &str| {
        let mut b = built(preset, &["domain.dx=0.05"]);
        b.world.advance_to(0.3).unwrap();
        b.world.state.steps
    };
    let (w, d) = (steps("dam-break"), steps(DFSPH_SCENE));
    assert!(w >= 10 * d, "wcsph {w} steps, dfsph {d}");
}

/// A checkpoint of the model's internal state restores a bit-identical
/// continuation (the warm starts; α recomputed from the positions).
#[test]
fn internal_state_round_trip_is_bit_identical() {
    let mut a = built(DFSPH_SCENE, &["domain.dx=0.05"]);
    for _ in 0..10 {
        a.world.step(Real::INFINITY).unwrap();
    }
    let mut b = built(DFSPH_SCENE, &["domain.dx=0.05"]);
    b.world.state = a.world.state.clone();
    b.world
        .model
        .set_internal_state(&a.world.model.internal_state())
        .unwrap();
    for _ in 0..10 {
        a.world.step(Real::INFINITY).unwrap();
        b.world.step(Real::INFINITY).unwrap();
    }
    assert!(a.world.state.fluid.x == b.world.state.fluid.x);
    assert!(a.world.state.fluid.v == b.world.state.fluid.v);
    assert!(b.world.model.set_internal_state(&[2.0, 1.0]).is_err());
}
