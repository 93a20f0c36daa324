//! Occupancy grids, cells and the 8 moves (seed sec. 3.1, Eq. 2-3).
//!
//! (0,0) is the top-left cell and y grows downward, as in the Moving AI format.

mod movingai;
mod scen;

pub use movingai::{MapError, parse_map, read_map, write_map};
pub use scen::{Problem, ScenError, Scenario, Selection, parse_scen, read_scen};

use std::f64::consts::SQRT_2;

/// `v.floor() as i32` to the bit (saturating, NaN to 0) without the call: the build's
/// target has no rounding instruction, so `floor` is a library routine of some twenty
/// instructions, and the executor turns points into cells half a million times a run.
#[inline]
pub fn floor_i32(v: f64) -> i32 {
    let t = v as i32;
    // Truncation went up (a negative fraction): one less, as floor does.
    if f64::from(t) > v {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// A grid cell. Signed so that neighbour arithmetic can step off the map and be rejected.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
}

impl Cell {
    pub const fn new(x: i32, y: i32) -> Self {
        Cell { x, y }
    }

    /// Euclidean distance between cell centres, in cells.
    pub fn dist(self, other: Cell) -> f64 {
        let dx = f64::from(self.x - other.x);
        let dy = f64::from(self.y - other.y);
        (dx * dx + dy * dy).sqrt()
    }

    /// The cell's centre in metres, cells of `cell_size_m`.
    pub fn centre_m(self, cell_size_m: f64) -> (f64, f64) {
        (
            (f64::from(self.x) + 0.5) * cell_size_m,
            (f64::from(self.y) + 0.5) * cell_size_m,
        )
    }

    /// The cell that holds the point (`x`, `y`) on cells of side `side` (the point's
    /// length unit): `(x / side).floor() as i32` each way.
    pub fn containing(x: f64, y: f64, side: f64) -> Cell {
        Cell::new(floor_i32(x / side), floor_i32(y / side))
    }

    /// Chebyshev (king-move) distance, in cells.
    pub fn chebyshev(self, other: Cell) -> i32 {
        (self.x - other.x).abs().max((self.y - other.y).abs())
    }

    pub fn step(self, m: Move) -> Cell {
        let (dx, dy) = m.delta();
        Cell::new(self.x + dx, self.y + dy)
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// The 8 actions of seed Eq. 3, in the fixed order that decides every tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Move {
    N,
    NE,
    E,
    SE,
    S,
    SW,
    W,
    NW,
}

impl Move {
    pub const ALL: [Move; 8] = [
        Move::N,
        Move::NE,
        Move::E,
        Move::SE,
        Move::S,
        Move::SW,
        Move::W,
        Move::NW,
    ];

    pub const fn index(self) -> usize {
        self as usize
    }

    pub const fn delta(self) -> (i32, i32) {
        match self {
            Move::N => (0, -1),
            Move::NE => (1, -1),
            Move::E => (1, 0),
            Move::SE => (1, 1),
            Move::S => (0, 1),
            Move::SW => (-1, 1),
            Move::W => (-1, 0),
            Move::NW => (-1, -1),
        }
    }

    pub const fn is_diagonal(self) -> bool {
        (self as usize) % 2 == 1
    }

    /// Step length in cells: 1 straight, sqrt 2 diagonal (Eq. 5 on the grid).
    pub fn cost(self) -> f64 {
        if self.is_diagonal() { SQRT_2 } else { 1.0 }
    }

    /// The move from `a` to its neighbour `b`, if they are neighbours.
    pub fn between(a: Cell, b: Cell) -> Option<Move> {
        let d = (b.x - a.x, b.y - a.y);
        Move::ALL.into_iter().find(|m| m.delta() == d)
    }
}

/// Whether a diagonal move may pass a blocked orthogonal neighbour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CornerRule {
    /// Both orthogonal neighbours must be free (the Moving AI rule; our default).
    #[default]
    NoCut,
    /// One free orthogonal neighbour is enough.
    CutOne,
    /// Diagonals ignore their orthogonal neighbours.
    CutBoth,
}

/// An occupancy grid. `blocked[y * width + x]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    width: usize,
    height: usize,
    blocked: Vec<bool>,
    corner: CornerRule,
}

impl Grid {
    /// An all-free grid.
    pub fn new(width: usize, height: usize) -> Self {
        Grid {
            width,
            height,
            blocked: vec![false; width * height],
            corner: CornerRule::NoCut,
        }
    }

