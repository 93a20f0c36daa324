//! `amrlab calibrate`: the camera's lens and pose over the floor from known floor points
//! (a lattice of the map's points, a list of measured marks, or just the four corners).

use super::{Failure, bad_input, failed};
use amrlab_engine::grid::read_map;
use amrlab_engine::vision::calib::{
    DEFAULT_MARKER_SPACING_M, DEFAULT_MAX_RESIDUAL_MM, parse_corners, parse_points,
};
use amrlab_engine::vision::lens_fit::FitOptions;
use amrlab_engine::vision::mapimg::parse_size;
use amrlab_engine::vision::{Calibration, Image};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// A frame of the camera (PNG or JPEG) showing the whole map.
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// The pixels of a lattice of floor points spanning the map, row by row from its
    /// top-left: "x,y;x,y;...". With the default 3x3 lattice: the corners, the edge
    /// midpoints and the centre. Fits the lens's distortion.
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["corners", "points_file"])]
    pub points: Option<String>,
    /// Points across and down the --points lattice, COLSxROWS (each 2..=20).
    #[arg(long, default_value = "3x3", requires = "points")]
    pub lattice: String,
    /// Or: a file of measured marks, one "x_px,y_px,x_m,y_m" a line (# comments).
    #[arg(long, conflicts_with = "corners")]
    pub points_file: Option<PathBuf>,
    /// Or: only the map's four corners in pixels, clockwise from its top-left,
    /// "x,y;x,y;x,y;x,y": no lens distortion, and no residual to check.
    #[arg(long, allow_hyphen_values = true)]
    pub corners: Option<String>,
    /// Height of the cars' marker LEDs above the floor, metres: poses are computed in
    /// their plane (a Tiny:bit's RGB lights are about 0.04 m up; measure yours).
    #[arg(long, default_value_t = 0.04)]
    pub marker_height_m: f64,
    /// Distance between a car's front and rear marker LEDs, metres: the tracker pairs a
    /// car's LEDs by it.
    #[arg(long, default_value_t = DEFAULT_MARKER_SPACING_M)]
    pub marker_spacing_m: f64,
    /// Fit tangential distortion too (needs 8 or more points).
    #[arg(long)]
    pub tangential: bool,
    /// Refuse the fit when a point is farther than this off the fitted lens, mm.
    #[arg(long, default_value_t = DEFAULT_MAX_RESIDUAL_MM)]
    pub max_residual_mm: f64,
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

/// The known points: pixels and their floor positions, metres.
type Points = (Vec<(f64, f64)>, Vec<(f64, f64)>);

fn known_points(args: &CalibrateArgs, floor: (f64, f64), image: &Image) -> Result<Points, Failure> {
    if let Some(text) = &args.points {
        let (cols, rows) =
            parse_size(&args.lattice, 20, "--lattice (points)").map_err(bad_input)?;
        if cols < 2 || rows < 2 {
            return Err(bad_input(format!(
                "--lattice: at least 2x2 points span the map, found {}",
                args.lattice
            )));
        }
        let pixels = parse_points(text, "--points").map_err(bad_input)?;
        if pixels.len() != cols * rows {
            return Err(bad_input(format!(
                "--points: a {cols}x{rows} lattice has {} points, found {}",
                cols * rows,
                pixels.len()
            )));
        }
        let lattice = (0..rows)
            .flat_map(|j| {
                (0..cols).map(move |i| {
                    (
                        floor.0 * i as f64 / (cols - 1) as f64,
                        floor.1 * j as f64 / (rows - 1) as f64,
                    )
                })
            })
            .collect();
        on_image(&pixels, image, "--points")?;
        return Ok((pixels, lattice));
    }
    if let Some(path) = &args.points_file {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
        let (mut pixels, mut metres) = (Vec::new(), Vec::new());
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let v: Vec<Option<f64>> = line
                .split(',')
                .map(|x| x.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect();
            match v[..] {
                [Some(px), Some(py), Some(x), Some(y)] => {
                    pixels.push((px, py));
                    metres.push((x, y));
                }
                _ => {
                    return Err(bad_input(format!(
                        "{}:{}:1: expected x_px,y_px,x_m,y_m (four numbers), found `{line}`",
                        path.display(),
                        n + 1
                    )));
                }
            }
        }
        on_image(&pixels, image, &path.display().to_string())?;
        return Ok((pixels, metres));
    }
    match &args.corners {
        Some(c) => {
            let corners = corners_on_image(c, image)?;
            let metres = vec![(0.0, 0.0), (floor.0, 0.0), floor, (0.0, floor.1)];
            Ok((corners.to_vec(), metres))
        }
        None => Err(bad_input(
            "give the known points: --points (a lattice over the map), --points-file FILE, \
             or --corners (the four corners only)",
        )),
    }
}

