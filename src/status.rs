//! Typed statuses: every status and failure kind that reaches CSV or JSON is an enum
//! with one name (its serde name, its CSV field and its `Display`), so that no code ever
//! compares statuses as strings.

/// Declares a status enum whose variants carry their external name once: serde
/// (de)serialises by it, [`std::fmt::Display`] prints it, [`std::str::FromStr`] parses it.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
        pub enum $name {
            $( $(#[$vmeta])* #[serde(rename = $text)] $variant ),+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The external name (CSV field, JSON string).
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::status::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| $crate::status::UnknownName {
                        kind: stringify!($name),
                        name: s.to_owned(),
                    })
            }
        }
    };
}

/// A name that is not one of a status enum's names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{name}` is not a {kind}")]
pub struct UnknownName {
    /// The enum.
    pub kind: &'static str,
    /// The name given.
    pub name: String,
}

named_enum! {
    /// Why one three-switch mode has no reported solution (the `status` of a candidate).
    pub enum SolveStatus {
        /// The iteration ran into a constraint of (3.1): the target lies outside this mode's region.
        ConstraintActive = "constraint_active",
        /// No step lowers the residual and no constraint is active (a local minimum).
        Stalled = "stalled",
        /// The iteration limit was reached.
        MaxIterations = "max_iterations",
        /// The integrator failed.
        IntegrationFailed = "integration_failed",
        /// Re-simulation at a tighter tolerance does not confirm the solution.
        VerificationFailed = "verification_failed",
        /// The target's work budget (integrator steps) ran out: a hopeless search ended.
        BudgetExhausted = "budget_exhausted",
        /// Not tried: a mode outside the region's kind is only continued from the parent's
        /// solution, and the parent has none.
        NotPropagated = "not_propagated",
    }
}

named_enum! {
    /// The status of one target (a grid point, or `solve`): solved, or why not.
    pub enum PointStatus {
        /// A three-switch solution was found and verified.
        Ok = "ok",
        /// The target is outside the map's box and was not classified.
        Unclassified = "unclassified",
        /// No mode was tried (or none reported a reason).
        NoSolution = "no_solution",
        /// See [`SolveStatus::ConstraintActive`] (the first mode tried).
        ConstraintActive = "constraint_active",
        /// See [`SolveStatus::Stalled`].
        Stalled = "stalled",
        /// See [`SolveStatus::MaxIterations`].
        MaxIterations = "max_iterations",
        /// See [`SolveStatus::IntegrationFailed`].
        IntegrationFailed = "integration_failed",
        /// See [`SolveStatus::VerificationFailed`].
        VerificationFailed = "verification_failed",
        /// See [`SolveStatus::BudgetExhausted`].
        BudgetExhausted = "budget_exhausted",
        /// See [`SolveStatus::NotPropagated`].
        NotPropagated = "not_propagated",
    }
}

impl From<SolveStatus> for PointStatus {
    fn from(s: SolveStatus) -> Self {
        match s {
            SolveStatus::ConstraintActive => PointStatus::ConstraintActive,
            SolveStatus::Stalled => PointStatus::Stalled,
            SolveStatus::MaxIterations => PointStatus::MaxIterations,
            SolveStatus::IntegrationFailed => PointStatus::IntegrationFailed,
            SolveStatus::VerificationFailed => PointStatus::VerificationFailed,
            SolveStatus::BudgetExhausted => PointStatus::BudgetExhausted,
            SolveStatus::NotPropagated => PointStatus::NotPropagated,
        }
    }
}

named_enum! {
    /// The verdict of the maximum principle on a control.
    pub enum PmpStatus {
        /// First-order necessary conditions hold: signs agree everywhere, `H ≥ 0` constant.
        Extremal = "extremal",
        /// Some switching function has the wrong sign somewhere (or `H < 0`, or the control
        /// misses its target): the control is provably not time-optimal.
        NotExtremal = "not_extremal",
        /// The switching function of one drive vanishes identically: the maximum principle
        /// does not determine that drive's control; the other drive agrees.
        Singular = "singular",
    }
}

impl PmpStatus {
    /// True for `extremal` and `singular`: the first-order conditions hold.
    pub fn is_certified(self) -> bool {
        matches!(self, PmpStatus::Extremal | PmpStatus::Singular)
    }
}

named_enum! {
    /// Why the time-optimal control could not be reported at all.
    pub enum OptimumFailureKind {
        /// The integrator failed.
        IntegrationFailed = "integration_failed",
        /// The end conditions could not be restored from the starting control.
        Restoration = "restoration_failed",
        /// The target's work budget ran out.
        BudgetExhausted = "budget_exhausted",
    }
}

named_enum! {
    /// The verdict of the second-order sufficient conditions for a bang-bang extremal
    /// (Maurer & Osmolovskii; Maurer, Büskens, Kim & Kaya 2005).
    pub enum SecondOrderStatus {
        /// Strict bang-bang property and a positive definite reduced Hessian of the
        /// induced switching-time problem (or a null space {0}): a strict strong local
        /// minimum.
        StrictLocalMinimum = "strict_local_minimum",
        /// The reduced Hessian has a negative eigenvalue: a feasible change of the
        /// switching times lowers T, so the extremal is no local minimum.
        NotAMinimum = "not_a_minimum",
        /// The test cannot decide (strict bang-bang property fails, irregular end
        /// conditions, or an eigenvalue within the round-off of 0).
        Inconclusive = "inconclusive",
        /// The theory does not apply: a singular arc, or not an extremal.
        NotApplicable = "not_applicable",
    }
}

