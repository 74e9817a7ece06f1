//! The optimization methods a session runs ([`Method`]): the paper's GA with either constraint handling, and
//! the evolution strategy of `evo` beside it.

use evo::ConstraintHandling;
use serde::{Deserialize, Serialize};

/// An optimization method of a session. Ordered as declared (repair, tournament, cmaes): the GA's two
/// methods keep the order of their names, as the result files always listed them.
///
/// Serialized in the checkpoint by its variant name (`"Tournament"`, `"Repair"`, as checkpoints of the GA
/// alone wrote their `ConstraintHandling`), in result files by [`Method::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Method {
    /// The GA; infeasible chromosomes are repaired (O and K moved) and simulated.
    Repair,
    /// The GA with Deb's tournament rules: infeasible chromosomes are never simulated.
    Tournament,
    /// CMA-ES (`evo::cmaes`) with IPOP restarts and Deb's rules in the ranking (infeasible samples are never
    /// simulated and rank after every feasible one by their violation, as in the tournament GA).
    Cmaes,
}

impl Method {
    /// Every method, in the order a session runs them and the reports show them (the paper's GA methods
    /// first, tournament before repair as in its tables and figure).
    pub const ALL: [Method; 3] = [Method::Tournament, Method::Repair, Method::Cmaes];

    /// Lower-case name, as on a command line and in result files: `tournament`, `repair`, `cmaes`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Tournament => "tournament",
            Method::Repair => "repair",
            Method::Cmaes => "cmaes",
        }
    }

    /// The method of a lower-case name ([`Method::name`]).
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// How the method handles the 8 posture constraints: repair for [`Method::Repair`], Deb's rules for
    /// every other.
    pub fn constraint_handling(self) -> ConstraintHandling {
        match self {
            Method::Repair => ConstraintHandling::Repair,
            Method::Tournament | Method::Cmaes => ConstraintHandling::Tournament,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_have_their_file_names_and_the_papers_order() {
        assert_eq!(
            Method::ALL.map(Method::name),
            ["tournament", "repair", "cmaes"]
        );
        for m in Method::ALL {
            assert_eq!(Method::from_name(m.name()), Some(m));
        }
        assert_eq!(Method::from_name("Tournament"), None);
        assert!(Method::Repair < Method::Tournament);
    }

    #[test]
    fn the_checkpoint_spelling_of_the_ga_methods_is_unchanged() {
        assert_eq!(
            serde_json::to_string(&[Method::Tournament, Method::Repair]).unwrap(),
            serde_json::to_string(&[ConstraintHandling::Tournament, ConstraintHandling::Repair])
                .unwrap()
        );
    }
}
