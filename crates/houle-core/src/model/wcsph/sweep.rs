//! The pair-once continuity pass, the density update and the pair-once
//! momentum pass in one sweep over bands of cell rows ([`crate::bands`]):
//! the momentum call of a row takes the neighbour lists (and kernel
//! gradient factors) its continuity call sifted a few rows earlier
//! instead of sifting them again. The calls, and so every sum, are those
//! of the two passes apart, in the same order: the results are the same
//! byte for byte.

use super::{PassCtx, Wcsph, continuity_at, continuity_row, momentum_row, update_density};
use crate::bands::{self, Op};
use crate::neighbors::{ForwardCell, NeighborList};
use crate::world::State;
use crate::{Real, Vec2, par, simd};
use std::cell::RefCell;
use std::time::Instant;

/// The neighbour blocks of one row's particles as its continuity call
/// sifted them (their indices less the row's first, 4 to a
/// [`simd::Quad`]; `x_ij`, r² and ∂W/∂r / r are computed again from the
/// positions, the same operations as the sift's and the continuity
/// call's), for its momentum call.
#[derive(Default)]
pub(super) struct RowLists {
    /// The row whose lists the slot holds.
    row: Option<usize>,
    /// The sweep that kept them ([`SWEEPS`]).
    sweep: u64,
    /// Particle and entry count of each block, in call order.
    blocks: Vec<(u32, u32)>,
    /// The row's first particle, the base of the quads' offsets (a row's
    /// forward neighbours lie in it and the next row: [`worth_it`] keeps
    /// two rows within `u16::MAX` particles).
    base: usize,
    /// Quads in use.
    used: usize,
    /// The quads.
    quads: Vec<simd::Quad>,
}

impl RowLists {
    fn start(&mut self, row: usize, base: usize, sweep: u64) {
        self.row = Some(row);
        self.sweep = sweep;
        self.base = base;
        self.blocks.clear();
        self.used = 0;
    }

    /// Keep particle `i`'s block `nb` (its indices; `(lo, hi)` its
    /// [`simd::span`]).
    #[inline(always)]
    pub(super) fn push(&mut self, i: usize, nb: &NeighborList, (lo, hi): (u32, u32)) {
        let (n, at) = (nb.len, self.used);
        let g = n.div_ceil(4);
        if self.quads.len() < at + g {
            // grow to what is needed and a little more (kept from step to
            // step: no allocation once warm)
            self.quads.reserve_exact(at + g + 32 - self.quads.len());
            self.quads.resize(at + g + 32, simd::Quad::default());
        }
        // (i and n below 2^32: the positions are fewer than 2^30)
        self.blocks.push((i as u32, n as u32));
        // the quads a few particles ahead, owned before they are written
        let ahead = (at + simd::KEPT_PREFETCH_QUADS).min(self.quads.len());
        let end = (ahead + 2).min(self.quads.len());
        simd::prefetch_write(&mut self.quads[ahead..end]);
        // the offsets from the base, checked to fit by the block's span;
        // the lanes past the last entry are set below
        let base = self.base as u32;
        assert!(
            n == 0 || (lo >= base && hi - base <= u16::MAX as u32),
            "a neighbour not within u16::MAX of {base}"
        );
        for (k, dst) in self.quads[at..at + g].iter_mut().enumerate() {
            let e = 4 * k;
            for l in 0..4 {
                dst.j[l] = nb.j[e + l].wrapping_sub(base) as u16;
            }
        }
        if !n.is_multiple_of(4) {
            // the lanes past the last entry: one of the block's indices,
            // so that the row's indices can be checked whole (a select a
            // lane: a fill of 1 to 3 lanes compiles to a loop)
            let (last, rem) = (&mut self.quads[at + g - 1].j, n % 4);
            let (lanes, j) = (*last, last[0]);
            *last = std::array::from_fn(|l| if l < rem { lanes[l] } else { j });
        }
        self.used = at + g;
    }

    /// Heap bytes per kept entry (a block's quads padded to 4 entries).
    const ENTRY_BYTES: usize = std::mem::size_of::<simd::Quad>() / 4;
}

