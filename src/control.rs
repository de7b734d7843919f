//! Controls as data. [`Relay`]: each drive at `±M_i⁰`, switching at given instants, the
//! piecewise-constant control the integrator runs (the families (3.1) and (3.3) of the
//! paper are built on it in [`crate::modes`]). [`Control`]: the time-optimal control in
//! general, each drive a sequence of bang arcs and singular arcs (a singular torque
//! tabulated against time), with its switching [`Structure`].

use thiserror::Error;

/// A malformed relay control.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// A time is not finite.
    #[error("control of drive M{drive}: switching time {value} is not finite")]
    NonFinite {
        /// Drive, 1 or 2.
        drive: usize,
        /// The value.
        value: f64,
    },
    /// Switching times out of order or outside `[0, T]`.
    #[error(
        "control of drive M{drive}: switching times must be ordered within [0, T = {t_final}], got {times:?}"
    )]
    Order {
        /// Drive, 1 or 2.
        drive: usize,
        /// Final time.
        t_final: f64,
        /// The times given.
        times: Vec<f64>,
    },
    /// Final time not positive and finite.
    #[error("final time T = {0} must be finite and ≥ 0")]
    FinalTime(f64),
}

/// A relay control on `[0, T]`: drive `i` starts at `first_sign[i]·M_i⁰` and flips sign
/// at each of its switching times.
///
/// ```
/// use regionmap::control::Relay;
/// // (4.5): M1 = 2 on [0, 1), −2 after; M2 = +1, −1 on [5/6, 11/6), +1 after.
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![5.0 / 6.0, 11.0 / 6.0]], 2.0).unwrap();
/// assert_eq!(u.torque(1.5), [-2.0, -1.0]);
/// assert_eq!(u.boundaries(), vec![0.0, 5.0 / 6.0, 1.0, 11.0 / 6.0, 2.0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Relay {
    limits: [f64; 2],
    first_sign: [i8; 2],
    switches: [Vec<f64>; 2],
    t_final: f64,
}

/// One interval of constant torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// Start time.
    pub t0: f64,
    /// End time (`> t0`).
    pub t1: f64,
    /// Torques `(M1, M2)` on the arc.
    pub m: [f64; 2],
}

impl Relay {
    /// Builds and checks a relay control. `first_sign` entries are `+1` or `−1` (any
    /// other value is read by its sign, `0` as `+1`).
    pub fn new(
        limits: [f64; 2],
        first_sign: [i8; 2],
        switches: [Vec<f64>; 2],
        t_final: f64,
    ) -> Result<Self, ControlError> {
        if !(t_final.is_finite() && t_final >= 0.0) {
            return Err(ControlError::FinalTime(t_final));
        }
        for (d, sw) in switches.iter().enumerate() {
            if let Some(&v) = sw.iter().find(|v| !v.is_finite()) {
                return Err(ControlError::NonFinite {
                    drive: d + 1,
                    value: v,
                });
            }
            let ordered = sw.windows(2).all(|w| w[0] <= w[1]);
            let inside = sw.iter().all(|&v| (0.0..=t_final).contains(&v));
            if !(ordered && inside) {
                return Err(ControlError::Order {
                    drive: d + 1,
                    t_final,
                    times: sw.clone(),
                });
            }
        }
        let sign = |s: i8| if s < 0 { -1 } else { 1 };
        Ok(Self {
            limits,
            first_sign: [sign(first_sign[0]), sign(first_sign[1])],
            switches,
            t_final,
        })
    }

    /// The mirrored control `M → −M`: every drive's first sign flipped, the same times.
    ///
    /// ```
    /// use regionmap::control::Relay;
    /// let u = Relay::new([2.0, 1.0], [1, -1], [vec![1.0], vec![0.5]], 2.0).unwrap();
    /// assert_eq!(u.mirrored().torque(0.7), [-2.0, -1.0]);
    /// ```
    pub fn mirrored(&self) -> Self {
        Self {
            first_sign: self.first_sign.map(|s| -s),
            ..self.clone()
        }
    }

    /// Torque limits `(M1⁰, M2⁰)`.
    pub fn limits(&self) -> [f64; 2] {
        self.limits
    }
    /// Signs of the first arc.
    pub fn first_sign(&self) -> [i8; 2] {
        self.first_sign
    }
    /// Switching times of drive `d` (0 for M1, 1 for M2).
    pub fn switches(&self, d: usize) -> &[f64] {
        &self.switches[d]
    }
    /// Final time T.
    pub fn t_final(&self) -> f64 {
        self.t_final
    }

