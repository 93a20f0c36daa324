//! What the executions of one experiment compute alike, computed by the first one that
//! needs it and shared by the others (on any worker thread): the follower's route for
//! each first route driven (its string pulling), each patrol's line image, and the
//! collision monitor's clearance tables. An entry
//! keeps what it was computed from, so a cache that serves other worlds too only misses;
//! it holds at most [`KEPT_ROUTES`] routes and [`KEPT_BYTES`] of images, the oldest going
//! first.

use crate::control::follow::FollowParams;
use crate::control::monitor::{Monitor, MonitorParams};
use crate::control::route::Route;
use crate::control::sensors::Raster;
use crate::grid::{Cell, Grid};
use std::sync::{Arc, Mutex, MutexGuard};

/// How many bytes of patrol images a cache keeps (one byte a pixel: 107 kB on the seed's
/// 37 x 29 map, 26 MB on a 512 x 512 one).
pub const KEPT_BYTES: usize = 64 << 20;

/// How many routes a cache keeps (a route is its points and cells: a few kB).
pub const KEPT_ROUTES: usize = 256;

/// See the module docs. One per experiment run (`Default`), shared by reference.
#[derive(Default)]
pub struct ExecCache {
    routes: Mutex<Vec<RouteEntry>>,
    patrols: Mutex<Vec<PatrolEntry>>,
    monitors: Mutex<Vec<MonitorEntry>>,
}

/// A collision monitor as [`Monitor::new`] builds it from these.
struct MonitorEntry {
    params: MonitorParams,
    grid: Grid,
    cell_size_m: f64,
    cruise_mps: f64,
    monitor: Arc<Monitor>,
}

/// A route as `follow.route(grid, cell_size_m)` then `set(None, cells, cell_size_m)`
/// builds it; `None`: before its first `set`.
struct RouteEntry {
    grid: Grid,
    cell_size_m: f64,
    follow: FollowParams,
    cells: Option<Vec<Cell>>,
    route: Route,
}

impl RouteEntry {
    fn is(
        &self,
        grid: &Grid,
        cell_size_m: f64,
        follow: &FollowParams,
        cells: Option<&[Cell]>,
    ) -> bool {
        self.cells.as_deref() == cells
            && self.cell_size_m == cell_size_m
            && self.follow == *follow
            && self.grid == *grid
    }
}

/// What a patrol's image is drawn from ([`Raster::for_patrol`]'s arguments).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PatrolImage {
    pub grid_width: usize,
    pub grid_height: usize,
    pub px_per_cell: f64,
    pub cell_size_m: f64,
    pub line: Vec<Cell>,
    pub line_width_px: f64,
    pub marker_half_px: f64,
    pub marker_depth_px: f64,
}

struct PatrolEntry {
    image: PatrolImage,
    raster: Arc<Raster>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A cache whose filler panicked holds only finished entries.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Drop the oldest images until the rest fit in [`KEPT_BYTES`].
fn bound(entries: &mut Vec<PatrolEntry>) {
    let bytes = |e: &PatrolEntry| e.raster.width() * e.raster.height();
    let mut total: usize = entries.iter().map(bytes).sum();
    while total > KEPT_BYTES && !entries.is_empty() {
        total -= bytes(&entries.remove(0));
    }
}

impl ExecCache {
    /// The follower's route over `grid` set to `cells` from the first cell's centre:
    /// what `follow.route(grid, cell_size_m)` and `set(None, cells, cell_size_m)` give.
    pub fn first_route(
        &self,
        grid: &Grid,
        cell_size_m: f64,
        follow: &FollowParams,
        cells: &[Cell],
    ) -> Route {
        let find = |cells: Option<&[Cell]>| {
            lock(&self.routes)
                .iter()
                .find(|e| e.is(grid, cell_size_m, follow, cells))
                .map(|e| e.route.clone())
        };
        if let Some(r) = find(Some(cells)) {
            return r;
        }
        let blank = find(None).unwrap_or_else(|| {
            let r = follow.route(grid, cell_size_m);
            self.keep_route(grid, cell_size_m, follow, None, &r);
            r
        });
        let mut route = blank;
        route.set(None, cells, cell_size_m);
        self.keep_route(grid, cell_size_m, follow, Some(cells), &route);
        route
    }

