//! Dormand–Prince 8(5,3) with the 7th-order dense output of Hairer, Nørsett & Wanner,
//! "Solving ODEs I", 2nd ed. (code DOP853), on fixed-size arrays: no allocation per step.

// Stage formulas read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use thiserror::Error;

/// Error tolerances of the step-size control: `|err_i| ≤ atol + rtol·|y_i|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
}

impl Tolerance {
    /// `rtol = atol = tol`.
    pub const fn uniform(tol: f64) -> Self {
        Self {
            rtol: tol,
            atol: tol,
        }
    }

    /// This tolerance loosened to at least `tol` in each part, never tightened: the
    /// looser evaluations far from a root, and those that only steer steps.
    ///
    /// ```
    /// use regionmap::integrate::Tolerance;
    /// let t = Tolerance { rtol: 1e-12, atol: 1e-7 }.at_least(1e-8);
    /// assert_eq!((t.rtol, t.atol), (1e-8, 1e-7));
    /// ```
    pub fn at_least(self, tol: f64) -> Self {
        Self {
            rtol: self.rtol.max(tol),
            atol: self.atol.max(tol),
        }
    }
}

/// The default: `rtol = atol = 1e-12`, which keeps end states of this problem within
/// about 1e-11 of the exact flow (tests `tighter_tolerance_*`).
pub const DEFAULT_TOL: Tolerance = Tolerance::uniform(1e-12);

/// Why an integration stopped early.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IntegrationError {
    /// The step size fell below the round-off limit.
    #[error("step size underflow at t = {t}")]
    StepTooSmall {
        /// Time reached.
        t: f64,
    },
    /// More steps than allowed.
    #[error("more than {max_steps} steps before t = {t}")]
    MaxSteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// The solution left the finite numbers.
    #[error("non-finite state at t = {t}")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
    /// The work budget of the current target ran out ([`super::with_budget`]).
    #[error("the work budget ran out at t = {t}")]
    BudgetExhausted {
        /// Time reached.
        t: f64,
    },
    /// The control to integrate is not a valid relay (its times left the finite numbers
    /// or their order).
    #[error("no valid control to integrate: {reason}")]
    InvalidControl {
        /// Why.
        reason: String,
    },
}

/// An autonomous or time-dependent right-hand side `y' = f(t, y)` on `N` components.
pub trait Rhs<const N: usize> {
    /// Writes `f(t, y)` into `dy`.
    fn eval(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
}

/// Options of one integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Error tolerances.
    pub tol: Tolerance,
    /// Only the first `n_err` components enter the error norm (the state, not its
    /// variational companions). `0` means all.
    pub n_err: usize,
    /// Largest step allowed.
    pub h_max: f64,
    /// Initial step; `0` lets the integrator choose (Hairer's `hinit`).
    pub h0: f64,
    /// Step limit.
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            tol: DEFAULT_TOL,
            n_err: 0,
            h_max: f64::INFINITY,
            h0: 0.0,
            max_steps: 100_000,
        }
    }
}

const C: [f64; 16] = [
    0.0,
    5.260_015_195_876_773E-2,
    7.890_022_793_815_16E-2,
    1.183_503_419_072_274E-1,
    2.816_496_580_927_726E-1,
    3.333_333_333_333_333E-1,
    0.25,
    3.076_923_076_923_077E-1,
    6.512_820_512_820_513E-1,
    0.6,
    8.571_428_571_428_571E-1,
    1.0,
    1.0,
    0.1,
    0.2,
    7.777_777_777_777_778E-1,
];

