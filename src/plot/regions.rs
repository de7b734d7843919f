//! The paper's Fig. 2: the boundary Φ0(l) (bold), Φ0(0) (dashed), the four regions
//! shaded and labelled, the start marked, failed grid points crossed out.

use plotters::prelude::*;

use super::axes::{Axis, Ticks};
use super::svg::{Canvas, Chart, Frame, Stroke, pixel_curve};
use super::{Figure, err, font};

/// An error of drawing on a [`Canvas`].
pub(crate) type AreaError = DrawingAreaErrorKind<std::io::Error>;
use crate::modes::Region;
use crate::numerics::dist_to_segment;
use crate::region::{RegionMap, RegionPolygon};
use crate::status::PointStatus;
use crate::sweep::Sweep;

/// Colour of Φ0(0), the same arm with l = 0.
const LINEAR: RGBColor = RGBColor(90, 90, 90);

/// Fill colour of a region.
pub fn region_colour(r: Region) -> RGBColor {
    match r {
        Region::Phi1 { alpha: 0 } => RGBColor(198, 219, 239),
        Region::Phi1 { .. } => RGBColor(199, 233, 192),
        Region::Phi2 { alpha: 0 } => RGBColor(253, 208, 162),
        Region::Phi2 { .. } => RGBColor(218, 218, 235),
        _ => WHITE,
    }
}

/// `Φ₁⁽⁰⁾` and so on.
pub fn region_label(r: Region) -> String {
    let sup = |a: u8| if a == 0 { "⁽⁰⁾" } else { "⁽¹⁾" };
    match r {
        Region::Phi1 { alpha } => format!("Φ₁{}", sup(alpha)),
        Region::Phi2 { alpha } => format!("Φ₂{}", sup(alpha)),
        Region::Phi0 { alpha, beta } => format!("Φ₀⁽{alpha},{beta}⁾"),
        Region::Start => "start".into(),
    }
}

/// What a region's modes do, for a legend.
pub(crate) fn region_meaning(r: Region) -> String {
    let sign = |a: u8| if a == 0 { '+' } else { '−' };
    match r {
        Region::Phi1 { alpha } => format!("M1 switches once (first {}M1⁰), M2 twice", sign(alpha)),
        Region::Phi2 { alpha } => format!("M2 switches once (first {}M2⁰), M1 twice", sign(alpha)),
        _ => String::new(),
    }
}

/// A point well inside the polygon (the lattice point farthest from its edges), for the
/// label; the box is `start + [−e, e]²`.
fn label_point(poly: &RegionPolygon, start: [f64; 2], e: f64) -> Option<[f64; 2]> {
    let v = &poly.vertices;
    let n = 60;
    let mut best: Option<(f64, [f64; 2])> = None;
    for j in 0..n {
        for i in 0..n {
            let p = [
                start[0] - e + 2.0 * e * (i as f64 + 0.5) / n as f64,
                start[1] - e + 2.0 * e * (j as f64 + 0.5) / n as f64,
            ];
            if !poly.contains(p) {
                continue;
            }
            let d = (0..v.len())
                .map(|k| dist_to_segment(p, v[k], v[(k + 1) % v.len()]))
                .fold(f64::INFINITY, f64::min);
            if best.is_none_or(|(bd, _)| d > bd) {
                best = Some((d, p));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// The data of Fig. 2.
#[derive(Debug, Clone, Copy)]
pub struct Fig2<'a> {
    /// The map at the arm's `l`.
    pub map: &'a RegionMap,
    /// The same arm at `l = 0`, drawn dashed (omitted when the arm has `l = 0`).
    pub linear: Option<&'a RegionMap>,
    /// The solved grid, whose failures are marked.
    pub sweep: Option<&'a Sweep>,
    /// How the angle axes are ticked.
    pub ticks: Ticks,
}

impl Figure for Fig2<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 1160)
    }
    fn draw(&self, root: &Canvas) -> Result<(), String> {
        draw_fig2(root, self)
    }
}