    /// Torque of drive `d` just after the `k`-th switch (`k = 0`: before any).
    pub fn level(&self, d: usize, k: usize) -> f64 {
        let s = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        s * f64::from(self.first_sign[d]) * self.limits[d]
    }

    /// Torques at `t`, right-continuous (the value after a switch at `t`); at `T`, the
    /// value of the last arc.
    pub fn torque(&self, t: f64) -> [f64; 2] {
        let t = t.min(self.t_final);
        std::array::from_fn(|d| {
            let k = if t >= self.t_final {
                self.switches[d]
                    .iter()
                    .filter(|&&s| s < self.t_final)
                    .count()
            } else {
                self.switches[d].iter().filter(|&&s| s <= t).count()
            };
            self.level(d, k)
        })
    }

    /// `0`, every switching time and `T`, sorted, without repeats.
    pub fn boundaries(&self) -> Vec<f64> {
        let mut b = Vec::with_capacity(2 + self.switches[0].len() + self.switches[1].len());
        b.push(0.0);
        b.extend(self.switches[0].iter().chain(&self.switches[1]).copied());
        b.push(self.t_final);
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    /// Arcs of constant torque between consecutive boundaries.
    pub fn arcs(&self) -> Vec<Arc> {
        self.boundaries()
            .windows(2)
            .map(|w| Arc {
                t0: w[0],
                t1: w[1],
                m: self.torque(w[0]),
            })
            .collect()
    }

    /// `∫₀ᵗ M1 dt`, which equals the momentum `K(t)` on every solution (NOTES).
    pub fn m1_integral(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.t_final);
        let mut acc = 0.0;
        let mut prev = 0.0;
        for (k, &s) in self.switches[0].iter().enumerate() {
            if s >= t {
                return acc + self.level(0, k) * (t - prev);
            }
            acc += self.level(0, k) * (s - prev);
            prev = s;
        }
        acc + self.level(0, self.switches[0].len()) * (t - prev)
    }

    /// Number of switchings of each drive.
    pub fn switch_counts(&self) -> [usize; 2] {
        [self.switches[0].len(), self.switches[1].len()]
    }
}

/// What one drive does on one arc of a [`Control`].
#[derive(Debug, Clone, PartialEq)]
pub enum ArcKind {
    /// At a bound: `torque = ±M_d⁰`.
    Bang {
        /// The torque.
        torque: f64,
    },
    /// Off its bounds: the singular torque as `[t, torque]` points, the first at the
    /// arc's start and the last at its end; between them the torque is interpolated
    /// linearly.
    Singular {
        /// The tabulated torque.
        samples: Vec<[f64; 2]>,
    },
}

/// One arc of one drive.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveArc {
    /// The drive, 1 or 2.
    pub drive: usize,
    /// Start time.
    pub from: f64,
    /// End time (`> from`).
    pub to: f64,
    /// Bang or singular.
    pub kind: ArcKind,
}

impl DriveArc {
    /// The torque at `t` within the arc, right-continuous where the table jumps.
    pub fn torque(&self, t: f64) -> f64 {
        match &self.kind {
            ArcKind::Bang { torque } => *torque,
            ArcKind::Singular { samples } => interpolate(samples, t, false),
        }
    }

    /// The torque just before `t` within the arc (left limit where the table jumps).
    pub fn torque_left(&self, t: f64) -> f64 {
        match &self.kind {
            ArcKind::Bang { torque } => *torque,
            ArcKind::Singular { samples } => interpolate(samples, t, true),
        }
    }
}

/// Linear interpolation in `[t, v]` points sorted by `t` (constant beyond the ends); at a
/// time listed twice (a jump) the later value, or with `left` the earlier.
fn interpolate(samples: &[[f64; 2]], t: f64, left: bool) -> f64 {
    let k = if left {
        samples.partition_point(|p| p[0] < t)
    } else {
        samples.partition_point(|p| p[0] <= t)
    };
    if left && k < samples.len() && samples[k][0] == t {
        return samples[k][1];
    }
    match k {
        0 => samples.first().map_or(0.0, |p| p[1]),
        k if k >= samples.len() => samples.last().map_or(0.0, |p| p[1]),
        k => {
            let ([t0, v0], [t1, v1]) = (samples[k - 1], samples[k]);
            if t1 > t0 {
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            } else {
                v1
            }
        }
    }
}

