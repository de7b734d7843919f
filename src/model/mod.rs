//! The manipulator: parameters (dimensionless and SI), validation, scaling and the
//! dynamics (1.1).
//!
//! The dimensionless form follows (1.5)–(1.6) with the time scale corrected as in
//! NOTES, erratum 1: moments are scaled by M2⁰ and time by `sqrt(m L1² / M2⁰)`, so that
//! `m = L1 = M2⁰ = 1`. The paper's (1.5) prints M1⁰ in that place; its seconds in (4.4)
//! are therefore too small by `sqrt(M1⁰/M2⁰)`.
//!
//! State `x = (φ1, φ1', φ2, φ2')`, angles absolute from the O1X axis (the equations,
//! their linearisation and the costate equation are in [`dynamics`], generic over the
//! number type):
//!
//! ```text
//! J1 φ1'' + l c φ2'' = M1 − M2 − l s φ2'²        J1 = I1 + 1
//! l c φ1'' + I2 φ2'' = M2     + l s φ1'²         c, s = cos, sin(φ1 − φ2)
//! ```

pub mod dynamics;

use thiserror::Error;

/// State vector `(φ1, φ1', φ2, φ2')`.
pub type State = [f64; 4];

/// A parameter that broke a rule.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// One parameter is out of its range.
    #[error("parameter `{param}` = {value:?}: {rule}")]
    Invalid {
        /// Name of the parameter, as on the command line or in the params file.
        param: &'static str,
        /// The offending value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// The mass matrix is not positive definite for every angle.
    #[error(
        "parameters `{i1}`, `{i2}`, `{l}`: the mass matrix must be positive definite for every angle, \
         which needs (I1 + 1)·I2 > l², but (I1 + 1)·I2 = {lhs} and l² = {rhs}"
    )]
    MassMatrix {
        /// Name of the I1 parameter.
        i1: &'static str,
        /// Name of the I2 parameter.
        i2: &'static str,
        /// Name of the l parameter.
        l: &'static str,
        /// `(I1 + 1)·I2` (dimensionless).
        lhs: f64,
        /// `l²` (dimensionless).
        rhs: f64,
    },
    /// The second link's inertia about O2 is below the parallel-axis bound.
    #[error(
        "parameter `inertia2` = {inertia2} kg·m²: I2 about the hinge O2 must be at least m·l² = {bound} kg·m² \
         (parallel-axis theorem)"
    )]
    ParallelAxis {
        /// I2 in kg·m².
        inertia2: f64,
        /// `m l²` in kg·m².
        bound: f64,
    },
}

fn finite(param: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::Invalid {
            param,
            value,
            rule: "must be a finite number",
        })
    }
}

fn positive(param: &'static str, value: f64) -> Result<f64, ModelError> {
    finite(param, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::Invalid {
            param,
            value,
            rule: "must be positive (> 0)",
        })
    }
}

fn non_negative(param: &'static str, value: f64) -> Result<f64, ModelError> {
    finite(param, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::Invalid {
            param,
            value,
            rule: "must not be negative (≥ 0)",
        })
    }
}

fn at_most(
    param: &'static str,
    value: f64,
    max: f64,
    rule: &'static str,
) -> Result<f64, ModelError> {
    if value <= max {
        Ok(value)
    } else {
        Err(ModelError::Invalid { param, value, rule })
    }
}

fn at_least(
    param: &'static str,
    value: f64,
    min: f64,
    rule: &'static str,
) -> Result<f64, ModelError> {
    if value >= min {
        Ok(value)
    } else {
        Err(ModelError::Invalid { param, value, rule })
    }
}

/// Largest dimensionless inertia `I1`, `I2` (over `m L1²`).
pub const INERTIA_MAX: f64 = 1e4;
/// Smallest `I2` (over `m L1²`).
pub const I2_MIN: f64 = 1e-4;
/// Largest `l` (over `L1`).
pub const L_MAX: f64 = 100.0;
/// Smallest and largest torque ratio `M1⁰/M2⁰`.
pub const M1_MAX_RANGE: [f64; 2] = [1e-3, 1e3];

/// A validated arm in dimensionless form (1.6): `m = L1 = M2⁰ = 1`.
///
/// ```
/// use regionmap::model::Arm;
/// let arm = Arm::paper(); // data (4.2)
/// assert_eq!(arm.l(), 0.2);
/// assert!(Arm::new(1.0 / 3.0, 0.0, 0.2, 2.0).is_err()); // I2 must be > 0
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    i1: f64,
    i2: f64,
    l: f64,
    m1_max: f64,
}