/// Draws Fig. 2 on `root`.
pub fn draw_fig2(root: &Canvas, fig: &Fig2) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let (top, bottom) = root.split_vertically(h - 150);
    let b = &fig.map.boundary;
    let e = b.extent;
    let s0 = b.start;
    let (xr, yr) = (
        Axis::angle(s0[0] - e, s0[0] + e, fig.ticks),
        Axis::angle(s0[1] - e, s0[1] + e, fig.ticks),
    );
    let (xl, yl) = (xr.clone(), yr.clone());
    let arm = b.arm;
    let caption = format!(
        "Regions of the three-switch modes: l = {}, I1 = {:.4}, I2 = {:.4}, M1⁰/M2⁰ = {}",
        arm.l(),
        arm.i1(),
        arm.i2(),
        arm.m1_max()
    );
    let mut chart = ChartBuilder::on(&top)
        .caption(caption, font(22.0))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("φ₁ᵀ, rad")
        .y_desc("φ₂ᵀ, rad")
        .x_label_formatter(&|v| xl.label(*v))
        .y_label_formatter(&|v| yl.label(*v))
        .label_style(font(17.0))
        .axis_desc_style(font(20.0))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(err)?;
    fill_regions(&mut chart, fig.map)?;
    let mut failed = 0usize;
    if let Some(sweep) = fig.sweep {
        let bad: Vec<(f64, f64)> = sweep
            .points
            .iter()
            .filter(|p| p.status() != PointStatus::Ok)
            .map(|p| (p.phi[0], p.phi[1]))
            .collect();
        failed = bad.len();
        chart
            .draw_series(
                bad.into_iter()
                    .map(|p| Cross::new(p, 4, RED.stroke_width(2))),
            )
            .map_err(err)?;
    }
    let frame = Frame::of(&chart);
    let area = chart.plotting_area();
    if let Some(lin) = fig.linear {
        for br in &lin.boundary.branches {
            let pts = br.points.iter().map(|p| (p.phi[0], p.phi[1]));
            area.draw(&frame.curve(pts, Stroke::dashed(LINEAR, 2.0, 9.0, 6.0)))
                .map_err(err)?;
        }
    }
    for br in &b.branches {
        let pts = br.points.iter().map(|p| (p.phi[0], p.phi[1]));
        area.draw(&frame.curve(pts, Stroke::solid(BLACK, 4.0)))
            .map_err(err)?;
    }
    for poly in &fig.map.polygons {
        if let Some(p) = label_point(poly, s0, e) {
            chart
                .draw_series(std::iter::once(Text::new(
                    region_label(poly.region),
                    (p[0], p[1]),
                    font(30.0).pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    )),
                )))
                .map_err(err)?;
        }
    }
    let s = b.start;
    chart
        .draw_series([
            Circle::new((s[0], s[1]), 6, BLACK.filled()),
            Circle::new((s[0], s[1]), 9, BLACK.stroke_width(2)),
        ])
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(
            EmptyElement::at((s[0], s[1]))
                + Text::new(
                    super::axes::minus(format!("start ({}, {})", s[0], s[1])),
                    (14, 6),
                    font(18.0).pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Left,
                        plotters::style::text_anchor::VPos::Top,
                    )),
                ),
        ))
        .map_err(err)?;
    draw_legend(&bottom, fig, failed, w).map_err(err)?;
    Ok(())
}

/// Fills the regions of `map` with their colours, clipped to its box.
pub(crate) fn fill_regions(chart: &mut Chart, map: &RegionMap) -> Result<(), String> {
    let (e, s0) = (map.boundary.extent, map.boundary.start);
    let clip = |p: [f64; 2]| {
        (
            p[0].clamp(s0[0] - e, s0[0] + e),
            p[1].clamp(s0[1] - e, s0[1] + e),
        )
    };
    for poly in &map.polygons {
        let pts: Vec<(f64, f64)> = poly.vertices.iter().map(|&p| clip(p)).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                pts,
                region_colour(poly.region).filled(),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// A legend entry's symbol.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A line, solid or dashed.
    Line(RGBColor, u32, bool),
    /// A filled box.
    Fill(RGBColor),
    /// A cross marker.
    Cross(RGBColor),
    /// A dot marker.
    Dot(RGBColor),
}

/// Draws a legend entry's symbol with its left end at `(x, y)`, 42 px wide.
pub(crate) fn draw_swatch(area: &Canvas, swatch: Swatch, x: i32, y: i32) -> Result<(), AreaError> {
    let (ox, oy) = area.get_base_pixel();
    let (x0, y0) = (f64::from(ox + x), f64::from(oy + y));
    match swatch {
        Swatch::Line(c, w, dashed) => {
            let stroke = if dashed {
                Stroke::dashed(c, f64::from(w), 9.0, 7.0)
            } else {
                Stroke::solid(c, f64::from(w))
            };
            area.draw(&pixel_curve(&[(x0, y0), (x0 + 41.0, y0)], stroke))
        }
        Swatch::Fill(c) => area.draw(&Rectangle::new([(x, y - 9), (x + 42, y + 9)], c.filled())),
        Swatch::Cross(c) => area.draw(&Cross::new((x + 21, y), 6, c.stroke_width(2))),
        Swatch::Dot(c) => area.draw(&Circle::new((x + 21, y), 3, c.filled())),
    }
}

/// Draws legend entries in two columns.
pub(crate) fn draw_legend_items(
    area: &Canvas,
    items: &[(Swatch, String)],
    w: u32,
) -> Result<(), AreaError> {
    let x0 = 90i32;
    let col = (w as i32 - x0) / 2;
    for (k, (swatch, text)) in items.iter().enumerate() {
        let (c, r) = ((k % 2) as i32, (k / 2) as i32);
        let (x, y) = (x0 + c * col, 20 + r * 30);
        draw_swatch(area, *swatch, x, y)?;
        area.draw(&Text::new(
            text.clone(),
            (x + 54, y),
            font(17.0).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        ))?;
    }
    Ok(())
}

fn draw_legend(area: &Canvas, fig: &Fig2, failed: usize, w: u32) -> Result<(), AreaError> {
    let l = fig.map.boundary.arm.l();
    let mut items = vec![(
        Swatch::Line(BLACK, 4, false),
        format!("Φ₀(l), l = {l}: both drives switch once"),
    )];
    if fig.linear.is_some() {
        items.push((
            Swatch::Line(LINEAR, 2, true),
            "Φ₀(0): the same arm with l = 0 (section 2)".into(),
        ));
    }
    let mut order: Vec<&RegionPolygon> = fig.map.polygons.iter().collect();
    order.sort_by_key(|p| match p.region {
        Region::Phi1 { alpha } => alpha,
        Region::Phi2 { alpha } => 2 + alpha,
        _ => 4,
    });
    for poly in order {
        items.push((
            Swatch::Fill(region_colour(poly.region)),
            format!(
                "{}  {}",
                region_label(poly.region),
                region_meaning(poly.region)
            ),
        ));
    }
    if failed > 0 {
        items.push((
            Swatch::Cross(RED),
            format!("no solution ({failed} grid points)"),
        ));
    }
    draw_legend_items(area, &items, w)
}