const A: [[f64; 15]; 16] = {
    let mut a = [[0.0; 15]; 16];
    a[1][0] = 5.260_015_195_876_773E-2;
    a[2][0] = 1.972_505_698_453_79E-2;
    a[2][1] = 5.917_517_095_361_37E-2;
    a[3][0] = 2.958_758_547_680_685E-2;
    a[3][2] = 8.876_275_643_042_054E-2;
    a[4][0] = 2.413_651_341_592_667E-1;
    a[4][2] = -8.845_494_793_282_861E-1;
    a[4][3] = 9.248_340_032_617_92E-1;
    a[5][0] = 3.703_703_703_703_703_5E-2;
    a[5][3] = 1.708_286_087_294_738_6E-1;
    a[5][4] = 1.254_676_875_668_224_2E-1;
    a[6][0] = 3.710_937_5E-2;
    a[6][3] = 1.702_522_110_195_440_5E-1;
    a[6][4] = 6.021_653_898_045_596E-2;
    a[6][5] = -1.757_812_5E-2;
    a[7][0] = 3.709_200_011_850_479E-2;
    a[7][3] = 1.703_839_257_122_399_8E-1;
    a[7][4] = 1.072_620_304_463_732_8E-1;
    a[7][5] = -1.531_943_774_862_440_2E-2;
    a[7][6] = 8.273_789_163_814_023E-3;
    a[8][0] = 6.241_109_587_160_757E-1;
    a[8][3] = -3.360_892_629_446_941_4;
    a[8][4] = -8.682_193_468_417_26E-1;
    a[8][5] = 2.759_209_969_944_671E1;
    a[8][6] = 2.015_406_755_047_789_4E1;
    a[8][7] = -4.348_988_418_106_996E1;
    a[9][0] = 4.776_625_364_382_643_4E-1;
    a[9][3] = -2.488_114_619_971_667_7;
    a[9][4] = -5.902_908_268_368_43E-1;
    a[9][5] = 2.123_005_144_818_119_3E1;
    a[9][6] = 1.527_923_363_288_242_3E1;
    a[9][7] = -3.328_821_096_898_486E1;
    a[9][8] = -2.033_120_170_850_862_7E-2;
    a[10][0] = -9.371_424_300_859_873E-1;
    a[10][3] = 5.186_372_428_844_064;
    a[10][4] = 1.091_437_348_996_729_5;
    a[10][5] = -8.149_787_010_746_927;
    a[10][6] = -1.852_006_565_999_696E1;
    a[10][7] = 2.273_948_709_935_050_5E1;
    a[10][8] = 2.493_605_552_679_652_3;
    a[10][9] = -3.046_764_471_898_219_6;
    a[11][0] = 2.273_310_147_516_538;
    a[11][3] = -1.053_449_546_673_725E1;
    a[11][4] = -2.000_872_058_224_862_5;
    a[11][5] = -1.795_893_186_311_88E1;
    a[11][6] = 2.794_888_452_941_996E1;
    a[11][7] = -2.858_998_277_135_023_5;
    a[11][8] = -8.872_856_933_530_63;
    a[11][9] = 1.236_056_717_579_430_3E1;
    a[11][10] = 6.433_927_460_157_636E-1;
    // Stage 12 is f at the new point; 13–15 are the extra stages of the dense output.
    a[13][0] = 5.616_750_228_304_795_4E-2;
    a[13][6] = 2.535_002_102_166_248_3E-1;
    a[13][7] = -2.462_390_374_708_025E-1;
    a[13][8] = -1.241_914_232_638_163_7E-1;
    a[13][9] = 1.532_917_982_787_656_8E-1;
    a[13][10] = 8.201_052_295_634_69E-3;
    a[13][11] = 7.567_897_660_545_699E-3;
    a[13][12] = -8.298E-3;
    a[14][0] = 3.183_464_816_350_214E-2;
    a[14][5] = 2.830_090_967_236_677_6E-2;
    a[14][6] = 5.354_198_830_743_856_6E-2;
    a[14][7] = -5.492_374_857_139_099E-2;
    a[14][10] = -1.083_473_286_972_493_2E-4;
    a[14][11] = 3.825_710_908_356_584E-4;
    a[14][12] = -3.404_650_086_874_045_6E-4;
    a[14][13] = 1.413_124_436_746_325E-1;
    a[15][0] = -4.288_963_015_837_919_4E-1;
    a[15][5] = -4.697_621_415_361_164;
    a[15][6] = 7.683_421_196_062_599;
    a[15][7] = 4.068_989_818_397_11;
    a[15][8] = 3.567_271_874_552_811E-1;
    a[15][12] = -1.399_024_165_159_014_5E-3;
    a[15][13] = 2.947_514_789_152_772_4;
    a[15][14] = -9.150_958_472_179_87;
    a
};