impl Arm {
    /// Validates and builds an arm. Names in errors are the CLI's: `i1`, `i2`, `l`, `m1_max`.
    ///
    /// Rules: all finite; `0 ≤ I1 ≤ 1e4`; `1e-4 ≤ I2 ≤ 1e4`; `0 ≤ l ≤ 100`;
    /// `1e-3 ≤ M1⁰ ≤ 1e3`; `(I1 + 1)·I2 > l²`. The ranges keep every product of the
    /// dynamics finite and the time scales of the two links within a few orders of
    /// magnitude of each other (README, "Limits").
    pub fn new(i1: f64, i2: f64, l: f64, m1_max: f64) -> Result<Self, ModelError> {
        non_negative("i1", i1)?;
        at_most("i1", i1, INERTIA_MAX, "must be at most 1e4")?;
        positive("i2", i2)?;
        at_least("i2", i2, I2_MIN, "must be at least 1e-4")?;
        at_most("i2", i2, INERTIA_MAX, "must be at most 1e4")?;
        non_negative("l", l)?;
        at_most("l", l, L_MAX, "must be at most 100")?;
        positive("m1_max", m1_max)?;
        at_least("m1_max", m1_max, M1_MAX_RANGE[0], "must be at least 1e-3")?;
        at_most("m1_max", m1_max, M1_MAX_RANGE[1], "must be at most 1e3")?;
        let lhs = (i1 + 1.0) * i2;
        let rhs = l * l;
        if lhs <= rhs {
            return Err(ModelError::MassMatrix {
                i1: "i1",
                i2: "i2",
                l: "l",
                lhs,
                rhs,
            });
        }
        Ok(Self { i1, i2, l, m1_max })
    }

    /// The paper's data (4.2): `I1 = I2 = 1/3`, `l = 0.2`, `M1⁰ = 2`.
    pub fn paper() -> Self {
        Self {
            i1: 1.0 / 3.0,
            i2: 1.0 / 3.0,
            l: 0.2,
            m1_max: 2.0,
        }
    }

    /// The same arm with another `l` (validated).
    pub fn with_l(&self, l: f64) -> Result<Self, ModelError> {
        Self::new(self.i1, self.i2, l, self.m1_max)
    }

    /// I1, inertia of the first link about O1 (dimensionless).
    pub fn i1(&self) -> f64 {
        self.i1
    }
    /// I2, inertia of the second link about O2 (dimensionless).
    pub fn i2(&self) -> f64 {
        self.i2
    }
    /// l, distance O2C over L1.
    pub fn l(&self) -> f64 {
        self.l
    }
    /// M1⁰ over M2⁰, the shoulder torque limit (the elbow limit is 1).
    pub fn m1_max(&self) -> f64 {
        self.m1_max
    }
    /// `J1 = I1 + 1` (I1 + m L1² in dimensionless form).
    pub fn j1(&self) -> f64 {
        self.i1 + 1.0
    }
    /// Torque limits `(M1⁰, M2⁰) = (M1⁰, 1)`.
    pub fn limits(&self) -> [f64; 2] {
        [self.m1_max, 1.0]
    }

    /// Angular accelerations `(φ1'', φ2'')` from (1.1) under torques `m = (M1, M2)`.
    #[inline]
    pub fn accel(&self, x: &State, m: [f64; 2]) -> [f64; 2] {
        dynamics::accel(self, x, &m)
    }

    /// Right-hand side `x' = f(x, M)` of (1.1) in first-order form.
    #[inline]
    pub fn rhs(&self, x: &State, m: [f64; 2]) -> State {
        dynamics::rhs(self, x, &m)
    }

    /// Jacobian `∂f/∂x` (row `i`, column `j` is `∂f_i/∂x_j`).
    #[inline]
    pub fn jacobian(&self, x: &State, m: [f64; 2]) -> [[f64; 4]; 4] {
        dynamics::jacobian(self, x, &m)
    }