thread_local! {
    /// Each thread's ring of 4 rows' lists (slot `row % 4`: a band holds
    /// at most 4 rows' lists at once, tested in [`crate::bands`]).
    static RING: RefCell<[RowLists; 4]> = RefCell::new(Default::default());
    /// Each thread's lists of the first two rows of a band above a seam
    /// (slot `row − band start`), for the seam's chain above.
    static SEAM: RefCell<[RowLists; 2]> = RefCell::new(Default::default());
}

/// Sweeps so far in the process: the lists a slot holds are those of
/// row `r` of this sweep only if the slot says so (a seam's momentum call
/// may run on another thread than the call that kept its row's lists, or
/// find a slot of an earlier sweep).
static SWEEPS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Where an operation keeps (continuity) or finds (momentum) its row's
/// lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lists {
    /// Nowhere: the momentum call sifts the neighbours again.
    None,
    /// The thread's ring; a band's momentum call always finds them there.
    Ring,
    /// The thread's ring, if they are there (a seam's call below it).
    TryRing,
    /// Slot `k` of the thread's [`SEAM`] lists (if they are there, for a
    /// momentum call).
    Seam(usize),
}

/// The [`SEAM`] slot of row `r`, one of the first two above the seam at
/// row `edge`: where the band above keeps its lists and the seam's chain
/// above finds them.
fn above_seam(r: usize, edge: usize) -> Lists {
    debug_assert!((edge..edge + 2).contains(&r));
    Lists::Seam(r - edge)
}

/// Kept entries per particle assumed by [`worth_it`]: the forward half of
/// about 28 neighbours at h = 1.5·dx (12.4 on average in the dam break),
/// rounded up to whole quads of 4 with a margin.
const ENTRIES_PER_PARTICLE: usize = 16;

/// The kept lists may cost at most this many bytes per fluid particle, as
/// [`worth_it`] estimates them (their offsets only, 2 bytes an entry;
/// with the blocks' counts and some slack they take up to about twice
/// that): the step holds 154–189 bytes a particle without them (`houle
/// bench`: 1M to 10k particles), and must stay within 200 (at 10k on 2
/// threads it holds 198 with them, the two seam slots of [`SEAM`]
/// included: the estimate counts the ring's 4 rows, which a sweep of one
/// band fills too). The standard dam break then sweeps from a few
/// thousand particles on 1 or 2 threads.
const LIST_BYTES_PER_PARTICLE: usize = 8;

/// A thread's kept lists must fit in this many bytes. They are read back
/// two rows after they were written, from the second- or third-level
/// cache. Measured in `docs/performance.md`: on an Intel Xeon (2 MB of L2
/// a core) 1M particles' 3.8 MB of lists made the 2-thread step no faster
/// (and no slower); on an AMD EPYC (Zen 3: 512 KB of L2, 32 MB of L3)
/// they made it 8–9 % faster, and 6–14 % at 300k. So they may spill
/// from L2, but not far past a core's share of a typical L3.
const LIST_BYTES_PER_THREAD: usize = 8 << 20;

/// Whether the sweep applies ([`applies`]) and pays: each thread keeps 4
/// rows' lists, which must cost at most [`LIST_BYTES_PER_PARTICLE`] (a
/// small problem has few, long rows) and fit [`LIST_BYTES_PER_THREAD`]
/// (a large one has long rows too).
pub(super) fn worth_it(s: &State) -> bool {
    let g = &s.grid;
    if !applies(s) || g.rows() < 2 * bands::MIN_BAND {
        return false;
    }
    let widest = (0..g.rows())
        .map(|r| g.row_start(r + 1) - g.row_start(r))
        .max()
        .unwrap_or(0);
    let per_thread = 4 * widest * ENTRIES_PER_PARTICLE * RowLists::ENTRY_BYTES;
    // a row's neighbours within u16::MAX of its first particle
    2 * widest <= u16::MAX as usize
        && per_thread <= LIST_BYTES_PER_THREAD
        && par::threads() * per_thread <= LIST_BYTES_PER_PARTICLE * s.fluid.len()
}

