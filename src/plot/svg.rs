//! The drawing surface of every figure: an SVG backend for plotters (after
//! `plotters-svg`, whose elements it writes the same way) that can also draw [`Curve`]s,
//! paths with sub-pixel coordinates. Plotters maps data to whole pixels, which shows as
//! steps on a thick curve and as ragged dashes; data curves are therefore drawn through a
//! [`Frame`] that maps data coordinates to pixels in floating point, clipped to the plot.

use std::fmt::Write as _;
use std::io::Error;

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontTransform,
};

use super::axes::Axis;

/// The drawing area every figure draws on.
pub type Canvas<'a> = DrawingArea<Svg<'a>, Shift>;

/// A chart with [`Axis`] axes on a [`Canvas`].
pub type Chart<'a, 'b> = ChartContext<'a, Svg<'b>, Cartesian2d<Axis, Axis>>;

/// An SVG document written into a string.
pub struct Svg<'a> {
    buf: &'a mut String,
    size: (u32, u32),
    clips: usize,
    closed: bool,
}

fn colour(c: BackendColor) -> String {
    let (r, g, b) = c.rgb;
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn escape(buf: &mut String, value: &str) {
    for c in value.chars() {
        match c {
            '<' => buf.push_str("&lt;"),
            '>' => buf.push_str("&gt;"),
            '&' => buf.push_str("&amp;"),
            '"' => buf.push_str("&quot;"),
            '\'' => buf.push_str("&apos;"),
            other => buf.push(other),
        }
    }
}

fn points(path: impl IntoIterator<Item = BackendCoord>) -> String {
    path.into_iter().fold(String::new(), |mut s, (x, y)| {
        let _ = write!(s, "{x},{y} ");
        s
    })
}

impl<'a> Svg<'a> {
    /// A document laid out on `size` pixels, written into `buf`.
    pub fn new(buf: &'a mut String, size: (u32, u32)) -> Self {
        Self::sized(buf, size, size)
    }

    /// A document laid out on `size` pixels and shown at `output` pixels.
    pub fn sized(buf: &'a mut String, size: (u32, u32), output: (u32, u32)) -> Self {
        let _ = writeln!(
            buf,
            r#"<svg width="{}" height="{}" viewBox="0 0 {} {}" xmlns="http://www.w3.org/2000/svg">"#,
            output.0, output.1, size.0, size.1
        );
        Svg {
            buf,
            size,
            clips: 0,
            closed: false,
        }
    }

    fn element(&mut self, tag: &str, attrs: &[(&str, String)]) {
        self.buf.push('<');
        self.buf.push_str(tag);
        for (k, v) in attrs {
            self.buf.push(' ');
            self.buf.push_str(k);
            self.buf.push_str("=\"");
            escape(self.buf, v);
            self.buf.push('"');
        }
        self.buf.push_str("/>\n");
    }

    /// Writes a curve.
    fn curve(&mut self, c: &Curve) {
        let mut attrs = vec![
            ("d", c.d.clone()),
            ("fill", "none".to_string()),
            ("stroke", colour(c.stroke.colour.to_backend_color())),
            ("stroke-width", format!("{}", c.stroke.width)),
            ("stroke-linejoin", "round".to_string()),
        ];
        if let Some([on, off]) = c.stroke.dash {
            attrs.push(("stroke-dasharray", format!("{on} {off}")));
        } else {
            attrs.push(("stroke-linecap", "round".to_string()));
        }
        if let Some([x0, y0, x1, y1]) = c.clip {
            self.clips += 1;
            let id = format!("clip{}", self.clips);
            let _ = writeln!(
                self.buf,
                r#"<clipPath id="{id}"><rect x="{x0}" y="{y0}" width="{}" height="{}"/></clipPath>"#,
                x1 - x0,
                y1 - y0
            );
            attrs.push(("clip-path", format!("url(#{id})")));
        }
        self.element("path", &attrs);
    }
}

impl DrawingBackend for Svg<'_> {
    type ErrorType = Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Error>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Error>> {
        if !self.closed {
            self.buf.push_str("</svg>\n");
            self.closed = true;
        }
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<Error>> {
        if c.alpha > 0.0 {
            self.element(
                "rect",
                &[
                    ("x", p.0.to_string()),
                    ("y", p.1.to_string()),
                    ("width", "1".into()),
                    ("height", "1".into()),
                    ("fill", colour(c)),
                    ("opacity", c.alpha.to_string()),
                ],
            );
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha > 0.0 {
            self.element(
                "line",
                &[
                    ("opacity", c.alpha.to_string()),
                    ("stroke", colour(c)),
                    ("stroke-width", style.stroke_width().to_string()),
                    ("x1", from.0.to_string()),
                    ("y1", from.1.to_string()),
                    ("x2", to.0.to_string()),
                    ("y2", to.1.to_string()),
                ],
            );
        }
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha > 0.0 {
            let (fill, stroke) = if fill {
                (colour(c), "none".to_string())
            } else {
                ("none".to_string(), colour(c))
            };
            // Filled cells meet edge to edge: no anti-aliased seams between them.
            self.element(
                "rect",
                &[
                    ("shape-rendering", "crispEdges".into()),
                    ("x", ul.0.to_string()),
                    ("y", ul.1.to_string()),
                    ("width", (br.0 - ul.0).to_string()),
                    ("height", (br.1 - ul.1).to_string()),
                    ("opacity", c.alpha.to_string()),
                    ("fill", fill),
                    ("stroke", stroke),
                ],
            );
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha > 0.0 {
            self.element(
                "polyline",
                &[
                    ("fill", "none".into()),
                    ("opacity", c.alpha.to_string()),
                    ("stroke", colour(c)),
                    ("stroke-width", style.stroke_width().to_string()),
                    ("points", points(path)),
                ],
            );
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha > 0.0 {
            self.element(
                "polygon",
                &[
                    ("opacity", c.alpha.to_string()),
                    ("fill", colour(c)),
                    ("points", points(path)),
                ],
            );
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        centre: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha > 0.0 {
            let (stroke, fill) = if fill {
                ("none".to_string(), colour(c))
            } else {
                (colour(c), "none".to_string())
            };
            self.element(
                "circle",
                &[
                    ("cx", centre.0.to_string()),
                    ("cy", centre.1.to_string()),
                    ("r", radius.to_string()),
                    ("opacity", c.alpha.to_string()),
                    ("fill", fill),
                    ("stroke", stroke),
                    ("stroke-width", style.stroke_width().to_string()),
                ],
            );
        }
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Error>> {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let (x, y) = pos;
        let anchor = match style.anchor().h_pos {
            HPos::Left => "start",
            HPos::Right => "end",
            HPos::Center => "middle",
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => "0.76em",
            VPos::Center => "0.5ex",
            VPos::Bottom => "-0.5ex",
        };
        let _ = write!(
            self.buf,
            r#"<text x="{x}" y="{y}" dy="{dy}" text-anchor="{anchor}" font-family="{}" font-size="{}" opacity="{}" fill="{}""#,
            style.family().as_str(),
            style.size() / 1.24,
            c.alpha,
            colour(c)
        );
        let angle = match style.transform() {
            FontTransform::Rotate90 => Some(90),
            FontTransform::Rotate180 => Some(180),
            FontTransform::Rotate270 => Some(270),
            _ => None,
        };
        if let Some(a) = angle {
            let _ = write!(self.buf, r#" transform="rotate({a}, {x}, {y})""#);
        }
        self.buf.push('>');
        escape(self.buf, text);
        self.buf.push_str("</text>\n");
        Ok(())
    }
}

/// How a [`Curve`] is stroked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Colour.
    pub colour: RGBColor,
    /// Width in pixels.
    pub width: f64,
    /// Dash and gap lengths in pixels, for a dashed curve.
    pub dash: Option<[f64; 2]>,
}

impl Stroke {
    /// A solid stroke.
    pub fn solid(colour: RGBColor, width: f64) -> Self {
        Stroke {
            colour,
            width,
            dash: None,
        }
    }
    /// A dashed stroke.
    pub fn dashed(colour: RGBColor, width: f64, on: f64, off: f64) -> Self {
        Stroke {
            colour,
            width,
            dash: Some([on, off]),
        }
    }
}

/// A polyline in pixel coordinates (not rounded), drawn on an [`Svg`] canvas with
/// `area.draw(&curve)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    d: String,
    stroke: Stroke,
    clip: Option<[f64; 4]>,
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a Curve {
    type Point = &'a C;
    type IntoIter = std::iter::Empty<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::empty()
    }
}

impl Drawable<Svg<'_>> for Curve {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        _pos: I,
        backend: &mut Svg<'_>,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<Error>> {
        backend.curve(self);
        Ok(())
    }
}

/// The pixel frame of a chart: data coordinates to pixels exactly as plotters maps them,
/// but without rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    x: [f64; 4],
    y: [f64; 4],
    plot: [f64; 4],
}

impl Frame {
    /// The frame of `chart`.
    pub fn of(chart: &Chart) -> Frame {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let spec = chart.as_coord_spec();
        let (xs, ys) = (spec.x_spec().range(), spec.y_spec().range());
        let f = |v: i32| f64::from(v);
        Frame {
            x: [xs.start, xs.end, f(xr.start), f(xr.end - 1)],
            y: [ys.start, ys.end, f(yr.end - 1), f(yr.start)],
            plot: [f(xr.start), f(yr.start), f(xr.end), f(yr.end)],
        }
    }

    fn along(a: [f64; 4], v: f64) -> f64 {
        let span = a[1] - a[0];
        let t = if span != 0.0 { (v - a[0]) / span } else { 0.5 };
        a[2] + t * (a[3] - a[2])
    }

    /// The pixel of a data point.
    pub fn pixel(&self, p: (f64, f64)) -> (f64, f64) {
        (Self::along(self.x, p.0), Self::along(self.y, p.1))
    }

    /// The curve through data points, clipped to the plotting area.
    pub fn curve(&self, pts: impl IntoIterator<Item = (f64, f64)>, stroke: Stroke) -> Curve {
        let mut d = String::new();
        for (k, p) in pts.into_iter().enumerate() {
            let (x, y) = self.pixel(p);
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let _ = write!(
                d,
                "{}{:.2},{:.2}",
                if k == 0 || d.is_empty() { "M" } else { " L" },
                x,
                y
            );
        }
        Curve {
            d,
            stroke,
            clip: Some(self.plot),
        }
    }
}

impl Frame {
    /// [`Frame::curve`] through points flagged `exact`: unflagged points are put on whole
    /// pixels (so that horizontal and vertical runs between them stay crisp, as plotters
    /// draws them), flagged ones keep sub-pixel precision.
    pub fn curve_snapped(
        &self,
        pts: impl IntoIterator<Item = (f64, f64, bool)>,
        stroke: Stroke,
    ) -> Curve {
        let mut d = String::new();
        for (x, y, exact) in pts {
            let (mut px, mut py) = self.pixel((x, y));
            if !(px.is_finite() && py.is_finite()) {
                continue;
            }
            if !exact {
                (px, py) = (px.round(), py.round());
            }
            let _ = write!(
                d,
                "{}{px:.2},{py:.2}",
                if d.is_empty() { "M" } else { " L" }
            );
        }
        Curve {
            d,
            stroke,
            clip: Some(self.plot),
        }
    }
}

/// A curve through pixel points (legend swatches and the like), not clipped.
pub fn pixel_curve(pts: &[(f64, f64)], stroke: Stroke) -> Curve {
    let mut d = String::new();
    for (k, (x, y)) in pts.iter().enumerate() {
        let _ = write!(d, "{}{x:.2},{y:.2}", if k == 0 { "M" } else { " L" });
    }
    Curve {
        d,
        stroke,
        clip: None,
    }
}
