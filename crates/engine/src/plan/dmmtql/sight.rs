//! Line of sight between cell centres, under the grid's corner rule.

use crate::grid::Cell;

/// Whether the segment between the centres of `a` and `b` crosses only cells that
/// `free` accepts. Where it passes exactly through a cell corner, both cells beside the
/// corner must be free: the same rule as a diagonal move, so a visible target can always
/// be approached by some move. Cost: one `free` call per cell crossed.
pub fn line_of_sight(a: Cell, b: Cell, mut free: impl FnMut(Cell) -> bool) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let (nx, ny) = (i64::from(dx.abs()), i64::from(dy.abs()));
    let (sx, sy) = (dx.signum(), dy.signum());
    let (mut ix, mut iy) = (0i64, 0i64);
    let (mut x, mut y) = (a.x, a.y);
    while ix < nx || iy < ny {
        // Compare where the segment crosses the next vertical and horizontal cell edges.
        let horizontal = (1 + 2 * ix) * ny;
        let vertical = (1 + 2 * iy) * nx;
        if horizontal == vertical {
            if !free(Cell::new(x + sx, y)) || !free(Cell::new(x, y + sy)) {
                return false;
            }
            x += sx;
            y += sy;
            ix += 1;
            iy += 1;
        } else if horizontal < vertical {
            x += sx;
            ix += 1;
        } else {
            y += sy;
            iy += 1;
        }
        if !free(Cell::new(x, y)) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    #[test]
    fn line_of_sight_follows_the_corner_rule() {
        let g = Grid::from_ascii(&["....", ".#..", "...."]);
        let free = |c: Cell| g.is_free(c);
        assert!(line_of_sight(Cell::new(0, 0), Cell::new(3, 0), free));
        assert!(!line_of_sight(Cell::new(0, 1), Cell::new(3, 1), free));
        // Through the corner of the blocked cell: refused, as a diagonal move would be.
        assert!(!line_of_sight(Cell::new(0, 0), Cell::new(2, 2), free));
        assert!(line_of_sight(Cell::new(2, 0), Cell::new(3, 2), free));
        assert!(line_of_sight(Cell::new(1, 0), Cell::new(1, 0), free));
    }
}