const B: [f64; 12] = [
    5.429_373_411_656_876_5E-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450_312_892_752_409,
    1.891_517_899_314_500_3,
    -5.801_203_960_010_585,
    3.111_643_669_578_199E-1,
    -1.521_609_496_625_161E-1,
    2.013_654_008_040_303_4E-1,
    4.471_061_572_777_259E-2,
];

/// `b − bhh` of the 3rd-order estimate: only stages 0, 8 and 11 of `bhh` are non-zero.
const BHH: [f64; 3] = [
    2.440_944_881_889_764E-1,
    7.338_466_882_816_118E-1,
    2.205_882_352_941_176_6E-2,
];

const ER: [f64; 12] = [
    1.312_004_499_419_488E-2,
    0.0,
    0.0,
    0.0,
    0.0,
    -1.225_156_446_376_204_4,
    -4.957_589_496_572_502E-1,
    1.664_377_182_454_986_4,
    -3.503_288_487_499_736_6E-1,
    3.341_791_187_130_175E-1,
    8.192_320_648_511_571E-2,
    -2.235_530_786_388_629_4E-2,
];

/// Dense-output coefficients `d4..d7` over the 16 stages.
const D: [[f64; 16]; 4] = {
    let mut d = [[0.0; 16]; 4];
    d[0][0] = -8.428_938_276_109_013;
    d[0][5] = 5.667_149_535_193_777E-1;
    d[0][6] = -3.068_949_945_949_891_7;
    d[0][7] = 2.384_667_656_512_07;
    d[0][8] = 2.117_034_582_445_028;
    d[0][9] = -8.713_915_837_779_73E-1;
    d[0][10] = 2.240_437_430_260_788_3;
    d[0][11] = 6.315_787_787_694_688E-1;
    d[0][12] = -8.899_033_645_133_331E-2;
    d[0][13] = 1.814_850_552_085_472_7E1;
    d[0][14] = -9.194_632_392_478_356;
    d[0][15] = -4.436_036_387_594_894;
    d[1][0] = 1.042_750_864_257_913_4E1;
    d[1][5] = 2.422_834_917_752_581_7E2;
    d[1][6] = 1.652_004_517_172_702_8E2;
    d[1][7] = -3.745_467_547_226_902E2;
    d[1][8] = -2.211_366_685_312_530_6E1;
    d[1][9] = 7.733_432_668_472_264;
    d[1][10] = -3.067_408_473_108_939_8E1;
    d[1][11] = -9.332_130_526_430_229;
    d[1][12] = 1.569_723_812_177_084_5E1;
    d[1][13] = -3.113_940_321_956_517_8E1;
    d[1][14] = -9.352_924_358_844_48;
    d[1][15] = 3.581_684_148_639_408E1;
    d[2][0] = 1.998_505_324_200_243_3E1;
    d[2][5] = -3.870_373_087_493_518E2;
    d[2][6] = -1.891_781_381_951_675_8E2;
    d[2][7] = 5.278_081_592_054_236E2;
    d[2][8] = -1.157_390_253_995_963E1;
    d[2][9] = 6.881_232_694_696_3;
    d[2][10] = -1.000_605_096_691_083_8;
    d[2][11] = 7.777_137_798_053_443E-1;
    d[2][12] = -2.778_205_752_353_508;
    d[2][13] = -6.019_669_523_126_412E1;
    d[2][14] = 8.432_040_550_667_716E1;
    d[2][15] = 1.199_229_113_618_279E1;
    d[3][0] = -2.569_393_346_270_375E1;
    d[3][5] = -1.541_897_486_902_364_3E2;
    d[3][6] = -2.315_293_791_760_455E2;
    d[3][7] = 3.576_391_179_106_141E2;
    d[3][8] = 9.340_532_418_362_432E1;
    d[3][9] = -3.745_832_313_645_163E1;
    d[3][10] = 1.040_996_495_089_623E2;
    d[3][11] = 2.984_029_342_666_05E1;
    d[3][12] = -4.353_345_659_001_114E1;
    d[3][13] = 9.632_455_395_918_828E1;
    d[3][14] = -3.917_726_167_561_544E1;
    d[3][15] = -1.497_268_362_579_856_4E2;
    d
};

