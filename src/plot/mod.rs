//! Figures: drawn with plotters to SVG, then parsed with DejaVu Sans embedded in the
//! binary (licence in `src/plot/LICENSE_DEJAVU`) so that all text becomes glyph outlines,
//! and written as that SVG, rendered to PNG by `resvg` (anti-aliased) or converted to PDF
//! by `svg2pdf`: the three show the same figure in every viewer, and no system font is
//! needed. Sizes and colours are fixed, so the same inputs give the same bytes.

mod arm;
mod atlas;
pub mod axes;
mod heatmap;
pub mod models;
mod regions;
pub mod svg;
mod trajectory;

use std::path::Path;
use std::sync::{Arc, OnceLock};

use plotters::prelude::*;
use thiserror::Error;

pub use arm::{ArmFigure, Geometry, draw_arm, positions};
pub use atlas::{Atlas, AtlasPanel, draw_atlas};
pub use axes::Ticks;
pub use heatmap::{CLASS_COLOURS, Fill, Heatmap, draw_heatmap, is_three_switch, viridis};
pub use regions::{Fig2, draw_fig2, region_colour, region_label};
pub use svg::{Canvas, Curve, Frame, Stroke, Svg};
pub use trajectory::{Band, Comparison, Fig3, Units, draw_fig3};

/// DejaVu Sans, embedded.
pub const FONT: &[u8] = include_bytes!("DejaVuSans.ttf");
/// The font family name figures use.
pub const FAMILY: &str = "sans-serif";

/// The outcome of registering the embedded font (once per process).
static FONT_REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the embedded font with plotters (once per process); an error where it does
/// not parse (never, for the font built in: `tests/cli_figures.rs` draws with it).
pub fn register_font() -> Result<(), PlotError> {
    FONT_REGISTERED
        .get_or_init(|| {
            for (style, name) in [
                (FontStyle::Normal, "normal"),
                (FontStyle::Bold, "bold"),
                (FontStyle::Italic, "italic"),
                (FontStyle::Oblique, "oblique"),
            ] {
                plotters::style::register_font(FAMILY, style, FONT)
                    .map_err(|_| format!("the embedded font does not parse ({name})"))?;
            }
            Ok(())
        })
        .clone()
        .map_err(PlotError::Draw)
}

/// A figure file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics, text as paths (no font needed to view it).
    Svg,
    /// Portable network graphics, anti-aliased.
    Png,
    /// Portable document format, one page, text as paths.
    Pdf,
    /// Animated GIF (the arm only).
    Gif,
}

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The extension is not one of the figure's formats.
    #[error("{path}: unknown figure format (use a file name ending in {allowed})")]
    Extension {
        /// The path given.
        path: String,
        /// The extensions allowed, e.g. `.svg, .png or .pdf`.
        allowed: &'static str,
    },
    /// Drawing failed.
    #[error("drawing failed: {0}")]
    Draw(String),
}

impl Format {
    /// The format named by the extension of `path`: `.svg`, `.png` or `.pdf` (or `.gif`
    /// when `gif` is allowed).
    pub fn from_path(path: &Path, gif: bool) -> Result<Self, PlotError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            Some("pdf") => Ok(Format::Pdf),
            Some("gif") if gif => Ok(Format::Gif),
            _ => Err(PlotError::Extension {
                path: path.display().to_string(),
                allowed: if gif {
                    ".svg, .png, .pdf or .gif"
                } else {
                    ".svg, .png or .pdf"
                },
            }),
        }
    }
}

/// The size of a written figure: pixels (points for a PDF). With one side given the other
/// follows the figure's own aspect; with both, the figure is laid out at that aspect.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Size {
    /// Width.
    pub width: Option<u32>,
    /// Height.
    pub height: Option<u32>,
}

impl Size {
    /// The smallest and largest side allowed.
    pub const RANGE: std::ops::RangeInclusive<u32> = 100..=10_000;

    /// Checks both sides against [`Self::RANGE`].
    pub fn validate(&self) -> Result<(), crate::error::OptionError> {
        for (param, v) in [("width", self.width), ("height", self.height)] {
            if let Some(v) = v
                && !Self::RANGE.contains(&v)
            {
                return Err(crate::error::OptionError::new(
                    param,
                    v,
                    "must be between 100 and 10000 pixels",
                ));
            }
        }
        Ok(())
    }

    /// The layout size (design units) and the output size (pixels) of a figure whose
    /// design size is `design`.
    pub fn plan(&self, design: (u32, u32)) -> ((u32, u32), (u32, u32)) {
        let (w0, h0) = (f64::from(design.0), f64::from(design.1));
        let round = |v: f64| v.round().max(1.0) as u32;
        match (self.width, self.height) {
            (None, None) => (design, design),
            (Some(w), None) => (design, (w, round(h0 * f64::from(w) / w0))),
            (None, Some(h)) => (design, (round(w0 * f64::from(h) / h0), h)),
            (Some(w), Some(h)) => {
                // Keep the design width for the layout, give it the asked aspect.
                let layout = (design.0, round(w0 * f64::from(h) / f64::from(w)));
                (layout, (w, h))
            }
        }
    }
}

/// Something that draws itself on a [`Canvas`].
pub trait Figure {
    /// Design size in pixels (the layout's units).
    fn size(&self) -> (u32, u32);
    /// Draws on `root`.
    fn draw(&self, root: &Canvas) -> Result<(), String>;
}

