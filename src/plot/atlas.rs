//! The atlas of a study: small multiples of Φ0(l) and the regions, one labelled panel
//! per arm, on the same axes, so that the eye follows how the map changes with the arm.

use plotters::prelude::*;

use super::axes::{Axis, Ticks};
use super::regions::{
    Swatch, draw_legend_items, fill_regions, region_colour, region_label, region_meaning,
};
use super::svg::{Canvas, Frame, Stroke};
use super::{Figure, err, font};
use crate::modes::Region;
use crate::region::RegionMap;

/// One panel: an arm's region map, or why it has none.
#[derive(Debug, Clone)]
pub struct AtlasPanel {
    /// The arm, e.g. `l = 0.2, I1 = 0.3333, I2 = 0.3333, M1⁰/M2⁰ = 2`.
    pub label: String,
    /// Φ0(l) and the regions (`None` for a job that failed).
    pub map: Option<RegionMap>,
    /// Grid points without a solution (crossed out).
    pub failed: Vec<[f64; 2]>,
    /// Why there is no map.
    pub note: Option<String>,
}

/// Small multiples of region maps.
#[derive(Debug, Clone)]
pub struct Atlas {
    /// The title.
    pub title: String,
    /// The panels, in job order (row by row).
    pub panels: Vec<AtlasPanel>,
}

/// Panels per row: about square overall.
fn columns(n: usize) -> usize {
    (1..=n.max(1)).find(|c| c * c >= n).unwrap_or(1)
}

/// Side of one panel, px.
fn panel_side(cols: usize) -> u32 {
    (1600 / cols as u32).clamp(220, 420)
}

const TITLE: u32 = 50;
/// Height of the legend: three rows of two entries.
const LEGEND: u32 = 110;

impl Figure for Atlas {
    fn size(&self) -> (u32, u32) {
        let cols = columns(self.panels.len());
        let rows = self.panels.len().div_ceil(cols).max(1);
        let side = panel_side(cols);
        (
            (cols as u32 * side).max(900),
            TITLE + rows as u32 * (side + 24) + LEGEND,
        )
    }
    fn draw(&self, root: &Canvas) -> Result<(), String> {
        draw_atlas(root, self)
    }
}

/// Draws the atlas on `root`.
pub fn draw_atlas(root: &Canvas, fig: &Atlas) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let rest = super::titled(root, &fig.title, TITLE, 20.0)?;
    let (body, legend) = rest.split_vertically(h - TITLE - LEGEND);
    let cols = columns(fig.panels.len());
    let (bw, _) = body.dim_in_pixel();
    let side = panel_side(cols);
    let x0 = (bw.saturating_sub(cols as u32 * side) / 2) as i32;
    for (k, panel) in fig.panels.iter().enumerate() {
        let (r, c) = ((k / cols) as i32, (k % cols) as i32);
        let (x, y) = (x0 + c * side as i32, r * (side as i32 + 24));
        let area = body.clone().shrink((x, y), (side, side + 24));
        draw_panel(&area, panel, side)?;
    }
    let mut items: Vec<(Swatch, String)> = [
        Region::Phi1 { alpha: 0 },
        Region::Phi1 { alpha: 1 },
        Region::Phi2 { alpha: 0 },
        Region::Phi2 { alpha: 1 },
    ]
    .into_iter()
    .map(|r| {
        (
            Swatch::Fill(region_colour(r)),
            format!("{}  {}", region_label(r), region_meaning(r)),
        )
    })
    .collect();
    items.insert(0, (Swatch::Line(BLACK, 3, false), "Φ₀(l)".into()));
    if fig.panels.iter().any(|p| !p.failed.is_empty()) {
        items.push((Swatch::Cross(RED), "no solution".into()));
    }
    draw_legend_items(&legend, &items, w).map_err(err)
}

/// One panel: label above, then the map on angle axes ticked at multiples of π.
fn draw_panel(area: &Canvas, p: &AtlasPanel, side: u32) -> Result<(), String> {
    let rest = super::titled(area, &p.label, 24, 13.0)?;
    let Some(map) = &p.map else {
        let note = p.note.clone().unwrap_or_else(|| "no map".into());
        let short: String = note.chars().take(60).collect();
        rest.draw(&Text::new(
            format!("failed: {short}"),
            (side as i32 / 2, side as i32 / 2),
            font(12.0)
                .color(&RED)
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                )),
        ))
        .map_err(err)?;
        return Ok(());
    };
    let b = &map.boundary;
    let (e, s0) = (b.extent, b.start);
    let (xr, yr) = (
        Axis::angle(s0[0] - e, s0[0] + e, Ticks::Pi),
        Axis::angle(s0[1] - e, s0[1] + e, Ticks::Pi),
    );
    let (xl, yl) = (xr.clone(), yr.clone());
    let mut chart = ChartBuilder::on(&rest)
        .margin(6)
        .x_label_area_size(22)
        .y_label_area_size(34)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| xl.label(*v))
        .y_label_formatter(&|v| yl.label(*v))
        .label_style(font(11.0))
        .draw()
        .map_err(err)?;
    fill_regions(&mut chart, map)?;
    chart
        .draw_series(
            p.failed
                .iter()
                .map(|q| Cross::new((q[0], q[1]), 3, RED.stroke_width(1))),
        )
        .map_err(err)?;
    let frame = Frame::of(&chart);
    let plot = chart.plotting_area();
    for br in &b.branches {
        let pts = br.points.iter().map(|q| (q.phi[0], q.phi[1]));
        plot.draw(&frame.curve(pts, Stroke::solid(BLACK, 2.0)))
            .map_err(err)?;
    }
    chart
        .draw_series(std::iter::once(Circle::new(
            (s0[0], s0[1]),
            3,
            BLACK.filled(),
        )))
        .map_err(err)?;
    Ok(())
}
