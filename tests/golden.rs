//! Regression images: each figure rendered from fixed inputs and compared with its
//! reference PNG in `tests/golden/`.
//!
//! Tolerance: a pixel differs when one of its channels differs by more than 16 (of 255);
//! a figure fails when more than 0.01 % of its pixels differ. Rendering is deterministic
//! (embedded font, fixed sizes and colours), so on one machine the match is exact; the
//! margin only absorbs anti-aliasing round-off elsewhere. On failure the actual image and
//! a diff (differing pixels red on a faded copy) go to `target/golden-diff/`.
//! `scripts/update-golden.sh` rewrites the references on purpose
//! (`REGIONMAP_UPDATE_GOLDEN=1 cargo test --test golden`).

use std::path::PathBuf;

use regionmap::boundary::TraceOptions;
use regionmap::integrate::{self, DEFAULT_TOL};
use regionmap::map::{self, RegionMap, SweepOptions};
use regionmap::model::{Arm, Endpoints};
use regionmap::plot::{self, Figure, Format};
use regionmap::solve::{self, SolverOptions};

const CHANNEL_TOL: i16 = 16;
const PIXEL_SHARE: f64 = 1e-4;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn check<F: Figure>(name: &str, fig: &F) {
    let png = plot::render(fig, Format::Png).expect("renders");
    let path = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("REGIONMAP_UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, &png).unwrap();
        eprintln!("updated {}", path.display());
        return;
    }
    let reference = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (run scripts/update-golden.sh)", path.display()))
        .to_rgb8();
    let actual = image::load_from_memory(&png).unwrap().to_rgb8();
    assert_eq!(
        actual.dimensions(),
        reference.dimensions(),
        "{name}: size changed"
    );
    let mut diff = image::RgbImage::new(actual.width(), actual.height());
    let mut differing = 0usize;
    for (x, y, a) in actual.enumerate_pixels() {
        let r = reference.get_pixel(x, y);
        let worst = (0..3)
            .map(|c| (i16::from(a[c]) - i16::from(r[c])).abs())
            .max()
            .unwrap();
        if worst > CHANNEL_TOL {
            differing += 1;
            diff.put_pixel(x, y, image::Rgb([255, 0, 0]));
        } else {
            let fade = |v: u8| 255 - (255 - v) / 4;
            diff.put_pixel(x, y, image::Rgb([fade(r[0]), fade(r[1]), fade(r[2])]));
        }
    }
    let total = (actual.width() * actual.height()) as usize;
    if differing as f64 > PIXEL_SHARE * total as f64 {
        let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/golden-diff");
        std::fs::create_dir_all(&out).unwrap();
        diff.save(out.join(format!("{name}-diff.png"))).unwrap();
        std::fs::write(out.join(format!("{name}-actual.png")), &png).unwrap();
        panic!(
            "{name}: {differing} of {total} pixels differ (allowed {:.0}); see {}",
            PIXEL_SHARE * total as f64,
            out.display()
        );
    }
}

fn paper_solution() -> (Arm, Endpoints, solve::ModeSolution) {
    let arm = Arm::paper();
    let e = Endpoints::from_origin([1.0, 2.0]);
    let best = solve::solve(&arm, &e, &SolverOptions::default())
        .best()
        .cloned()
        .unwrap();
    (arm, e, best)
}

#[test]
fn fig2_small_grid() {
    let arm = Arm::paper();
    let topts = TraceOptions::default();
    let map = RegionMap::trace(&arm, [0.0, 0.0], &topts).unwrap();
    let linear = RegionMap::trace(&arm.with_l(0.0).unwrap(), [0.0, 0.0], &topts).unwrap();
    let sweep = map::sweep(
        &map,
        &SweepOptions {
            grid: 11,
            ..Default::default()
        },
        &|| {},
    );
    check(
        "fig2-small",
        &plot::Fig2 {
            map: &map,
            linear: Some(&linear),
            sweep: Some(&sweep),
        },
    );
}

#[test]
fn fig3_paper_example() {
    let (arm, e, best) = paper_solution();
    let u = best.mode.relay(&arm, best.times).unwrap();
    let samples =
        integrate::samples(&arm, e.x0(), &u, best.times.t_final / 600.0, DEFAULT_TOL).unwrap();
    let t = best.times;
    let fig = plot::Fig3 {
        samples: &samples,
        control: &u,
        instants: vec![
            ("t1 (M1)".into(), t.t1),
            ("t2 (M2)".into(), t.t2),
            ("t3 (M2)".into(), t.t3),
        ],
        title: format!("Target (1, 2): mode {}, T = {:.6}", best.mode, t.t_final),
        units: plot::Units::DIMENSIONLESS,
    };
    check("fig3", &fig);
}

#[test]
fn arm_paper_example() {
    let (arm, e, best) = paper_solution();
    let u = best.mode.relay(&arm, best.times).unwrap();
    let samples =
        integrate::samples(&arm, e.x0(), &u, best.times.t_final / 59.0, DEFAULT_TOL).unwrap();
    let fig = plot::ArmFigure {
        samples: &samples,
        geometry: plot::Geometry {
            link1: 1.0,
            link2: 1.0,
            com: arm.l(),
            unit: "L1",
        },
        instants: 14,
        title: format!(
            "Target (1, 2): mode {}, T = {:.4}",
            best.mode, best.times.t_final
        ),
        frame: None,
    };
    check("arm", &fig);
}

#[test]
fn tmap_small_grid() {
    let arm = Arm::paper();
    let map = RegionMap::trace(&arm, [0.0, 0.0], &TraceOptions::default()).unwrap();
    let sweep = map::sweep(
        &map,
        &SweepOptions {
            grid: 21,
            ..Default::default()
        },
        &|| {},
    );
    check("tmap", &regionmap::cli::tmap(&map, &sweep, None));
}

#[test]
fn rendering_is_byte_identical_run_to_run() {
    let (arm, e, best) = paper_solution();
    let u = best.mode.relay(&arm, best.times).unwrap();
    let samples = integrate::samples(&arm, e.x0(), &u, 0.05, DEFAULT_TOL).unwrap();
    let fig = plot::ArmFigure {
        samples: &samples,
        geometry: plot::Geometry {
            link1: 1.0,
            link2: 1.0,
            com: arm.l(),
            unit: "L1",
        },
        instants: 6,
        title: "t".into(),
        frame: None,
    };
    for format in [Format::Png, Format::Svg, Format::Gif] {
        assert_eq!(
            plot::render(&fig, format).unwrap(),
            plot::render(&fig, format).unwrap(),
            "{format:?}"
        );
    }
}
