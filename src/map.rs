//! The region map: Φ1⁽⁰⁾, Φ1⁽¹⁾, Φ2⁽⁰⁾, Φ2⁽¹⁾ bounded by the traced branches of Φ0(l)
//! (3.5)–(3.8), classification of targets, and the grid sweep behind the paper's Fig. 2.
//!
//! The four branches run from the start to the edge of the box Φ. Going round the
//! start, neighbouring branches share one sign index: the sector between
//! Φ0^(α,0) and Φ0^(α,1) is Φ1^(α) (M1 switches once, first sign (−1)^α), the sector
//! between Φ0^(0,β) and Φ0^(1,β) is Φ2^(β) (M2 switches once, first sign (−1)^β), as in
//! (2.7)–(2.9) at l = 0.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

use rayon::prelude::*;
use thiserror::Error;

use crate::boundary::Boundary;
use crate::model::{Arm, Endpoints};
use crate::modes::{Mode, OneSwitch, OneSwitchMode, Region, SwitchTimes};
use crate::solve::{self, Answer, Seed, SolverOptions};

/// A region map that cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    /// The start is not strictly inside the box.
    #[error("--from ({x}, {y}) must lie strictly inside the box Φ = [−{extent}, {extent}]²")]
    StartOutside {
        /// φ1⁰.
        x: f64,
        /// φ2⁰.
        y: f64,
        /// Half-width of the box.
        extent: f64,
    },
    /// Neighbouring branches do not share a sign index: the regions are not those of
    /// (3.6)–(3.8) (branches crossing or ending early).
    #[error("branches Φ0^({},{}) and Φ0^({},{}) are neighbours but share no sign index", a.alpha, a.beta, b.alpha, b.beta)]
    Topology {
        /// One branch.
        a: OneSwitchMode,
        /// Its neighbour.
        b: OneSwitchMode,
    },
}

/// One region as a polygon: start, one branch, the box edge, the other branch back.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionPolygon {
    /// The region.
    pub region: Region,
    /// Vertices in counter-clockwise order (absolute angles), not closed.
    pub vertices: Vec<[f64; 2]>,
    /// The two branches that bound it, clockwise one first.
    pub between: [OneSwitchMode; 2],
    bands: Bands,
}

/// Edges of a polygon sorted into horizontal bands, for fast crossing tests.
#[derive(Debug, Clone, PartialEq)]
struct Bands {
    y0: f64,
    height: f64,
    edges: Vec<Vec<u32>>,
}

impl Bands {
    fn new(v: &[[f64; 2]], y0: f64, y1: f64, n: usize) -> Self {
        let height = (y1 - y0) / n as f64;
        let mut edges = vec![Vec::new(); n];
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let lo = ((a[1].min(b[1]) - y0) / height).floor().max(0.0) as usize;
            let hi = (((a[1].max(b[1]) - y0) / height).floor().max(0.0) as usize).min(n - 1);
            for band in edges.iter_mut().take(hi + 1).skip(lo.min(n - 1)) {
                band.push(i as u32);
            }
        }
        Self { y0, height, edges }
    }
}