fn on_image(pixels: &[(f64, f64)], image: &Image, what: &str) -> Result<(), Failure> {
    let (w, h) = (image.width() as f64, image.height() as f64);
    match pixels
        .iter()
        .position(|c| c.0 < 0.0 || c.1 < 0.0 || c.0 > w || c.1 > h)
    {
        Some(i) => Err(bad_input(format!(
            "{what}: point {} ({}, {}) is off the {w}x{h} image",
            i + 1,
            pixels[i].0,
            pixels[i].1
        ))),
        None => Ok(()),
    }
}

pub fn cmd_calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    let image = load_image(&args.image)?;
    let floor = floor_size(args)?;
    if !(0.0..0.5).contains(&args.marker_height_m) {
        return Err(bad_input(format!(
            "--marker-height-m must be 0 to 0.5 m, found {}",
            args.marker_height_m
        )));
    }
    if !(args.marker_spacing_m > 0.0 && args.marker_spacing_m < 1.0) {
        return Err(bad_input(format!(
            "--marker-spacing-m must be between 0 and 1 m, found {}",
            args.marker_spacing_m
        )));
    }
    if args.max_residual_mm.is_nan() || args.max_residual_mm <= 0.0 {
        return Err(bad_input(format!(
            "--max-residual-mm must be positive, found {}",
            args.max_residual_mm
        )));
    }
    let (pixels, metres) = known_points(args, floor, &image)?;
    let size = (image.width(), image.height());
    let opts = if args.corners.is_some() {
        FitOptions::exact_homography()
    } else {
        FitOptions::distortion(args.tangential)
    };
    let cal = Calibration {
        marker_spacing_m: args.marker_spacing_m,
        ..Calibration::fit(&pixels, &metres, floor, size, args.marker_height_m, opts)
            .map_err(bad_input)?
    };
    for (i, p) in cal.points.iter().enumerate() {
        println!(
            "point {}: pixel {:.1},{:.1} floor {:.3},{:.3} m: residual {:.1} mm",
            i + 1,
            p.pixel[0],
            p.pixel[1],
            p.floor_m[0],
            p.floor_m[1],
            p.residual_mm
        );
    }
    cal.check_residuals(args.max_residual_mm).map_err(|e| {
        bad_input(format!(
            "{e}; nothing written (--max-residual-mm {})",
            args.max_residual_mm
        ))
    })?;
    cal.save(&args.output).map_err(failed)?;
    let l = &cal.lens;
    let up = -l.position_m().z;
    let (mean, max) = cal.residual_mm();
    println!(
        "wrote {}: {}x{} px image, {:.3} x {:.3} m floor; camera {up:.2} m above the floor, \
         focal {:.0} px, k1 {:.3}, k2 {:.3}; residual mean {mean:.1} mm, max {max:.1} mm{}",
        args.output.display(),
        size.0,
        size.1,
        floor.0,
        floor.1,
        l.focal_px,
        l.k1,
        l.k2,
        if args.corners.is_some() {
            " (four corners fit exactly: give --points for a lens model and a check)"
        } else {
            ""
        }
    );
    Ok(())
}
