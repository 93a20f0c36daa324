//! `amrlab map from-image`: a Moving AI map from a photo of the empty arena.

use super::calibrate::{corners_on_image, load_image};
use super::{Failure, bad_input, failed};
use amrlab_engine::grid::write_map;
use amrlab_engine::vision::mapimg::{MapFromImage, map_from_calibration, parse_size};
use amrlab_engine::vision::{Calibration, map_from_image};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct FromImageArgs {
    /// A photo (PNG or JPEG) of the empty arena: cars off the floor.
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// The camera's calibration (`amrlab calibrate`): cells are looked up through its lens,
    /// so distortion and tilt bend no edge cell.
    #[arg(long, conflicts_with = "corners", required_unless_present = "corners")]
    pub calibration: Option<PathBuf>,
    /// Or: the map's four corners in pixels, clockwise from its top-left,
    /// "x,y;x,y;x,y;x,y" (a straight homography: no lens distortion).
    #[arg(long, allow_hyphen_values = true)]
    pub corners: Option<String>,
    /// Cells across and down, WIDTHxHEIGHT (the seed's map is 37x29).
    #[arg(long)]
    pub size: String,
    /// Enlarge every obstacle by N cells (the seed's safety margin, sec. 4.2).
    #[arg(long, default_value_t = 0)]
    pub inflate: usize,
    /// A sample is dark below this fraction of the floor's brightness.
    #[arg(long, default_value_t = 0.5)]
    pub dark_ratio: f64,
    /// Where to write the .map file.
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn cmd_map_from_image(args: &FromImageArgs) -> Result<(), Failure> {
    let (w, h) = parse_size(&args.size, 4096, "--size (cells)").map_err(bad_input)?;
    if !(args.dark_ratio > 0.0 && args.dark_ratio < 1.0) {
        return Err(bad_input(format!(
            "--dark-ratio must be between 0 and 1, found {}",
            args.dark_ratio
        )));
    }
    let image = load_image(&args.image)?;
    let params = MapFromImage {
        inflate: args.inflate,
        dark_ratio: args.dark_ratio,
        ..MapFromImage::new(w, h)
    };
    let grid = match (&args.calibration, &args.corners) {
        (Some(path), _) => {
            let cal = Calibration::load(path).map_err(bad_input)?;
            map_from_calibration(&image, &cal, &params)
        }
        (None, Some(c)) => map_from_image(&image, corners_on_image(c, &image)?, &params),
        (None, None) => return Err(bad_input("give --calibration FILE or --corners")),
    }
    .map_err(bad_input)?;
    std::fs::write(&args.output, write_map(&grid))
        .map_err(|e| failed(format!("{}: {e}", args.output.display())))?;
    println!(
        "wrote {}: {w}x{h} cells, {} blocked",
        args.output.display(),
        grid.len() - grid.free_count()
    );
    Ok(())
}
