//! An 8-bit RGB image and its files: PNG and JPEG in (`png`, `zune-jpeg`), PNG out.
//!
//! Why these two crates and not `image`: with only its png and jpeg features `image`
//! builds in about 14 s of a clean debug build on this 2-core machine against 3 s for
//! `png` + `zune-jpeg` (the same decoders underneath; `image` adds colour management),
//! and `image` 0.25 needs Rust 1.88 where amrlab promises 1.85.

use super::VisionError;
use std::io::Cursor;
use std::path::Path;

/// Row-major RGB8 pixels, (0, 0) the top-left, y growing downward.
#[derive(Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}x{})", self.width, self.height)
    }
}

/// The largest side accepted from a file: a corrupt header must not allocate gigabytes.
const MAX_SIDE: u32 = 16_384;

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            data: vec![0; width as usize * height as usize * 3],
        }
    }

    /// The image whose pixel (x, y) is `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> [u8; 3]) -> Image {
        let mut im = Image::new(width, height);
        for y in 0..height {
            for x in 0..width {
                im.put(x, y, f(x, y));
            }
        }
        im
    }

    /// Wrap raw RGB24 bytes; the length must be width * height * 3.
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Result<Image, VisionError> {
        let want = width as usize * height as usize * 3;
        if data.len() != want {
            return Err(VisionError::Decode(format!(
                "{width}x{height} RGB needs {want} bytes, found {}",
                data.len()
            )));
        }
        Ok(Image {
            width,
            height,
            data,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB24 bytes, row by row.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    pub fn as_raw_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The pixel at (x, y); the caller keeps (x, y) inside the image.
    #[inline]
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    #[inline]
    pub fn put(&mut self, x: u32, y: u32, rgb: [u8; 3]) {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        self.data[i..i + 3].copy_from_slice(&rgb);
    }

    /// Decode a PNG or a JPEG, told apart by their signatures.
    pub fn decode(bytes: &[u8]) -> Result<Image, VisionError> {
        if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            decode_png(bytes)
        } else if bytes.starts_with(&[0xFF, 0xD8]) {
            decode_jpeg(bytes)
        } else {
            Err(VisionError::Decode(
                "neither a PNG nor a JPEG (unknown signature)".into(),
            ))
        }
    }

    /// Read and decode an image file.
    pub fn load(path: &Path) -> Result<Image, VisionError> {
        let bytes = std::fs::read(path).map_err(|e| VisionError::io(path, e))?;
        Image::decode(&bytes).map_err(|e| match e {
            VisionError::Decode(m) => VisionError::File {
                path: path.to_path_buf(),
                message: m,
            },
            other => other,
        })
    }

    /// Encode as an 8-bit RGB PNG (fast compression: frames are written every tick).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        // Writing into a Vec cannot fail and the data length matches the header by
        // construction, so an error here is a bug in this type, not bad input.
        let mut w = enc.write_header().expect("PNG header into a Vec");
        w.write_image_data(&self.data)
            .expect("PNG data of the header's size");
        w.finish().expect("PNG end into a Vec");
        out
    }

    /// Write a PNG file.
    pub fn save_png(&self, path: &Path) -> Result<(), VisionError> {
        std::fs::write(path, self.encode_png()).map_err(|e| VisionError::io(path, e))
    }
}

fn check_size(width: usize, height: usize) -> Result<(), VisionError> {
    if width == 0 || height == 0 || width > MAX_SIDE as usize || height > MAX_SIDE as usize {
        return Err(VisionError::Decode(format!(
            "image size {width}x{height} is outside 1..={MAX_SIDE} a side"
        )));
    }
    Ok(())
}