    /// Build from rows of text where `#`, `@`, `O`, `T` and `W` are blocked (tests and docs).
    pub fn from_ascii(rows: &[&str]) -> Self {
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.len());
        let mut g = Grid::new(width, height);
        for (y, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                if matches!(ch, '#' | '@' | 'O' | 'T' | 'W') {
                    g.set_blocked(Cell::new(x as i32, y as i32), true);
                }
            }
        }
        g
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn len(&self) -> usize {
        self.blocked.len()
    }

    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty()
    }

    pub fn corner_rule(&self) -> CornerRule {
        self.corner
    }

    pub fn with_corner_rule(mut self, corner: CornerRule) -> Self {
        self.corner = corner;
        self
    }

    pub fn in_bounds(&self, c: Cell) -> bool {
        c.x >= 0 && c.y >= 0 && (c.x as usize) < self.width && (c.y as usize) < self.height
    }

    /// Flat index of an in-bounds cell.
    pub fn index(&self, c: Cell) -> usize {
        debug_assert!(self.in_bounds(c));
        c.y as usize * self.width + c.x as usize
    }

    pub fn cell(&self, index: usize) -> Cell {
        Cell::new((index % self.width) as i32, (index / self.width) as i32)
    }

    /// Free and on the map.
    pub fn is_free(&self, c: Cell) -> bool {
        self.in_bounds(c) && !self.blocked[self.index(c)]
    }

    pub fn is_blocked(&self, c: Cell) -> bool {
        !self.is_free(c)
    }

    pub fn set_blocked(&mut self, c: Cell, blocked: bool) {
        let i = self.index(c);
        self.blocked[i] = blocked;
    }

    pub fn free_count(&self) -> usize {
        self.blocked.iter().filter(|b| !**b).count()
    }

    /// The cell reached by `m` from `from`, if the move is legal under the corner rule.
    pub fn step(&self, from: Cell, m: Move) -> Option<Cell> {
        let to = from.step(m);
        if !self.is_free(to) {
            return None;
        }
        if m.is_diagonal() {
            let (dx, dy) = m.delta();
            let a = self.is_free(Cell::new(from.x + dx, from.y));
            let b = self.is_free(Cell::new(from.x, from.y + dy));
            let ok = match self.corner {
                CornerRule::NoCut => a && b,
                CornerRule::CutOne => a || b,
                CornerRule::CutBoth => true,
            };
            if !ok {
                return None;
            }
        }
        Some(to)
    }

    /// Legal moves from a cell, in the fixed move order.
    pub fn neighbours(&self, from: Cell) -> impl Iterator<Item = (Move, Cell)> + '_ {
        Move::ALL
            .into_iter()
            .filter_map(move |m| self.step(from, m).map(|c| (m, c)))
    }

    /// Enlarge every obstacle by `r` cells (Chebyshev), seed sec. 4.2's safety margin.
    /// O(cells) for any `r`: the Chebyshev dilation is a dilation along x, then along y,
    /// each a window count over prefix sums.
    pub fn inflated(&self, r: usize) -> Grid {
        if r == 0 {
            return self.clone();
        }
        let (w, h) = (self.width, self.height);
        // A window wider than the map covers it all.
        let r = r.min(w.max(h));
        let window =
            |flags: &mut dyn FnMut(usize) -> bool, n: usize, out: &mut dyn FnMut(usize, bool)| {
                let mut prefix = vec![0u32; n + 1];
                for i in 0..n {
                    prefix[i + 1] = prefix[i] + u32::from(flags(i));
                }
                for i in 0..n {
                    let (lo, hi) = (i.saturating_sub(r), (i + r + 1).min(n));
                    out(i, prefix[hi] > prefix[lo]);
                }
            };
        let mut along_x = vec![false; w * h];
        for y in 0..h {
            window(&mut |x| self.blocked[y * w + x], w, &mut |x, b| {
                along_x[y * w + x] = b
            });
        }
        let mut out = self.clone();
        for x in 0..w {
            window(&mut |y| along_x[y * w + x], h, &mut |y, b| {
                out.blocked[y * w + x] = b
            });
        }
        out
    }

    /// The transition table: `next[i * 8 + a]` is the flat index reached by action `a`
    /// from cell `i`, or [`Transitions::BLOCKED`]. The Q-learning hot loop reads only this.
    pub fn transitions(&self) -> Transitions {
        let mut next = vec![Transitions::BLOCKED; self.len() * 8];
        for i in 0..self.len() {
            if self.blocked[i] {
                continue;
            }
            let c = self.cell(i);
            for m in Move::ALL {
                if let Some(n) = self.step(c, m) {
                    next[i * 8 + m.index()] = self.index(n) as u32;
                }
            }
        }
        Transitions { next }
    }
}

/// Precomputed legal moves of a grid (see [`Grid::transitions`]).
#[derive(Debug, Clone)]
pub struct Transitions {
    pub next: Vec<u32>,
}