named_enum! {
    /// Why the search for the optimum ended short of a certified extremal (the
    /// `optimal.short_reason` of JSON, the `T_opt_short_reason` of CSV).
    pub enum ShortReason {
        /// The last needle bought (next to) nothing in T while the violation remains:
        /// switchings bunching up, the pattern of a singular arc that relay controls only
        /// approach, and no singular extremal could be certified in their place.
        NegligibleGain = "negligible_gain",
        /// The needle budget (`max_needles`) ran out.
        MaxNeedles = "max_needles",
        /// Another needle would make more than `MAX_SWITCHES` switchings (on an arc of
        /// order 2, more than `chatter_switches`).
        MaxSwitchings = "max_switchings",
        /// No needle (down to 1e-5 T wide) could be inserted with the end conditions
        /// restored, or the optimum after the last one misses them even restored at the
        /// verification tolerance.
        NeedleInfeasible = "needle_infeasible",
        /// Not certified, but the certificate names no time at which to insert a needle
        /// (the end conditions or `H ≥ 0` fail rather than a switching function's sign).
        Unlocated = "violation_not_located",
        /// The switchings bunch where a singular arc of *order 2* lies (`∂σ_d''/∂M_d`
        /// vanishes, `∂σ_d''''/∂M_d < 0`, its torque inside the bounds): its junctions
        /// with bang arcs chatter (Fuller), which neither relay controls nor regionmap's
        /// singular arcs (order 1) represent, and no relay with up to `chatter_switches`
        /// switchings met the certificate's tolerance. Set in place of the reason the
        /// search stopped on (named in the note).
        OrderTwoArc = "order2_singular_arc",
    }
}

/// The name of a bunch of switchings (the grid CSV's `T_opt_bunch`): the drive and the
/// order of the singular arc it approaches, `_to_T` where it runs up to T
/// (`M2_order2`, `M2_order2_to_T`, `M1_order1`, …).
///
/// ```
/// use regionmap::status::BunchKey;
/// let k: BunchKey = "M2_order2_to_T".parse().unwrap();
/// assert_eq!(k, BunchKey { drive: 2, order: 2, up_to_t: true });
/// assert_eq!(k.to_string(), "M2_order2_to_T");
/// assert!("M3_order1".parse::<BunchKey>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BunchKey {
    /// The drive, 1 or 2.
    pub drive: usize,
    /// The order of the singular arc, 1 or 2.
    pub order: u8,
    /// Whether the bunch runs up to T.
    pub up_to_t: bool,
}

impl std::fmt::Display for BunchKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let end = if self.up_to_t { "_to_T" } else { "" };
        write!(f, "M{}_order{}{end}", self.drive, self.order)
    }
}

impl std::str::FromStr for BunchKey {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || UnknownName {
            kind: "BunchKey",
            name: s.to_owned(),
        };
        let (body, up_to_t) = match s.strip_suffix("_to_T") {
            Some(b) => (b, true),
            None => (s, false),
        };
        let (drive, order) = body
            .strip_prefix('M')
            .and_then(|r| r.split_once("_order"))
            .ok_or_else(unknown)?;
        match (drive, order) {
            ("1" | "2", "1" | "2") => Ok(Self {
                drive: if drive == "1" { 1 } else { 2 },
                order: if order == "1" { 1 } else { 2 },
                up_to_t,
            }),
            _ => Err(unknown()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde_and_from_str() {
        for &s in PointStatus::ALL {
            let json = serde_json::to_value(s).unwrap();
            assert_eq!(json, serde_json::Value::String(s.name().to_owned()));
            assert_eq!(serde_json::from_value::<PointStatus>(json).unwrap(), s);
            assert_eq!(s.name().parse::<PointStatus>().unwrap(), s);
        }
        for &s in SolveStatus::ALL {
            assert_eq!(PointStatus::from(s).name(), s.name());
        }
        for &s in ShortReason::ALL {
            assert_eq!(s.name().parse::<ShortReason>().unwrap(), s);
            let json = serde_json::to_value(s).unwrap();
            assert_eq!(serde_json::from_value::<ShortReason>(json).unwrap(), s);
        }
        assert!("okay".parse::<PmpStatus>().is_err());
        for drive in [1, 2] {
            for order in [1, 2] {
                for up_to_t in [false, true] {
                    let k = BunchKey {
                        drive,
                        order,
                        up_to_t,
                    };
                    assert_eq!(k.to_string().parse::<BunchKey>().unwrap(), k);
                }
            }
        }
        for bad in [
            "",
            "M1",
            "M1_order3",
            "M0_order1",
            "M1_order1_to_t",
            "m1_order1",
        ] {
            assert!(bad.parse::<BunchKey>().is_err(), "{bad}");
        }
    }
}