fn decode_png(bytes: &[u8]) -> Result<Image, VisionError> {
    let bad = |e: png::DecodingError| VisionError::Decode(format!("PNG: {e}"));
    let mut dec = png::Decoder::new(Cursor::new(bytes));
    // Palette and low bit depths expand to 8 bits; 16-bit samples keep their high byte.
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(bad)?;
    let (w, h) = (reader.info().width, reader.info().height);
    check_size(w as usize, h as usize)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| VisionError::Decode("PNG: frame too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(bad)?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => {
            return Err(VisionError::Decode("PNG: palette was not expanded".into()));
        }
    };
    let mut data = Vec::with_capacity(w as usize * h as usize * 3);
    for row in buf.chunks(info.line_size).take(h as usize) {
        for px in row[..w as usize * channels].chunks_exact(channels) {
            // Alpha is dropped: a camera frame has none, and a tracker must not guess a
            // background to blend over.
            if channels < 3 {
                data.extend_from_slice(&[px[0], px[0], px[0]]);
            } else {
                data.extend_from_slice(&px[..3]);
            }
        }
    }
    Image::from_raw(w, h, data)
}

fn decode_jpeg(bytes: &[u8]) -> Result<Image, VisionError> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let opts = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGB)
        .set_max_width(MAX_SIDE as usize)
        .set_max_height(MAX_SIDE as usize);
    let mut dec = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), opts);
    let data = dec
        .decode()
        .map_err(|e| VisionError::Decode(format!("JPEG: {e:?}")))?;
    let info = dec
        .info()
        .ok_or_else(|| VisionError::Decode("JPEG: no header".into()))?;
    let (w, h) = (info.width as usize, info.height as usize);
    check_size(w, h)?;
    Image::from_raw(w as u32, h as u32, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Image {
        Image::from_fn(7, 5, |x, y| {
            [x as u8 * 30, y as u8 * 50, 200 - x as u8 * 10]
        })
    }

    #[test]
    fn png_round_trip_is_lossless() {
        let im = sample();
        let back = Image::decode(&im.encode_png()).unwrap();
        assert_eq!(back, im);
        assert_eq!(back.pixel(6, 4), [180, 200, 140]);
    }

    #[test]
    fn grey_and_alpha_pngs_become_rgb() {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, 2, 1);
        enc.set_color(png::ColorType::GrayscaleAlpha);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&[10, 255, 90, 0]).unwrap();
        w.finish().unwrap();
        let im = Image::decode(&out).unwrap();
        assert_eq!(im.pixel(0, 0), [10, 10, 10]);
        assert_eq!(im.pixel(1, 0), [90, 90, 90]);
    }

    #[test]
    fn bad_bytes_are_errors_not_panics() {
        assert!(Image::decode(b"GIF89a").is_err());
        assert!(Image::decode(b"\x89PNG\r\n\x1a\nxxxx").is_err());
        assert!(Image::decode(&[0xFF, 0xD8, 0xFF, 0x00, 0x01]).is_err());
        let mut png = sample().encode_png();
        png.truncate(png.len() / 2);
        assert!(Image::decode(&png).is_err());
        assert!(Image::from_raw(2, 2, vec![0; 11]).is_err());
    }

    #[test]
    fn committed_jpeg_decodes_to_its_colours() {
        // tests/data/vision/quadrants.jpg: 32x24, four flat quadrants (red, green, blue,
        // white), quality 95; JPEG is lossy, so the centres are checked within a margin.
        let path = crate::repo_file("tests/data/vision/quadrants.jpg");
        let im = Image::load(&path).unwrap();
        assert_eq!((im.width(), im.height()), (32, 24));
        let near = |p: [u8; 3], q: [u8; 3]| p.iter().zip(q).all(|(a, b)| a.abs_diff(b) <= 12);
        assert!(near(im.pixel(8, 6), [255, 0, 0]), "{:?}", im.pixel(8, 6));
        assert!(near(im.pixel(24, 6), [0, 255, 0]), "{:?}", im.pixel(24, 6));
        assert!(near(im.pixel(8, 18), [0, 0, 255]), "{:?}", im.pixel(8, 18));
        assert!(
            near(im.pixel(24, 18), [255, 255, 255]),
            "{:?}",
            im.pixel(24, 18)
        );
    }
}