impl Transitions {
    pub const BLOCKED: u32 = u32::MAX;

    #[inline]
    pub fn get(&self, state: usize, action: usize) -> u32 {
        self.next[state * 8 + action]
    }
}

/// Path length in cells (seed Eq. 5 over cell centres).
pub fn path_length(path: &[Cell]) -> f64 {
    path.windows(2).map(|w| w[0].dist(w[1])).sum()
}

/// Number of direction changes along a path.
pub fn path_turns(path: &[Cell]) -> u32 {
    let dirs: Vec<(i32, i32)> = path
        .windows(2)
        .map(|w| (w[1].x - w[0].x, w[1].y - w[0].y))
        .collect();
    dirs.windows(2).filter(|d| d[0] != d[1]).count() as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i32_is_floor_as_i32() {
        let edges = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_999,
            -2.000_000_001,
            1e-300,
            -1e-300,
            2_147_483_647.5,
            2_147_483_648.0,
            -2_147_483_648.0,
            -2_147_483_648.5,
            -3e9,
            3e9,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let random = (0..100_000).map(|_| {
            // xorshift: values over many magnitudes and both signs.
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x as i64 as f64) * 2f64.powi((x % 64) as i32 - 90)
        });
        for v in edges.into_iter().chain(random) {
            assert_eq!(floor_i32(v), v.floor() as i32, "{v:e}");
        }
        assert_eq!(Cell::containing(-0.01, 0.12, 0.05), Cell::new(-1, 2));
    }

    #[test]
    fn move_order_and_costs() {
        assert_eq!(Move::ALL[0].delta(), (0, -1));
        assert_eq!(Move::ALL[3].delta(), (1, 1));
        assert!(Move::NE.is_diagonal() && !Move::E.is_diagonal());
        assert_eq!(
            Move::between(Cell::new(2, 2), Cell::new(1, 3)),
            Some(Move::SW)
        );
        assert_eq!(Move::between(Cell::new(2, 2), Cell::new(4, 2)), None);
    }

    #[test]
    fn corner_rules() {
        let g = Grid::from_ascii(&["..", "#."]);
        let from = Cell::new(0, 0);
        assert_eq!(g.step(from, Move::SE), None, "no corner cutting by default");
        let cut = g.clone().with_corner_rule(CornerRule::CutOne);
        assert_eq!(cut.step(from, Move::SE), Some(Cell::new(1, 1)));
        let both = Grid::from_ascii(&[".#", "#."]).with_corner_rule(CornerRule::CutOne);
        assert_eq!(both.step(from, Move::SE), None);
        let any = Grid::from_ascii(&[".#", "#."]).with_corner_rule(CornerRule::CutBoth);
        assert_eq!(any.step(from, Move::SE), Some(Cell::new(1, 1)));
    }

    #[test]
    fn off_map_and_blocked_are_illegal() {
        let g = Grid::from_ascii(&[".#", ".."]);
        assert_eq!(g.step(Cell::new(0, 0), Move::N), None);
        assert_eq!(g.step(Cell::new(0, 0), Move::E), None);
        assert_eq!(g.step(Cell::new(0, 0), Move::S), Some(Cell::new(0, 1)));
        let t = g.transitions();
        assert_eq!(t.get(0, Move::S.index()), 2);
        assert_eq!(t.get(0, Move::E.index()), Transitions::BLOCKED);
    }

    #[test]
    fn length_and_turns() {
        let p = [
            Cell::new(0, 0),
            Cell::new(1, 1),
            Cell::new(2, 1),
            Cell::new(3, 1),
        ];
        assert!((path_length(&p) - (SQRT_2 + 2.0)).abs() < 1e-12);
        assert_eq!(path_turns(&p), 1);
    }

    #[test]
    fn inflation_grows_obstacles() {
        let g = Grid::from_ascii(&["...", ".#.", "..."]);
        assert_eq!(g.inflated(1).free_count(), 0);
        assert_eq!(g.inflated(0), g);
    }

    #[test]
    fn inflation_matches_the_chebyshev_definition_for_any_radius() {
        let g = Grid::from_ascii(&["#.........", "....#.....", "..........", ".........#"]);
        for r in [1, 2, 3, 9, 100_000, usize::MAX] {
            let fast = g.inflated(r);
            for i in 0..g.len() {
                let c = g.cell(i);
                let near = (0..g.len()).any(|j| {
                    let o = g.cell(j);
                    g.is_blocked(o)
                        && (o.x - c.x).unsigned_abs().max((o.y - c.y).unsigned_abs()) as usize <= r
                });
                assert_eq!(fast.is_blocked(c), near, "r {r} at {c}");
            }
        }
    }
}
