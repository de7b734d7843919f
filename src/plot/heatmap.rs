//! Maps over the grid of targets: a value as a heatmap with a colour bar (T-maps, gap
//! maps), or a class per cell with a legend (the map of optimal structures); the
//! branches of Φ0 on top, the start, and points without a value, crossed out or dotted.

use std::collections::BTreeMap;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{Axis, Ticks, decimal_label, multiples, nice_step};
use super::regions::{Swatch, draw_legend_items};
use super::svg::{Canvas, Chart, Frame, Stroke};
use super::{Figure, err, font};
use crate::boundary::Boundary;
use crate::control::Structure;
use crate::model::Scale;
use crate::pipeline::MapSweep;
use crate::status::ShortReason;
use crate::sweep::{GridPoint, Lattice};

/// Viridis, sampled at nine points (matplotlib's `viridis`, public domain).
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// The colour of `v ∈ [0, 1]` (clamped) on the viridis scale.
pub fn viridis(v: f64) -> RGBColor {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = v * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Twelve distinguishable colours for classes (Tableau 10 and two more), in order.
pub const CLASS_COLOURS: [RGBColor; 12] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(89, 161, 79),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(237, 201, 72),
    RGBColor(176, 122, 161),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
    RGBColor(186, 176, 172),
    RGBColor(31, 119, 180),
    RGBColor(140, 86, 75),
];

/// Colour of cells without a value.
const NO_VALUE: RGBColor = RGBColor(150, 150, 150);

/// Colour of the structures beyond the legend's (see [`Heatmap::structures`]).
const OTHER: RGBColor = RGBColor(228, 228, 228);

/// `1 point`, `12 points`.
fn points(n: usize) -> String {
    if n == 1 {
        "1 point".into()
    } else {
        format!("{n} points")
    }
}

/// How the cells are coloured.
#[derive(Debug, Clone, PartialEq)]
pub enum Fill {
    /// A value per cell on the viridis scale, with a colour bar.
    Scale {
        /// Values, row-major like [`crate::sweep::Sweep::points`]; `None`: grey.
        values: Vec<Option<f64>>,
        /// Label of the colour bar.
        bar_label: String,
    },
    /// A class per cell, with a legend.
    Classes {
        /// Class index per cell, row-major; `None`: grey.
        classes: Vec<Option<usize>>,
        /// Each class's legend text and colour.
        names: Vec<(String, RGBColor)>,
    },
}

/// A map over an `n × n` grid of targets.
#[derive(Debug, Clone)]
pub struct Heatmap<'a> {
    /// The grid.
    pub lattice: Lattice,
    /// The cells' colours.
    pub fill: Fill,
    /// Branches drawn on top.
    pub boundary: &'a Boundary,
    /// Title line.
    pub title: String,
    /// Legend text for grey cells (no value).
    pub missing_label: String,
    /// Points crossed out (e.g. an optimum that is not certified), and their legend text.
    pub crossed: (Vec<[f64; 2]>, String),
    /// Points crossed out in magenta (an optimum not certified where the switchings bunch
    /// on a singular arc of order 2, `order2_singular_arc`), and their legend text.
    pub order_two: (Vec<[f64; 2]>, String),
    /// Points dotted (e.g. an optimum with a singular arc), and their legend text.
    pub dotted: (Vec<[f64; 2]>, String),
    /// Points dotted in magenta (a certified relay whose switchings bunch on a singular
    /// arc of order 2: it approximates that arc's chattering optimum), and their legend
    /// text.
    pub chattering: (Vec<[f64; 2]>, String),
    /// How the angle axes are ticked.
    pub ticks: Ticks,
}

fn title_of(ms: &MapSweep, what: &str) -> String {
    let arm = ms.map.boundary.arm;
    format!(
        "{what}: l = {}, I1 = {:.4}, I2 = {:.4}, M1⁰/M2⁰ = {}",
        arm.l(),
        arm.i1(),
        arm.i2(),
        arm.m1_max()
    )
}

