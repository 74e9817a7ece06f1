//! The gait family as data: each gait is a set of lift-off delays (its phase relations) and a duty factor.
//!
//! The coupling of the network ([`crate::cpg`]) attracts the legs to the relations of whichever gait it is
//! given, so adding a gait is adding a row to [`GAITS`] (and an item to the FMU's `Gait` enumeration, which is
//! rendered from this table).
//!
//! Lift-off delays are fractions of the gait cycle relative to FL (order FL, FR, HL, HR). The four gaits are
//! the symmetric quadruped gaits of Righetti and Ijspeert 2008 (their coupling matrices for walk, trot, pace
//! and bound; the same phase biases as the EPFL CPG template of Bellegarda and Ijspeert's CPG-RL, 2022):
//! - walk: the lateral-sequence walk FL-HR-FR-HL, a quarter cycle apart: the paper's crawl, and the default;
//! - trot: diagonal pairs (FL+HR, FR+HL) half a cycle apart;
//! - pace: lateral pairs (FL+HL, FR+HR) half a cycle apart;
//! - bound: girdle pairs (FL+FR, HL+HR) half a cycle apart.
//!
//! Duty factors (stance fraction beta): the walk's 0.75 is the paper's crawl (three legs on the ground at
//! all times); trot, pace and bound use 0.5, the duty factor at which two legs of a pair are always in
//! stance and no flight phase occurs (Righetti and Ijspeert's value for those gaits). Each is an FMU
//! parameter (`duty_factor`, `duty_factor_trot`, ...), these are their start values.

use crate::legs::N_LEGS;

/// One of the gaits of [`GAITS`]; its FMU enumeration value is `index + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Gait {
    /// Lateral-sequence walk FL-HR-FR-HL: the paper's crawl.
    Walk,
    /// Diagonal pairs.
    Trot,
    /// Lateral pairs.
    Pace,
    /// Fore and hind pairs.
    Bound,
}

/// Number of gaits.
pub const N_GAITS: usize = 4;

/// The phase relations and duty factor of a gait: what the coupling attracts the legs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitPattern {
    /// Lift-off delay of each leg behind FL, as a fraction of the cycle (order FL, FR, HL, HR; FL is 0).
    pub lift_off_delay: [f64; N_LEGS],
    /// Fraction of the cycle each leg is in stance.
    pub duty_factor: f64,
}

/// A row of the gait table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitRow {
    /// The gait.
    pub gait: Gait,
    /// Its name (the FMU enumeration item and the command line's `--gait NAME`).
    pub name: &'static str,
    /// What it is, for the model description.
    pub description: &'static str,
    /// Its phase relations and default duty factor.
    pub pattern: GaitPattern,
}

/// The gait family, in enumeration order (FMU values 1, 2, 3, 4).
pub const GAITS: [GaitRow; N_GAITS] = [
    GaitRow {
        gait: Gait::Walk,
        name: "walk",
        description: "Lateral-sequence walk FL-HR-FR-HL, legs a quarter cycle apart, duty factor 0.75: the \
                      paper's crawl (the default)",
        pattern: GaitPattern {
            lift_off_delay: [0.0, 0.5, 0.75, 0.25],
            duty_factor: 0.75,
        },
    },
    GaitRow {
        gait: Gait::Trot,
        name: "trot",
        description: "Trot: diagonal pairs FL+HR and FR+HL half a cycle apart, duty factor 0.5",
        pattern: GaitPattern {
            lift_off_delay: [0.0, 0.5, 0.5, 0.0],
            duty_factor: 0.5,
        },
    },
    GaitRow {
        gait: Gait::Pace,
        name: "pace",
        description: "Pace: lateral pairs FL+HL and FR+HR half a cycle apart, duty factor 0.5",
        pattern: GaitPattern {
            lift_off_delay: [0.0, 0.5, 0.0, 0.5],
            duty_factor: 0.5,
        },
    },
    GaitRow {
        gait: Gait::Bound,
        name: "bound",
        description: "Bound: fore pair FL+FR and hind pair HL+HR half a cycle apart, duty factor 0.5",
        pattern: GaitPattern {
            lift_off_delay: [0.0, 0.0, 0.5, 0.5],
            duty_factor: 0.5,
        },
    },
];

impl Gait {
    /// Every gait, in enumeration order.
    pub const ALL: [Gait; N_GAITS] = [Gait::Walk, Gait::Trot, Gait::Pace, Gait::Bound];

    /// Its row of [`GAITS`].
    pub fn row(self) -> &'static GaitRow {
        &GAITS[self.index()]
    }

    /// Position in [`GAITS`] (0-based).
    pub fn index(self) -> usize {
        match self {
            Gait::Walk => 0,
            Gait::Trot => 1,
            Gait::Pace => 2,
            Gait::Bound => 3,
        }
    }

    /// The FMU enumeration value (1-based).
    pub fn value(self) -> i32 {
        self.index() as i32 + 1
    }

    /// The gait with this FMU enumeration value, if any.
    pub fn from_value(value: i32) -> Option<Gait> {
        let index = usize::try_from(value.checked_sub(1)?).ok()?;
        Gait::ALL.get(index).copied()
    }

    /// The gait of this name (see [`GaitRow::name`]), if any.
    pub fn from_name(name: &str) -> Option<Gait> {
        Gait::ALL.into_iter().find(|g| g.row().name == name)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        self.row().name
    }
}

/// The FMU enumeration type of the gaits, rendered from [`GAITS`].
pub const GAIT_ITEMS: [(&str, &str); N_GAITS] = [
    (GAITS[0].name, GAITS[0].description),
    (GAITS[1].name, GAITS[1].description),
    (GAITS[2].name, GAITS[2].description),
    (GAITS[3].name, GAITS[3].description),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_names_and_rows_agree() {
        for (i, row) in GAITS.iter().enumerate() {
            assert_eq!(row.gait.index(), i);
            assert_eq!(Gait::from_value(row.gait.value()), Some(row.gait));
            assert_eq!(Gait::from_name(row.name), Some(row.gait));
            assert_eq!(
                row.pattern.lift_off_delay[0], 0.0,
                "{} is relative to FL",
                row.name
            );
            assert!(row.pattern.duty_factor > 0.0 && row.pattern.duty_factor < 1.0);
        }
        assert_eq!(Gait::from_value(0), None);
        assert_eq!(Gait::from_value(5), None);
        assert_eq!(Gait::from_value(i32::MIN), None);
        assert_eq!(Gait::from_name("gallop"), None);
    }

    #[test]
    fn pairs_move_together_in_the_two_beat_gaits() {
        let d = |g: Gait| g.row().pattern.lift_off_delay;
        // FL FR HL HR
        let trot = d(Gait::Trot);
        assert_eq!((trot[0], trot[1]), (trot[3], trot[2]));
        let pace = d(Gait::Pace);
        assert_eq!((pace[0], pace[1]), (pace[2], pace[3]));
        let bound = d(Gait::Bound);
        assert_eq!((bound[0], bound[2]), (bound[1], bound[3]));
        for g in [trot, pace, bound] {
            // The two pairs half a cycle apart.
            let mut s = g;
            s.sort_by(f64::total_cmp);
            assert_eq!(s, [0.0, 0.0, 0.5, 0.5]);
        }
    }
}