impl RegionPolygon {
    /// Even-odd test: is `p` inside?
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let v = &self.vertices;
        let band = ((p[1] - self.bands.y0) / self.bands.height).floor();
        if band < 0.0 || band as usize >= self.bands.edges.len() {
            return false;
        }
        let mut inside = false;
        for &i in &self.bands.edges[band as usize] {
            let (a, b) = (v[i as usize], v[(i as usize + 1) % v.len()]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

/// The traced boundary and the four region polygons.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionMap {
    /// Φ0(l).
    pub boundary: Boundary,
    /// Φ1⁽⁰⁾, Φ1⁽¹⁾, Φ2⁽⁰⁾, Φ2⁽¹⁾ in counter-clockwise order round the start.
    pub polygons: Vec<RegionPolygon>,
}

/// Position along the box edge, counter-clockwise from the corner (−E, −E).
fn perimeter(p: [f64; 2], e: f64) -> f64 {
    let [x, y] = p;
    let dist = [(y + e).abs(), (x - e).abs(), (y - e).abs(), (x + e).abs()];
    let side = (0..4)
        .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        .expect("four sides");
    match side {
        0 => x + e,
        1 => 2.0 * e + (y + e),
        2 => 4.0 * e + (e - x),
        _ => 6.0 * e + (e - y),
    }
}

fn corner(k: usize, e: f64) -> [f64; 2] {
    [[-e, -e], [e, -e], [e, e], [-e, e]][k % 4]
}

/// Where the ray from `p` along `d` leaves the box `[−e, e]²`.
fn ray_exit(p: [f64; 2], d: [f64; 2], e: f64) -> [f64; 2] {
    let mut t = f64::INFINITY;
    for i in 0..2 {
        if d[i] > 0.0 {
            t = t.min((e - p[i]) / d[i]);
        } else if d[i] < 0.0 {
            t = t.min((-e - p[i]) / d[i]);
        }
    }
    let t = if t.is_finite() { t.max(0.0) } else { 0.0 };
    [p[0] + t * d[0], p[1] + t * d[1]]
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

impl RegionMap {
    /// Builds the region polygons from a traced boundary. A branch that stopped before
    /// the edge is continued straight along its last chord (and the map says so through
    /// [`Boundary::branches`]' `end`).
    pub fn new(boundary: Boundary) -> Result<Self, MapError> {
        let e = boundary.extent;
        let s = boundary.start;
        if !(s[0].abs() < e && s[1].abs() < e) {
            return Err(MapError::StartOutside {
                x: s[0],
                y: s[1],
                extent: e,
            });
        }
        // A slightly larger box, so that grid points on the edge of Φ are inside.
        let ew = e * (1.0 + 1e-9) + 1e-12;
        let mut ends: Vec<(f64, usize, Vec<[f64; 2]>)> = boundary
            .branches
            .iter()
            .enumerate()
            .map(|(i, br)| {
                let mut pts: Vec<[f64; 2]> = br.points.iter().map(|p| p.phi).collect();
                let n = pts.len();
                let dir = if n >= 2 {
                    [pts[n - 1][0] - pts[n - 2][0], pts[n - 1][1] - pts[n - 2][1]]
                } else {
                    [1.0, 0.0]
                };
                // On to the slightly larger box (a straight continuation if the branch
                // stopped early).
                pts.push(ray_exit(pts[n - 1], dir, ew));
                let end = *pts.last().expect("non-empty");
                (perimeter(end, ew), i, pts)
            })
            .collect();
        ends.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut polygons = Vec::with_capacity(4);
        for k in 0..ends.len() {
            let (sa, ia, pa) = &ends[k];
            let (sb, ib, pb) = &ends[(k + 1) % ends.len()];
            let (ma, mb) = (boundary.branches[*ia].mode, boundary.branches[*ib].mode);
            let region = if ma.alpha == mb.alpha {
                Region::Phi1 { alpha: ma.alpha }
            } else if ma.beta == mb.beta {
                Region::Phi2 { alpha: ma.beta }
            } else {
                return Err(MapError::Topology { a: ma, b: mb });
            };
            let span = (sb - sa).rem_euclid(8.0 * ew);
            let mut v: Vec<[f64; 2]> = pa.clone();
            let mut corners: Vec<(f64, [f64; 2])> = (0..4)
                .map(|c| {
                    let sc = 2.0 * ew * c as f64;
                    ((sc - sa).rem_euclid(8.0 * ew), corner(c, ew))
                })
                .filter(|(d, _)| *d > 0.0 && *d < span)
                .collect();
            corners.sort_by(|a, b| a.0.total_cmp(&b.0));
            v.extend(corners.into_iter().map(|(_, c)| c));
            v.extend(pb.iter().rev().take(pb.len() - 1));
            let bands = Bands::new(&v, -ew, ew, 1024);
            polygons.push(RegionPolygon {
                region,
                vertices: v,
                between: [ma, mb],
                bands,
            });
        }
        Ok(Self { boundary, polygons })
    }

    /// Traces Φ0(l) for `arm` from `start` over `[−extent, extent]²` and builds the map.
    pub fn trace(
        arm: &Arm,
        start: [f64; 2],
        opts: &crate::boundary::TraceOptions,
    ) -> Result<Self, MapError> {
        Self::new(crate::boundary::trace(arm, start, opts))
    }

    /// The region of target `p`: `Start`, `Phi0` when within `on_tol` of a branch,
    /// else the polygon that holds it; `None` outside the box.
    ///
    /// ```
    /// use regionmap::{boundary::TraceOptions, map::RegionMap, model::Arm, modes::Region};
    /// let opts = TraceOptions { extent: 2.5, ..Default::default() };
    /// let map = RegionMap::trace(&Arm::paper(), [0.0, 0.0], &opts).unwrap();
    /// assert_eq!(map.classify([1.0, 2.0], 1e-9), Some(Region::Phi1 { alpha: 0 })); // (4.3)
    /// ```
    pub fn classify(&self, p: [f64; 2], on_tol: f64) -> Option<Region> {
        if p == self.boundary.start {
            return Some(Region::Start);
        }
        let e = self.boundary.extent * (1.0 + 1e-9) + 1e-12;
        if !(p[0].abs() <= e && p[1].abs() <= e) {
            return None;
        }
        if on_tol > 0.0 {
            let near = |a: [f64; 2], b: [f64; 2]| {
                p[0] >= a[0].min(b[0]) - on_tol
                    && p[0] <= a[0].max(b[0]) + on_tol
                    && p[1] >= a[1].min(b[1]) - on_tol
                    && p[1] <= a[1].max(b[1]) + on_tol
                    && dist_to_segment(p, a, b) <= on_tol
            };
            for br in &self.boundary.branches {
                if br.points.windows(2).any(|w| near(w[0].phi, w[1].phi)) {
                    return Some(Region::Phi0 {
                        alpha: br.mode.alpha,
                        beta: br.mode.beta,
                    });
                }
            }
        }
        self.polygons
            .iter()
            .find(|poly| poly.contains(p))
            .map(|poly| poly.region)
    }

    /// The polygon of `region`.
    pub fn polygon(&self, region: Region) -> Option<&RegionPolygon> {
        self.polygons.iter().find(|p| p.region == region)
    }

    /// Seeds for `mode` from the boundary: the point of a bounding branch of `region`
    /// nearest to `target`, with its one-switch control written as a degenerate
    /// three-switch solution of `mode` (t2 = 0 or t3 = T).
    pub fn boundary_seeds(&self, region: Region, mode: Mode, target: [f64; 2]) -> Vec<Seed> {
        let Some(poly) = self.polygon(region) else {
            return Vec::new();
        };
        if region.kind() != Some(mode.kind) {
            return Vec::new();
        }
        let mut best: Option<(f64, Seed)> = None;
        for &bm in &poly.between {
            let br = self.boundary.branch(bm);
            for p in br.points.iter().skip(1) {
                let d = (p.phi[0] - target[0]).powi(2) + (p.phi[1] - target[1]).powi(2);
                if best.as_ref().is_some_and(|(bd, _)| *bd <= d) {
                    continue;
                }
                let (t1b, tau, t) = (p.t_solved, p.t_fixed, p.t_final);
                let times = match mode.kind {
                    // M2's single switch at τ becomes v_β with t3 = T (β = β') or t2 = 0.
                    OneSwitch::M1 if mode.beta == bm.beta => SwitchTimes {
                        t1: t1b,
                        t2: tau,
                        t3: t,
                        t_final: t,
                    },
                    OneSwitch::M1 => SwitchTimes {
                        t1: t1b,
                        t2: 0.0,
                        t3: tau,
                        t_final: t,
                    },
                    // M1's single switch at T/2 becomes v_β with t3 = T (β = α') or t2 = 0.
                    OneSwitch::M2 if mode.beta == bm.alpha => SwitchTimes {
                        t1: tau,
                        t2: t1b,
                        t3: t,
                        t_final: t,
                    },
                    OneSwitch::M2 => SwitchTimes {
                        t1: tau,
                        t2: 0.0,
                        t3: t1b,
                        t_final: t,
                    },
                };
                best = Some((d, Seed::guess(p.phi, times)));
            }
        }
        best.map(|(_, s)| vec![s]).unwrap_or_default()
    }
}

/// Solves one target with the map: classified by the traced branches, seeded from the
/// nearest boundary point when the closed-form guess fails.
pub fn solve_target(
    map: &RegionMap,
    target: [f64; 2],
    on_tol: f64,
    opts: &SolverOptions,
) -> Answer {
    let arm = map.boundary.arm;
    let e = Endpoints {
        start: map.boundary.start,
        target,
    };
    match map.classify(target, on_tol) {
        Some(region) => solve::solve_in_region(&arm, &e, region, opts, |mode| {
            let mut seeds = vec![Seed::guess(
                target,
                crate::linear::frozen_guess(&arm, &e, mode),
            )];
            seeds.extend(map.boundary_seeds(region, mode, target));
            seeds
        }),
        None => solve::solve(&arm, &e, opts),
    }
}

/// Options of a grid sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Points per axis (the grid is `grid × grid`, edges included).
    pub grid: usize,
    /// Distance below which a target counts as on Φ0.
    pub on_tol: f64,
    /// Solver options.
    pub solver: SolverOptions,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            grid: 101,
            on_tol: 1e-9,
            solver: SolverOptions {
                multistart: false,
                ..SolverOptions::default()
            },
        }
    }
}

