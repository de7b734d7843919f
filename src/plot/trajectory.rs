//! The paper's Fig. 3: φ1 (bold solid), φ2 (solid), φ1' (bold dashed), φ2' (dashed)
//! against time, switching instants marked; below, the torques M1(t), M2(t). The same
//! figure shows the time-optimal control: singular arcs shaded, other instants (the
//! three-switch control's T) marked, and another control overlaid faintly to compare.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::Axis;
use super::regions::{Swatch, draw_legend_items};
use super::svg::{Canvas, Chart, Frame, Stroke};
use super::{Figure, err, font};
use crate::control::{ArcKind, Control};
use crate::integrate::Sample;

/// Colour of φ1 and φ1'.
pub const PHI1: RGBColor = RGBColor(20, 40, 120);
/// Colour of φ2 and φ2'.
pub const PHI2: RGBColor = RGBColor(170, 50, 20);

/// Units of the axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    /// Seconds per plotted time unit (1 for dimensionless time).
    pub time: f64,
    /// N·m per plotted torque unit (1 for dimensionless torque).
    pub torque: f64,
    /// True when the values are in SI units.
    pub si: bool,
}

impl Units {
    /// Dimensionless: time in units of `sqrt(m L1²/M2⁰)`, torques in units of M2⁰.
    pub const DIMENSIONLESS: Units = Units {
        time: 1.0,
        torque: 1.0,
        si: false,
    };

    /// The dimensionless time `t` as shown: `t = 0.912 s` or `t = 0.288`.
    pub fn time_label(&self, t: f64) -> String {
        if self.si {
            format!("t = {:.3} s", t * self.time)
        } else {
            format!("t = {t:.3}")
        }
    }
}

/// A control drawn faintly behind the main one, for comparison.
#[derive(Debug, Clone)]
pub struct Comparison<'a> {
    /// Its samples (absolute angles).
    pub samples: &'a [Sample],
    /// Its control.
    pub control: Control,
    /// Its name in the legend, e.g. `three-switch control`.
    pub name: String,
}

/// A time interval shaded across both panels, labelled (a singular arc).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Start (dimensionless).
    pub from: f64,
    /// End.
    pub to: f64,
    /// Label, e.g. `M1 singular`.
    pub label: String,
}

/// The data of Fig. 3 (dimensionless; [`Units`] scales it for display).
#[derive(Debug, Clone)]
pub struct Fig3<'a> {
    /// Dense samples of the motion (absolute angles).
    pub samples: &'a [Sample],
    /// The control.
    pub control: Control,
    /// Named switching instants, e.g. `("t1 (M1)", 1.07)`, drawn as dashed lines.
    pub instants: Vec<(String, f64)>,
    /// Other named instants, drawn as dotted lines labelled below the torque panel, e.g.
    /// the three-switch control's T.
    pub marks: Vec<(String, f64)>,
    /// Shaded intervals (singular arcs).
    pub bands: Vec<Band>,
    /// A control overlaid faintly.
    pub compare: Option<Comparison<'a>>,
    /// Title line.
    pub title: String,
    /// Units of the axes.
    pub units: Units,
}