    fn keep_route(
        &self,
        grid: &Grid,
        cell_size_m: f64,
        follow: &FollowParams,
        cells: Option<&[Cell]>,
        route: &Route,
    ) {
        let mut routes = lock(&self.routes);
        if routes
            .iter()
            .any(|e| e.is(grid, cell_size_m, follow, cells))
        {
            return;
        }
        routes.push(RouteEntry {
            grid: grid.clone(),
            cell_size_m,
            follow: follow.clone(),
            cells: cells.map(<[Cell]>::to_vec),
            route: route.clone(),
        });
        if routes.len() > KEPT_ROUTES {
            routes.remove(0);
        }
    }

    /// The collision monitor of `grid`, built once per grid and parameters (its clearance
    /// tables are a pass over the grid).
    pub(crate) fn monitor(
        &self,
        params: &MonitorParams,
        grid: &Grid,
        cell_size_m: f64,
        cruise_mps: f64,
    ) -> Arc<Monitor> {
        let same = |e: &MonitorEntry| {
            e.params == *params
                && e.cell_size_m == cell_size_m
                && e.cruise_mps == cruise_mps
                && e.grid == *grid
        };
        if let Some(e) = lock(&self.monitors).iter().find(|e| same(e)) {
            return e.monitor.clone();
        }
        let monitor = Arc::new(Monitor::new(params, grid, cell_size_m, cruise_mps));
        let mut monitors = lock(&self.monitors);
        if !monitors.iter().any(same) {
            monitors.push(MonitorEntry {
                params: params.clone(),
                grid: grid.clone(),
                cell_size_m,
                cruise_mps,
                monitor: monitor.clone(),
            });
            // A sweep over grids keeps only the latest few.
            if monitors.len() > 16 {
                monitors.remove(0);
            }
        }
        monitor
    }

    /// A patrol's line image, drawn once per line.
    pub(crate) fn patrol_image(&self, image: &PatrolImage) -> Arc<Raster> {
        if let Some(e) = lock(&self.patrols).iter().find(|e| e.image == *image) {
            return e.raster.clone();
        }
        let raster = Arc::new(Raster::for_patrol(
            image.grid_width,
            image.grid_height,
            image.px_per_cell,
            image.cell_size_m,
            &image.line,
            image.line_width_px,
            image.marker_half_px,
            image.marker_depth_px,
        ));
        let mut patrols = lock(&self.patrols);
        if !patrols.iter().any(|e| e.image == *image) {
            patrols.push(PatrolEntry {
                image: image.clone(),
                raster: raster.clone(),
            });
            bound(&mut patrols);
        }
        raster
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::sensors::Image;

    /// A route from the cache is the one built fresh: the same points, cells and image,
    /// for a route seen before, a new one, and no cells at all (not the unset blank).
    #[test]
    fn cached_routes_are_the_fresh_ones() {
        let grid = Grid::from_ascii(&[
            "............",
            "....#.......",
            "....#...##..",
            "............",
        ]);
        let (cs, follow) = (0.05, FollowParams::default());
        let line = |n: i32, y: i32| -> Vec<Cell> { (1..n).map(|x| Cell::new(x, y)).collect() };
        let cache = ExecCache::default();
        for cells in [line(11, 0), line(11, 0), line(9, 3), Vec::new()] {
            let cached = cache.first_route(&grid, cs, &follow, &cells);
            let mut fresh = follow.route(&grid, cs);
            fresh.set(None, &cells, cs);
            assert_eq!(cached.cells(), fresh.cells());
            assert_eq!(cached.length(), fresh.length());
            for k in 0..20 {
                let s = f64::from(k) * 0.03;
                assert_eq!(cached.point_at(s), fresh.point_at(s));
            }
            for j in 0..40 {
                for i in 0..120 {
                    let (x, y) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
                    assert_eq!(cached.image().at_px(x, y), fresh.image().at_px(x, y));
                }
            }
        }
        assert_eq!(lock(&cache.routes).len(), 4, "the blank and three routes");
    }
}