/// The result at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// Target `(φ1ᵀ, φ2ᵀ)`.
    pub phi: [f64; 2],
    /// Its region (`None`: not classified).
    pub region: Option<Region>,
    /// Every mode tried and the best.
    pub answer: Option<Answer>,
    /// The maximum-principle analysis of the best solution (`sweep --optimal`); boxed, so
    /// that a grid without it stays small.
    pub optimal: Option<Box<crate::optimal::Analysis>>,
}

impl GridPoint {
    /// `ok`, or the name of the failure.
    pub fn status(&self) -> &'static str {
        match &self.answer {
            None => "unclassified",
            Some(a) if a.best.is_some() => "ok",
            Some(a) => a
                .candidates
                .first()
                .and_then(|c| c.outcome.as_ref().err())
                .map_or("no_solution", |e| e.status()),
        }
    }

    /// T of the other β of the best solution's kind and α, if it converged.
    pub fn t_other_beta(&self) -> Option<f64> {
        self.answer
            .as_ref()
            .and_then(|a| a.alternative())
            .map(|s| s.times.t_final)
    }
}

/// A solved grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Points per axis.
    pub n: usize,
    /// Half-width of the box.
    pub extent: f64,
    /// Row-major by φ2ᵀ then φ1ᵀ: index `j·n + i` holds `(x_i, x_j)`, `x_k = −E + 2E k/(n−1)`.
    pub points: Vec<GridPoint>,
}

