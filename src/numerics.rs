//! Numerical helpers used across the pipeline, each defined once: small matrices, the
//! bracketing root finder, the minimum-norm Newton step and backtracking. (The
//! verification policy, the tolerance of every certifying re-simulation, is
//! [`crate::integrate::verification_tol`].)

use nalgebra::{DMatrix, DVector, Matrix4};

/// A 4×4 matrix, row-major.
pub type Mat4 = [[f64; 4]; 4];

/// The 4×4 identity.
pub const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// `a · b`.
pub fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| a[i][k] * b[k][j]).sum()))
}

/// `a · v`.
pub fn mat_vec(a: &Mat4, v: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| (0..4).map(|k| a[i][k] * v[k]).sum())
}

/// `aᵀ`.
pub fn transpose(a: &Mat4) -> Mat4 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

/// `a⁻¹`, when it exists.
pub fn invert(a: &Mat4) -> Option<Mat4> {
    let inv = Matrix4::from_fn(|i, j| a[i][j]).try_inverse()?;
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| inv[(i, j)])
    }))
}

/// `aᵀ b`.
pub fn dot(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    (0..4).map(|i| a[i] * b[i]).sum()
}

/// Distance of the points `a` and `b` of the plane.
///
/// ```
/// assert_eq!(regionmap::numerics::distance([1.0, 1.0], [4.0, 5.0]), 5.0);
/// ```
pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the segment `[a, b]` in the plane.
pub fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// `max |v_i|`.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// A root of `g` on `[a, b]` with `g(a)·g(b) < 0`, by the Illinois variant of regula
/// falsi. Stops when `|g(c)| ≤ g_tol`, when the bracket is narrower than `x_tol`, or after
/// `max_iter` evaluations, and returns the last point evaluated. `g` may fail; its error
/// ends the search.
pub fn illinois<E>(
    mut g: impl FnMut(f64) -> Result<f64, E>,
    (mut a, mut ga): (f64, f64),
    (mut b, mut gb): (f64, f64),
    x_tol: f64,
    g_tol: f64,
    max_iter: usize,
) -> Result<f64, E> {
    let mut side = 0;
    let mut c = 0.5 * (a + b);
    for _ in 0..max_iter {
        c = (a * gb - b * ga) / (gb - ga);
        let gc = g(c)?;
        if gc.abs() <= g_tol || (b - a).abs() <= x_tol {
            return Ok(c);
        }
        if gc.signum() == gb.signum() {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    Ok(c)
}

/// The minimum-norm solution `x` of `J x = r` (least squares where inconsistent), by SVD
/// with singular values below `rcond · s_max` treated as zero; with the condition number
/// `s_max / s_min` of `J`.
pub fn min_norm_solve(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    rcond: f64,
) -> Option<(DVector<f64>, f64)> {
    let svd = j.clone().svd(true, true);
    let s_max = svd.singular_values.max();
    let cond = s_max / svd.singular_values.min().max(1e-300);
    let x = svd.solve(r, rcond * s_max).ok()?;
    Some((x, cond))
}

/// Backtracking along a step: offers `α = 1, 1/2, 1/4, …` (`1 + halvings` trials) to
/// `trial`, which returns what it accepts; the first accepted `(α, value)` is returned.
pub fn backtrack<T>(halvings: usize, mut trial: impl FnMut(f64) -> Option<T>) -> Option<(f64, T)> {
    let mut alpha = 1.0;
    for _ in 0..=halvings {
        if let Some(v) = trial(alpha) {
            return Some((alpha, v));
        }
        alpha *= 0.5;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illinois_finds_a_simple_root_to_round_off() {
        let r: Result<f64, ()> = illinois(
            |x| Ok(x * x - 2.0),
            (0.0, -2.0),
            (2.0, 2.0),
            4.0 * f64::EPSILON,
            0.0,
            200,
        );
        assert!((r.unwrap() - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn min_norm_solve_picks_the_shortest_solution() {
        // x + y = 2 has the minimum-norm solution (1, 1).
        let j = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let (x, _) = min_norm_solve(&j, &DVector::from_vec(vec![2.0]), 1e-12).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn backtrack_halves_until_accepted() {
        let (a, v) = backtrack(5, |a| (a < 0.3).then_some(a * 10.0)).unwrap();
        assert_eq!(a, 0.25);
        assert_eq!(v, 2.5);
        assert!(backtrack(1, |a| (a < 0.3).then_some(())).is_none());
    }
}
