//! `amrlab calibrate`: the camera's homography pixel -> metres from the map's corners.

use super::{Failure, bad_input, failed};
use amrlab_engine::grid::read_map;
use amrlab_engine::vision::calib::parse_corners;
use amrlab_engine::vision::{Calibration, Image};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// A frame of the camera (PNG or JPEG) showing the whole map.
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// The map's four corners in pixels, clockwise from its top-left: "x,y;x,y;x,y;x,y".
    #[arg(long, allow_hyphen_values = true)]
    pub corners: String,
    /// The floor size the corners span, metres: W,H.
    #[arg(long, conflicts_with_all = ["map", "cell_size_m"])]
    pub size_m: Option<String>,
    /// Or: the map file whose width x height cells the corners span ...
    #[arg(long, requires = "cell_size_m")]
    pub map: Option<PathBuf>,
    /// ... with this cell size, metres.
    #[arg(long, requires = "map")]
    pub cell_size_m: Option<f64>,
    /// Where to write the calibration TOML.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Image corners given as pixels must lie on the image (a little outside is a typo).
pub(crate) fn corners_on_image(
    corners_arg: &str,
    image: &Image,
) -> Result<[(f64, f64); 4], Failure> {
    let corners = parse_corners(corners_arg).map_err(bad_input)?;
    let (w, h) = (image.width() as f64, image.height() as f64);
    for (i, c) in corners.iter().enumerate() {
        if c.0 < 0.0 || c.1 < 0.0 || c.0 > w || c.1 > h {
            return Err(bad_input(format!(
                "--corners: corner {} ({}, {}) is off the {w}x{h} image",
                i + 1,
                c.0,
                c.1
            )));
        }
    }
    Ok(corners)
}

fn floor_size(args: &CalibrateArgs) -> Result<(f64, f64), Failure> {
    if let Some(s) = &args.size_m {
        let v: Vec<Option<f64>> = s
            .split(',')
            .map(|p| {
                p.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0)
            })
            .collect();
        return match v[..] {
            [Some(w), Some(h)] => Ok((w, h)),
            _ => Err(bad_input(format!(
                "--size-m: expected W,H in metres, both positive (like 1.85,1.45), found `{s}`"
            ))),
        };
    }
    match (&args.map, args.cell_size_m) {
        (Some(map), Some(cell)) => {
            if !(cell > 0.0 && cell.is_finite()) {
                return Err(bad_input(format!(
                    "--cell-size-m must be positive metres, found {cell}"
                )));
            }
            let g = read_map(map).map_err(|e| {
                bad_input(format!(
                    "{}:{}:{}: {}",
                    map.display(),
                    e.line,
                    e.column,
                    e.message
                ))
            })?;
            Ok((g.width() as f64 * cell, g.height() as f64 * cell))
        }
        _ => Err(bad_input(
            "give the floor size: --size-m W,H, or --map FILE --cell-size-m S",
        )),
    }
}

pub(crate) fn load_image(path: &Path) -> Result<Image, Failure> {
    Image::load(path).map_err(bad_input)
}

pub fn cmd_calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    let image = load_image(&args.image)?;
    let corners = corners_on_image(&args.corners, &image)?;
    let (w_m, h_m) = floor_size(args)?;
    let cal = Calibration::from_corners(corners, w_m, h_m, (image.width(), image.height()))
        .map_err(bad_input)?;
    cal.save(&args.output).map_err(failed)?;
    // Pixels per metre along the top edge: a quick check that the numbers are sane.
    let top = (corners[1].0 - corners[0].0).hypot(corners[1].1 - corners[0].1) / w_m;
    println!(
        "wrote {}: {}x{} px image, {w_m:.3} x {h_m:.3} m floor, about {top:.0} px/m along the top edge",
        args.output.display(),
        image.width(),
        image.height()
    );
    Ok(())
}
