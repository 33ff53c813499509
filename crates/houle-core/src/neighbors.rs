//! Uniform-grid neighbour search.
//!
//! The grid covers a fixed rectangle (the domain plus a margin) with square
//! cells of side ≥ the search radius, so every neighbour of a particle lies
//! in the 3×3 block of cells around it. [`Grid::rebuild`] is a counting sort
//! in O(n): count particles per cell, prefix-sum into `cell_start`, then
//! scatter particle indices into `order` (stable: within a cell particles
//! keep their index order, which keeps the result deterministic).
//!
//! Particles outside the rectangle are clamped into the border cells.
//! Clamping is 1-Lipschitz on cell indices, so two particles closer than a
//! cell still land in adjacent cells and no neighbour is missed; a far-away
//! particle merely costs extra distance checks. Non-finite positions are
//! clamped too and never panic (the health checks report them).
//!
//! Along x the grid can be periodic: then it has an integer number of cells
//! across the period and distances use the minimum image.

use crate::{Real, Vec2};

/// Most cells a [`Grid`] has (about: up to three times this for a domain
/// much longer than wide): 4·10⁶ cells, 16 MB of cell starts.
pub const MAX_CELLS: usize = 1 << 22;

/// A dense uniform grid over a rectangle, with particle indices sorted by cell.
#[derive(Clone, Debug)]
pub struct Grid {
    origin: Vec2,
    /// 1/(cell width), 1/(cell height) (1/m): a point's cell is found
    /// with a product (a division costs several times more, and a cell
    /// holds its neighbours either way).
    inv_cell: Vec2,
    nx: usize,
    ny: usize,
    radius: Real,
    period_x: Option<Real>,
    cell_start: Vec<u32>,
    cell_of: Vec<u32>,
    order: Vec<u32>,
    /// `order` is the identity (set by [`Grid::mark_sorted`], cleared by
    /// [`Grid::rebuild`]): cell `c` holds points `cell_start[c]..cell_start[c + 1]`.
    sorted: bool,
    /// Scratch of `rebuild`: the next free slot of every cell (kept, so
    /// that a rebuild allocates nothing once the grid has its size).
    cursor: Vec<u32>,
    /// Scratch of `rebuild`: the lowest and highest cell of each block of
    /// [`SPAN_BLOCK`] points, so that each half of the scatter skips the
    /// blocks without a cell of its own.
    spans: Vec<(u32, u32)>,
    /// Per cell, whether it or one of its neighbour cells holds a point
    /// ([`Grid::mark_near`]; empty, as after every rebuild, when unknown):
    /// a search from a cell without lets [`Grid::fold_neighbor_lists`]
    /// return at once.
    near: Vec<bool>,
}

/// The cell `floor(f)` clamped to `0..n` of a grid coordinate `f` (in
/// cells): clamped to the grid, floor(f) is the truncation of f where
/// f ≥ 0 and 0 elsewhere, so no call to `floor` (not inlined without
/// SSE4.1). `as` saturates and maps NaN to 0, so this never panics.
#[inline(always)]
pub(crate) fn clamp_cell(f: Real, n: usize) -> usize {
    if f >= 1.0 { (f as usize).min(n - 1) } else { 0 }
}

/// Points per task of the cells pass of [`Grid::rebuild`].
const CELL_CHUNK: usize = 2048;

impl Grid {
    /// A grid covering `[min, max]` (m) for a search radius `radius` (m).
    /// With `period_x = Some(L)`, x is periodic over `[min.x, min.x + L)`.
    ///
    /// Cells are `radius` wide, or wider where that would make more than
    /// about [`MAX_CELLS`] of them (a search radius tiny against the
    /// domain): any cell at least `radius` wide finds the same neighbours.
    pub fn new(min: Vec2, max: Vec2, radius: Real, period_x: Option<Real>) -> Self {
        let ext = (max - min).max(Vec2::splat(radius));
        let cap = MAX_CELLS as Real;
        let side = radius
            .max((ext.x * ext.y / cap).sqrt())
            .max(ext.x.max(ext.y) / cap);
        let (nx, cell_x) = match period_x {
            Some(l) => {
                let nx = ((l / side).floor() as usize).max(1);
                (nx, l / nx as Real)
            }
            None => {
                let nx = ((ext.x / side).ceil() as usize).max(1);
                (nx, side)
            }
        };
        let ny = ((ext.y / side).ceil() as usize).max(1);
        Grid {
            origin: min,
            inv_cell: Vec2::new(1.0 / cell_x, 1.0 / side),
            nx,
            ny,
            radius,
            period_x,
            cell_start: vec![0; nx * ny + 1],
            cell_of: Vec::new(),
            order: Vec::new(),
            sorted: false,
            cursor: Vec::new(),
            spans: Vec::new(),
            near: Vec::new(),
        }
    }

    /// Number of cells along x and y.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Search radius (m).
    pub fn radius(&self) -> Real {
        self.radius
    }

    /// The periodic length along x, if any.
    pub fn period_x(&self) -> Option<Real> {
        self.period_x
    }

    #[inline]
    fn cell_coords(&self, p: Vec2) -> (usize, usize) {
        let fx = (p.x - self.origin.x) * self.inv_cell.x;
        let fy = (p.y - self.origin.y) * self.inv_cell.y;
        let cx = match self.period_x {
            Some(_) => (fx.floor() as i64).rem_euclid(self.nx as i64) as usize,
            None => clamp_cell(fx, self.nx),
        };
        (cx, clamp_cell(fy, self.ny))
    }