/// Whether the sweep can run: the pairs once need a sorted grid without a
/// periodic wrap.
pub(super) fn applies(s: &State) -> bool {
    s.grid.forward_ready()
}

/// The arrays a band or a seam writes: the particles of its rows, from
/// particle `base` (the velocities too: a row's particles are kicked once
/// its accelerations are complete, [`Shared::finish`]).
struct Rows<'a> {
    base: usize,
    v: &'a mut [Vec2],
    drho: &'a mut [Real],
    rho: &'a mut [Real],
    p: &'a mut [Real],
    inv_rho: &'a mut [Real],
    a: &'a mut [Vec2],
}

impl<'a> Rows<'a> {
    /// The same rows, borrowed again.
    fn reborrow(&mut self) -> Rows<'_> {
        Rows {
            base: self.base,
            v: &mut *self.v,
            drho: &mut *self.drho,
            rho: &mut *self.rho,
            p: &mut *self.p,
            inv_rho: &mut *self.inv_rho,
            a: &mut *self.a,
        }
    }

    /// Split at particle `at` (global index).
    fn split(self, at: usize) -> (Rows<'a>, Rows<'a>) {
        let k = at - self.base;
        let (v0, v1) = self.v.split_at_mut(k);
        let (d0, d1) = self.drho.split_at_mut(k);
        let (r0, r1) = self.rho.split_at_mut(k);
        let (p0, p1) = self.p.split_at_mut(k);
        let (i0, i1) = self.inv_rho.split_at_mut(k);
        let (a0, a1) = self.a.split_at_mut(k);
        (
            Rows {
                base: self.base,
                v: v0,
                drho: d0,
                rho: r0,
                p: p0,
                inv_rho: i0,
                a: a0,
            },
            Rows {
                base: at,
                v: v1,
                drho: d1,
                rho: r1,
                p: p1,
                inv_rho: i1,
                a: a1,
            },
        )
    }
}

/// What every band reads.
struct Shared<'a> {
    /// The walls' part of the continuity pass (no fluid density; the
    /// velocities come from the band's [`Rows`]).
    walls: PassCtx<'a>,
    /// The coefficients and arrays of the passes (the fluid velocity,
    /// density, pressure and 1/ρ come from the band's [`Rows`]).
    all: PassCtx<'a>,
    /// The kick `v += kick·a` of [`Wcsph::momentum_kick`].
    kick: Option<Real>,
    /// This sweep's number ([`SWEEPS`]).
    sweep: u64,
    near_walls: &'a [bool],
    material: &'a crate::world::Material,
    dt: Real,
    rho_min: Real,
    rows: usize,
}