/// Adds the maximum-principle analysis (certificate of the three-switch answer and the
/// true optimum) to every solved grid point, in parallel. Then repair passes: where a
/// neighbour's optimum is certified and this point's is not, or is more than 2 % faster,
/// the search is run again from the neighbour's control (restored to this target); the
/// faster result is kept. Each pass reads only the previous one, so the outcome does not
/// depend on the number of threads.
pub fn analyse_sweep(
    map: &RegionMap,
    sweep: &mut Sweep,
    opts: &crate::optimal::OptimumOptions,
    tick: &(dyn Fn() + Sync),
) {
    use crate::optimal::{Optimum, PmpStatus};
    let arm = map.boundary.arm;
    let start = map.boundary.start;
    let n = sweep.n;
    sweep.points.par_iter_mut().for_each(|p| {
        let best = p
            .answer
            .as_ref()
            .and_then(|a| a.best())
            .filter(|s| s.times.t_final > 0.0)
            .cloned();
        if let Some(best) = best {
            let e = Endpoints {
                start,
                target: p.phi,
            };
            p.optimal = crate::optimal::analyse(&arm, &e, &best, opts)
                .ok()
                .map(|a| Box::new(a.compact()));
        }
        tick();
    });
    let certified = |o: &Optimum| {
        matches!(
            o.certificate.status,
            PmpStatus::Extremal | PmpStatus::Singular { .. }
        )
    };
    passes(
        n,
        8,
        &mut sweep.points,
        |points: &Vec<GridPoint>, k| {
            let own = optimum_of(&points[k])?;
            let e = Endpoints {
                start,
                target: points[k].phi,
            };
            let mut seeds: Vec<&Optimum> = all_neighbours(k % n, k / n, n)
                .into_iter()
                .filter_map(|nk| optimum_of(&points[nk]))
                .filter(|o| (certified(o) && !certified(own)) || o.t_final < 0.98 * own.t_final)
                .collect();
            seeds.sort_by(|a, b| a.t_final.total_cmp(&b.t_final));
            let mut best: Option<Optimum> = None;
            for s in seeds.into_iter().take(2) {
                if let Ok(o) = crate::optimal::optimize(&arm, &e, &s.control, opts) {
                    let bar = best.as_ref().map_or(own.t_final, |b| b.t_final);
                    if o.residual <= opts.residual_tol && o.t_final < bar - 1e-10 {
                        best = Some(o);
                    }
                }
            }
            best.map(|mut o| {
                o.certificate.samples = Vec::new();
                o
            })
        },
        |points, k, o| {
            if let Some(a) = points[k].optimal.as_mut() {
                a.optimum = Ok(o);
            }
        },
    );
}