/// The 7th-order interpolant of one accepted step.
#[derive(Debug, Clone, Copy)]
pub struct DenseStep<const N: usize> {
    t0: f64,
    h: f64,
    cont: [[f64; N]; 8],
}

impl<const N: usize> DenseStep<N> {
    /// Start of the step.
    pub fn t0(&self) -> f64 {
        self.t0
    }
    /// End of the step.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
    /// The interpolated solution at `t` (meant for `t0 ≤ t ≤ t1`).
    pub fn at(&self, t: f64) -> [f64; N] {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let c = &self.cont;
        std::array::from_fn(|i| {
            c[0][i]
                + s * (c[1][i]
                    + s1 * (c[2][i]
                        + s * (c[3][i]
                            + s1 * (c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]))))))
        })
    }
    /// Component `i` of the interpolant at `t`.
    pub fn component(&self, i: usize, t: f64) -> f64 {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let c = &self.cont;
        c[0][i]
            + s * (c[1][i]
                + s1 * (c[2][i]
                    + s * (c[3][i]
                        + s1 * (c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]))))))
    }
}

/// What the observer of accepted steps asks for next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop at this time inside the last step; the state there is recomputed by a
    /// fresh step from the step's start (full accuracy, not interpolated).
    StopAt(f64),
}

/// End of an integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct End<const N: usize> {
    /// Time reached (the end time, or the stop time asked for by the observer).
    pub t: f64,
    /// State there.
    pub y: [f64; N],
    /// Step size proposed for a continuation.
    pub h_next: f64,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// True when the observer stopped the integration.
    pub stopped: bool,
}

struct Stepper<'a, const N: usize, F: Rhs<N>> {
    f: &'a F,
    opts: Options,
    n_err: usize,
    k: [[f64; N]; 16],
}

impl<'a, const N: usize, F: Rhs<N>> Stepper<'a, N, F> {
    /// Stages 1..=11 from `k[0] = f(t, y)`; returns the 8th-order solution.
    fn stages(&mut self, t: f64, y: &[f64; N], h: f64) -> [f64; N] {
        // Contiguous axpy per stage (vectorises), skipping the tableau's zeros.
        for s in 1..12 {
            let mut ys = *y;
            for j in 0..s {
                if A[s][j] != 0.0 {
                    let c = h * A[s][j];
                    let kj = &self.k[j];
                    for i in 0..N {
                        ys[i] += c * kj[i];
                    }
                }
            }
            self.f.eval(t + C[s] * h, &ys, &mut self.k[s]);
        }
        let mut y1 = *y;
        for (s, b) in B.iter().enumerate() {
            if *b != 0.0 {
                let c = h * b;
                for i in 0..N {
                    y1[i] += c * self.k[s][i];
                }
            }
        }
        y1
    }

