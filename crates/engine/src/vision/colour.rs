//! Marker colours by name, with the HSV ranges the blob detector accepts, and the
//! `[front, rear]` pairs that identify a car.
//!
//! CHOICE (the seed's Table 1 assigns colours but its values are not in our copy): the
//! ranges below, wide enough for an LED's halo under uneven light, narrow enough that
//! neighbouring names do not overlap. An LED's core often saturates to near white on a
//! camera; the halo carries the hue, so detection keys on the halo. "white" therefore
//! also fires on the core of any bright LED: use it only when no other LED is in view.

use super::VisionError;
use super::hsv::rgb_to_hsv;

/// A named marker colour: hue interval in degrees (wrapping through 0 when lo > hi),
/// saturation and value bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Colour {
    pub name: &'static str,
    /// The LED's nominal RGB (the renderer lights it so).
    pub rgb: [u8; 3],
    /// Accepted hue [lo, hi) in degrees; `None` for white (hue is meaningless).
    pub hue: Option<(f32, f32)>,
    pub s_min: f32,
    pub s_max: f32,
    pub v_min: f32,
}

const fn chroma(name: &'static str, rgb: [u8; 3], lo: f32, hi: f32) -> Colour {
    Colour {
        name,
        rgb,
        hue: Some((lo, hi)),
        s_min: 0.45,
        s_max: 1.0,
        v_min: 0.35,
    }
}

/// Every colour the tracker knows, in the order `--help` lists them.
pub const COLOURS: [Colour; 8] = [
    chroma("red", [255, 20, 20], 345.0, 15.0),
    chroma("orange", [255, 110, 0], 18.0, 38.0),
    chroma("yellow", [255, 220, 0], 45.0, 70.0),
    chroma("green", [20, 255, 40], 95.0, 145.0),
    chroma("cyan", [0, 230, 255], 170.0, 200.0),
    chroma("blue", [30, 40, 255], 220.0, 255.0),
    chroma("magenta", [255, 0, 220], 285.0, 330.0),
    Colour {
        name: "white",
        rgb: [255, 255, 255],
        hue: None,
        s_min: 0.0,
        s_max: 0.2,
        v_min: 0.85,
    },
];

impl Colour {
    /// The colour of that name (case-insensitive).
    pub fn by_name(name: &str) -> Option<Colour> {
        COLOURS
            .iter()
            .find(|c| c.name.eq_ignore_ascii_case(name.trim()))
            .copied()
    }

    /// The names, comma-separated, for error messages.
    pub fn names() -> String {
        COLOURS.map(|c| c.name).join(", ")
    }

    /// Whether a pixel of this HSV is this colour.
    #[inline]
    pub fn matches_hsv(&self, h: f32, s: f32, v: f32) -> bool {
        if s < self.s_min || s > self.s_max || v < self.v_min {
            return false;
        }
        match self.hue {
            None => true,
            Some((lo, hi)) if lo <= hi => h >= lo && h < hi,
            Some((lo, hi)) => h >= lo || h < hi,
        }
    }

    #[inline]
    pub fn matches(&self, rgb: [u8; 3]) -> bool {
        let (h, s, v) = rgb_to_hsv(rgb);
        self.matches_hsv(h, s, v)
    }
}

/// One car's two LEDs: position = their midpoint, heading = rear -> front. In TOML a
/// pair is `["front", "rear"]`, so `markers = [["red", "green"], ["blue", "yellow"]]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(try_from = "[String; 2]", into = "[String; 2]")]
pub struct MarkerPair {
    pub front: Colour,
    pub rear: Colour,
}

impl MarkerPair {
    /// A pair from two colour names.
    pub fn new(front: &str, rear: &str) -> Result<MarkerPair, VisionError> {
        let get = |n: &str| {
            Colour::by_name(n).ok_or_else(|| {
                VisionError::Invalid(format!(
                    "unknown marker colour `{n}`; known: {}",
                    Colour::names()
                ))
            })
        };
        Ok(MarkerPair {
            front: get(front)?,
            rear: get(rear)?,
        })
    }