    /// Sort the points into cells (a stable counting sort, O(n + cells)):
    /// the cell of every point, the counts in two parts of the points
    /// (split at a block of [`SPAN_BLOCK`]), the prefix sum and then the
    /// scatter in two halves of the cells, each in parallel (each half
    /// writes its own part of the order). The order is the one a serial
    /// stable sort gives, whatever the threads.
    pub fn rebuild(&mut self, x: &[Vec2]) {
        let ncell = self.nx * self.ny;
        let n = x.len();
        self.near.clear();
        self.sorted = false;
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.resize(n, 0);
        if self.period_x.is_none() {
            let g = crate::simd::CellGrid {
                origin: self.origin,
                inv: self.inv_cell,
                nx: self.nx,
                ny: self.ny,
            };
            crate::par::for_each_chunk(&mut cell_of, CELL_CHUNK, |c, out| {
                crate::simd::cells_of(g, &x[c * CELL_CHUNK..][..out.len()], out)
            });
        } else {
            let g = &*self;
            crate::par::fill(&mut cell_of, |i| {
                let (cx, cy) = g.cell_coords(x[i]);
                (cy * g.nx + cx) as u32
            });
        }
        self.cell_of = cell_of;
        // counts of the first half of the points in cell_start[c + 1], of
        // the second in cursor[c]
        // (each half zeroes its own counts)
        self.cell_start.resize(ncell + 1, 0);
        self.cell_start[0] = 0;
        self.cursor.resize(ncell, 0);
        // (halves at a block boundary, each block's span from its half)
        let h = n / 2 / SPAN_BLOCK * SPAN_BLOCK;
        self.spans.resize(n.div_ceil(SPAN_BLOCK), (0, 0));
        let (first, second) = self.cell_of.split_at(h);
        let (spans_a, spans_b) = self.spans.split_at_mut(h / SPAN_BLOCK);
        let (count_a, count_b) = (&mut self.cell_start[1..], &mut self.cursor[..]);
        crate::par::join(
            || {
                count_a.fill(0);
                count_runs(first, count_a, spans_a);
            },
            || {
                count_b.fill(0);
                count_runs(second, count_b, spans_b);
            },
        );
        // the prefix sum, each half of the cells on its own thread (the
        // counts lie in both threads' caches), then the first half's total
        // added to the second's
        let m = ncell / 2;
        let (ends_a, ends_b) = self.cell_start[1..].split_at_mut(m);
        let (cursor_a, cursor_b) = self.cursor.split_at_mut(m);
        let (mut total_a, mut total_b) = (0, 0);
        crate::par::join(
            || total_a = prefix_counts(ends_a, cursor_a),
            || total_b = prefix_counts(ends_b, cursor_b),
        );
        debug_assert_eq!(total_a + total_b, n as u32);
        for (e, c) in ends_b.iter_mut().zip(cursor_b.iter_mut()) {
            *e += total_a;
            *c += total_a;
        }
        // the scatter: the cells below `mid` (about half of the points)
        // fill order[..cut], the others order[cut..]
        let mid = self
            .cell_start
            .partition_point(|&s| (s as usize) < n / 2)
            .min(ncell);
        let cut = self.cell_start[mid] as usize;
        self.order.resize(n, 0);
        let (order_a, order_b) = self.order.split_at_mut(cut);
        let (cursor_a, cursor_b) = self.cursor.split_at_mut(mid);
        let (cell_of, spans) = (&self.cell_of, &self.spans);
        let mid = mid as u32;
        crate::par::join(
            || scatter_runs(cell_of, spans, 0..mid, cursor_a, order_a, 0),
            || {
                scatter_runs(
                    cell_of,
                    spans,
                    mid..ncell as u32,
                    cursor_b,
                    order_b,
                    cut as u32,
                )
            },
        );
    }

    /// Record, per cell, whether a point of the last rebuild lies in it or
    /// in one of its neighbour cells (the ones a search from it visits),
    /// so that searches from the empty neighbourhoods return at once. For
    /// a grid rebuilt rarely, like the walls' (O(cells); the next rebuild
    /// forgets it).
    pub fn mark_near(&mut self) {
        let (nx, ny) = (self.nx, self.ny);
        self.near.clear();
        self.near.resize(nx * ny, false);
        for cy in 0..ny {
            for cx in 0..nx {
                let c = cy * nx + cx;
                if self.cell_start[c + 1] == self.cell_start[c] {
                    continue;
                }
                for row in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    let (cells, nr) = self.row_cells(cx, row);
                    for &(c0, c1) in &cells[..nr] {
                        self.near[c0..c1].fill(true);
                    }
                }
            }
        }
    }

    /// The permutation of the last rebuild: `order()[k]` is the index of the
    /// k-th particle in cell order.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Tell the grid that the caller has permuted its arrays by [`Grid::order`],
    /// so that sorted position `k` is now particle `k`.
    pub fn mark_sorted(&mut self) {
        crate::par::for_each(&mut self.order, |k, o| *o = k as u32);
        // (cell_of, indexed by particle, is stale now; only `rebuild` reads
        // it, after recomputing it)
        self.sorted = true;
    }

    /// `x_i − x_j`, using the minimum image along a periodic x.
    #[inline]
    pub fn delta(&self, xi: Vec2, xj: Vec2) -> Vec2 {
        let mut d = xi - xj;
        if let Some(l) = self.period_x {
            if d.x > 0.5 * l {
                d.x -= l;
            } else if d.x < -0.5 * l {
                d.x += l;
            }
        }
        d
    }

    /// Call `f(j, x_ij, r²)` for every indexed point `j` with `r = |x_i − x_j|`
    /// strictly below the search radius, including `j = i` itself when `xi`
    /// is one of the points. `points` are the positions the grid was built on.
    /// Visits cells row by row and, in a cell, in sorted order: deterministic.
    #[inline]
    pub fn for_each_neighbor(
        &self,
        xi: Vec2,
        points: &[Vec2],
        mut f: impl FnMut(usize, Vec2, Real),
    ) {
        self.fold_neighbors(xi, points, (), |(), j, x_ij, r2| f(j, x_ij, r2));
    }
}

impl Grid {
    /// Fold `f(acc, j, x_ij, r²)` over the same neighbours, in the same
    /// order, as [`Grid::for_each_neighbor`] (which calls it). The accumulator is passed by
    /// value, so the inner loop keeps it in registers (a closure that adds
    /// into a captured variable makes the compiler store and reload it at
    /// every neighbour); the non-periodic case subtracts positions without
    /// the minimum-image test. The passes of the SPH models use this.
    #[inline]
    pub fn fold_neighbors<A>(
        &self,
        xi: Vec2,
        points: &[Vec2],
        init: A,
        mut f: impl FnMut(A, usize, Vec2, Real) -> A,
    ) -> A {
        let r2max = self.radius * self.radius;
        let (cx, cy) = self.cell_coords(xi);
        let y0 = cy.saturating_sub(1);
        let y1 = (cy + 1).min(self.ny - 1);
        let periodic = self.period_x.is_some();
        let mut acc = init;
        for row in y0..=y1 {
            let (cells, nr) = self.row_cells(cx, row);
            for &(c0, c1) in &cells[..nr] {
                let s = self.cell_start[c0] as usize;
                let e = self.cell_start[c1] as usize;
                for &j in &self.order[s..e] {
                    let j = j as usize;
                    let x_ij = if periodic {
                        self.delta(xi, points[j])
                    } else {
                        xi - points[j]
                    };
                    let r2 = x_ij.length_squared();
                    if r2 < r2max {
                        acc = f(acc, j, x_ij, r2);
                    }
                }
            }
        }
        acc
    }
}