/// The optimum found at a grid point, if any.
fn optimum_of(p: &GridPoint) -> Option<&crate::optimal::Optimum> {
    p.optimal.as_ref()?.optimum.as_ref().ok()
}

/// Grid passes in the manner of Jacobi: `propose(state, k)` suggests a new value for
/// point `k` from the state the previous pass left; a pass's proposals are applied
/// together, and only the neighbours of changed points are looked at again, until a pass
/// changes nothing or `max` passes are done. The outcome does not depend on the number of
/// threads.
fn passes<S: Sync, T: Send>(
    n: usize,
    max: usize,
    state: &mut S,
    propose: impl Fn(&S, usize) -> Option<T> + Sync,
    mut apply: impl FnMut(&mut S, usize, T),
) {
    let mut dirty = vec![true; n * n];
    for _ in 0..max {
        let current: &S = state;
        let updates: Vec<(usize, T)> = (0..n * n)
            .into_par_iter()
            .filter(|&k| dirty[k])
            .filter_map(|k| propose(current, k).map(|t| (k, t)))
            .collect();
        if updates.is_empty() {
            return;
        }
        dirty.iter_mut().for_each(|d| *d = false);
        for (k, t) in updates {
            apply(state, k, t);
            for nk in all_neighbours(k % n, k / n, n) {
                dirty[nk] = true;
            }
        }
    }
}

/// The answer with the candidates of its region's kind offered to `retry` (which
/// returns a better solution, or nothing); `None` when none improved.
fn revised(
    a: &Answer,
    mut retry: impl FnMut(&solve::Candidate) -> Option<solve::ModeSolution>,
) -> Option<Answer> {
    let kind = a.region.kind()?;
    let mut changed = a.clone();
    let mut any = false;
    for c in changed
        .candidates
        .iter_mut()
        .filter(|c| c.mode.kind == kind)
    {
        if let Some(s) = retry(c) {
            c.outcome = Ok(s);
            any = true;
        }
    }
    any.then(|| {
        changed.recompute_best();
        changed
    })
}

/// Grid coordinate `k` of `n` over `[−e, e]`.
pub fn grid_coord(k: usize, n: usize, e: f64) -> f64 {
    if k == n - 1 {
        e
    } else {
        -e + 2.0 * e * k as f64 / (n - 1) as f64
    }
}