/// Solved points (other than the start) whose optimum is missing or not certified: those
/// ending short on a singular arc of order 2, and the others; then the certified relays
/// that approximate an arc of order 2; with their legend texts.
fn uncertified(ms: &MapSweep) -> [(Vec<[f64; 2]>, String); 3] {
    let (mut order_two, mut other, mut chattering) = (Vec::new(), Vec::new(), Vec::new());
    for p in &ms.sweep.points {
        if !p.t_three_switch().is_some_and(|t| t > 0.0) {
            continue;
        }
        let o = p.optimal.as_ref().and_then(|a| a.optimum.as_ref().ok());
        if o.is_some_and(|o| o.certificate.status.is_certified()) {
            if o.is_some_and(|o| o.bunch.as_ref().is_some_and(|b| b.order == 2)) {
                chattering.push(p.phi);
            }
            continue;
        }
        if o.is_some_and(|o| o.short == Some(ShortReason::OrderTwoArc)) {
            order_two.push(p.phi);
        } else {
            other.push(p.phi);
        }
    }
    [
        (order_two, "not certified, order-2 arc (chattering)".into()),
        (other, "optimum not certified".into()),
        (chattering, "relay approaching an order-2 arc".into()),
    ]
}

impl<'a> Heatmap<'a> {
    /// A heatmap of `value` at every point of a solved grid, the arm in the title.
    pub fn of(
        ms: &'a MapSweep,
        value: impl Fn(&GridPoint) -> Option<f64>,
        what: &str,
        bar_label: &str,
        missing_label: &str,
    ) -> Self {
        Heatmap {
            lattice: ms.sweep.lattice,
            fill: Fill::Scale {
                values: ms.sweep.points.iter().map(value).collect(),
                bar_label: bar_label.into(),
            },
            boundary: &ms.map.boundary,
            title: title_of(ms, what),
            missing_label: missing_label.into(),
            crossed: (Vec::new(), String::new()),
            order_two: (Vec::new(), String::new()),
            dotted: (Vec::new(), String::new()),
            chattering: (Vec::new(), String::new()),
            ticks: Ticks::Pi,
        }
    }

    /// The T-map: T of the fastest three-switch control (in seconds with a scale).
    pub fn tmap(ms: &'a MapSweep, scale: Option<Scale>) -> Self {
        let f = scale.map_or(1.0, |s| s.time);
        let bar = if scale.is_some() {
            "T, s"
        } else {
            "T (dimensionless)"
        };
        Self::of(
            ms,
            |p| p.t_three_switch().map(|t| t * f),
            "T of the fastest three-switch control",
            bar,
            "no solution",
        )
    }

    /// The T_opt-map of an analysed grid: T of the time-optimal control found.
    pub fn t_opt(ms: &'a MapSweep, scale: Option<Scale>) -> Self {
        let f = scale.map_or(1.0, |s| s.time);
        let bar = if scale.is_some() {
            "T_opt, s"
        } else {
            "T_opt (dimensionless)"
        };
        let mut m = Self::of(
            ms,
            |p| {
                if p.t_three_switch() == Some(0.0) {
                    return Some(0.0);
                }
                let o = p.optimal.as_ref()?.optimum.as_ref().ok()?;
                Some(o.t_final * f)
            },
            "T of the time-optimal control found",
            bar,
            "no optimum",
        );
        [m.order_two, m.crossed, m.chattering] = uncertified(ms);
        m
    }

    /// The gap map of an analysed grid: `T/T_opt − 1` of the three-switch control, in %;
    /// points whose optimum is not certified crossed out.
    pub fn gap(ms: &'a MapSweep) -> Self {
        let mut m = Self::of(
            ms,
            |p| {
                let t = p.t_three_switch()?;
                if t == 0.0 {
                    return Some(0.0);
                }
                p.optimal.as_ref()?.gap(t).map(|g| 100.0 * g)
            },
            "Gap of the three-switch control, T/T_opt − 1",
            "T/T_opt − 1, %",
            "no optimum",
        );
        [m.order_two, m.crossed, m.chattering] = uncertified(ms);
        m
    }

