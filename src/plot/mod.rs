//! Figures, rendered in memory to SVG or PNG (chosen by file extension) and written
//! atomically. Text uses DejaVu Sans embedded in the binary (licence in
//! `src/plot/LICENSE_DEJAVU`), so no system font is needed; sizes and colours are fixed,
//! so the same inputs give the same bytes.

mod regions;

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use thiserror::Error;

pub use regions::{Fig2, draw_fig2};

/// DejaVu Sans, embedded.
pub const FONT: &[u8] = include_bytes!("DejaVuSans.ttf");
/// The font family name figures use.
pub const FAMILY: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

/// Registers the embedded font with plotters (once per process).
pub fn register_font() {
    FONT_ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            if plotters::style::register_font(FAMILY, style, FONT).is_err() {
                unreachable!("the embedded font parses");
            }
        }
    });
}

/// A figure file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics.
    Png,
}

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The extension is neither `.svg` nor `.png`.
    #[error("{path}: unknown figure format (use a .svg or .png file name)")]
    Extension {
        /// The path given.
        path: String,
    },
    /// Drawing failed.
    #[error("drawing failed: {0}")]
    Draw(String),
}

impl Format {
    /// The format named by the extension of `path`.
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(PlotError::Extension {
                path: path.display().to_string(),
            }),
        }
    }
}

/// Something that draws itself on any plotters backend.
pub trait Figure {
    /// Pixel size.
    fn size(&self) -> (u32, u32);
    /// Draws on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Renders a figure to the bytes of a file of `format`.
pub fn render<F: Figure>(fig: &F, format: Format) -> Result<Vec<u8>, PlotError> {
    register_font();
    let (w, h) = fig.size();
    match format {
        Format::Svg => {
            let mut s = String::new();
            {
                let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
                fig.draw(&root).map_err(PlotError::Draw)?;
                root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
            }
            Ok(s.into_bytes())
        }
        Format::Png => {
            let mut buf = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                fig.draw(&root).map_err(PlotError::Draw)?;
                root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
            }
            let img = image::RgbImage::from_raw(w, h, buf).expect("buffer of w·h·3 bytes");
            let mut out = std::io::Cursor::new(Vec::new());
            img.write_to(&mut out, image::ImageOutputFormat::Png)
                .map_err(|e| PlotError::Draw(e.to_string()))?;
            Ok(out.into_inner())
        }
    }
}

/// Maps any drawing error to a string.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A text style of the embedded font.
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}