/// Classifies and solves an `n × n` grid over the map's box, in parallel.
///
/// Points are solved outward from the start's cell: a point is warm-started from its
/// neighbours one ring (Chebyshev distance) closer to the start (same mode, edge
/// neighbours first), or from the nearest boundary point, and is scheduled as soon as
/// all those neighbours are done. What a point reads is fixed, so results do not depend
/// on the number of threads. `tick` is called once per point (for a progress bar).
pub fn sweep(map: &RegionMap, opts: &SweepOptions, tick: &(dyn Fn() + Sync)) -> Sweep {
    let n = opts.grid;
    let e = map.boundary.extent;
    let arm = map.boundary.arm;
    let start = map.boundary.start;
    let xs: Vec<f64> = (0..n).map(|k| grid_coord(k, n, e)).collect();
    let nearest = |v: f64| {
        ((v + e) / (2.0 * e) * (n - 1) as f64)
            .round()
            .clamp(0.0, (n - 1) as f64) as i64
    };
    let (i0, j0) = (nearest(start[0]), nearest(start[1]));
    let ring = |i: usize, j: usize| (i as i64 - i0).abs().max((j as i64 - j0).abs());
    let regions: Vec<Option<Region>> = (0..n * n)
        .into_par_iter()
        .map(|k| map.classify([xs[k % n], xs[k / n]], opts.on_tol))
        .collect();
    // Each point waits for its inward neighbours (one ring closer to the start) and
    // starts as soon as they are all done. Neighbour lists are computed when needed.
    let parents_of = |k: usize| inward_neighbours(k % n, k / n, i0, j0, n, ring(k % n, k / n));
    let pending: Vec<AtomicU8> = (0..n * n)
        .map(|k| AtomicU8::new(parents_of(k).len() as u8))
        .collect();
    let answers: Vec<OnceLock<Option<Answer>>> = (0..n * n).map(|_| OnceLock::new()).collect();
    let solve_point = |k: usize| -> Option<Answer> {
        let (i, j) = (k % n, k / n);
        let target = [xs[i], xs[j]];
        regions[k].map(|region| {
            let e = Endpoints { start, target };
            solve::solve_in_region(&arm, &e, region, &opts.solver, |mode| {
                let mut seeds: Vec<Seed> = parents_of(k)
                    .iter()
                    .filter_map(|&nk| {
                        let a = answers[nk].get()?.as_ref()?;
                        let s = a
                            .candidates
                            .iter()
                            .find(|c| c.mode == mode)?
                            .outcome
                            .as_ref()
                            .ok()?;
                        Some(Seed::from_solution([xs[nk % n], xs[nk / n]], s))
                    })
                    .take(2)
                    .collect();
                // The boundary only where no neighbour has solved this mode.
                if seeds.is_empty() {
                    seeds.extend(map.boundary_seeds(region, mode, target));
                }
                seeds
            })
        })
    };
    let children_of = |k: usize| outward_neighbours(k % n, k / n, i0, j0, n, ring(k % n, k / n));
    let job = Job {
        solve_point: &solve_point,
        children_of: &children_of,
        answers: &answers,
        pending: &pending,
        tick,
    };
    let root = (j0 as usize) * n + i0 as usize;
    rayon::scope(|s| job.run(s, root));
    let mut answers: Vec<Option<Answer>> = answers
        .into_iter()
        .map(|a| {
            a.into_inner()
                .expect("every point is reached from the start")
        })
        .collect();
    repair(map, opts, n, &xs, &mut answers);
    last_resort(map, opts, n, &xs, &mut answers);
    for a in answers.iter_mut().flatten() {
        a.forget_linearizations();
    }
    let points = (0..n * n)
        .map(|k| GridPoint {
            phi: [xs[k % n], xs[k / n]],
            region: regions[k],
            answer: answers[k].take(),
            optimal: None,
        })
        .collect();
    Sweep {
        n,
        extent: e,
        points,
    }
}

/// Repair passes. A mode of the region's kind is solved again at a point from every
/// neighbour whose solution of the same mode is markedly faster (by more than
/// [`DESCENT_GAP`]), or from every neighbour that solved it when it failed here; the
/// faster result is kept. A mode can have several solution families, and this lets the
/// faster family spread across the grid. Passes repeat until one changes nothing (at most
/// 64). Each pass reads only the previous pass's results, so the outcome does not depend
/// on the number of threads.
fn repair(
    map: &RegionMap,
    opts: &SweepOptions,
    n: usize,
    xs: &[f64],
    answers: &mut Vec<Option<Answer>>,
) {
    let arm = map.boundary.arm;
    let start = map.boundary.start;
    let quick = SolverOptions {
        path_halvings: 1,
        ..opts.solver
    };
    let solution_of = |a: &Answer, mode: Mode| {
        a.candidates
            .iter()
            .find(|c| c.mode == mode)
            .and_then(|c| c.outcome.as_ref().ok())
            .cloned()
    };
    passes(
        n,
        64,
        answers,
        |answers: &Vec<Option<Answer>>, k| {
            let a = answers[k].as_ref()?;
            let (i, j) = (k % n, k / n);
            let e = Endpoints {
                start,
                target: [xs[i], xs[j]],
            };
            revised(a, |c| {
                let own = c
                    .outcome
                    .as_ref()
                    .map_or(f64::INFINITY, |s| s.times.t_final);
                let mut seeds: Vec<(f64, Seed)> = all_neighbours(i, j, n)
                    .into_iter()
                    .filter_map(|nk| {
                        let na = answers[nk].as_ref()?;
                        if na.region != a.region {
                            return None;
                        }
                        let s = solution_of(na, c.mode)?;
                        (s.times.t_final < own * (1.0 - DESCENT_GAP)).then(|| {
                            (
                                s.times.t_final,
                                Seed::from_solution([xs[nk % n], xs[nk / n]], &s),
                            )
                        })
                    })
                    .collect();
                if seeds.is_empty() {
                    return None;
                }
                seeds.sort_by(|p, q| p.0.total_cmp(&q.0));
                let seeds: Vec<Seed> = seeds.into_iter().take(3).map(|(_, s)| s).collect();
                solve::solve_from_seeds(&arm, &e, c.mode, &seeds, &quick)
                    .ok()
                    .filter(|s| s.times.t_final < own - 1e-9)
            })
        },
        |answers, k, a| answers[k] = Some(a),
    );
}