    /// The map of optimal structures of an analysed grid: each cell coloured by the
    /// switching structure of its optimum (sign sequence of each drive, `s` a singular
    /// arc), the legend listing the structures present, largest areas first (beyond
    /// eleven, or ten where the eleventh's mirror image would be left out, the rest share
    /// one colour); optima with a singular arc dotted, those not certified crossed out.
    pub fn structures(ms: &'a MapSweep) -> Self {
        let structure = |p: &GridPoint| -> Option<Structure> {
            if p.t_three_switch() == Some(0.0) {
                return None;
            }
            Some(p.optimal.as_ref()?.optimum.as_ref().ok()?.structure())
        };
        let per_point: Vec<Option<Structure>> = ms.sweep.points.iter().map(structure).collect();
        let mut counts: BTreeMap<&Structure, usize> = BTreeMap::new();
        for s in per_point.iter().flatten() {
            *counts.entry(s).or_default() += 1;
        }
        let mut order: Vec<(&Structure, usize)> = counts.into_iter().collect();
        // Largest first; ties by the structure's order, a mirror pair's (the smaller of
        // the two) first, so that a pair of equal areas is listed together.
        let pair = |s: &Structure| s.clone().min(s.mirrored());
        order.sort_by(|a, b| {
            b.1.cmp(&a.1)
                .then_with(|| pair(a.0).cmp(&pair(b.0)))
                .then(a.0.cmp(b.0))
        });
        let mut shown = if order.len() > CLASS_COLOURS.len() {
            CLASS_COLOURS.len() - 1
        } else {
            order.len()
        };
        // A mirror pair is shown whole or not at all (on a map from the origin, which is
        // its own mirror image, both halves look alike).
        if shown < order.len() && *order[shown].0 == order[shown - 1].0.mirrored() {
            shown -= 1;
        }
        let colour = |k: usize| if k < shown { CLASS_COLOURS[k] } else { OTHER };
        let index = |s: &Structure| {
            order
                .iter()
                .position(|(o, _)| *o == s)
                .map(|k| k.min(shown))
        };
        let classes: Vec<Option<usize>> = per_point
            .iter()
            .map(|s| s.as_ref().and_then(index))
            .collect();
        let mut names: Vec<(String, RGBColor)> = order[..shown]
            .iter()
            .enumerate()
            .map(|(k, (s, n))| {
                let three = if is_three_switch(s) {
                    "  (a three-switch mode)"
                } else {
                    ""
                };
                (format!("{s}: {}{three}", points(*n)), colour(k))
            })
            .collect();
        if order.len() > shown {
            let rest: usize = order[shown..].iter().map(|(_, n)| n).sum();
            names.push((
                format!("{} other structures: {}", order.len() - shown, points(rest)),
                OTHER,
            ));
        }
        let dotted = ms
            .sweep
            .points
            .iter()
            .zip(&per_point)
            .filter(|(_, s)| s.as_ref().is_some_and(Structure::has_singular_arc))
            .map(|(p, _)| p.phi)
            .collect();
        let [order_two, crossed, chattering] = uncertified(ms);
        Heatmap {
            lattice: ms.sweep.lattice,
            fill: Fill::Classes { classes, names },
            boundary: &ms.map.boundary,
            title: title_of(ms, "Structure of the time-optimal control"),
            missing_label: "no optimum, or the start".into(),
            crossed,
            order_two,
            dotted: (dotted, "with a singular arc".into()),
            chattering,
            ticks: Ticks::Pi,
        }
    }
}

/// True for the structure of a three-switch mode (3.1): bang-bang, one drive with one sign
/// change, the other with two.
pub fn is_three_switch(s: &Structure) -> bool {
    let c = [s.sign_changes(0), s.sign_changes(1)];
    !s.has_singular_arc() && (c == [1, 2] || c == [2, 1])
}

impl Figure for Heatmap<'_> {
    fn size(&self) -> (u32, u32) {
        match &self.fill {
            Fill::Scale { .. } => (1080, 1000),
            Fill::Classes { names, .. } => (1000, 1000 + 30 * names.len().div_ceil(2) as u32),
        }
    }
    fn draw(&self, root: &Canvas) -> Result<(), String> {
        draw_heatmap(root, self)
    }
}