    /// `f(x, M)` and the two non-trivial rows (1 and 3) of `∂f/∂x`; rows 0 and 2 are
    /// `e_1ᵀ` and `e_3ᵀ`. Columns 0 and 2 of each row are opposite (only `φ1 − φ2` enters).
    #[inline]
    pub fn linearization(&self, x: &State, m: [f64; 2]) -> (State, [[f64; 4]; 2]) {
        dynamics::linearization(self, x, &m)
    }

    /// The momentum conjugate to turning the whole arm, `K = (J1 + l c) φ1' + (I2 + l c) φ2'`.
    ///
    /// It obeys `K' = M1` exactly (NOTES, "A conservation law").
    pub fn momentum(&self, x: &State) -> f64 {
        let lc = self.l * (x[0] - x[2]).cos();
        (self.j1() + lc) * x[1] + (self.i2 + lc) * x[3]
    }
}

impl Default for Arm {
    fn default() -> Self {
        Self::paper()
    }
}

/// Physical (SI) parameters of an arm, the keys of a params file.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SiArm {
    /// L1, distance between the hinge axes O1 O2, m.
    pub link1_length: f64,
    /// l, distance from O2 to the centre of mass C of the second link with its load, m.
    pub com_distance: f64,
    /// m, mass of the second link with its load, kg.
    pub mass2: f64,
    /// I1, inertia of the first link about O1, kg·m².
    pub inertia1: f64,
    /// I2, inertia of the second link (with load) about O2, kg·m².
    pub inertia2: f64,
    /// M1⁰, shoulder torque limit, N·m.
    pub torque1_max: f64,
    /// M2⁰, elbow torque limit, N·m.
    pub torque2_max: f64,
}

/// Scales that turn dimensionless values back into SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// Seconds per unit of dimensionless time, `sqrt(m L1² / M2⁰)` (NOTES, erratum 1).
    pub time: f64,
    /// N·m per unit of dimensionless torque, `M2⁰`.
    pub torque: f64,
}

impl Scale {
    /// Dimensionless time to seconds.
    pub fn seconds(&self, t: f64) -> f64 {
        t * self.time
    }
}

impl SiArm {
    /// The paper's data (4.1).
    pub fn paper() -> Self {
        Self {
            link1_length: 1.0,
            com_distance: 0.2,
            mass2: 10.0,
            inertia1: 10.0 / 3.0,
            inertia2: 10.0 / 3.0,
            torque1_max: 2.0,
            torque2_max: 1.0,
        }
    }

    /// Validates the physical parameters and converts to dimensionless form.
    ///
    /// ```
    /// use regionmap::model::SiArm;
    /// let (arm, scale) = SiArm::paper().to_dimensionless().unwrap();
    /// assert!((arm.i1() - 1.0 / 3.0).abs() < 1e-15);
    /// assert!((scale.time - 10f64.sqrt()).abs() < 1e-15); // not √5 as in the paper
    /// ```
    pub fn to_dimensionless(&self) -> Result<(Arm, Scale), ModelError> {
        positive("link1_length", self.link1_length)?;
        non_negative("com_distance", self.com_distance)?;
        positive("mass2", self.mass2)?;
        non_negative("inertia1", self.inertia1)?;
        positive("inertia2", self.inertia2)?;
        positive("torque1_max", self.torque1_max)?;
        positive("torque2_max", self.torque2_max)?;
        let ml2 = self.mass2 * self.com_distance * self.com_distance;
        if self.inertia2 < ml2 {
            return Err(ModelError::ParallelAxis {
                inertia2: self.inertia2,
                bound: ml2,
            });
        }
        let ml1 = self.mass2 * self.link1_length * self.link1_length;
        let time = (ml1 / self.torque2_max).sqrt();
        if !(ml1.is_finite() && ml1 > 0.0 && time.is_finite() && time > 0.0) {
            return Err(ModelError::Invalid {
                param: "mass2·link1_length²/torque2_max",
                value: ml1 / self.torque2_max,
                rule: "must be a positive finite number (the time unit is its square root)",
            });
        }
        let arm = Arm::new(
            self.inertia1 / ml1,
            self.inertia2 / ml1,
            self.com_distance / self.link1_length,
            self.torque1_max / self.torque2_max,
        )
        .map_err(|e| match e {
            ModelError::MassMatrix { lhs, rhs, .. } => ModelError::MassMatrix {
                i1: "inertia1",
                i2: "inertia2",
                l: "com_distance",
                lhs,
                rhs,
            },
            ModelError::Invalid { param, value, rule } => ModelError::Invalid {
                param: match param {
                    "i1" => "inertia1/(mass2·link1_length²)",
                    "i2" => "inertia2/(mass2·link1_length²)",
                    "l" => "com_distance/link1_length",
                    _ => "torque1_max/torque2_max",
                },
                value,
                rule,
            },
            other => other,
        })?;
        let scale = Scale {
            time,
            torque: self.torque2_max,
        };
        Ok((arm, scale))
    }
}