impl Shared<'_> {
    /// Run `op` on `w` (the rows `op` touches lie in it); `lists`: where a
    /// continuity call keeps its lists, where a momentum call finds them.
    /// The rows a momentum call completes are finished ([`Shared::finish`],
    /// their largest |v|², |a|² into `mx`). Returns the seconds spent, and
    /// whether on the density side.
    fn run(&self, op: Op, w: &mut Rows<'_>, lists: Lists, mx: &mut Maxima) -> (f64, bool) {
        let t0 = Instant::now();
        let grid = self.all.grid;
        let window = |r: usize| {
            (
                grid.row_start(r) - w.base,
                grid.row_start((r + 2).min(self.rows)) - w.base,
            )
        };
        let n = w.rho.len();
        let base = w.base;
        let density = !matches!(op, Op::Momentum(_));
        match op {
            Op::Continuity(r) => {
                let (s, e) = window(r);
                let ctx = PassCtx {
                    base,
                    v: w.v,
                    rho: w.rho,
                    p: &[],
                    m: &self.all.m[base..base + n],
                    inv_rho: w.inv_rho,
                    grad_rho: if self.all.grad_rho.is_empty() {
                        &[]
                    } else {
                        &self.all.grad_rho[base..base + n]
                    },
                    ..self.all
                };
                let out = &mut w.drho[s..e];
                let sweep = self.sweep;
                NeighborList::with(|nb| {
                    ForwardCell::with(|fc| {
                        let mut keep = |slot: &mut RowLists| {
                            slot.start(r, grid.row_start(r), sweep);
                            continuity_row(&ctx, nb, fc, r, out, Some(slot));
                        };
                        match lists {
                            Lists::Ring | Lists::TryRing => {
                                RING.with(|ring| keep(&mut ring.borrow_mut()[r % 4]))
                            }
                            Lists::Seam(k) => SEAM.with(|seam| keep(&mut seam.borrow_mut()[k])),
                            Lists::None => continuity_row(&ctx, nb, fc, r, out, None),
                        }
                    })
                });
            }
            Op::Update(q) => {
                let (s, e) = (grid.row_start(q) - base, grid.row_start(q + 1) - base);
                let walls = PassCtx {
                    base,
                    v: w.v,
                    ..self.walls
                };
                for k in s..e {
                    // (a particle with no wall within reach keeps its
                    // fluid part)
                    let i = base + k;
                    if self.near_walls[i] {
                        let d = w.drho[k];
                        w.drho[k] = NeighborList::with(|nb| continuity_at(&walls, nb, i, d, true));
                    }
                }
                update_density(
                    self.material,
                    self.dt,
                    self.rho_min,
                    &w.drho[s..e],
                    &mut w.rho[s..e],
                    &mut w.p[s..e],
                    &mut w.inv_rho[s..e],
                );
            }
            Op::Momentum(r) => {
                let (s, e) = window(r);
                let ctx = PassCtx {
                    base,
                    v: w.v,
                    rho: w.rho,
                    p: w.p,
                    m: &self.all.m[base..base + n],
                    inv_rho: w.inv_rho,
                    grad_rho: &[],
                    ..self.all
                };
                let out = &mut w.a[s..e];
                let sweep = self.sweep;
                NeighborList::with(|nb| {
                    // the kept lists where this sweep's row r's are there,
                    // else the neighbours sifted again (the same blocks in
                    // the same order: the same sums either way)
                    let mut run = |slot: Option<&RowLists>| match slot {
                        Some(kept) if kept.row == Some(r) && kept.sweep == sweep => {
                            momentum_row_kept(&ctx, nb, kept, r, out)
                        }
                        _ => {
                            assert!(lists != Lists::Ring, "row {r}'s lists were not kept");
                            ForwardCell::with(|fc| momentum_row(&ctx, nb, fc, r, out))
                        }
                    };
                    match lists {
                        Lists::Ring | Lists::TryRing => {
                            RING.with(|ring| run(Some(&ring.borrow()[r % 4])))
                        }
                        Lists::Seam(k) => SEAM.with(|seam| run(Some(&seam.borrow()[k]))),
                        Lists::None => run(None),
                    }
                });
                if let Some(rows) = bands::completes(r, self.rows) {
                    self.finish(rows, w, mx);
                }
            }
        }
        (t0.elapsed().as_secs_f64(), density)
    }

    /// The rows `rows`, whose fluid pairs' accelerations are complete: the
    /// per-particle end of [`Wcsph::momentum_kick`] for each particle with
    /// no wall within reach (the body force and the walls' contact added,
    /// the kick, the largest |v|² and |a|² into `mx`), while its rows are
    /// still in cache; those near a wall wait for the wall pass.
    fn finish(&self, rows: std::ops::Range<usize>, w: &mut Rows<'_>, mx: &mut Maxima) {
        let grid = self.all.grid;
        let (s, e) = (
            grid.row_start(rows.start) - w.base,
            grid.row_start(rows.end) - w.base,
        );
        let g = w.base + s..w.base + e;
        let (x, near) = (&self.all.x[g.clone()], &self.near_walls[g]);
        let all = &self.all;
        let range = all.c.contact_range;
        let end = simd::KickEnd {
            // what `body_at` gives where the contact is zero
            body: all.body + Vec2::ZERO * all.c.contact_accel,
            far: all.domain.far_box(range),
            kick: self.kick,
        };
        let (v2, a2) = simd::finish_kick((x, near), &mut w.a[s..e], &mut w.v[s..e], &end, |x| {
            all.body_at(x)
        });
        mx.add(v2, a2);
    }

    /// Band `[a, b)`: its operations, the lists of the rows whose
    /// momentum call it runs kept. Returns the density and force seconds.
    fn band(&self, a: usize, b: usize, w: &mut Rows<'_>, mx: &mut Maxima) -> (f64, f64) {
        let rows = self.rows;
        // the momentum calls that wait for the seams
        let kept = bands::band_momentum(a, b, rows);
        let in_band = |r: usize| kept.contains(&r);
        let mut t = (0.0, 0.0);
        bands::band_ops(a, b, rows, |op| {
            let lists = match op {
                // (the ring also keeps the last two rows below a seam, for
                // its chain below: no later call of the band overwrites
                // them; the first two above one go to the seam slots)
                Op::Continuity(r) if in_band(r) || (b < rows && r + 3 >= b) => Lists::Ring,
                Op::Continuity(r) if a > 0 && r < a + 2 => above_seam(r, a),
                Op::Momentum(r) if in_band(r) => Lists::Ring,
                _ => Lists::None,
            };
            let (dt, density) = self.run(op, w, lists, mx);
            if density {
                t.0 += dt;
            } else {
                t.1 += dt;
            }
        });
        t
    }

    /// The bands between `bounds[0]` and `bounds[last]` (the rows of `w`),
    /// in parallel; each band's wall time into `times`.
    fn bands(
        &self,
        bounds: &[usize],
        times: &mut [f64],
        w: Rows<'_>,
        mx: &mut Maxima,
    ) -> (f64, f64) {
        if bounds.len() == 2 {
            let mut w = w;
            let t0 = Instant::now();
            let r = self.band(bounds[0], bounds[1], &mut w, mx);
            times[0] = t0.elapsed().as_secs_f64();
            return r;
        }
        let mid = bounds.len() / 2;
        let (lo, hi) = w.split(self.all.grid.row_start(bounds[mid]));
        let (t_lo, t_hi) = times.split_at_mut(mid);
        let (mut x, mut y) = ((0.0, 0.0), (0.0, 0.0));
        let (mut mx_lo, mut mx_hi) = (Maxima::default(), Maxima::default());
        par::join(
            || x = self.bands(&bounds[..=mid], t_lo, lo, &mut mx_lo),
            || y = self.bands(&bounds[mid..], t_hi, hi, &mut mx_hi),
        );
        mx.merge(mx_lo);
        mx.merge(mx_hi);
        (x.0 + y.0, x.1 + y.1)
    }

    /// The seams at `seams` (the rows of `w` hold their rows), in parallel.
    fn seams(&self, seams: &[usize], w: Rows<'_>, mx: &mut Maxima) -> (f64, f64) {
        let grid = self.all.grid;
        match seams.len() {
            0 => (0.0, 0.0),
            1 => {
                let b = seams[0];
                let (r0, r1) = bands::seam_rows(b);
                let (_, rest) = w.split(grid.row_start(r0));
                let (mut w, _) = rest.split(grid.row_start(r1));
                let seam = bands::seam(b);
                let mut t = (0.0, 0.0);
                let add = |t: &mut (f64, f64), (dt, density): (f64, bool)| {
                    if density {
                        t.0 += dt;
                    } else {
                        t.1 += dt;
                    }
                };
                // the head's continuity call keeps the lists of the row
                // across the seam for the last call, on the same thread,
                // in its ring (the bands that used it are done; the slot is
                // not one of the two rows below the seam)
                for op in seam.head {
                    let lists = match op {
                        Op::Continuity(_) => Lists::Ring,
                        _ => Lists::None,
                    };
                    add(&mut t, self.run(op, &mut w, lists, mx));
                }
                // the two chains (rows below b, rows from b) at once
                let (mut lo, mut hi) = w.reborrow().split(grid.row_start(b));
                let (mut x, mut y) = ((0.0, 0.0), (0.0, 0.0));
                let (mut mx_lo, mut mx_hi) = (Maxima::default(), Maxima::default());
                par::join(
                    || {
                        for &op in &seam.below {
                            let lists = match op {
                                Op::Momentum(_) => Lists::TryRing,
                                _ => Lists::None,
                            };
                            add(&mut x, self.run(op, &mut lo, lists, &mut mx_lo));
                        }
                    },
                    || {
                        for &op in &seam.above {
                            let lists = match op {
                                Op::Momentum(r) => above_seam(r, b),
                                _ => Lists::None,
                            };
                            add(&mut y, self.run(op, &mut hi, lists, &mut mx_hi));
                        }
                    },
                );
                mx.merge(mx_lo);
                mx.merge(mx_hi);
                add(&mut t, self.run(seam.last, &mut w, Lists::TryRing, mx));
                (t.0 + x.0 + y.0, t.1 + x.1 + y.1)
            }
            k => {
                let mid = k / 2;
                let (lo, hi) = w.split(grid.row_start(bands::seam_rows(seams[mid]).0));
                let (mut x, mut y) = ((0.0, 0.0), (0.0, 0.0));
                let (mut mx_lo, mut mx_hi) = (Maxima::default(), Maxima::default());
                par::join(
                    || x = self.seams(&seams[..mid], lo, &mut mx_lo),
                    || y = self.seams(&seams[mid..], hi, &mut mx_hi),
                );
                mx.merge(mx_lo);
                mx.merge(mx_hi);
                (x.0 + y.0, x.1 + y.1)
            }
        }
    }
}

