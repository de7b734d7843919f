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

use regionmap::pipeline::{Problem, Silent, TargetAnswer};
use regionmap::plot::{self, Figure, Format, Heatmap, models};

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

fn paper_solution() -> (Problem, TargetAnswer) {
    let problem = Problem::builder().build().unwrap();
    let t = problem.solve([1.0, 2.0]).unwrap();
    (problem, t)
}

#[test]
fn fig2_small_grid() {
    let problem = Problem::builder().grid(11).build().unwrap();
    let (map, linear) = problem.region_maps().unwrap();
    let ms = problem.sweep_map(map, &Silent);
    check(
        "fig2-small",
        &plot::Fig2 {
            map: &ms.map,
            linear: linear.as_ref(),
            sweep: Some(&ms.sweep),
            ticks: plot::Ticks::Pi,
        },
    );
}

#[test]
fn fig3_paper_example() {
    let (problem, t) = paper_solution();
    let best = t.answer.best().unwrap();
    let traj = problem.trajectory(&t, best.times.t_final / 600.0).unwrap();
    check("fig3", &models::fig3(&problem, &t, &traj));
}

#[test]
fn arm_paper_example() {
    let (problem, t) = paper_solution();
    let best = t.answer.best().unwrap();
    let traj = problem.trajectory(&t, best.times.t_final / 59.0).unwrap();
    check("arm", &models::arm_figure(&problem, &t, &traj, 1.0, 14));
}

#[test]
fn tmap_small_grid() {
    let problem = Problem::builder().grid(21).build().unwrap();
    let ms = problem.sweep(&Silent).unwrap();
    check("tmap", &Heatmap::tmap(&ms, None));
}

#[test]
fn atlas_of_four_arms() {
    // The atlas as `study merge` draws it: l = 0, 0.5 and M1⁰/M2⁰ = 1, 2; a failed job.
    let mut panels = Vec::new();
    for (l, m) in [(0.0, 1.0), (0.5, 2.0), (0.5, 1.0)] {
        let arm = regionmap::model::Arm::new(1.0 / 3.0, 1.0 / 3.0, l, m).unwrap();
        let problem = Problem::builder().arm(arm).build().unwrap();
        panels.push(plot::AtlasPanel {
            label: format!("l = {l}, M1⁰/M2⁰ = {m}"),
            map: Some(problem.region_map().unwrap()),
            failed: if l > 0.0 {
                vec![[1.0, -2.0], [-3.0, 4.0]]
            } else {
                vec![]
            },
            note: None,
        });
    }
    panels.push(plot::AtlasPanel {
        label: "a job that failed".into(),
        map: None,
        failed: vec![],
        note: Some("the branches do not divide the box into four sectors".into()),
    });
    check(
        "atlas",
        &plot::Atlas {
            title: "Regions of the three-switch modes over 4 arms".into(),
            panels,
        },
    );
}

/// The singular case of the README: l = 0.5, target (1, −3), analysed.
fn singular_case() -> (Problem, TargetAnswer) {
    let arm = regionmap::model::Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).build().unwrap();
    let t = problem.solve_optimal([1.0, -3.0]).unwrap();
    (problem, t)
}

#[test]
fn fig3_of_the_optimum_with_its_singular_arc() {
    let (problem, t) = singular_case();
    let opt = problem.optimal_trajectory(&t, 0.003).unwrap();
    check(
        "fig3-optimal",
        &models::fig3_optimal(&problem, &t, &opt, None),
    );
}

#[test]
fn fig3_of_the_optimum_against_the_three_switch_control() {
    let (problem, t) = singular_case();
    let opt = problem.optimal_trajectory(&t, 0.003).unwrap();
    let best = t.answer.best().unwrap();
    let three = problem.trajectory(&t, best.times.t_final / 600.0).unwrap();
    check(
        "fig3-compare",
        &models::fig3_optimal(&problem, &t, &opt, Some(&three)),
    );
}

#[test]
fn arm_under_the_optimum() {
    let (problem, t) = singular_case();
    let opt = problem.optimal_trajectory(&t, 1.717119 / 59.0).unwrap();
    check(
        "arm-optimal",
        &models::arm_figure_optimal(&problem, &t, &opt, 1.0, 14),
    );
}

#[test]
fn structure_map_small_grid() {
    let arm = regionmap::model::Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).grid(11).build().unwrap();
    let ms = problem.sweep_optimal(&Silent).unwrap();
    check("structure", &Heatmap::structures(&ms));
}

#[test]
fn rendering_is_byte_identical_run_to_run() {
    let (problem, t) = paper_solution();
    let traj = problem.trajectory(&t, 0.05).unwrap();
    let mut fig = models::arm_figure(&problem, &t, &traj, 1.0, 6);
    fig.title = "t".into();
    for format in [Format::Png, Format::Svg, Format::Gif] {
        assert_eq!(
            plot::render(&fig, format).unwrap(),
            plot::render(&fig, format).unwrap(),
            "{format:?}"
        );
    }
}

#[test]
fn svg_and_pdf_carry_their_glyphs_and_the_pdf_is_one_page() {
    let (problem, t) = paper_solution();
    let best = t.answer.best().unwrap();
    let traj = problem.trajectory(&t, best.times.t_final / 600.0).unwrap();
    let fig = models::fig3(&problem, &t, &traj);
    let svg = String::from_utf8(plot::render(&fig, Format::Svg).unwrap()).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
    assert!(
        !svg.contains("<text"),
        "text left as <text>, needs a font to view"
    );
    assert!(!svg.contains("font-family"));
    let pdf = plot::render(&fig, Format::Pdf).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    let count = |needle: &[u8]| pdf.windows(needle.len()).filter(|w| *w == needle).count();
    assert_eq!(
        count(b"/Type /Page\n") + count(b"/Type /Page "),
        1,
        "one page"
    );
    assert_eq!(count(b"/Count 1"), 1);
    assert_eq!(count(b"/Font"), 0, "no font: glyphs are outlines");
    // At --width 1600 the PDF page is 1600 points wide, at the figure's aspect.
    let size = plot::Size {
        width: Some(1600),
        height: None,
    };
    let pdf = plot::render_sized(&fig, Format::Pdf, size).unwrap();
    let text = String::from_utf8_lossy(&pdf);
    assert!(text.contains("/MediaBox [0 0 1600 1520]"), "media box");
}