/// The grid's chart on `plot`: angle axes over the lattice's box, no mesh.
fn grid_chart<'a, 'b>(plot: &'a Canvas<'b>, fig: &Heatmap) -> Result<Chart<'a, 'b>, String> {
    let lat = fig.lattice;
    let (e, s0) = (lat.extent, lat.start);
    let (xr, yr) = (
        Axis::angle(s0[0] - e, s0[0] + e, fig.ticks),
        Axis::angle(s0[1] - e, s0[1] + e, fig.ticks),
    );
    let (xl, yl) = (xr.clone(), yr.clone());
    let mut chart = ChartBuilder::on(plot)
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(65)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("φ₁ᵀ, rad")
        .y_desc("φ₂ᵀ, rad")
        .x_label_formatter(&|v| xl.label(*v))
        .y_label_formatter(&|v| yl.label(*v))
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// Cells coloured by `colour` (grey where `None`), clipped to the box.
fn draw_cells(
    chart: &mut Chart,
    lat: &Lattice,
    colour: impl Fn(usize) -> Option<RGBColor>,
) -> Result<(), String> {
    let (e, n, s0) = (lat.extent, lat.n, lat.start);
    let cell = if n > 1 {
        2.0 * e / (n - 1) as f64
    } else {
        2.0 * e
    };
    let cells = (0..n * n).map(|k| {
        let [x, y] = lat.target(lat.node(k));
        let x0 = (x - 0.5 * cell).max(s0[0] - e);
        let x1 = (x + 0.5 * cell).min(s0[0] + e);
        let y0 = (y - 0.5 * cell).max(s0[1] - e);
        let y1 = (y + 0.5 * cell).min(s0[1] + e);
        Rectangle::new([(x0, y0), (x1, y1)], colour(k).unwrap_or(NO_VALUE).filled())
    });
    chart.draw_series(cells).map_err(err)?;
    Ok(())
}

/// The crosses of optima ending short on a singular arc of order 2, and the dots of
/// certified relays approaching one.
const ORDER_TWO: RGBColor = RGBColor(190, 0, 190);

/// Φ0 on top (white halo), the dots, the crosses, the start.
fn draw_overlays(chart: &mut Chart, fig: &Heatmap) -> Result<(), String> {
    let frame = Frame::of(chart);
    for br in &fig.boundary.branches {
        let pts: Vec<(f64, f64)> = br.points.iter().map(|p| (p.phi[0], p.phi[1])).collect();
        for stroke in [Stroke::solid(WHITE, 6.0), Stroke::solid(BLACK, 3.0)] {
            chart
                .plotting_area()
                .draw(&frame.curve(pts.iter().copied(), stroke))
                .map_err(err)?;
        }
    }
    for (marks, colour) in [(&fig.dotted, BLACK), (&fig.chattering, ORDER_TWO)] {
        chart
            .draw_series(
                marks
                    .0
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), 2, colour.filled())),
            )
            .map_err(err)?;
    }
    for (marks, colour) in [(&fig.crossed, RED), (&fig.order_two, ORDER_TWO)] {
        chart
            .draw_series(
                marks
                    .0
                    .iter()
                    .map(|p| Cross::new((p[0], p[1]), 5, colour.stroke_width(2))),
            )
            .map_err(err)?;
    }
    let s = fig.boundary.start;
    chart
        .draw_series([
            Circle::new((s[0], s[1]), 7, WHITE.filled()),
            Circle::new((s[0], s[1]), 7, BLACK.stroke_width(2)),
        ])
        .map_err(err)?;
    Ok(())
}