impl Grid {
    /// The candidate ranges of row `row` around cell column `cx`, as
    /// `[start, end)` cell indices: one range, or two where a periodic row
    /// wraps around.
    #[inline]
    fn row_cells(&self, cx: usize, row: usize) -> ([(usize, usize); 2], usize) {
        let base = row * self.nx;
        match self.period_x {
            None => {
                let x0 = cx.saturating_sub(1);
                let x1 = (cx + 1).min(self.nx - 1);
                ([(base + x0, base + x1 + 1), (0, 0)], 1)
            }
            Some(_) if self.nx < 3 => ([(base, base + self.nx), (0, 0)], 1),
            Some(_) => {
                let left = (cx + self.nx - 1) % self.nx;
                let right = (cx + 1) % self.nx;
                if left < right {
                    ([(base + left, base + right + 1), (0, 0)], 1)
                } else {
                    // wraps around: [left, nx) and [0, right]
                    ([(base + left, base + self.nx), (base, base + right + 1)], 2)
                }
            }
        }
    }

    /// Whether a search from `p` ([`Grid::fold_neighbor_lists`]) may find
    /// a point: false only where [`Grid::mark_near`] found none in the
    /// cells it would visit (so a caller can skip the search and its
    /// setup).
    #[inline]
    pub fn may_find(&self, p: Vec2) -> bool {
        let (cx, cy) = self.cell_coords(p);
        self.near_cell(cx, cy)
    }

    /// [`Grid::may_find`] of `other` (a copy of this grid's cells, as the
    /// walls' grid is of the fluid's) for every point this grid sorted,
    /// from the cells' point ranges: `out[i]` for point `i` (the answers
    /// of the per-point calls, without finding each point's cell again).
    ///
    /// Panics unless the points are sorted ([`Grid::mark_sorted`]) and the
    /// grids have the same cells.
    pub fn may_find_sorted(&self, other: &Grid, out: &mut Vec<bool>) {
        assert!(self.sorted, "points not sorted by this grid");
        assert!(
            (self.nx, self.ny, self.origin, self.inv_cell, self.period_x)
                == (
                    other.nx,
                    other.ny,
                    other.origin,
                    other.inv_cell,
                    other.period_x
                ),
            "grids of different cells"
        );
        let ncell = self.nx * self.ny;
        let n = self.cell_start[ncell] as usize;
        // (every element is written below)
        out.resize(n, true);
        if other.near.is_empty() {
            out.fill(true);
            return;
        }
        // the points of each run of cells with the same answer at once,
        // the cells in two halves of about half the points each, in
        // parallel
        let mid = self
            .cell_start
            .partition_point(|&s| (s as usize) < n / 2)
            .min(ncell);
        let cut = self.cell_start[mid] as usize;
        let (a, b) = out.split_at_mut(cut);
        let (starts, near) = (&self.cell_start[..], &other.near[..]);
        crate::par::join(
            || fill_runs(starts, near, 0..mid, a, 0),
            || fill_runs(starts, near, mid..ncell, b, cut),
        );
    }

    #[inline]
    fn near_cell(&self, cx: usize, cy: usize) -> bool {
        self.near.is_empty() || self.near[cy * self.nx + cx]
    }

    /// Fold `f(acc, list)` over the neighbours `j` of `xi` with
    /// `0 < r² < radius²` (the point itself and coincident points left
    /// out), handed over in blocks of at most [`LIST_CAP`] in the order of
    /// [`Grid::for_each_neighbor`]: a pass that sums over each block in
    /// order sums in the same order as over `for_each_neighbor`.
    ///
    /// The candidates are compacted without a branch (each is written,
    /// and the count advances when it is inside), so the ~65 % of
    /// candidates of the 3 × 3 cells that lie outside the support circle
    /// cost no mispredicted branch, and the caller's per-neighbour work
    /// runs over dense arrays.
    #[inline]
    pub fn fold_neighbor_lists<A>(
        &self,
        xi: Vec2,
        points: &[Vec2],
        list: &mut NeighborList,
        init: A,
        mut f: impl FnMut(A, &mut NeighborList) -> A,
    ) -> A {
        let r2max = self.radius * self.radius;
        let (cx, cy) = self.cell_coords(xi);
        list.len = 0;
        if !self.near_cell(cx, cy) {
            // no point in the cells a search from here visits
            return init;
        }
        let y0 = cy.saturating_sub(1);
        let y1 = (cy + 1).min(self.ny - 1);
        let mut acc = init;
        // every index written below indexes `points` (or comes from
        // `compact`, which checks it)
        list.bound = points.len();
        for row in y0..=y1 {
            let (cells, nr) = self.row_cells(cx, row);
            for &(c0, c1) in &cells[..nr] {
                let s = self.cell_start[c0] as usize;
                let e = self.cell_start[c1] as usize;
                let mut k = s;
                while k < e {
                    let room = LIST_CAP - list.len;
                    let take = (e - k).min(room);
                    if self.sorted && self.period_x.is_none() {
                        // points in cell order: candidate k is point k
                        list.len = crate::simd::compact(xi, points, k, k + take, r2max, list);
                    } else {
                        let mut n = list.len;
                        for &j in &self.order[k..k + take] {
                            let x_ij = self.delta(xi, points[j as usize]);
                            let r2 = x_ij.length_squared();
                            list.j[n] = j;
                            list.dx[n] = x_ij.x;
                            list.dy[n] = x_ij.y;
                            list.r2[n] = r2;
                            n += usize::from((r2 < r2max) & (r2 > 0.0));
                        }
                        list.len = n;
                    }
                    k += take;
                    if list.len == LIST_CAP {
                        acc = f(acc, list);
                        list.len = 0;
                    }
                }
            }
        }
        if list.len > 0 {
            acc = f(acc, list);
        }
        acc
    }
}
impl Grid {
    /// Whether [`Grid::fold_forward_lists`] and [`Grid::row_start`] apply:
    /// the points were permuted into cell order ([`Grid::mark_sorted`]) and
    /// x is not periodic.
    pub fn forward_ready(&self) -> bool {
        self.sorted && self.period_x.is_none()
    }

    /// Number of cell rows.
    pub fn rows(&self) -> usize {
        self.ny
    }

    /// First point of cell row `row` (`row = rows()` gives the point
    /// count): in cell order, row `row` holds points
    /// `row_start(row)..row_start(row + 1)`.
    pub fn row_start(&self, row: usize) -> usize {
        self.cell_start[row * self.nx] as usize
    }

