//! Criterion benches of the engine on the standard dam break (column
//! 1 × 2 m in a 4 × 3 m tank, model `wcsph`), at N ≈ 10k and 100k fluid
//! particles:
//!
//! - `grid_rebuild`: [`Grid::rebuild`] (counting sort) of the fluid grid
//!   on the current positions;
//! - `density_pass`, `force_pass`: the time a [`World::step`] spends in its
//!   density stage (continuity, EOS, wall pressures) and in its force
//!   stage (momentum), read from the world's stage timers
//!   ([`StageTimes`](houle_core::world::StageTimes)) with `iter_custom`, so
//!   the passes run inside real steps on real neighbourhoods;
//! - `full_step`: one [`World::step`].
//!
//! Throughput is reported in particles (elements), so criterion prints
//! particle-steps per second. Threads: the global rayon pool, i.e. all
//! cores; `RAYON_NUM_THREADS=1` for one.
//!
//! `cargo bench --manifest-path bench/Cargo.toml --bench engine`
//! (add a filter such as `-- full_step` to run one group).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use houle_core::World;
use houle_core::world::StageTimes;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// The particle counts benched.
const SIZES: [usize; 2] = [10_000, 100_000];

/// The dam-break world at about `n` fluid particles, a few steps in.
fn world(n: usize) -> World {
    let dx = houle_scene::standard::spacing_for(n);
    let mut w = houle_scene::load("dam-break", &[format!("domain.dx={dx}")])
        .expect("the dam-break preset builds")
        .world;
    for _ in 0..3 {
        w.step(f64::INFINITY).expect("a stable step");
    }
    w
}

/// Time `iters` steps, keeping the seconds one stage took.
fn stage_time(w: &mut World, iters: u64, stage: fn(&StageTimes) -> f64) -> Duration {
    w.state.timers = StageTimes::default();
    for _ in 0..iters {
        w.step(f64::INFINITY).expect("a stable step");
    }
    Duration::from_secs_f64(stage(&w.state.timers))
}

fn benches(c: &mut Criterion) {
    for n in SIZES {
        let mut w = world(n);
        let np = w.state.fluid.len() as u64;

        let mut g = c.benchmark_group("grid_rebuild");
        g.throughput(Throughput::Elements(np));
        let mut grid = w.state.grid.clone();
        let x = w.state.fluid.x.clone();
        g.bench_function(BenchmarkId::from_parameter(np), |b| {
            b.iter(|| {
                grid.rebuild(black_box(&x));
                black_box(grid.order().len())
            })
        });
        g.finish();

        for (name, stage) in [
            (
                "density_pass",
                (|t: &StageTimes| t.density) as fn(&StageTimes) -> f64,
            ),
            ("force_pass", |t: &StageTimes| t.forces),
        ] {
            let mut g = c.benchmark_group(name);
            g.throughput(Throughput::Elements(np));
            g.sample_size(20);
            g.bench_function(BenchmarkId::from_parameter(np), |b| {
                b.iter_custom(|iters| stage_time(&mut w, iters, stage))
            });
            g.finish();
        }

        let mut g = c.benchmark_group("full_step");
        g.throughput(Throughput::Elements(np));
        g.sample_size(20);
        g.bench_function(BenchmarkId::from_parameter(np), |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    black_box(w.step(f64::INFINITY).expect("a stable step"));
                }
                start.elapsed()
            })
        });
        g.finish();
    }
}

criterion_group! {
    name = engine;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    targets = benches
}
criterion_main!(engine);