simd::multiversion! {
    /// The momentum call of cell row `row` ([`momentum_row`]) on the
    /// lists its continuity call kept.
    fn momentum_row_kept(ctx: &PassCtx<'_>, nb: &mut NeighborList, kept: &RowLists, row: usize, out: &mut [Vec2]) -> () {
        let grid = ctx.grid;
        let base = grid.row_start(row);
        if row.is_multiple_of(2) {
            // the first phase's call is the first to touch its two rows
            out.fill(Vec2::ZERO);
        }
        // the fold of momentum_row over the same blocks, particle by
        // particle (the fields of i as momentum_i gives them)
        let (fl, c) = ctx.momentum_view();
        let lists = simd::KeptRow {
            particles: base..grid.row_start(row + 1),
            blocks: &kept.blocks,
            quads: &kept.quads[..kept.used],
            x: ctx.x,
            kernel: &ctx.c.k,
            base: kept.base as u32,
        };
        simd::momentum_row_kept(&lists, nb, &fl, &c, out, base);
    }
}

impl Wcsph {
    /// The fused sweep: `fluid.drho` (fluid and walls), `fluid.rho`,
    /// `fluid.p`, `inv_rho` updated as [`Wcsph::continuity_update`] does,
    /// and the fluid pairs' accelerations in `fluid.a`; for the particles
    /// with no wall within reach, also the rest of
    /// [`Wcsph::momentum_kick`] (the body force and contact, the kick
    /// `v += kick·a`). Returns the seconds spent on the density side and
    /// on the momentum side (summed over the threads), to share the pass's
    /// time between the two stages, and the largest |v|² and |a|² of the
    /// particles it finished.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn sweep(
        &self,
        s: &mut State,
        t: Real,
        (dt, kick): (Real, Option<Real>),
        rho_min: Real,
        inv_rho: &mut [Real],
        bal: &mut Balance,
    ) -> ((f64, f64), Maxima) {
        let grad_rho = &self.grad_rho;
        let c = self.coeffs(s, t);
        let body = s.forcing.total(t);
        let State {
            fluid,
            boundary,
            grid,
            bgrid,
            domain,
            material,
            ..
        } = s;
        // (the velocities from the bands' rows: they kick them)
        let walls = PassCtx::continuity_walls(
            c,
            (&fluid.x, &[], &fluid.m),
            boundary,
            (grid, bgrid),
            domain,
        );
        let all = PassCtx {
            body,
            grad_rho: if c.renormalised { grad_rho } else { &[] },
            ..walls
        };
        let rows = grid.rows();
        bal.plan(grid);
        let sh = Shared {
            walls,
            all,
            kick,
            sweep: SWEEPS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            near_walls: &self.near_walls,
            material,
            dt,
            rho_min,
            rows,
        };
        let w = Rows {
            base: 0,
            v: &mut fluid.v,
            drho: &mut fluid.drho,
            rho: &mut fluid.rho,
            p: &mut fluid.p,
            inv_rho,
            a: &mut fluid.a,
        };
        // (reborrowed twice: the bands, then the seams)
        let Rows {
            base,
            v,
            drho,
            rho,
            p,
            inv_rho,
            a,
        } = w;
        let first = Rows {
            base,
            v: &mut *v,
            drho: &mut *drho,
            rho: &mut *rho,
            p: &mut *p,
            inv_rho: &mut *inv_rho,
            a: &mut *a,
        };
        let mut mx = Maxima::default();
        let tb = sh.bands(&bal.bounds, &mut bal.times, first, &mut mx);
        let second = Rows {
            base,
            v,
            drho,
            rho,
            p,
            inv_rho,
            a,
        };
        let ts = sh.seams(&bal.bounds[1..bal.bounds.len() - 1], second, &mut mx);
        bal.learn(grid);
        ((tb.0 + ts.0, tb.1 + ts.1), mx)
    }
}