/// One piece of a drive's [`Structure`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Piece {
    /// A bang arc at `+M_d⁰`.
    Plus,
    /// A bang arc at `−M_d⁰`.
    Minus,
    /// A singular arc.
    Singular,
}

/// The switching structure of a control: the sequence of pieces of each drive, e.g.
/// `M1 +−, M2 +−+` for mode (3.1)(1) with `α = β = 0`, or `M1 +s−` for a singular arc
/// between two bang arcs.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Structure {
    /// Pieces of M1 and of M2, in time order.
    pub drives: [Vec<Piece>; 2],
}

impl Structure {
    /// Sign changes of drive `d` (0 or 1), a passage through a singular arc from one sign
    /// to the other counting as one.
    pub fn sign_changes(&self, d: usize) -> usize {
        let signs: Vec<Piece> = self.drives[d]
            .iter()
            .copied()
            .filter(|p| *p != Piece::Singular)
            .collect();
        signs.windows(2).filter(|w| w[0] != w[1]).count()
    }
    /// True when some drive has a singular arc.
    pub fn has_singular_arc(&self) -> bool {
        self.drives.iter().flatten().any(|p| *p == Piece::Singular)
    }
    /// The structure of the mirrored control `M → −M`: every bang arc's sign flipped.
    ///
    /// ```
    /// use regionmap::control::{Piece::*, Structure};
    /// let s = Structure { drives: [vec![Plus, Singular, Minus], vec![Minus, Plus]] };
    /// assert_eq!(s.mirrored().key(), "-s+;+-");
    /// ```
    pub fn mirrored(&self) -> Self {
        let flip = |p: &Piece| match p {
            Piece::Plus => Piece::Minus,
            Piece::Minus => Piece::Plus,
            Piece::Singular => Piece::Singular,
        };
        Self {
            drives: self.drives.clone().map(|v| v.iter().map(flip).collect()),
        }
    }
    /// `+−;+−+`-style key (ASCII; `s` for a singular arc), as written in CSV files.
    pub fn key(&self) -> String {
        let one = |v: &[Piece]| -> String {
            v.iter()
                .map(|p| match p {
                    Piece::Plus => '+',
                    Piece::Minus => '-',
                    Piece::Singular => 's',
                })
                .collect()
        };
        format!("{};{}", one(&self.drives[0]), one(&self.drives[1]))
    }
}

impl std::fmt::Display for Structure {
    /// `M1 +−, M2 +−+` (real minus signs; `s` for a singular arc).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let one = |v: &[Piece]| -> String {
            v.iter()
                .map(|p| match p {
                    Piece::Plus => '+',
                    Piece::Minus => '−',
                    Piece::Singular => 's',
                })
                .collect()
        };
        write!(
            f,
            "M1 {}, M2 {}",
            one(&self.drives[0]),
            one(&self.drives[1])
        )
    }
}

/// A control on `[0, T]` whose drives run through bang and singular arcs: the general
/// form of a time-optimal control.
///
/// ```
/// use regionmap::control::{Control, Relay};
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![5.0 / 6.0, 11.0 / 6.0]], 2.0).unwrap();
/// let c = Control::from_relay(&u);
/// assert_eq!(c.arcs().len(), 2 + 3);
/// assert_eq!(c.torque(1.5), [-2.0, -1.0]);
/// assert_eq!(c.structure().to_string(), "M1 +−, M2 +−+");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Control {
    limits: [f64; 2],
    t_final: f64,
    arcs: Vec<DriveArc>,
}

impl Control {
    /// The relay control `u` as bang arcs.
    pub fn from_relay(u: &Relay) -> Self {
        let mut arcs = Vec::new();
        for d in 0..2 {
            let mut t0 = 0.0;
            for (k, &s) in u.switches(d).iter().chain([&u.t_final()]).enumerate() {
                if s > t0 {
                    arcs.push(DriveArc {
                        drive: d + 1,
                        from: t0,
                        to: s,
                        kind: ArcKind::Bang {
                            torque: u.level(d, k),
                        },
                    });
                }
                t0 = t0.max(s);
            }
        }
        Self::new(u.limits(), u.t_final(), arcs)
    }

