//! Where each obstacle has been over the last `trail_s`: the cells its centre crossed,
//! and the places where it turned back. A patrol drives the same beat again and again.
//! Two uses, both built from tracked positions only (what a camera gives), like the
//! `observed` prediction:
//! - the prediction's beat ([`Trails::beat`]): an obstacle heading for a place where it
//!   was seen to turn back is predicted to turn there again and come back (a velocity
//!   alone says it drives on for ever);
//! - recovery's replan avoids the crossed cells as well as the horizon's prediction,
//!   since a way round that avoids only the latter leads back into the beat once the
//!   obstacle turns.

use super::cells_within;
use crate::grid::Cell;
use nalgebra::Vector2;

/// An obstacle's beat (see [`Trails::beat`]): where it turned back, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beat {
    /// The turn it heads for.
    pub ahead: Vector2<f64>,
    /// The turn it comes from (`None`: none seen).
    pub behind: Option<Vector2<f64>>,
}

/// How far off an obstacle's direction of travel a turn may lie and still be the one it
/// heads for, rad (CHOICE 30 degrees: a velocity estimated over a few frames points a
/// little off the beat, most of all just after a turn).
pub const BEAT_CONE_RAD: f64 = std::f64::consts::FRAC_PI_6;

/// How each obstacle moved lately: where its motion points, from where.
#[derive(Debug, Clone, Copy, Default)]
struct Heading {
    /// The position the last direction was taken from.
    anchor: Option<Vector2<f64>>,
    dir: Option<Vector2<f64>>,
}

/// The recent cells and turns of each tracked obstacle.
#[derive(Debug, Clone)]
pub struct Trails {
    window_s: f64,
    cell_size_m: f64,
    /// Per obstacle: each cell crossed and when it was last seen there, oldest first.
    seen: Vec<Vec<(Cell, f64)>>,
    /// Per obstacle: where it turned back, and when, oldest first.
    turns: Vec<Vec<(Vector2<f64>, f64)>>,
    heading: Vec<Heading>,
}

impl Trails {
    /// Trails of `obstacles` obstacles on cells of side `cell_size_m`, kept `window_s`
    /// (0 = none kept).
    pub fn new(obstacles: usize, cell_size_m: f64, window_s: f64) -> Self {
        Trails {
            window_s: window_s.max(0.0),
            cell_size_m,
            seen: vec![Vec::new(); obstacles],
            turns: vec![Vec::new(); obstacles],
            heading: vec![Heading::default(); obstacles],
        }
    }

    /// Take the obstacles' positions observed at `time_s` (obstacle k at `positions[k]`).
    pub fn observe(&mut self, time_s: f64, positions: impl IntoIterator<Item = Vector2<f64>>) {
        if self.window_s <= 0.0 {
            return;
        }
        let cs = self.cell_size_m;
        let window = self.window_s + 1e-9;
        for (k, p) in positions.into_iter().enumerate().take(self.seen.len()) {
            let trail = &mut self.seen[k];
            let c = Cell::containing(p.x, p.y, cs);
            match trail.iter_mut().find(|(d, _)| *d == c) {
                Some(e) => e.1 = time_s,
                None => trail.push((c, time_s)),
            }
            trail.retain(|&(_, t)| time_s - t <= window);
            // The direction is taken over half a cell of motion, so that a camera's jitter
            // or a turn in place makes no turn; a direction that flips (more than 120
            // degrees) turned back at the last anchor, within half a cell of the
            // farthest point reached.
            let h = &mut self.heading[k];
            let Some(anchor) = h.anchor else {
                h.anchor = Some(p);
                continue;
            };
            let d = p - anchor;
            if d.norm() >= 0.5 * cs {
                let dir = d / d.norm();
                if h.dir.is_some_and(|old| old.dot(&dir) < -0.5) {
                    self.turns[k].push((anchor, time_s));
                }
                h.dir = Some(dir);
                h.anchor = Some(p);
            }
            self.turns[k].retain(|&(_, t)| time_s - t <= window);
        }
    }

    /// Obstacle `k`'s beat, seen from where it is, `p`, moving at `v`: the nearest place
    /// ahead where it was seen to turn back (within [`BEAT_CONE_RAD`] of its direction of
    /// travel), and the nearest behind, farther than a cell. `None` while it stands, or when
    /// it was seen to turn nowhere ahead: nothing says it will turn.
    pub fn beat(&self, k: usize, p: Vector2<f64>, v: Vector2<f64>) -> Option<Beat> {
        let speed = v.norm();
        if speed < 1e-6 {
            return None;
        }
        let dir = v / speed;
        let cos = BEAT_CONE_RAD.cos();
        let mut ahead: Option<(f64, Vector2<f64>)> = None;
        let mut behind: Option<(f64, Vector2<f64>)> = None;
        for &(q, _) in self.turns.get(k)? {
            let r = q - p;
            let d = r.norm();
            // Within a cell: the turn it is making now, or just made.
            if d < self.cell_size_m {
                continue;
            }
            let c = r.dot(&dir) / d;
            let slot = if c >= cos {
                &mut ahead
            } else if c <= -cos {
                &mut behind
            } else {
                continue;
            };
            if slot.is_none_or(|(b, _)| d < b) {
                *slot = Some((d, q));
            }
        }
        Some(Beat {
            ahead: ahead?.1,
            behind: behind.map(|(_, q)| q),
        })
    }

