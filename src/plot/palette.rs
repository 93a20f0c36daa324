//! One colour per planner name, the same in every figure and every experiment: Okabe and
//! Ito's palette for colour-blind readers (Okabe & Ito 2008, "Color Universal Design"),
//! without its black (the routes and whiskers are black). The paper's four planners have
//! fixed colours; any other name takes the colour its name hashes to (FNV-1a, so the same
//! name gets the same colour in every run and on every machine), and only when two names
//! of one figure land on the same colour does the later of them (in name order) move on to
//! the next free one.

use plotters::style::RGBColor;

/// Okabe-Ito: blue, bluish green, vermillion, reddish purple, orange, sky blue, yellow.
pub const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
];

/// The paper's planners and their places in [`COLOURS`].
const FIXED: [(&str, usize); 4] = [("QL", 0), ("DMMTQL", 1), ("DOQL", 2), ("A*", 3)];

fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The colour a name asks for: its fixed one, or the one its hash picks.
fn preferred(name: &str) -> usize {
    FIXED
        .iter()
        .find(|(n, _)| *n == name)
        .map_or((fnv1a(name) % COLOURS.len() as u64) as usize, |&(_, i)| i)
}

/// The colours of the planners of one figure, in the order given.
pub fn colours<S: AsRef<str>>(names: &[S]) -> Vec<RGBColor> {
    let mut slot: Vec<Option<usize>> = vec![None; names.len()];
    let mut taken = [false; COLOURS.len()];
    // The fixed names first, then the others in name order: the outcome does not depend
    // on the order of the rows.
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by_key(|&i| {
        let n = names[i].as_ref();
        (!FIXED.iter().any(|(f, _)| *f == n), n.to_string())
    });
    for i in order {
        let want = preferred(names[i].as_ref());
        let free = (0..COLOURS.len())
            .map(|k| (want + k) % COLOURS.len())
            .find(|&k| !taken[k]);
        // More planners than colours: the rest share, by their own preference.
        let k = free.unwrap_or(want);
        taken[k] = true;
        slot[i] = Some(k);
    }
    slot.into_iter().map(|k| COLOURS[k.unwrap_or(0)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_keeps_its_colour_whatever_else_is_drawn() {
        let a = colours(&["QL", "DMMTQL", "A*"]);
        let b = colours(&["DOQL", "A*", "QL"]);
        assert_eq!(a[0], b[2], "QL");
        assert_eq!(a[2], b[1], "A*");
        assert_eq!(a[0], COLOURS[0]);
        // Rows reordered: every name keeps its colour.
        let names = [
            "DMMTQL no target",
            "DMMTQL",
            "DMMTQL alpha 0",
            "DMMTQL no metric",
        ];
        let fwd = colours(&names);
        let rev: Vec<&str> = names.iter().rev().copied().collect();
        let back = colours(&rev);
        for (i, c) in fwd.iter().enumerate() {
            assert_eq!(*c, back[names.len() - 1 - i], "{}", names[i]);
        }
        let mut distinct = fwd.clone();
        distinct.dedup();
        assert_eq!(distinct.len(), 4, "four names, four colours");
    }
}