/// Relative gap in T above which a neighbour's solution is tried as a seed in the
/// repair passes (the smooth change of T between grid points is far smaller).
pub const DESCENT_GAP: f64 = 0.05;

/// Continuation in `l` for the modes of the region's kind still unsolved after the
/// repair passes (a second solution family of a mode may exist beside the one the
/// neighbours hold).
fn last_resort(
    map: &RegionMap,
    opts: &SweepOptions,
    n: usize,
    xs: &[f64],
    answers: &mut Vec<Option<Answer>>,
) {
    let arm = map.boundary.arm;
    let start = map.boundary.start;
    passes(
        n,
        1,
        answers,
        |answers: &Vec<Option<Answer>>, k| {
            let e = Endpoints {
                start,
                target: [xs[k % n], xs[k / n]],
            };
            revised(answers[k].as_ref()?, |c| {
                c.outcome
                    .is_err()
                    .then(|| solve::continuation_in_l(&arm, &e, c.mode, &opts.solver).ok())
                    .flatten()
            })
        },
        |answers, k, a| answers[k] = Some(a),
    );
}

/// The eight grid neighbours of `(i, j)`, edge neighbours first.
fn all_neighbours(i: usize, j: usize, n: usize) -> Vec<usize> {
    let mut out: Vec<(i64, usize)> = Vec::with_capacity(8);
    for dj in -1i64..=1 {
        for di in -1i64..=1 {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if (di, dj) != (0, 0) && a >= 0 && b >= 0 && a < n as i64 && b < n as i64 {
                out.push((di.abs() + dj.abs(), b as usize * n + a as usize));
            }
        }
    }
    out.sort();
    out.into_iter().map(|(_, k)| k).collect()
}

/// The dependency-driven schedule of the sweep.
struct Job<'a, F, G> {
    solve_point: &'a F,
    children_of: &'a G,
    answers: &'a [OnceLock<Option<Answer>>],
    pending: &'a [AtomicU8],
    tick: &'a (dyn Fn() + Sync),
}

impl<'a, F, G> Job<'a, F, G>
where
    F: Fn(usize) -> Option<Answer> + Sync,
    G: Fn(usize) -> Vec<usize> + Sync,
{
    /// Solves point `k`, then spawns every child whose parents are now all done.
    fn run<'s>(&'s self, scope: &rayon::Scope<'s>, k: usize)
    where
        'a: 's,
    {
        let _ = self.answers[k].set((self.solve_point)(k));
        (self.tick)();
        for c in (self.children_of)(k) {
            if self.pending[c].fetch_sub(1, Ordering::AcqRel) == 1 {
                scope.spawn(move |s| self.run(s, c));
            }
        }
    }
}

/// Grid neighbours of `(i, j)` one ring farther from `(i0, j0)`.
fn outward_neighbours(i: usize, j: usize, i0: i64, j0: i64, n: usize, r: i64) -> Vec<usize> {
    let mut out = Vec::with_capacity(8);
    for dj in -1i64..=1 {
        for di in -1i64..=1 {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if (di, dj) == (0, 0) || a < 0 || b < 0 || a >= n as i64 || b >= n as i64 {
                continue;
            }
            if (a - i0).abs().max((b - j0).abs()) == r + 1 {
                out.push(b as usize * n + a as usize);
            }
        }
    }
    out
}

/// Grid neighbours of `(i, j)` one ring closer to `(i0, j0)`, nearest first.
fn inward_neighbours(i: usize, j: usize, i0: i64, j0: i64, n: usize, r: i64) -> Vec<usize> {
    let mut out: Vec<(i64, usize)> = Vec::with_capacity(3);
    for dj in -1i64..=1 {
        for di in -1i64..=1 {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if (di, dj) == (0, 0) || a < 0 || b < 0 || a >= n as i64 || b >= n as i64 {
                continue;
            }
            if (a - i0).abs().max((b - j0).abs()) == r - 1 {
                out.push((di.abs() + dj.abs(), b as usize * n + a as usize));
            }
        }
    }
    out.sort();
    out.into_iter().map(|(_, k)| k).collect()
}