/// The colour bar of `[lo, hi]` with nice ticks, on `bar`.
fn draw_bar(bar: &Canvas, (lo, hi): (f64, f64), label: &str) -> Result<(), String> {
    let (bw, bh) = bar.dim_in_pixel();
    let (top, bottom) = (40i32, bh as i32 - 70);
    let x0 = 20i32;
    // One filled row per pixel, contiguous.
    let span = bottom - top;
    for k in 0..span {
        let f = (f64::from(k) + 0.5) / f64::from(span);
        let y = bottom - k;
        bar.draw(&Rectangle::new(
            [(x0, y - 1), (x0 + 28, y)],
            viridis(f).filled(),
        ))
        .map_err(err)?;
    }
    bar.draw(&Rectangle::new(
        [(x0, top), (x0 + 28, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    // Nice ticks (1, 2, 5 × 10ᵏ) within the value range.
    let tick_step = nice_step(hi - lo, 5.0);
    for v in multiples(lo, hi, tick_step) {
        let f = (v - lo) / (hi - lo);
        let y = bottom - ((bottom - top) as f64 * f).round() as i32;
        bar.draw(&PathElement::new(
            vec![(x0 + 28, y), (x0 + 34, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
        bar.draw(&Text::new(
            decimal_label(v, tick_step),
            (x0 + 38, y),
            font(15.0).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
    }
    bar.draw(&Text::new(
        label.to_string(),
        (bw as i32 / 2 - 10, top - 22),
        font(16.0).pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .map_err(err)?;
    Ok(())
}

/// The range of the values (a unit range when there are none).
fn value_range(values: &[Option<f64>]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo.is_finite() {
        (lo, hi.max(lo + 1e-12))
    } else {
        (0.0, 1.0)
    }
}

/// Draws the map on `root`.
pub fn draw_heatmap(root: &Canvas, fig: &Heatmap) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let rest = super::titled(root, &fig.title, 50, 20.0)?;
    let mut items = vec![(Swatch::Line(BLACK, 3, false), "Φ₀(l)".to_string())];
    match &fig.fill {
        Fill::Scale { values, bar_label } => {
            let (body, legend) = rest.split_vertically(h - 50 - 80);
            let (plot, bar) = body.split_horizontally(w - 150);
            let (lo, hi) = value_range(values);
            let mut chart = grid_chart(&plot, fig)?;
            draw_cells(&mut chart, &fig.lattice, |k| {
                values[k].map(|v| viridis((v - lo) / (hi - lo)))
            })?;
            draw_overlays(&mut chart, fig)?;
            draw_bar(&bar, (lo, hi), bar_label)?;
            let missing = values.iter().filter(|v| v.is_none()).count();
            push_marks(&mut items, fig, (missing > 0).then_some(missing));
            draw_legend_items(&legend, &items, w).map_err(err)?;
        }
        Fill::Classes { classes, names } => {
            let mut all: Vec<(Swatch, String)> = names
                .iter()
                .map(|(n, c)| (Swatch::Fill(*c), n.clone()))
                .collect();
            all.append(&mut items);
            let missing = classes.iter().filter(|v| v.is_none()).count();
            push_marks(&mut all, fig, (missing > 0).then_some(missing));
            // Two columns of 30 px rows; at least the height of the structures' rows and
            // two more.
            let rows = |n: usize| n.div_ceil(2) as u32;
            let height = (80 + 30 * rows(names.len())).max(20 + 30 * rows(all.len()));
            let (body, legend) = rest.split_vertically(h - 50 - height);
            let (plot, _) = body.split_horizontally(w - 40);
            let mut chart = grid_chart(&plot, fig)?;
            draw_cells(&mut chart, &fig.lattice, |k| classes[k].map(|c| names[c].1))?;
            draw_overlays(&mut chart, fig)?;
            draw_legend_items(&legend, &all, w).map_err(err)?;
        }
    }
    Ok(())
}

/// Legend entries of the grey cells, the dots and the crosses that are present.
fn push_marks(items: &mut Vec<(Swatch, String)>, fig: &Heatmap, missing: Option<usize>) {
    if let Some(n) = missing {
        items.push((
            Swatch::Fill(NO_VALUE),
            format!("{} ({})", fig.missing_label, points(n)),
        ));
    }
    for (marks, colour) in [(&fig.dotted, BLACK), (&fig.chattering, ORDER_TWO)] {
        if !marks.0.is_empty() {
            items.push((
                Swatch::Dot(colour),
                format!("{} ({})", marks.1, points(marks.0.len())),
            ));
        }
    }
    for (marks, colour) in [(&fig.order_two, ORDER_TWO), (&fig.crossed, RED)] {
        if !marks.0.is_empty() {
            items.push((
                Swatch::Cross(colour),
                format!("{} ({})", marks.1, points(marks.0.len())),
            ));
        }
    }
}