    /// Cell row of sorted point `i` (at the position `x` it was sorted at).
    #[inline]
    pub fn row_of(&self, x: Vec2) -> usize {
        self.cell_coords(x).1
    }

    /// Fold `f(acc, list)` over the *forward* neighbours of sorted point
    /// `i` (at `points[i]`): those `j` with `0 < r² < radius²` later in
    /// cell order in its own cell, in the next cell of its row, and in the
    /// three cells of the row above, in blocks of at most [`LIST_CAP`]
    /// (in that order). Over all `i`, every unordered pair of neighbours
    /// comes once: a pair in one row from its left (or, in one cell, its
    /// lower) point, a pair across two rows from its lower one. Every `j`
    /// lies in the row of `i` or the one above.
    ///
    /// Panics unless [`Grid::forward_ready`].
    #[inline]
    pub fn fold_forward_lists<A>(
        &self,
        i: usize,
        points: &[Vec2],
        list: &mut NeighborList,
        init: A,
        mut f: impl FnMut(A, &mut NeighborList) -> A,
    ) -> A {
        assert!(self.forward_ready());
        let r2max = self.radius * self.radius;
        let xi = points[i];
        let (own_end, up) = self.forward_ranges(self.cell_coords(xi));
        let own = (i + 1, own_end);
        let mut acc = init;
        list.len = 0;
        list.bound = points.len();
        for (s, e) in [own, up] {
            let mut k = s;
            while k < e {
                let take = (e - k).min(LIST_CAP - list.len);
                list.len = crate::simd::compact(xi, points, k, k + take, r2max, list);
                k += take;
                if list.len == LIST_CAP {
                    acc = f(acc, list);
                    list.len = 0;
                }
            }
        }
        if list.len > 0 {
            acc = f(acc, list);
        }
        acc
    }

    /// [`Grid::fold_forward_lists`], with the candidates of the cell of `i`
    /// kept in `cell` between calls: the same blocks, in the same order,
    /// with the same values, but the positions of the five cells'
    /// candidates are split into x and y once per cell rather than once per
    /// point, so that a call sifts them with plain vector loads. Calls for
    /// the points of one cell in a row (as the pair passes make them)
    /// share one load, and each call sifts the next point's candidates
    /// before it hands over its own (into the cache's second list), so
    /// that a list is read well after its stores. A cell whose candidates
    /// could fill more than one block takes the uncached path (with
    /// `list`). A `cell` serves one set of points: take it from
    /// [`ForwardCell::with`] (emptied) for each pass.
    ///
    /// Panics unless [`Grid::forward_ready`].
    #[inline]
    pub fn fold_forward_cached<A>(
        &self,
        i: usize,
        points: &[Vec2],
        cell: &mut ForwardCell,
        list: &mut NeighborList,
        init: A,
        mut f: impl FnMut(A, &mut NeighborList) -> A,
    ) -> A {
        assert!(self.forward_ready());
        let xi = points[i];
        // A point sorted into the held cell is in it (the grid was sorted
        // by these positions' cells): no need to find its cell again.
        let held = cell.key.is_some()
            && cell.points == points.len()
            && (cell.start..cell.end).contains(&i);
        if held {
            debug_assert_eq!(cell.key, Some(self.cell_coords(xi)));
        } else {
            let key = self.cell_coords(xi);
            if cell.key != Some(key) || cell.points != points.len() {
                self.load_forward_cell(key, points, cell);
            }
        }
        // the cache holds j > i only for points of the cell it was loaded
        // for (cell order: a point of a later cell would miss some)
        if !cell.fits || !(cell.start..cell.end).contains(&i) {
            return self.fold_forward_lists(i, points, list, init, f);
        }
        let r2max = self.radius * self.radius;
        let sift = |cell: &mut ForwardCell, i: usize, slot: usize| {
            let l = &mut cell.lists[slot];
            l.bound = points.len();
            l.len = crate::simd::compact_cell(points[i], i, &cell.cand, r2max, l);
        };
        let slot = match cell.ready {
            Some(k) if k == i => cell.slot,
            _ => {
                sift(cell, i, 0);
                0
            }
        };
        // the next point of the cell, sifted ahead
        cell.ready = None;
        if i + 1 < cell.end {
            sift(cell, i + 1, 1 - slot);
            (cell.ready, cell.slot) = (Some(i + 1), 1 - slot);
        }
        let l = &mut cell.lists[slot];
        if l.len > 0 { f(init, l) } else { init }
    }

    /// The forward ranges of cell `(cx, cy)`: where the points of the cell
    /// and of the next one in its row end, and the points of the (up to)
    /// three cells of the row above.
    #[inline]
    fn forward_ranges(&self, (cx, cy): (usize, usize)) -> (usize, (usize, usize)) {
        let right = (cx + 1).min(self.nx - 1);
        let own_end = self.cell_start[cy * self.nx + right + 1] as usize;
        let up = if cy + 1 < self.ny {
            let base = (cy + 1) * self.nx;
            (
                self.cell_start[base + cx.saturating_sub(1)] as usize,
                self.cell_start[base + right + 1] as usize,
            )
        } else {
            (0, 0)
        };
        (own_end, up)
    }

    /// Fill `cell` with the forward candidates of the cell at `key`: the
    /// points of that cell and the next one of its row, then of the three
    /// cells above (the ranges of [`Grid::fold_forward_lists`], the own
    /// one from the cell's first point).
    fn load_forward_cell(&self, key: (usize, usize), points: &[Vec2], cell: &mut ForwardCell) {
        let c = key.1 * self.nx + key.0;
        let (own_end, up) = self.forward_ranges(key);
        let own = (self.cell_start[c] as usize, own_end);
        cell.key = Some(key);
        cell.points = points.len();
        cell.ready = None;
        cell.start = own.0;
        cell.end = self.cell_start[c + 1] as usize;
        let count = (own.1 - own.0) + (up.1 - up.0);
        cell.fits = count <= LIST_CAP;
        if !cell.fits {
            return;
        }
        let cand = &mut cell.cand;
        cand.start = own.0;
        let mut n = 0;
        for (s, e) in [own, up] {
            n = crate::simd::split_points(points, s, e, cand, n);
        }
        // a vector's worth of padding at infinity, never within reach
        for k in n..n + LIST_PAD {
            cand.x[k] = Real::INFINITY;
            cand.y[k] = Real::INFINITY;
            cand.j[k] = 0;
        }
        cand.len = n;
    }
}