/// Start and target configurations `(φ1, φ2)`, both at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Endpoints {
    /// Start `(φ1⁰, φ2⁰)`, radians.
    pub start: [f64; 2],
    /// Target `(φ1ᵀ, φ2ᵀ)`, radians.
    pub target: [f64; 2],
}

impl Endpoints {
    /// From the origin to `target`.
    pub fn from_origin(target: [f64; 2]) -> Self {
        Self {
            start: [0.0, 0.0],
            target,
        }
    }

    /// Checks that all four angles are finite; `what` names them in the error (`target`, `from`).
    pub fn validate(&self) -> Result<(), ModelError> {
        finite("from", self.start[0])?;
        finite("from", self.start[1])?;
        finite("target", self.target[0])?;
        finite("target", self.target[1])?;
        Ok(())
    }

    /// Rotated start state (1.6): `(0, 0, φ2⁰ − φ1⁰, 0)`.
    pub fn x0(&self) -> State {
        [0.0, 0.0, self.start[1] - self.start[0], 0.0]
    }

    /// Rotated target angles `(φ1ᵀ − φ1⁰, φ2ᵀ − φ1⁰)`.
    pub fn target_rotated(&self) -> [f64; 2] {
        [
            self.target[0] - self.start[0],
            self.target[1] - self.start[0],
        ]
    }

    /// `(φ1ᵀ − φ1⁰, Δφ2ᵀ)`, the coordinates of section 2, with `Δφ2ᵀ = φ2ᵀ − φ2⁰`.
    pub fn displacement(&self) -> [f64; 2] {
        [
            self.target[0] - self.start[0],
            self.target[1] - self.start[1],
        ]
    }

    /// Rotated target state `(φ1ᵀ − φ1⁰, 0, φ2ᵀ − φ1⁰, 0)`.
    pub fn x_target(&self) -> State {
        let t = self.target_rotated();
        [t[0], 0.0, t[1], 0.0]
    }

    /// `max |(3.2)|` of an end state `x` (rotated): its largest distance from the target
    /// at rest, over the four components.
    ///
    /// ```
    /// use regionmap::model::Endpoints;
    /// let e = Endpoints::from_origin([1.0, 2.0]);
    /// assert_eq!(e.miss(&[1.0, 0.25, 2.0, -0.5]), 0.5);
    /// ```
    pub fn miss(&self, x: &State) -> f64 {
        let xf = self.x_target();
        (0..4).fold(0.0f64, |m, i| m.max((x[i] - xf[i]).abs()))
    }

    /// `1` or `−1`, the sign of the displacement's first nonzero component (`1` at the
    /// start); [`Self::mirrored`] flips it. Residuals odd under the mirror (the end
    /// state's) multiplied by it are bitwise the same for mirrored endpoints, so that the
    /// linear algebra on them, not equivariant under sign flips of some rows, gives
    /// mirrored targets the same steps.
    ///
    /// ```
    /// use regionmap::model::Endpoints;
    /// let e = Endpoints::from_origin([0.0, -2.0]);
    /// assert_eq!((e.orientation(), e.mirrored().orientation()), (-1.0, 1.0));
    /// ```
    pub fn orientation(&self) -> f64 {
        let d = self.displacement();
        if d[0] > 0.0 || (d[0] == 0.0 && d[1] >= 0.0) {
            1.0
        } else {
            -1.0
        }
    }

    /// The mirror image `(φ, M) → (−φ, −M)`: start `−φ⁰`, target `−φᵀ`. Mode `(α, β)`
    /// here is mode `(1−α, 1−β)` there, with the same times. When `φ1⁰ = φ2⁰` this is the
    /// central symmetry about the start (the dynamics see only `φ1 − φ2`).
    pub fn mirrored(&self) -> Self {
        Self {
            start: [-self.start[0], -self.start[1]],
            target: [-self.target[0], -self.target[1]],
        }
    }
}