impl Figure for Fig3<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 950)
    }
    fn draw(&self, root: &Canvas) -> Result<(), String> {
        draw_fig3(root, self)
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = 0.06 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

/// Colour of shaded singular arcs.
const BAND: RGBColor = RGBColor(255, 238, 190);
/// Colour of instants.
const INSTANT: RGBColor = RGBColor(120, 120, 120);
/// Colour of marks.
const MARK: RGBColor = RGBColor(20, 130, 60);

/// How much of a colour a compared control keeps (mixed with white).
const FAINT: f64 = 0.45;

fn faint(c: RGBColor) -> RGBColor {
    let m = |v: u8| (255.0 - FAINT * (255.0 - f64::from(v))).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// The torque history of drive `d` as chart points (time and torque scaled), with a flag
/// per point: `true` where it lies on a singular arc (drawn at sub-pixel precision),
/// `false` at bang levels (kept on whole pixels so that they stay crisp).
fn torque_path(c: &Control, d: usize, u: Units) -> Vec<(f64, f64, bool)> {
    let mut pts = Vec::new();
    for a in c.drive_arcs(d) {
        match &a.kind {
            ArcKind::Bang { torque } => {
                pts.push((a.from * u.time, torque * u.torque, false));
                pts.push((a.to * u.time, torque * u.torque, false));
            }
            ArcKind::Singular { samples } => {
                pts.extend(
                    samples
                        .iter()
                        .map(|p| (p[0] * u.time, p[1] * u.torque, true)),
                );
            }
        }
    }
    pts
}

/// The four state curves: (component, divisor of the value, stroke).
fn state_curves(fig: &Fig3, samples: &[Sample], mute: bool) -> Vec<(Vec<(f64, f64)>, Stroke)> {
    let u = fig.units;
    let colour = |c: RGBColor| if mute { faint(c) } else { c };
    let width = |w: f64| if mute { (0.6 * w).max(1.5) } else { w };
    let series = |idx: usize, scale: f64| -> Vec<(f64, f64)> {
        samples
            .iter()
            .map(|p| (p.t * u.time, p.x[idx] / scale))
            .collect()
    };
    vec![
        (series(0, 1.0), Stroke::solid(colour(PHI1), width(4.0))),
        (series(2, 1.0), Stroke::solid(colour(PHI2), width(2.0))),
        (
            series(1, u.time),
            Stroke::dashed(colour(PHI1), width(4.0), 12.0, 6.0),
        ),
        (
            series(3, u.time),
            Stroke::dashed(colour(PHI2), width(2.0), 12.0, 6.0),
        ),
    ]
}

/// Draws Fig. 3 on `root`.
pub fn draw_fig3(root: &Canvas, fig: &Fig3) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let rest = super::titled(root, &fig.title, 50, 21.0)?;
    let (band, rest) = rest.split_vertically(44);
    let legend_h = legend_height(fig);
    let (upper, rest) = rest.split_vertically((h - 94) * 55 / 100);
    let (lower, legend) = rest.split_vertically(rest.dim_in_pixel().1 - legend_h);
    let u = fig.units;
    let mut t_end = fig.control.t_final();
    if let Some(c) = &fig.compare {
        t_end = t_end.max(c.control.t_final());
    }
    for (_, t) in &fig.marks {
        t_end = t_end.max(*t);
    }
    let t_end = t_end * u.time;
    let vel_unit = if u.si { "rad/s" } else { "rad per time unit" };
    let time_desc = if u.si {
        "t, s".to_string()
    } else {
        "t (dimensionless, unit sqrt(m L1²/M2⁰))".to_string()
    };
    let all = fig
        .samples
        .iter()
        .chain(fig.compare.iter().flat_map(|c| c.samples.iter()));
    let (ylo, yhi) = range(all.flat_map(|p| [p.x[0], p.x[2], p.x[1] / u.time, p.x[3] / u.time]));
    let time_axis = || Axis::decimal(0.0, t_end, 10.0);
    let mut top = ChartBuilder::on(&upper)
        .margin_left(20)
        .margin_right(30)
        .margin_top(10)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(time_axis(), Axis::decimal(ylo, yhi, 8.0))
        .map_err(err)?;
    let (tl, yl) = (time_axis(), Axis::decimal(ylo, yhi, 8.0));
    top.configure_mesh()
        .x_label_formatter(&|v| tl.label(*v))
        .y_label_formatter(&|v| yl.label(*v))
        .x_desc(time_desc.clone())
        .y_desc(format!("angles, rad;  velocities, {vel_unit}"))
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    // Controls, as step functions (and singular torques) from the arcs.
    let lim = fig.control.limits();
    let mmax = lim[0].max(lim[1]) * u.torque * 1.15;
    let mut bottom = ChartBuilder::on(&lower)
        .margin_left(20)
        .margin_right(30)
        .margin_top(10)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(time_axis(), Axis::decimal(-mmax, mmax, 6.0))
        .map_err(err)?;
    let ml = Axis::decimal(-mmax, mmax, 6.0);
    bottom
        .configure_mesh()
        .x_label_formatter(&|v| tl.label(*v))
        .y_label_formatter(&|v| ml.label(*v))
        .x_desc(time_desc)
        .y_desc(if u.si {
            "torques, N·m"
        } else {
            "torques (unit M2⁰)"
        })
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    draw_bands(&top, &bottom, fig, (ylo, yhi), mmax)?;
    draw_instants(&band, &upper, &top, &bottom, fig, (ylo, yhi), mmax, w)?;
    let frame = Frame::of(&top);
    let lower_frame = Frame::of(&bottom);
    if let Some(c) = &fig.compare {
        for (pts, stroke) in state_curves(fig, c.samples, true) {
            top.plotting_area()
                .draw(&frame.curve(pts, stroke))
                .map_err(err)?;
        }
        for (d, colour, width) in [(0usize, PHI1, 2.0), (1, PHI2, 1.0)] {
            let pts = torque_path(&c.control, d, u);
            bottom
                .plotting_area()
                .draw(&lower_frame.curve_snapped(pts, Stroke::solid(faint(colour), width)))
                .map_err(err)?;
        }
    }
    for (pts, stroke) in state_curves(fig, fig.samples, false) {
        top.plotting_area()
            .draw(&frame.curve(pts, stroke))
            .map_err(err)?;
    }
    for (d, colour, width) in [(0usize, PHI1, 4.0), (1, PHI2, 2.0)] {
        let pts = torque_path(&fig.control, d, u);
        bottom
            .plotting_area()
            .draw(&lower_frame.curve_snapped(pts, Stroke::solid(colour, width)))
            .map_err(err)?;
    }
    draw_legend_items(&legend, &legend_items(fig), w).map_err(err)?;
    Ok(())
}

/// Shades the bands over both panels and labels them at the top of the upper one.
fn draw_bands<'b>(
    top: &Chart<'_, 'b>,
    bottom: &Chart<'_, 'b>,
    fig: &Fig3,
    (ylo, yhi): (f64, f64),
    mmax: f64,
) -> Result<(), String> {
    let u = fig.units;
    for b in &fig.bands {
        let (t0, t1) = (b.from * u.time, b.to * u.time);
        top.plotting_area()
            .draw(&Rectangle::new([(t0, ylo), (t1, yhi)], BAND.filled()))
            .map_err(err)?;
        bottom
            .plotting_area()
            .draw(&Rectangle::new([(t0, -mmax), (t1, mmax)], BAND.filled()))
            .map_err(err)?;
        top.plotting_area()
            .draw(&Text::new(
                b.label.clone(),
                (0.5 * (t0 + t1), yhi),
                font(15.0).pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// The instants as dashed lines through both panels, named in the band above (staggered
/// when close); the marks as dotted green lines, named inside the torque panel.
#[allow(clippy::too_many_arguments)]
fn draw_instants<'b>(
    band: &Canvas<'b>,
    upper: &Canvas<'b>,
    top: &Chart<'_, 'b>,
    bottom: &Chart<'_, 'b>,
    fig: &Fig3,
    (ylo, yhi): (f64, f64),
    mmax: f64,
    w: u32,
) -> Result<(), String> {
    let u = fig.units;
    let mut order: Vec<(f64, &String)> =
        fig.instants.iter().map(|(n, t)| (t * u.time, n)).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (band_x, _) = band.get_base_pixel();
    let (upper_x, _) = upper.get_base_pixel();
    let mut last_px: Option<i32> = None;
    let mut row = 0;
    for (t, name) in order {
        for (area, lo, hi) in [
            (top.plotting_area(), ylo, yhi),
            (bottom.plotting_area(), -mmax, mmax),
        ] {
            for dash in DashedLineSeries::new(vec![(t, lo), (t, hi)], 4, 4, INSTANT.stroke_width(1))
            {
                area.draw(&dash).map_err(err)?;
            }
        }
        let (px, _) = top.backend_coord(&(t, yhi));
        let px = px + upper_x - band_x;
        row = match last_px {
            Some(lp) if px - lp < 150 => 1 - row,
            _ => 0,
        };
        last_px = Some(px);
        band.draw(&Text::new(
            format!("{name} = {t:.4}"),
            (px.clamp(80, w as i32 - 80), 4 + 20 * row),
            font(15.0).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    for (name, t) in &fig.marks {
        let t = t * u.time;
        for (area, lo, hi) in [
            (top.plotting_area(), ylo, yhi),
            (bottom.plotting_area(), -mmax, mmax),
        ] {
            for dash in DashedLineSeries::new(vec![(t, lo), (t, hi)], 2, 3, MARK.stroke_width(2)) {
                area.draw(&dash).map_err(err)?;
            }
        }
        top.plotting_area()
            .draw(&Text::new(
                format!("{name} = {t:.4} "),
                (t, ylo),
                font(15.0)
                    .color(&MARK)
                    .pos(Pos::new(HPos::Right, VPos::Bottom)),
            ))
            .map_err(err)?;
    }
    Ok(())
}

fn legend_items(fig: &Fig3) -> Vec<(Swatch, String)> {
    let mut items = vec![
        (
            Swatch::Line(PHI1, 4, false),
            "φ₁ (shoulder angle)".to_string(),
        ),
        (
            Swatch::Line(PHI2, 2, false),
            "φ₂ (link 2 angle)".to_string(),
        ),
        (Swatch::Line(PHI1, 4, true), "φ₁′ (velocity)".to_string()),
        (Swatch::Line(PHI2, 2, true), "φ₂′ (velocity)".to_string()),
        (
            Swatch::Line(PHI1, 4, false),
            "M1, shoulder torque (lower panel)".to_string(),
        ),
        (
            Swatch::Line(PHI2, 2, false),
            "M2, elbow torque (lower panel)".to_string(),
        ),
    ];
    if let Some(c) = &fig.compare {
        items.push((
            Swatch::Line(faint(PHI1), 2, false),
            format!("faint, same styles: the {}", c.name),
        ));
    }
    if !fig.bands.is_empty() {
        items.push((
            Swatch::Fill(BAND),
            "singular arc (torque off its bounds)".into(),
        ));
    }
    items
}

/// Height of the legend: three rows of two, and one more for extra entries.
fn legend_height(fig: &Fig3) -> u32 {
    let extra = usize::from(fig.compare.is_some()) + usize::from(!fig.bands.is_empty());
    if extra > 0 { 135 } else { 105 }
}