/// `out[i − base] = near[c]` for the points `i` of every cell `c` in
/// `cells` (`starts`: the cells' first points; `out` holds the points of
/// those cells, from point `base`), a run of cells with the same flag at
/// once.
fn fill_runs(
    starts: &[u32],
    near: &[bool],
    cells: std::ops::Range<usize>,
    out: &mut [bool],
    base: usize,
) {
    let mut c = cells.start;
    while c < cells.end {
        let flag = near[c];
        let run = near[c..cells.end].iter().position(|&f| f != flag);
        let e = run.map_or(cells.end, |k| c + k);
        out[starts[c] as usize - base..starts[e] as usize - base].fill(flag);
        c = e;
    }
}

/// The forward candidates of one cell, kept by
/// [`Grid::fold_forward_cached`] between its calls for the cell's points,
/// and the two lists it sifts them into. About 14 kB: keep one per thread
/// ([`ForwardCell::with`]).
#[derive(Clone, Debug, Default)]
pub struct ForwardCell {
    /// The cell held (cell coordinates), `None` before the first load.
    key: Option<(usize, usize)>,
    /// Length of the points it was loaded from (points of another length
    /// reload it; [`ForwardCell::with`] empties it for a new pass).
    points: usize,
    /// The cell's points: `start..end` (the first candidates).
    start: usize,
    end: usize,
    /// Whether its candidates fit one block (else the uncached path).
    fits: bool,
    cand: Box<Candidates>,
    /// The point whose list is sifted ahead, in `lists[slot]`.
    ready: Option<usize>,
    slot: usize,
    lists: Box<[NeighborList; 2]>,
}

/// The prefix sum of a range of cells from 0: each cell's count, the
/// first half's in `ends[c]` and the second's in `starts[c]`, replaced by
/// its start in `starts` and its end in `ends`; returns the range's
/// total. (The sum in a register, not through the array just stored: a
/// chain of store-to-load round trips.)
fn prefix_counts(ends: &mut [u32], starts: &mut [u32]) -> u32 {
    let mut start = 0;
    for (e, s) in ends.iter_mut().zip(starts.iter_mut()) {
        let count = *e + *s;
        *s = start;
        start += count;
        *e = start;
    }
    start
}

/// Points per block of the counting sort's spans ([`count_runs`]).
const SPAN_BLOCK: usize = 1024;

/// `count[c] += 1` for every `c` of `cells`, a run of equal cells at a
/// time (the points are mostly sorted by cell from the last rebuild):
/// one update a run, not a chain of store-to-load round trips through
/// the same count. `spans[b]` gets the lowest and highest cell of block
/// `b` of [`SPAN_BLOCK`] points (`spans` has a span per block).
fn count_runs(cells: &[u32], count: &mut [u32], spans: &mut [(u32, u32)]) {
    assert_eq!(spans.len(), cells.len().div_ceil(SPAN_BLOCK));
    for (block, span) in cells.chunks(SPAN_BLOCK).zip(spans) {
        // (a loop the compiler vectorises)
        *span = block
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), &c| (lo.min(c), hi.max(c)));
        let (mut c, mut run) = (block[0], 0);
        for &d in block {
            if d != c {
                count[c as usize] += run;
                (c, run) = (d, 0);
            }
            run += 1;
        }
        count[c as usize] += run;
    }
}

/// The scatter of the counting sort for the cells in `range`: for each
/// point `i` in order whose cell `c = cells[i]` lies in it, `order[k −
/// base] = i` with `k = cursor[c − range.start]`, then that cursor
/// incremented. The blocks whose span ([`count_runs`]: one per
/// [`SPAN_BLOCK`] points) misses `range` are skipped (with points
/// mostly sorted by cell, each half of the scatter reads about half of
/// them); in a block, the cursor of the current run of equal cells stays
/// in a register. The same order as one point at a time.
fn scatter_runs(
    cells: &[u32],
    spans: &[(u32, u32)],
    range: std::ops::Range<u32>,
    cursor: &mut [u32],
    order: &mut [u32],
    base: u32,
) {
    let (lo, hi) = (range.start, range.end);
    let inside = |c: u32| c >= lo && c < hi;
    for (b, block) in cells.chunks(SPAN_BLOCK).enumerate() {
        let (min, max) = spans[b];
        if max < lo || min >= hi {
            continue;
        }
        let s = b * SPAN_BLOCK;
        // the run's cell and its cursor (meaningful where the cell is
        // inside)
        let mut c = block[0];
        let mut k = if inside(c) {
            cursor[(c - lo) as usize]
        } else {
            0
        };
        for (i, &d) in block.iter().enumerate() {
            if d != c {
                if inside(c) {
                    cursor[(c - lo) as usize] = k;
                }
                c = d;
                if inside(c) {
                    k = cursor[(c - lo) as usize];
                }
            }
            if inside(c) {
                order[(k - base) as usize] = (s + i) as u32;
                k += 1;
            }
        }
        if inside(c) {
            cursor[(c - lo) as usize] = k;
        }
    }
}

/// The candidates of a [`ForwardCell`]: positions split into x and y, and
/// their indices.
#[derive(Clone, Debug)]
pub struct Candidates {
    /// The cell's first point (the first candidate).
    pub(crate) start: usize,
    /// Candidates held (crate-private, like the arrays: the vectorised
    /// sift relies on `len <= LIST_CAP` and on the [`LIST_PAD`] entries
    /// after them lying at infinity).
    pub(crate) len: usize,
    pub(crate) x: [Real; LIST_CAP + LIST_PAD],
    pub(crate) y: [Real; LIST_CAP + LIST_PAD],
    pub(crate) j: [u32; LIST_CAP + LIST_PAD],
}

impl Default for Candidates {
    fn default() -> Self {
        Candidates {
            start: 0,
            len: 0,
            x: [0.0; LIST_CAP + LIST_PAD],
            y: [0.0; LIST_CAP + LIST_PAD],
            j: [0; LIST_CAP + LIST_PAD],
        }
    }
}

impl ForwardCell {
    /// Run `f` with this thread's cell cache, emptied first (the grid may
    /// have been rebuilt since its last use).
    pub fn with<R>(f: impl FnOnce(&mut ForwardCell) -> R) -> R {
        CELL.with(|c| {
            let mut c = c.borrow_mut();
            c.key = None;
            c.ready = None;
            f(&mut c)
        })
    }
}

thread_local! {
    static CELL: std::cell::RefCell<Box<ForwardCell>> = std::cell::RefCell::new(Box::default());
}

/// Capacity of a [`NeighborList`]: neighbours handed over per block.
pub const LIST_CAP: usize = 128;