/// The fonts of the renderer: the embedded DejaVu Sans for every family.
fn fonts() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        let family = db
            .faces()
            .next()
            .and_then(|f| f.families.first())
            .map(|f| f.0.clone())
            .unwrap_or_else(|| "DejaVu Sans".into());
        db.set_sans_serif_family(family.clone());
        db.set_serif_family(family.clone());
        db.set_monospace_family(family);
        Arc::new(db)
    })
    .clone()
}

/// The figure as drawn: SVG laid out at `layout`, sized `output` (the view box keeps the
/// layout), text as `<text>` elements.
pub fn svg_of<F: Figure>(
    fig: &F,
    layout: (u32, u32),
    output: (u32, u32),
) -> Result<String, PlotError> {
    register_font()?;
    let mut s = String::new();
    {
        let root = Svg::sized(&mut s, layout, output).into_drawing_area();
        fig.draw(&root).map_err(PlotError::Draw)?;
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    Ok(s)
}

/// The figure drawn as SVG at `layout`, sized `output`, parsed with the embedded font:
/// text becomes glyph outlines.
fn tree_of<F: Figure>(
    fig: &F,
    layout: (u32, u32),
    output: (u32, u32),
) -> Result<usvg::Tree, PlotError> {
    let s = svg_of(fig, layout, output)?;
    let opts = usvg::Options {
        fontdb: fonts(),
        ..usvg::Options::default()
    };
    usvg::Tree::from_str(&s, &opts).map_err(|e| PlotError::Draw(e.to_string()))
}

/// The tree written back as SVG: every glyph an outline, no `<text>` left.
fn outlined(tree: &usvg::Tree) -> String {
    tree.to_string(&usvg::WriteOptions::default())
}

/// The tree rendered on white.
fn pixmap(tree: &usvg::Tree) -> Result<resvg::tiny_skia::Pixmap, PlotError> {
    let size = tree.size().to_int_size();
    let mut pm = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| PlotError::Draw("empty figure".into()))?;
    pm.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        tree,
        resvg::tiny_skia::Transform::default(),
        &mut pm.as_mut(),
    );
    Ok(pm)
}

/// Renders a figure at its design size (see [`render_sized`]).
pub fn render<F: Figure>(fig: &F, format: Format) -> Result<Vec<u8>, PlotError> {
    render_sized(fig, format, Size::default())
}

/// Renders a figure to the bytes of a file of `format` at `size` (a GIF of one frame for
/// `Gif`). SVG, PNG and PDF come from the same drawing, with the same glyphs.
pub fn render_sized<F: Figure>(fig: &F, format: Format, size: Size) -> Result<Vec<u8>, PlotError> {
    let (layout, output) = size.plan(fig.size());
    let tree = || tree_of(fig, layout, output);
    match format {
        Format::Gif => animate_sized(std::slice::from_ref(fig), 100, size),
        Format::Svg => Ok(outlined(&tree()?).into_bytes()),
        Format::Png => pixmap(&tree()?)?
            .encode_png()
            .map_err(|e| PlotError::Draw(e.to_string())),
        Format::Pdf => {
            // The outlined SVG again: glyphs as paths, so the PDF has no text objects.
            let outlined = usvg::Tree::from_str(&outlined(&tree()?), &usvg::Options::default())
                .map_err(|e| PlotError::Draw(e.to_string()))?;
            svg2pdf::to_pdf(
                &outlined,
                svg2pdf::ConversionOptions::default(),
                svg2pdf::PageOptions::default(),
            )
            .map_err(|e| PlotError::Draw(e.to_string()))
        }
    }
}

/// Encodes frames as an animated GIF at their design size, `delay_ms` per frame, looping.
pub fn animate<F: Figure>(frames: &[F], delay_ms: u32) -> Result<Vec<u8>, PlotError> {
    animate_sized(frames, delay_ms, Size::default())
}

/// [`animate`] at `size`.
pub fn animate_sized<F: Figure>(
    frames: &[F],
    delay_ms: u32,
    size: Size,
) -> Result<Vec<u8>, PlotError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let mut out = Vec::new();
    {
        let mut enc = GifEncoder::new_with_speed(&mut out, 10);
        enc.set_repeat(Repeat::Infinite)
            .map_err(|e| PlotError::Draw(e.to_string()))?;
        for f in frames {
            let (layout, output) = size.plan(f.size());
            let pm = pixmap(&tree_of(f, layout, output)?)?;
            let img = image::RgbaImage::from_raw(pm.width(), pm.height(), pm.take())
                .ok_or_else(|| PlotError::Draw("frame buffer".into()))?;
            let frame =
                image::Frame::from_parts(img, 0, 0, image::Delay::from_numer_denom_ms(delay_ms, 1));
            enc.encode_frame(frame)
                .map_err(|e| PlotError::Draw(e.to_string()))?;
        }
    }
    Ok(out)
}

/// Maps any drawing error to a string.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Splits off a title band of `height` pixels at the top of `root` and writes `title`
/// centred in it; returns the rest.
pub(crate) fn titled<'a>(
    root: &Canvas<'a>,
    title: &str,
    height: u32,
    size: f64,
) -> Result<Canvas<'a>, String> {
    let (w, _) = root.dim_in_pixel();
    let (band, rest) = root.split_vertically(height);
    band.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, height as i32 / 2 + 3),
        font(size).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        )),
    ))
    .map_err(err)?;
    Ok(rest)
}

/// A text style of the embedded font.
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}