    /// Hairer's scaled error of the last `stages` call.
    fn error(&self, y: &[f64; N], y1: &[f64; N], h: f64) -> f64 {
        let tol = self.opts.tol;
        let k = &self.k;
        let (mut err, mut err2) = (0.0, 0.0);
        for i in 0..self.n_err {
            let inv = 1.0 / (tol.atol + tol.rtol * y[i].abs().max(y1[i].abs()));
            // ER and B vanish on stages 1–4.
            let mut e = ER[0] * k[0][i];
            let mut bsum = B[0] * k[0][i];
            for s in 5..12 {
                e += ER[s] * k[s][i];
                bsum += B[s] * k[s][i];
            }
            let e2 = bsum - BHH[0] * k[0][i] - BHH[1] * k[8][i] - BHH[2] * k[11][i];
            err += (e * inv) * (e * inv);
            err2 += (e2 * inv) * (e2 * inv);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * err * (1.0 / (self.n_err as f64 * deno)).sqrt()
    }

    /// Dense output of the accepted step `t → t + h`; needs `k[12] = f(t + h, y1)`.
    fn dense(&mut self, t: f64, y: &[f64; N], y1: &[f64; N], h: f64) -> DenseStep<N> {
        for s in 13..16 {
            let mut ys = *y;
            for j in 0..s {
                if A[s][j] != 0.0 {
                    let c = h * A[s][j];
                    for i in 0..N {
                        ys[i] += c * self.k[j][i];
                    }
                }
            }
            self.f.eval(t + C[s] * h, &ys, &mut self.k[s]);
        }
        let mut cont = [[0.0; N]; 8];
        for i in 0..N {
            let ydiff = y1[i] - y[i];
            let bspl = h * self.k[0][i] - ydiff;
            cont[0][i] = y[i];
            cont[1][i] = ydiff;
            cont[2][i] = bspl;
            cont[3][i] = ydiff - h * self.k[12][i] - bspl;
            for (r, row) in D.iter().enumerate() {
                let mut acc = 0.0;
                for (s, d) in row.iter().enumerate() {
                    acc += d * self.k[s][i];
                }
                cont[4 + r][i] = h * acc;
            }
        }
        DenseStep { t0: t, h, cont }
    }

    fn initial_step(&mut self, t: f64, y: &[f64; N], t_end: f64) -> f64 {
        let tol = self.opts.tol;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..self.n_err {
            let sk = tol.atol + tol.rtol * y[i].abs();
            dnf += (self.k[0][i] / sk).powi(2);
            dny += (y[i] / sk).powi(2);
        }
        let span = (t_end - t).abs();
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            0.01 * (dny / dnf).sqrt()
        };
        h = h.min(self.opts.h_max).min(span);
        let y1: [f64; N] = std::array::from_fn(|i| y[i] + h * self.k[0][i]);
        let mut f1 = [0.0; N];
        self.f.eval(t + h, &y1, &mut f1);
        let mut der2 = 0.0;
        for i in 0..self.n_err {
            let sk = tol.atol + tol.rtol * y[i].abs();
            der2 += ((f1[i] - self.k[0][i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / 8.0)
        };
        (100.0 * h).min(h1).min(self.opts.h_max).min(span)
    }
}

/// Integrates `y' = f(t, y)` from `(t0, y0)` to `t_end > t0`.
///
/// `observe` sees every accepted step; it receives the dense interpolant when `dense` is
/// true (three more stages per step), `None` otherwise, and may stop the integration
/// inside the step.
pub fn integrate<const N: usize, F: Rhs<N>>(
    f: &F,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: Options,
    dense: bool,
    mut observe: impl FnMut(f64, &[f64; N], f64, &[f64; N], Option<&DenseStep<N>>) -> Flow,
) -> Result<End<N>, IntegrationError> {
    let n_err = if opts.n_err == 0 || opts.n_err > N {
        N
    } else {
        opts.n_err
    };
    let mut st = Stepper {
        f,
        opts,
        n_err,
        k: [[0.0; N]; 16],
    };
    let mut t = t0;
    let mut y = y0;
    let (mut accepted, mut rejected) = (0usize, 0usize);
    if t_end <= t0 {
        return Ok(End {
            t,
            y,
            h_next: opts.h0,
            accepted,
            rejected,
            stopped: false,
        });
    }
    f.eval(t, &y, &mut st.k[0]);
    let mut h = if opts.h0 > 0.0 {
        opts.h0.min(opts.h_max)
    } else {
        st.initial_step(t, &y, t_end)
    };
    let mut reject = false;
    let mut last = false;
    let mut h_next = h;
    loop {
        if !super::budget::charge() {
            return Err(IntegrationError::BudgetExhausted { t });
        }
        if accepted + rejected >= opts.max_steps {
            return Err(IntegrationError::MaxSteps {
                t,
                max_steps: opts.max_steps,
            });
        }
        if 0.1 * h.abs() <= t.abs() * f64::EPSILON {
            return Err(IntegrationError::StepTooSmall { t });
        }
        if t + 1.01 * h >= t_end {
            h = t_end - t;
            last = true;
        }
        let y1 = st.stages(t, &y, h);
        let err = st.error(&y, &y1, h);
        if !err.is_finite() || y1.iter().any(|v| !v.is_finite()) {
            if h.abs() < 1e-300 {
                return Err(IntegrationError::NonFinite { t });
            }
            h *= 0.1;
            last = false;
            reject = true;
            rejected += 1;
            continue;
        }
        // err^(1/8) by three square roots (much cheaper than powf).
        let fac11 = err.sqrt().sqrt().sqrt();
        let fac = (fac11 / 0.9).clamp(1.0 / 6.0, 3.0);
        let mut h_new = h / fac;
        if err <= 1.0 {
            accepted += 1;
            let mut k12 = [0.0; N];
            f.eval(t + h, &y1, &mut k12);
            st.k[12] = k12;
            let dense_step = if dense {
                Some(st.dense(t, &y, &y1, h))
            } else {
                None
            };
            let flow = observe(t, &y, t + h, &y1, dense_step.as_ref());
            if let Flow::StopAt(ts) = flow {
                let hs = (ts - t).clamp(0.0, h);
                let ys = if hs <= 0.0 {
                    y
                } else if hs >= h {
                    y1
                } else {
                    // k[0] still holds f(t, y).
                    st.stages(t, &y, hs)
                };
                return Ok(End {
                    t: t + hs,
                    y: ys,
                    h_next: h,
                    accepted,
                    rejected,
                    stopped: true,
                });
            }
            st.k[0] = k12;
            y = y1;
            t += h;
            if h_new.abs() > opts.h_max {
                h_new = opts.h_max;
            }
            if reject {
                h_new = h_new.min(h);
            }
            if !last {
                h_next = h_new;
            }
            if last {
                return Ok(End {
                    t: t_end,
                    y,
                    h_next,
                    accepted,
                    rejected,
                    stopped: false,
                });
            }
            reject = false;
        } else {
            h_new = h / (fac11 / 0.9).min(3.0);
            reject = true;
            last = false;
            rejected += 1;
        }
        h = h_new;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Oscillator;
    impl Rhs<2> for Oscillator {
        fn eval(&self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
    }

    #[test]
    fn harmonic_oscillator_to_tolerance() {
        let end = integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            10.0,
            Options::default(),
            false,
            |_, _, _, _, _| Flow::Continue,
        )
        .unwrap();
        assert!((end.y[0] - 10f64.cos()).abs() < 1e-11);
        assert!((end.y[1] + 10f64.sin()).abs() < 1e-11);
    }

    #[test]
    fn dense_output_is_seventh_order_accurate() {
        let mut worst: f64 = 0.0;
        integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            6.0,
            Options::default(),
            true,
            |t0, _, t1, _, d| {
                let d = d.unwrap();
                for j in 0..=10 {
                    let t = t0 + (t1 - t0) * j as f64 / 10.0;
                    worst = worst.max((d.component(0, t) - t.cos()).abs());
                }
                Flow::Continue
            },
        )
        .unwrap();
        assert!(worst < 1e-11, "dense output error {worst}");
    }

    #[test]
    fn stop_inside_a_step_recomputes_the_state() {
        let end = integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            10.0,
            Options::default(),
            true,
            |t0, _, t1, _, _| {
                if t0 < 1.0 && t1 >= 1.0 {
                    Flow::StopAt(1.0)
                } else {
                    Flow::Continue
                }
            },
        )
        .unwrap();
        assert!(end.stopped);
        assert_eq!(end.t, 1.0);
        assert!((end.y[0] - 1f64.cos()).abs() < 1e-12);
    }
}