/// Slack after the [`LIST_CAP`] entries of a [`NeighborList`]: a vectorised
/// compaction stores whole 8-lane registers past the last entry it keeps.
pub const LIST_PAD: usize = 8;

/// A block of neighbours of one point, compacted by
/// [`Grid::fold_neighbor_lists`]: for `k < len`, neighbour `j[k]` at
/// `x_ij = (dx[k], dy[k])`, `r² = r2[k]` with `0 < r² < radius²`. `f` is
/// scratch for the caller (a kernel factor per neighbour, say), so that a
/// pass can compute it for the whole block in one vectorisable loop.
///
/// About 5 kB: keep one per thread ([`NeighborList::with`]) rather than
/// one per particle.
///
/// Every array starts on a 64-byte boundary (the struct is aligned so, and
/// each array before the indices is a whole number of 64 bytes), so that a
/// group of 8 entries is one cache line of each: a vector store of a group
/// then forwards to the vector load that reads it back.
#[derive(Clone, Debug)]
#[repr(C, align(64))]
pub struct NeighborList {
    /// `x_i − x_j`, x component (m).
    pub dx: [Real; LIST_CAP + LIST_PAD],
    /// `x_i − x_j`, y component (m).
    pub dy: [Real; LIST_CAP + LIST_PAD],
    /// `|x_i − x_j|²` (m²).
    pub r2: [Real; LIST_CAP + LIST_PAD],
    /// Free per-neighbour scratch.
    pub f: [Real; LIST_CAP + LIST_PAD],
    /// Their indices (crate-private: read them with [`NeighborList::js`]).
    pub(crate) j: [u32; LIST_CAP + LIST_PAD],
    /// Number of neighbours in the block (crate-private, like `j` and
    /// `bound`: the vectorised loops rely on `j[k] < bound` for `k < len`).
    pub(crate) len: usize,
    /// Every index of the block is below this: the length of the points
    /// the block was gathered from.
    pub(crate) bound: usize,
}

// each f64 array a whole number of cache lines
const _: () = assert!(((LIST_CAP + LIST_PAD) * 8).is_multiple_of(64));

impl Default for NeighborList {
    fn default() -> Self {
        NeighborList {
            len: 0,
            j: [0; LIST_CAP + LIST_PAD],
            bound: 0,
            dx: [0.0; LIST_CAP + LIST_PAD],
            dy: [0.0; LIST_CAP + LIST_PAD],
            r2: [0.0; LIST_CAP + LIST_PAD],
            f: [0.0; LIST_CAP + LIST_PAD],
        }
    }
}

thread_local! {
    static LIST: std::cell::RefCell<Box<NeighborList>> = std::cell::RefCell::new(Box::default());
}

impl NeighborList {
    /// Run `f` with this thread's list (allocated once per thread, so the
    /// passes allocate nothing per step).
    pub fn with<R>(f: impl FnOnce(&mut NeighborList) -> R) -> R {
        LIST.with(|l| f(&mut l.borrow_mut()))
    }

    /// Number of neighbours in the block.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the block is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The indices `j` of the block's neighbours.
    #[inline]
    pub fn js(&self) -> &[u32] {
        &self.j[..self.len]
    }

    /// `x_ij` of entry `k`.
    #[inline]
    pub fn x_ij(&self, k: usize) -> Vec2 {
        Vec2::new(self.dx[k], self.dy[k])
    }
}