    /// A control from its arcs (sorted here by start time, then drive).
    pub fn new(limits: [f64; 2], t_final: f64, mut arcs: Vec<DriveArc>) -> Self {
        arcs.sort_by(|a, b| a.from.total_cmp(&b.from).then(a.drive.cmp(&b.drive)));
        Control {
            limits,
            t_final,
            arcs,
        }
    }

    /// Torque limits `(M1⁰, M2⁰)`.
    pub fn limits(&self) -> [f64; 2] {
        self.limits
    }
    /// Final time T.
    pub fn t_final(&self) -> f64 {
        self.t_final
    }
    /// The arcs, by start time, then drive.
    pub fn arcs(&self) -> &[DriveArc] {
        &self.arcs
    }
    /// The arcs of drive `d` (0 or 1), in time order.
    pub fn drive_arcs(&self, d: usize) -> impl Iterator<Item = &DriveArc> {
        self.arcs.iter().filter(move |a| a.drive == d + 1)
    }

    /// Torques at `t`, right-continuous; at `T`, those of the last arcs.
    pub fn torque(&self, t: f64) -> [f64; 2] {
        std::array::from_fn(|d| {
            let arcs: Vec<&DriveArc> = self.drive_arcs(d).collect();
            match arcs.len() {
                0 => 0.0,
                n => arcs[arcs.partition_point(|a| a.to <= t).min(n - 1)].torque(t),
            }
        })
    }

    /// Torques just before `t` (left limits; at 0 the first arcs').
    pub fn torque_left(&self, t: f64) -> [f64; 2] {
        std::array::from_fn(|d| {
            let arcs: Vec<&DriveArc> = self.drive_arcs(d).collect();
            match arcs.len() {
                0 => 0.0,
                n => arcs[arcs.partition_point(|a| a.to < t).min(n - 1)].torque_left(t),
            }
        })
    }

    /// `0`, every arc boundary and `T`, sorted, without repeats.
    pub fn boundaries(&self) -> Vec<f64> {
        let mut b: Vec<f64> = std::iter::once(0.0)
            .chain(self.arcs.iter().flat_map(|a| [a.from, a.to]))
            .chain(std::iter::once(self.t_final))
            .collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    /// The singular arcs.
    pub fn singular_arcs(&self) -> impl Iterator<Item = &DriveArc> {
        self.arcs
            .iter()
            .filter(|a| matches!(a.kind, ArcKind::Singular { .. }))
    }

    /// The switching structure.
    pub fn structure(&self) -> Structure {
        let drives = std::array::from_fn(|d| {
            let mut v: Vec<Piece> = Vec::new();
            for a in self.drive_arcs(d) {
                let p = match a.kind {
                    ArcKind::Bang { torque } if torque >= 0.0 => Piece::Plus,
                    ArcKind::Bang { .. } => Piece::Minus,
                    ArcKind::Singular { .. } => Piece::Singular,
                };
                if v.last() != Some(&p) {
                    v.push(p);
                }
            }
            v
        });
        Structure { drives }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_times() {
        assert!(Relay::new([1.0, 1.0], [1, 1], [vec![0.5, 0.2], vec![]], 1.0).is_err());
        assert!(Relay::new([1.0, 1.0], [1, 1], [vec![1.5], vec![]], 1.0).is_err());
        assert!(Relay::new([1.0, 1.0], [1, 1], [vec![f64::NAN], vec![]], 1.0).is_err());
        assert!(Relay::new([1.0, 1.0], [1, 1], [vec![], vec![]], f64::INFINITY).is_err());
    }

    #[test]
    fn coincident_switches_cancel() {
        let u = Relay::new([2.0, 1.0], [-1, 1], [vec![0.5], vec![0.3, 0.3]], 1.0).unwrap();
        assert_eq!(u.torque(0.4), [-2.0, 1.0]);
        assert_eq!(u.torque(0.6), [2.0, 1.0]);
        assert_eq!(u.arcs().len(), 3);
        assert!((u.m1_integral(1.0) - 0.0).abs() < 1e-15);
        assert!((u.m1_integral(0.25) + 0.5).abs() < 1e-15);
    }
}