/// The largest |v|² and |a|² of the particles a sweep finished (0 for
/// none). A maximum is the same in any order, so the same whatever the
/// bands.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Maxima {
    pub(super) v2: f64,
    pub(super) a2: f64,
}

impl Maxima {
    #[inline]
    fn add(&mut self, v2: f64, a2: f64) {
        // the maxima of `par::for_each2_max`'s reduction (`f64::max`, which
        // drops a NaN; so do these comparisons), in one instruction each
        if v2 > self.v2 {
            self.v2 = v2;
        }
        if a2 > self.a2 {
            self.a2 = a2;
        }
    }

    fn merge(&mut self, o: Maxima) {
        self.add(o.v2, o.a2);
    }
}

/// Where the sweep cuts the rows into bands: each row's cost per particle,
/// learned from the bands' wall times, so that the bands take about equal
/// times (the rows near the floor cost more: the walls' part). Any cut
/// gives the same results; this one only keeps the threads busy.
#[derive(Default)]
pub(super) struct Balance {
    /// Seconds per particle of each row (smoothed), once learned.
    cost: Vec<f64>,
    learned: bool,
    /// Scratch: the cumulative cost of rows `0..r`.
    cum: Vec<f64>,
    bounds: Vec<usize>,
    times: Vec<f64>,
    /// About how many bands to cut.
    pub(super) want: usize,
    /// The most bands a sweep has had (for the tests).
    pub(super) most_bands: usize,
}