    /// Obstacle `k` was seen to turn back within the window: it shuttles.
    pub fn turned(&self, k: usize) -> bool {
        self.turns.get(k).is_some_and(|t| !t.is_empty())
    }

    /// The cells whose centres lie within `r` (m) of a cell obstacle `k` crossed, each once.
    pub fn cells_near(&self, k: usize, r: f64) -> Vec<Cell> {
        let cs = self.cell_size_m;
        let mut out: Vec<Cell> = self
            .seen
            .get(k)
            .into_iter()
            .flatten()
            .flat_map(|&(c, _)| {
                let (x, y) = c.centre_m(cs);
                cells_within(Vector2::new(x, y), r, cs)
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }
}

/// A patrol along y = 0.125 between x = 0.3 and 0.75 at 0.44 m/s, first seen at x = 0.5
/// heading +x, observed every 0.05 s until `until_s` (for this module's tests and the
/// prediction's).
#[cfg(test)]
pub(super) fn patrol(until_s: f64) -> (Trails, Vector2<f64>) {
    let mut t = Trails::new(1, 0.05, 10.0);
    let mut p = Vector2::new(0.5, 0.125);
    let mut dir = 1.0;
    for i in 0..=((until_s / 0.05).round() as i32) {
        t.observe(f64::from(i) * 0.05, [p]);
        p.x += dir * 0.022;
        if p.x >= 0.75 || p.x <= 0.3 {
            dir = -dir;
        }
    }
    (t, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trail_keeps_the_cells_crossed_within_its_window_and_nothing_without_one() {
        let mut t = Trails::new(1, 0.05, 1.0);
        for i in 0..10 {
            t.observe(
                f64::from(i) * 0.2,
                [Vector2::new(0.025 + 0.05 * f64::from(i), 0.025)],
            );
        }
        // Seen at 1.8 s: cells 4..=9 (0.8 s .. 1.8 s), not the older ones.
        let cells = t.cells_near(0, 0.0);
        assert_eq!(cells, (4..10).map(|x| Cell::new(x, 0)).collect::<Vec<_>>());
        // Enlarged by a cell: the rows either side too.
        assert!(t.cells_near(0, 0.051).contains(&Cell::new(5, 1)));
        let mut off = Trails::new(1, 0.05, 0.0);
        off.observe(0.0, [Vector2::new(0.025, 0.025)]);
        assert!(off.cells_near(0, 1.0).is_empty());
    }

    #[test]
    fn the_beat_ends_where_the_obstacle_was_seen_to_turn_not_where_it_was_first_seen() {
        // Heading +x from the start, before any turn: nothing ahead says it will turn.
        let (t, p) = patrol(0.3);
        assert_eq!(t.beat(0, p, Vector2::new(0.44, 0.0)), None);
        // After the turn at x = 0.75, heading -x: where it was first seen (0.5) is not
        // a turn; ahead it turned nowhere yet.
        let (t, p) = patrol(1.0);
        assert!(p.x < 0.75 && p.x > 0.5, "{p:?}");
        assert_eq!(t.beat(0, p, Vector2::new(-0.44, 0.0)), None);
        // Heading -x it turns at 0.3 and comes back +x: the turn at 0.75 lies ahead,
        // the one at 0.3 behind.
        let (t, p) = patrol(2.0);
        let b = t.beat(0, p, Vector2::new(0.44, 0.0)).expect("a beat");
        assert!((b.ahead.x - 0.75).abs() < 0.03, "{p:?} {b:?}");
        assert!(
            b.behind.is_some_and(|q| (q.x - 0.3).abs() < 0.03),
            "{p:?} {b:?}"
        );
        // A velocity a little off the line still heads for the same turn; one well
        // off it (45 degrees) heads for none.
        let off = t.beat(0, p, Vector2::new(0.44, 0.1)).expect("a beat");
        assert_eq!(off.ahead, b.ahead);
        assert_eq!(t.beat(0, p, Vector2::new(0.44, 0.44)), None);
        // Standing, no beat.
        assert_eq!(t.beat(0, p, Vector2::zeros()), None);
    }
}
