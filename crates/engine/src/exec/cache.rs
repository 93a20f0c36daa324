//! What the executions of one experiment compute alike, computed by the first one that
//! needs it and shared by the others (on any worker thread): the follower's route for
//! each first route driven (its string pulling), and each patrol's line image. An entry
//! keeps what it was computed from, so a cache that serves other worlds too only misses;
//! it holds at most [`KEPT_ROUTES`] routes and [`KEPT_BYTES`] of images, the oldest going
//! first.

use crate::control::follow::FollowParams;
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
}

/// A route as `follow.route(grid, cell_size_m)` then `set(None, cells, cell_size_m)`
/// builds it; no cells: before its first `set`.
struct RouteEntry {
    grid: Grid,
    cell_size_m: f64,
    follow: FollowParams,
    cells: Vec<Cell>,
    route: Route,
}

impl RouteEntry {
    fn is(&self, grid: &Grid, cell_size_m: f64, follow: &FollowParams, cells: &[Cell]) -> bool {
        self.cells == cells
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
        let find = |cells: &[Cell]| {
            lock(&self.routes)
                .iter()
                .find(|e| e.is(grid, cell_size_m, follow, cells))
                .map(|e| e.route.clone())
        };
        if let Some(r) = find(cells) {
            return r;
        }
        let blank = find(&[]).unwrap_or_else(|| {
            let r = follow.route(grid, cell_size_m);
            self.keep_route(grid, cell_size_m, follow, &[], &r);
            r
        });
        let mut route = blank;
        route.set(None, cells, cell_size_m);
        self.keep_route(grid, cell_size_m, follow, cells, &route);
        route
    }

    fn keep_route(
        &self,
        grid: &Grid,
        cell_size_m: f64,
        follow: &FollowParams,
        cells: &[Cell],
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
            cells: cells.to_vec(),
            route: route.clone(),
        });
        if routes.len() > KEPT_ROUTES {
            routes.remove(0);
        }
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