impl Balance {
    /// Cut `g`'s rows into about `want` bands of equal cost.
    fn plan(&mut self, g: &crate::neighbors::Grid) {
        let want = self.want;
        let rows = g.rows();
        if self.cost.len() != rows {
            self.cost.clear();
            self.cost.resize(rows, 1.0);
            self.learned = false;
        }
        self.cum.clear();
        self.cum.push(0.0);
        let mut acc = 0.0;
        for r in 0..rows {
            acc += (g.row_start(r + 1) - g.row_start(r)) as f64 * self.cost[r];
            self.cum.push(acc);
        }
        let cum = &self.cum;
        bands::boundaries(rows, |r| cum[r], want, &mut self.bounds);
        self.times.clear();
        self.times.resize(self.bounds.len() - 1, 0.0);
        self.most_bands = self.most_bands.max(self.times.len());
    }

    /// Learn the rows' costs from the bands' times of the last sweep.
    fn learn(&mut self, g: &crate::neighbors::Grid) {
        for (w, &t) in self.bounds.windows(2).zip(&self.times) {
            let n = g.row_start(w[1]) - g.row_start(w[0]);
            if n == 0 || t <= 0.0 {
                continue;
            }
            let c = t / n as f64;
            for cost in &mut self.cost[w[0]..w[1]] {
                *cost = if self.learned { 0.5 * (*cost + c) } else { c };
            }
        }
        self.learned = true;
    }
}
