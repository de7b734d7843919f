//! The relay control families of the paper as data: the eight three-switch modes (3.1)
//! and the four one-switch modes (3.3), and the regions Φ0, Φ1, Φ2 that call for them.

use std::fmt;

use crate::control::{ControlError, Relay};
use crate::model::Arm;

/// Which drive switches once in a three-switch mode (3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OneSwitch {
    /// (3.1)(1): `M1 = M1⁰ u_α` switches once (at t1), `M2 = v_β` twice (t2, t3).
    M1,
    /// (3.1)(2): `M2 = u_α` switches once (at t1), `M1 = M1⁰ v_β` twice (t2, t3).
    M2,
}

impl OneSwitch {
    /// `1` or `2`, the drive that switches once (the JSON field `one_switch_control`).
    pub fn number(self) -> u8 {
        match self {
            OneSwitch::M1 => 1,
            OneSwitch::M2 => 2,
        }
    }
    /// The other kind.
    pub fn other(self) -> Self {
        match self {
            OneSwitch::M1 => OneSwitch::M2,
            OneSwitch::M2 => OneSwitch::M1,
        }
    }
}

/// One of the eight three-switch modes (3.1).
///
/// `u_α = (−1)^α` on `[0, t1)`, `(−1)^{α+1}` after; `v_β = (−1)^β` on `[0, t2) ∪ [t3, T]`,
/// `(−1)^{β+1}` on `[t2, t3)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Mode {
    /// Which drive switches once.
    pub kind: OneSwitch,
    /// Sign index of the once-switching drive's first arc.
    pub alpha: u8,
    /// Sign index of the twice-switching drive's first arc.
    pub beta: u8,
}

impl Mode {
    /// A mode; `alpha`, `beta` are 0 or 1 (anything else is read modulo 2).
    pub fn new(kind: OneSwitch, alpha: u8, beta: u8) -> Self {
        Self {
            kind,
            alpha: alpha % 2,
            beta: beta % 2,
        }
    }

    /// All eight modes, kind-major.
    pub fn all() -> [Mode; 8] {
        let mut out = [Mode::new(OneSwitch::M1, 0, 0); 8];
        let mut i = 0;
        for kind in [OneSwitch::M1, OneSwitch::M2] {
            for alpha in 0..2 {
                for beta in 0..2 {
                    out[i] = Mode::new(kind, alpha, beta);
                    i += 1;
                }
            }
        }
        out
    }

    /// The mode that serves the mirrored target `(φ, M) → (−φ, −M)`: `(1−α, 1−β)`.
    pub fn mirrored(self) -> Self {
        Self::new(self.kind, 1 - self.alpha, 1 - self.beta)
    }

    /// The relay control of this mode with these times.
    ///
    /// ```
    /// use regionmap::{model::Arm, modes::{Mode, OneSwitch, SwitchTimes}};
    /// let t = SwitchTimes { t1: 1.0, t2: 5.0 / 6.0, t3: 11.0 / 6.0, t_final: 2.0 };
    /// let u = Mode::new(OneSwitch::M1, 0, 0).relay(&Arm::paper(), t).unwrap();
    /// assert_eq!(u.switches(0), &[1.0]);
    /// assert_eq!(u.switches(1), &[5.0 / 6.0, 11.0 / 6.0]);
    /// ```
    pub fn relay(self, arm: &Arm, t: SwitchTimes) -> Result<Relay, ControlError> {
        let sa = sign(self.alpha);
        let sb = sign(self.beta);
        match self.kind {
            OneSwitch::M1 => Relay::new(
                arm.limits(),
                [sa, sb],
                [vec![t.t1], vec![t.t2, t.t3]],
                t.t_final,
            ),
            OneSwitch::M2 => Relay::new(
                arm.limits(),
                [sb, sa],
                [vec![t.t2, t.t3], vec![t.t1]],
                t.t_final,
            ),
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "(3.1)({}) alpha={} beta={}",
            self.kind.number(),
            self.alpha,
            self.beta
        )
    }
}

fn sign(index: u8) -> i8 {
    if index == 0 { 1 } else { -1 }
}

/// Switching times `t1, t2, t3` and final time `T` of a three-switch mode (3.1).
///
/// `t1` belongs to the drive that switches once, `t2 ≤ t3` to the other.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwitchTimes {
    /// Switching time of the once-switching drive.
    pub t1: f64,
    /// First switching time of the twice-switching drive.
    pub t2: f64,
    /// Second switching time of the twice-switching drive.
    pub t3: f64,
    /// Final time T.
    pub t_final: f64,
}

impl SwitchTimes {
    /// The times scaled by `s` (e.g. to seconds).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            t1: self.t1 * s,
            t2: self.t2 * s,
            t3: self.t3 * s,
            t_final: self.t_final * s,
        }
    }
}

/// One of the one-switch modes (3.3), the controls of the boundary Φ0:
/// `M1 = M1⁰ (−1)^α sign(t1 − t)`, `M2 = (−1)^β sign(t2 − t)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OneSwitchMode {
    /// Sign index of M1's first arc.
    pub alpha: u8,
    /// Sign index of M2's first arc.
    pub beta: u8,
}