/// Brute-force O(n²) reference: indices `j` with `|x_i − x_j| < radius`
/// (minimum image along x when `period_x` is set), in increasing order.
pub fn brute_force_neighbors(
    xi: Vec2,
    points: &[Vec2],
    radius: Real,
    period_x: Option<Real>,
) -> Vec<usize> {
    let mut out = Vec::new();
    for (j, &xj) in points.iter().enumerate() {
        let mut d = xi - xj;
        if let Some(l) = period_x {
            if d.x > 0.5 * l {
                d.x -= l;
            } else if d.x < -0.5 * l {
                d.x += l;
            }
        }
        if d.length_squared() < radius * radius {
            out.push(j);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The run-wise count and scatter of the counting sort give the
        /// counts and the order of the one-point-at-a-time loops, for
        /// cells in runs, sorted (as from a previous rebuild: the halves
        /// skip blocks) or not, and for any split of the cells between
        /// the two halves.
        #[test]
        fn run_wise_counting_sort_matches_point_wise(
            mut runs in proptest::collection::vec((0u32..40, 1usize..120), 0..60),
            mid in 0u32..41,
            sorted in any::<bool>(),
        ) {
            // sorted runs: blocks that one half or the other skips
            if sorted {
                runs.sort();
            }
            let cells: Vec<u32> = runs.iter().flat_map(|&(c, n)| std::iter::repeat_n(c, n)).collect();
            let mut count = vec![0u32; 40];
            let mut spans = vec![(0, 0); cells.len().div_ceil(SPAN_BLOCK)];
            count_runs(&cells, &mut count, &mut spans);
            for (b, block) in cells.chunks(SPAN_BLOCK).enumerate() {
                let lo = *block.iter().min().unwrap();
                let hi = *block.iter().max().unwrap();
                prop_assert_eq!(spans[b], (lo, hi));
            }
            let mut want = vec![0u32; 40];
            for &c in &cells {
                want[c as usize] += 1;
            }
            prop_assert_eq!(&count, &want);
            // the exclusive prefix sums are the cursors; split at `mid`
            let start: Vec<u32> = (0..40).map(|c| want[..c].iter().sum()).collect();
            let cut = start.get(mid as usize).copied().unwrap_or(cells.len() as u32);
            let mut order = vec![u32::MAX; cells.len()];
            let (oa, ob) = order.split_at_mut(cut as usize);
            let (mut ca, mut cb) = (start[..mid as usize].to_vec(), start[mid as usize..].to_vec());
            scatter_runs(&cells, &spans, 0..mid, &mut ca, oa, 0);
            scatter_runs(&cells, &spans, mid..40, &mut cb, ob, cut);
            let mut cursor = start.clone();
            let mut reference = vec![0u32; cells.len()];
            for (i, &c) in cells.iter().enumerate() {
                reference[cursor[c as usize] as usize] = i as u32;
                cursor[c as usize] += 1;
            }
            prop_assert_eq!(order, reference);
            prop_assert_eq!([ca, cb].concat(), cursor);
        }
    }

    fn grid_sets(grid: &Grid, pts: &[Vec2]) -> Vec<Vec<usize>> {
        pts.iter()
            .map(|&p| {
                let mut v = Vec::new();
                grid.for_each_neighbor(p, pts, |j, _, _| v.push(j));
                v.sort_unstable();
                v
            })
            .collect()
    }

    /// A search radius tiny against the domain (a seed-spring scene with
    /// 10 µm particles in a 1 m box asked for 2.5·10⁹ cells, and the
    /// memory ran out) gets wider cells, at most about MAX_CELLS of them,
    /// and the same neighbours as brute force, periodic or not.
    #[test]
    fn tiny_radius_caps_the_cells() {
        let radius = 1e-5;
        let pts: Vec<Vec2> = (0..400)
            .map(|k| Vec2::new(0.3 + 4e-6 * (k % 20) as Real, 0.4 + 7e-6 * (k / 20) as Real))
            .collect();
        for period in [None, Some(1.0)] {
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(1.0, 1.0), radius, period);
            let (nx, ny) = grid.dims();
            assert!(nx * ny <= 3 * MAX_CELLS, "{nx} x {ny} cells");
            grid.rebuild(&pts);
            let sets = grid_sets(&grid, &pts);
            for (i, s) in sets.iter().enumerate() {
                assert_eq!(s, &brute_force_neighbors(pts[i], &pts, radius, period));
            }
            assert!(sets.iter().any(|s| s.len() > 1));
        }
    }

    proptest! {
        /// The grid returns exactly the brute-force neighbour sets, for
        /// random points spread beyond the gridded rectangle (outside the tank).
        #[test]
        fn grid_equals_brute_force(
            pts in prop::collection::vec((-1.5f64..3.5, -1.0f64..2.5), 1..300),
            radius in 0.05f64..0.8,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.5), radius, None);
            grid.rebuild(&pts);
            let sets = grid_sets(&grid, &pts);
            for (i, s) in sets.iter().enumerate() {
                prop_assert_eq!(s, &brute_force_neighbors(pts[i], &pts, radius, None));
            }
        }

        /// Same with a periodic x direction (points inside the period).
        #[test]
        fn periodic_grid_equals_brute_force(
            pts in prop::collection::vec((0.0f64..2.0, -0.5f64..1.5), 1..300),
            radius in 0.05f64..0.6,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, Some(2.0));
            grid.rebuild(&pts);
            let sets = grid_sets(&grid, &pts);
            for (i, s) in sets.iter().enumerate() {
                prop_assert_eq!(s, &brute_force_neighbors(pts[i], &pts, radius, Some(2.0)));
            }
        }
    }

    proptest! {
        /// `fold_neighbors` visits the same neighbours with the same x_ij
        /// and r², in the same order, as `for_each_neighbor` (periodic or
        /// not), which keeps the passes deterministic and unchanged.
        #[test]
        fn fold_visits_like_for_each(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 1..200),
            radius in 0.05f64..0.6,
            periodic in any::<bool>(),
        ) {
            let pts: Vec<Vec2> = pts
                .into_iter()
                .map(|(a, b)| Vec2::new(if periodic { a.rem_euclid(2.0) } else { a }, b))
                .collect();
            let period = periodic.then_some(2.0);
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, period);
            grid.rebuild(&pts);
            for &p in &pts {
                let mut a = Vec::new();
                grid.for_each_neighbor(p, &pts, |j, x, r2| a.push((j, x, r2)));
                let b = grid.fold_neighbors(p, &pts, Vec::new(), |mut v, j, x, r2| {
                    v.push((j, x, r2));
                    v
                });
                prop_assert_eq!(a, b);
            }
        }
    }

    proptest! {
        /// Over all sorted points, the forward lists hold every unordered
        /// pair of neighbours exactly once, with x_ij and r² as the full
        /// search has them, and every j in the row of i or the one above.
        #[test]
        fn forward_lists_hold_each_pair_once(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 1..250),
            radius in 0.05f64..0.6,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, None);
            grid.rebuild(&pts);
            let sorted: Vec<Vec2> = grid.order().iter().map(|&k| pts[k as usize]).collect();
            grid.mark_sorted();
            prop_assert!(grid.forward_ready());
            let mut pairs = Vec::new();
            let mut list = NeighborList::default();
            for i in 0..sorted.len() {
                let row = grid.row_of(sorted[i]);
                prop_assert!(grid.row_start(row) <= i && i < grid.row_start(row + 1));
                grid.fold_forward_lists(i, &sorted, &mut list, (), |(), nb| {
                    for k in 0..nb.len() {
                        let j = nb.js()[k] as usize;
                        pairs.push((i.min(j), i.max(j)));
                        assert!(j >= grid.row_start(row) && j < grid.row_start((row + 2).min(grid.rows())));
                        assert_eq!(nb.x_ij(k), sorted[i] - sorted[j]);
                    }
                });
            }
            pairs.sort_unstable();
            // every pair i < j of the full search, coincident points left out
            let mut want = Vec::new();
            for (i, &p) in sorted.iter().enumerate() {
                for j in brute_force_neighbors(p, &sorted, radius, None) {
                    if j > i && sorted[j] != p {
                        want.push((i, j));
                    }
                }
            }
            prop_assert_eq!(pairs, want);
        }

        /// `may_find_sorted` answers as `may_find` does point by point, for
        /// walls anywhere (or none) and fluid points in and out of reach.
        #[test]
        fn may_find_sorted_equals_per_point(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 1..250),
            walls in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 0..40),
            radius in 0.05f64..0.6,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let walls: Vec<Vec2> = walls.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, None);
            let mut wgrid = grid.clone();
            wgrid.rebuild(&walls);
            wgrid.mark_near();
            grid.rebuild(&pts);
            let sorted: Vec<Vec2> = grid.order().iter().map(|&k| pts[k as usize]).collect();
            grid.mark_sorted();
            let mut near = Vec::new();
            grid.may_find_sorted(&wgrid, &mut near);
            let want: Vec<bool> = sorted.iter().map(|&p| wgrid.may_find(p)).collect();
            prop_assert_eq!(near, want);
        }

        /// `fold_forward_cached` hands over the blocks `fold_forward_lists`
        /// does, entry for entry and bit for bit (indices, x_ij, r²), on
        /// every path the CPU has (portable, AVX2, AVX-512), with coincident points and
        /// cells too full for the cache (the fallback) among them.
        #[test]
        fn cached_forward_lists_equal_the_uncached(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 1..250),
            dense in 0usize..160,
            radius in 0.05f64..0.6,
            path in 0usize..3,
        ) {
            let mut pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            // a cluster (more than a block of candidates for small radii)
            // and a point twice
            pts.extend((0..dense).map(|k| Vec2::new(0.7 + 1e-4 * (k % 13) as Real, 0.6 + 1e-4 * (k / 13) as Real)));
            pts.push(pts[0]);
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, None);
            grid.rebuild(&pts);
            let sorted: Vec<Vec2> = grid.order().iter().map(|&k| pts[k as usize]).collect();
            grid.mark_sorted();
            let blocks = |nb: &NeighborList| -> Vec<(u32, u64, u64, u64)> {
                (0..nb.len()).map(|k| (nb.j[k], nb.dx[k].to_bits(), nb.dy[k].to_bits(), nb.r2[k].to_bits())).collect()
            };
            // one of the paths this CPU has (the portable one, AVX2, AVX-512)
            let paths = crate::simd::paths();
            crate::simd::set_widest(paths[path.min(paths.len() - 1)]);
            let mut list = NeighborList::default();
            let mut cell = ForwardCell::default();
            for i in 0..sorted.len() {
                let want = grid.fold_forward_lists(i, &sorted, &mut list, Vec::new(), |mut v, nb| {
                    v.push(blocks(nb));
                    v
                });
                let got = grid.fold_forward_cached(i, &sorted, &mut cell, &mut list, Vec::new(), |mut v, nb| {
                    v.push(blocks(nb));
                    v
                });
                prop_assert_eq!(got, want);
            }
            crate::simd::set_enabled(true);
        }
    }

    proptest! {
        /// With the neighbourhoods marked (`mark_near`), the block searches
        /// find the same neighbours, periodic or not, from points anywhere
        /// (inside the grid, outside it, far from every point).
        #[test]
        fn marked_searches_find_the_same(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 1..120),
            probes in prop::collection::vec((-1.0f64..3.0, -1.0f64..2.0), 1..60),
            radius in 0.05f64..0.6,
            periodic in any::<bool>(),
        ) {
            let wrap = |a: f64| if periodic { a.rem_euclid(2.0) } else { a };
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(wrap(a), b)).collect();
            let period = periodic.then_some(2.0);
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), radius, period);
            grid.rebuild(&pts);
            let mut marked = grid.clone();
            marked.mark_near();
            let mut list = NeighborList::default();
            let collect = |g: &Grid, p: Vec2, list: &mut NeighborList| {
                g.fold_neighbor_lists(p, &pts, list, Vec::new(), |mut v, nb| {
                    v.extend_from_slice(nb.js());
                    v
                })
            };
            for &(a, b) in &probes {
                let p = Vec2::new(wrap(a), b);
                prop_assert_eq!(collect(&grid, p, &mut list), collect(&marked, p, &mut list));
            }
        }
    }

    proptest! {
        /// The rebuild's order is the stable sort of the points by cell
        /// (what a serial counting sort gives), however the points fall
        /// on the two halves it splits the work into: all in one cell,
        /// clustered, spread, outside the grid; and, rebuilt on the points
        /// sorted by the first order with a few of them moved, with the
        /// blocks each half of the scatter skips (enough points for
        /// several blocks).
        #[test]
        fn rebuild_order_is_the_stable_sort_by_cell(
            pts in prop::collection::vec((-0.5f64..2.5, -0.5f64..1.5), 0..6000),
            cluster in 0.0f64..1.0,
            period in prop::option::of(Just(2.0)),
            moved in prop::collection::vec((any::<u16>(), -0.5f64..2.5, -0.5f64..1.5), 0..8),
        ) {
            // `cluster` pulls the points towards one spot (1: one cell)
            let pts: Vec<Vec2> = pts
                .iter()
                .map(|&(x, y)| Vec2::new(x, y).lerp(Vec2::new(0.55, 0.55), cluster))
                .collect();
            let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), 0.1, period);
            let check = |grid: &mut Grid, pts: &[Vec2]| -> Result<(), TestCaseError> {
                grid.rebuild(pts);
                let cell = |p: Vec2| {
                    let (cx, cy) = grid.cell_coords(p);
                    cy * grid.nx + cx
                };
                let mut want: Vec<u32> = (0..pts.len() as u32).collect();
                want.sort_by_key(|&i| cell(pts[i as usize]));
                prop_assert_eq!(grid.order(), &want[..]);
                for (c, w) in grid.cell_start.windows(2).enumerate() {
                    for &i in &grid.order()[w[0] as usize..w[1] as usize] {
                        prop_assert_eq!(cell(pts[i as usize]), c);
                    }
                }
                Ok(())
            };
            check(&mut grid, &pts)?;
            // the points in cell order, a few moved anywhere
            let mut sorted: Vec<Vec2> = grid.order().iter().map(|&i| pts[i as usize]).collect();
            if !sorted.is_empty() {
                for &(k, x, y) in &moved {
                    let n = sorted.len();
                    sorted[k as usize % n] = Vec2::new(x, y);
                }
            }
            check(&mut grid, &sorted)?;
        }
    }

    /// After permuting the points by `order` and `mark_sorted`, the sets are
    /// the same (renumbered), and cells hold contiguous particles.
    #[test]
    fn reorder_keeps_sets() {
        let pts: Vec<Vec2> = (0..500)
            .map(|i| {
                let t = i as Real * 0.618_033_988_75;
                Vec2::new(t.fract() * 2.0, (t * 0.37).fract())
            })
            .collect();
        let mut grid = Grid::new(Vec2::ZERO, Vec2::new(2.0, 1.0), 0.1, None);
        grid.rebuild(&pts);
        let order: Vec<usize> = grid.order().iter().map(|&k| k as usize).collect();
        let sorted: Vec<Vec2> = order.iter().map(|&k| pts[k]).collect();
        grid.mark_sorted();
        for (k, &p) in sorted.iter().enumerate() {
            let mut a = Vec::new();
            grid.for_each_neighbor(p, &sorted, |j, _, _| a.push(order[j]));
            a.sort_unstable();
            assert_eq!(a, brute_force_neighbors(pts[order[k]], &pts, 0.1, None));
        }
    }

    /// NaN and infinite positions do not panic.
    #[test]
    fn non_finite_positions_do_not_panic() {
        let pts = vec![
            Vec2::new(Real::NAN, 0.0),
            Vec2::new(Real::INFINITY, -Real::INFINITY),
            Vec2::new(0.5, 0.5),
        ];
        let mut grid = Grid::new(Vec2::ZERO, Vec2::ONE, 0.2, None);
        grid.rebuild(&pts);
        let mut n = 0;
        grid.for_each_neighbor(pts[2], &pts, |_, _, _| n += 1);
        assert_eq!(n, 1);
    }
}
