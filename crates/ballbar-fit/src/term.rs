//! The terms: the groups of parameters that the report ranks and names,
//! and that the fit reports, tests for identifiability and removes together.

use serde::{Deserialize, Serialize};

use crate::axis::Axis;

/// A group of parameters reported, ranked and removed together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// Radius error of each run: its mean radius less the nominal (bar
    /// length and scale together). On the wire `radius_error`; `radius` is
    /// still read.
    #[serde(rename = "radius_error", alias = "radius")]
    Radius,
    /// Centre of each run (set-up).
    Centre,
    /// Scale mismatch (cos 2θ).
    ScaleMismatch,
    /// Squareness (direction-independent sin 2θ).
    Squareness,
    /// Servo mismatch (direction-reversing sin 2θ).
    ServoMismatch,
    /// Straightness of the A axis.
    StraightnessA,
    /// Straightness of the B axis.
    StraightnessB,
    /// The direction-dependent sin 4θ term.
    Sin4Theta,
    /// Backlash of the A axis (its two reversals).
    BacklashA,
    /// Backlash of the B axis.
    BacklashB,
    /// Lateral play of the A axis.
    LateralPlayA,
    /// Lateral play of the B axis.
    LateralPlayB,
    /// Reversal spikes of the A axis.
    ReversalSpikesA,
    /// Reversal spikes of the B axis.
    ReversalSpikesB,
    /// Cyclic error of the A axis (both runs).
    CyclicErrorA,
    /// Cyclic error of the B axis.
    CyclicErrorB,
    /// Drift over time.
    Drift,
}

impl Term {
    /// Every term, in report order.
    pub const ALL: [Term; 17] = [
        Term::Radius,
        Term::Centre,
        Term::ScaleMismatch,
        Term::Squareness,
        Term::ServoMismatch,
        Term::StraightnessA,
        Term::StraightnessB,
        Term::Sin4Theta,
        Term::BacklashA,
        Term::BacklashB,
        Term::LateralPlayA,
        Term::LateralPlayB,
        Term::ReversalSpikesA,
        Term::ReversalSpikesB,
        Term::CyclicErrorA,
        Term::CyclicErrorB,
        Term::Drift,
    ];

    /// Machine errors ranked by their influence on circularity (Renishaw
    /// ranks these; radius, centre, drift and sin 4θ are not ranked).
    pub fn is_ranked(self) -> bool {
        !matches!(self, Term::Radius | Term::Centre | Term::Drift | Term::Sin4Theta)
    }

    /// The straightness term of `axis`.
    pub fn straightness(axis: Axis) -> Term {
        match axis {
            Axis::A => Term::StraightnessA,
            Axis::B => Term::StraightnessB,
        }
    }

    /// The backlash term of `axis`.
    pub fn backlash(axis: Axis) -> Term {
        match axis {
            Axis::A => Term::BacklashA,
            Axis::B => Term::BacklashB,
        }
    }

    /// The lateral play term of `axis`.
    pub fn lateral_play(axis: Axis) -> Term {
        match axis {
            Axis::A => Term::LateralPlayA,
            Axis::B => Term::LateralPlayB,
        }
    }

    /// The reversal spike term of `axis`.
    pub fn reversal_spikes(axis: Axis) -> Term {
        match axis {
            Axis::A => Term::ReversalSpikesA,
            Axis::B => Term::ReversalSpikesB,
        }
    }

    /// The cyclic error term of `axis`.
    pub fn cyclic_error(axis: Axis) -> Term {
        match axis {
            Axis::A => Term::CyclicErrorA,
            Axis::B => Term::CyclicErrorB,
        }
    }

    /// The axis a term belongs to, if it is one axis's.
    pub fn axis(self) -> Option<Axis> {
        match self {
            Term::StraightnessA
            | Term::BacklashA
            | Term::LateralPlayA
            | Term::ReversalSpikesA
            | Term::CyclicErrorA => Some(Axis::A),
            Term::StraightnessB
            | Term::BacklashB
            | Term::LateralPlayB
            | Term::ReversalSpikesB
            | Term::CyclicErrorB => Some(Axis::B),
            Term::Radius
            | Term::Centre
            | Term::ScaleMismatch
            | Term::Squareness
            | Term::ServoMismatch
            | Term::Sin4Theta
            | Term::Drift => None,
        }
    }

    /// The term in words without its axis ("Backlash"), for reports that
    /// add the plane's name of the axis ("Backlash Z").
    pub fn title(self) -> &'static str {
        match self {
            Term::Radius => "Radius error",
            Term::Centre => "Centre",
            Term::ScaleMismatch => "Scale mismatch",
            Term::Squareness => "Squareness",
            Term::ServoMismatch => "Servo mismatch",
            Term::StraightnessA | Term::StraightnessB => "Straightness",
            Term::Sin4Theta => "Sin 4θ",
            Term::BacklashA | Term::BacklashB => "Backlash",
            Term::LateralPlayA | Term::LateralPlayB => "Lateral play",
            Term::ReversalSpikesA | Term::ReversalSpikesB => "Reversal spikes",
            Term::CyclicErrorA | Term::CyclicErrorB => "Cyclic error",
            Term::Drift => "Drift",
        }
    }

    /// Renishaw's feature stem (`AF_…`), for ranked terms and the others.
    pub fn renishaw_name(self) -> &'static str {
        match self {
            Term::Radius => "AF_GLOBAL_SCALE",
            Term::Centre => "AF_CENTRE_OFFSET",
            Term::ScaleMismatch => "AF_SCALE_MISMATCH",
            Term::Squareness => "AF_SQUARENESS",
            Term::ServoMismatch => "AF_SERVO_MISMATCH",
            Term::StraightnessA => "AF_STRAIGHTNESS_A",
            Term::StraightnessB => "AF_STRAIGHTNESS_B",
            Term::Sin4Theta => "AF_SIN_4_THETA",
            Term::BacklashA => "AF_BACKLASH_A",
            Term::BacklashB => "AF_BACKLASH_B",
            Term::LateralPlayA => "AF_LATERAL_PLAY_A",
            Term::LateralPlayB => "AF_LATERAL_PLAY_B",
            Term::ReversalSpikesA => "AF_REVERSAL_SPIKES_A",
            Term::ReversalSpikesB => "AF_REVERSAL_SPIKES_B",
            Term::CyclicErrorA => "AF_CYCLIC_ERROR_A",
            Term::CyclicErrorB => "AF_CYCLIC_ERROR_B",
            Term::Drift => "DRIFT",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_axis_terms_know_their_axis() {
        let makers = [
            Term::straightness,
            Term::backlash,
            Term::lateral_play,
            Term::reversal_spikes,
            Term::cyclic_error,
        ];
        for axis in Axis::ALL {
            for make in makers {
                assert_eq!(make(axis).axis(), Some(axis));
            }
        }
        assert_eq!(Term::ALL.iter().filter(|t| t.axis().is_some()).count(), 2 * makers.len());
    }
}