impl OneSwitchMode {
    /// The four modes in the order (0,0), (0,1), (1,0), (1,1).
    pub fn all() -> [OneSwitchMode; 4] {
        [(0, 0), (0, 1), (1, 0), (1, 1)].map(|(alpha, beta)| OneSwitchMode { alpha, beta })
    }

    /// The relay control with M1 switching at `t1`, M2 at `t2`, ending at `t_final`.
    pub fn relay(self, arm: &Arm, t1: f64, t2: f64, t_final: f64) -> Result<Relay, ControlError> {
        Relay::new(
            arm.limits(),
            [sign(self.alpha), sign(self.beta)],
            [vec![t1], vec![t2]],
            t_final,
        )
    }

    /// The mirrored mode `(1−α, 1−β)`.
    pub fn mirrored(self) -> Self {
        Self {
            alpha: 1 - self.alpha,
            beta: 1 - self.beta,
        }
    }
}

/// The regions of the plane of targets (2.7)–(2.9), (3.5)–(3.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Region {
    /// The target is the start.
    Start,
    /// On the boundary branch Φ0^(α,β): both drives switch once.
    Phi0 {
        /// First sign index of M1.
        alpha: u8,
        /// First sign index of M2.
        beta: u8,
    },
    /// Φ1^(α): M1 switches once (first sign `(−1)^α`), M2 twice (mode (3.1)(1)).
    Phi1 {
        /// First sign index of M1.
        alpha: u8,
    },
    /// Φ2^(α): M2 switches once (first sign `(−1)^α`), M1 twice (mode (3.1)(2)).
    Phi2 {
        /// First sign index of M2.
        alpha: u8,
    },
}

impl Region {
    /// The modes this region calls for, both β: Φ1 → (3.1)(1), Φ2 → (3.1)(2); on Φ0 the
    /// three-switch modes of kind (1) degenerate to the one-switch control. β = α comes
    /// first, so that the mirrored region lists the mirrored modes in the same order
    /// ([`Mode::mirrored`]) and mirrored targets win ties alike.
    ///
    /// ```
    /// use regionmap::modes::Region;
    /// let r = Region::Phi2 { alpha: 1 };
    /// let mirrored: Vec<_> = r.modes().iter().map(|m| m.mirrored()).collect();
    /// assert_eq!(r.mirrored().modes(), mirrored);
    /// ```
    pub fn modes(&self) -> Vec<Mode> {
        let (kind, alpha) = match *self {
            Region::Start => return vec![],
            Region::Phi0 { alpha, .. } | Region::Phi1 { alpha } => (OneSwitch::M1, alpha),
            Region::Phi2 { alpha } => (OneSwitch::M2, alpha),
        };
        vec![
            Mode::new(kind, alpha, alpha),
            Mode::new(kind, alpha, 1 - alpha),
        ]
    }

    /// The kind of three-switch mode the region calls for.
    pub fn kind(&self) -> Option<OneSwitch> {
        self.modes().first().map(|m| m.kind)
    }

    /// The region of the mirrored target.
    pub fn mirrored(&self) -> Self {
        match *self {
            Region::Start => Region::Start,
            Region::Phi0 { alpha, beta } => Region::Phi0 {
                alpha: 1 - alpha,
                beta: 1 - beta,
            },
            Region::Phi1 { alpha } => Region::Phi1 { alpha: 1 - alpha },
            Region::Phi2 { alpha } => Region::Phi2 { alpha: 1 - alpha },
        }
    }
}

/// A region name that cannot be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a region (start, Phi0^(a,b), Phi1^(a), Phi2^(a))")]
pub struct RegionParseError(pub String);

impl std::str::FromStr for Region {
    type Err = RegionParseError;
    /// Parses the names of [`Region`]'s `Display`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || RegionParseError(s.to_owned());
        if s == "start" {
            return Ok(Region::Start);
        }
        let idx = |c: &str| match c {
            "0" => Ok(0u8),
            "1" => Ok(1u8),
            _ => Err(bad()),
        };
        let inner = |prefix: &str| s.strip_prefix(prefix).and_then(|r| r.strip_suffix(')'));
        if let Some(r) = inner("Phi0^(") {
            let (a, b) = r.split_once(',').ok_or_else(bad)?;
            return Ok(Region::Phi0 {
                alpha: idx(a)?,
                beta: idx(b)?,
            });
        }
        if let Some(r) = inner("Phi1^(") {
            return Ok(Region::Phi1 { alpha: idx(r)? });
        }
        if let Some(r) = inner("Phi2^(") {
            return Ok(Region::Phi2 { alpha: idx(r)? });
        }
        Err(bad())
    }
}

impl serde::Serialize for Region {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Region {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl fmt::Display for Region {
    /// `Phi1^(0)`, `Phi2^(1)`, `Phi0^(0,1)`, `start`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Region::Start => write!(f, "start"),
            Region::Phi0 { alpha, beta } => write!(f, "Phi0^({alpha},{beta})"),
            Region::Phi1 { alpha } => write!(f, "Phi1^({alpha})"),
            Region::Phi2 { alpha } => write!(f, "Phi2^({alpha})"),
        }
    }
}