    /// `FRONT,REAR[;FRONT,REAR...]`, e.g. `red,green;blue,yellow`. Every colour may be
    /// used once in the whole list: a colour on two LEDs makes acquisition ambiguous.
    pub fn parse_list(s: &str) -> Result<Vec<MarkerPair>, VisionError> {
        let mut out = Vec::new();
        for (i, car) in s.split(';').enumerate() {
            let parts: Vec<&str> = car.split(',').collect();
            if parts.len() != 2 {
                return Err(VisionError::Invalid(format!(
                    "car {}: expected FRONT,REAR (like red,green), found `{car}`",
                    i + 1
                )));
            }
            out.push(MarkerPair::new(parts[0], parts[1])?);
        }
        check_distinct(&out)?;
        Ok(out)
    }
}

impl TryFrom<[String; 2]> for MarkerPair {
    type Error = VisionError;

    fn try_from(v: [String; 2]) -> Result<MarkerPair, VisionError> {
        MarkerPair::new(&v[0], &v[1])
    }
}

impl From<MarkerPair> for [String; 2] {
    fn from(p: MarkerPair) -> [String; 2] {
        [p.front.name.to_string(), p.rear.name.to_string()]
    }
}

/// Every LED of every car has its own colour.
pub fn check_distinct(pairs: &[MarkerPair]) -> Result<(), VisionError> {
    if pairs.is_empty() {
        return Err(VisionError::Invalid(
            "no cars: give at least one FRONT,REAR pair".into(),
        ));
    }
    let mut seen: Vec<&str> = Vec::new();
    for p in pairs {
        for c in [p.front.name, p.rear.name] {
            if seen.contains(&c) {
                return Err(VisionError::Invalid(format!(
                    "colour `{c}` is on two LEDs; each LED needs its own colour (known: {})",
                    Colour::names()
                )));
            }
            seen.push(c);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_nominal_colour_matches_only_its_own_name() {
        for c in COLOURS {
            let hits: Vec<&str> = COLOURS
                .iter()
                .filter(|o| o.matches(c.rgb))
                .map(|o| o.name)
                .collect();
            assert_eq!(hits, vec![c.name], "{}", c.name);
        }
        for grey in [[128, 128, 128], [30, 30, 30], [200, 190, 180]] {
            assert!(COLOURS.iter().all(|c| !c.matches(grey)), "{grey:?}");
        }
    }

    #[test]
    fn hue_ranges_do_not_overlap() {
        for h in 0..360 {
            let n = COLOURS
                .iter()
                .filter(|c| c.matches_hsv(h as f32, 1.0, 1.0))
                .count();
            assert!(n <= 1, "hue {h} in {n} colours");
        }
    }

    #[test]
    fn red_wraps_through_zero() {
        let red = Colour::by_name("RED").unwrap();
        assert!(red.matches_hsv(350.0, 0.9, 0.9) && red.matches_hsv(5.0, 0.9, 0.9));
        assert!(!red.matches_hsv(20.0, 0.9, 0.9));
    }

    #[test]
    fn pairs_read_from_toml() {
        #[derive(Debug, serde::Deserialize, serde::Serialize)]
        struct T {
            markers: Vec<MarkerPair>,
        }
        let t: T = toml::from_str(r#"markers = [["red", "green"], ["Blue", "yellow"]]"#).unwrap();
        assert_eq!(
            t.markers,
            MarkerPair::parse_list("red,green;blue,yellow").unwrap()
        );
        let back = toml::to_string(&t).unwrap();
        assert!(back.contains(r#""blue""#), "{back}");
        let e = toml::from_str::<T>("markers = [[\"red\", \"pink\"]]").unwrap_err();
        assert!(e.to_string().contains("`pink`"), "{e}");
        assert!(e.to_string().contains("line 1"), "{e}");
    }

    #[test]
    fn pairs_parse_and_faults_are_explained() {
        let p = MarkerPair::parse_list("red,green; blue ,yellow").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!((p[1].front.name, p[1].rear.name), ("blue", "yellow"));
        let e = MarkerPair::parse_list("red,pink").unwrap_err().to_string();
        assert!(e.contains("`pink`") && e.contains("magenta"), "{e}");
        let e = MarkerPair::parse_list("red").unwrap_err().to_string();
        assert!(e.contains("FRONT,REAR"), "{e}");
        let e = MarkerPair::parse_list("red,green;green,blue").unwrap_err();
        assert!(e.to_string().contains("`green` is on two LEDs"), "{e}");
    }
}
