//! The minimum-violation (elastic) form of the landing problem: every
//! mission limit gets a non-negative slack in its own unit, and the
//! objective is the sum of the slacks divided by their typical sizes, plus
//! the original objective times [`COST_WEIGHT`] so that the optimum is
//! unique where the limits leave room. The dynamics, the linkages, the
//! impact map, the deflection ranges and rates and `N >= 0` stay hard.
//!
//! One slack serves a limit over its whole extent (every collocation point
//! of a path limit), so a slack is the distance the limit must move for the
//! nearest landing found to meet it: `alpha - s <= alpha_max` everywhere,
//! `x_stop - s <= stop_distance_max`, `|q_nose| - s <= 5 deg/s`, ...
//!
//! Every slack starts at the violation of the initial guess, so the start
//! satisfies every constraint but the dynamics: the problem is well posed
//! for any vehicle, including those the original problem cannot land.

use crate::io::problem::Limits;
use crate::io::results::{margin_scale, Violation};
use crate::model::RAD_PER_DEG;

/// Factor on the original objective in the elastic one: small enough that
/// no slack is traded for cost (a slack's term is its violation over a
/// typical size of 1 to 1000 units), large enough to pin the trajectory
/// where the limits do not.
pub const COST_WEIGHT: f64 = 1e-4;

/// A mission limit that the elastic problem relaxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Limit {
    /// Largest angle of attack in flight.
    AlphaMax,
    /// Smallest angle of attack in flight.
    AlphaMin,
    /// Largest Mach number.
    MachMax,
    /// Largest load factor.
    NzMax,
    /// Largest pitch-rate magnitude in flight.
    QMax,
    /// Main gear above the runway in flight.
    GearClearance,
    /// Largest horizontal speed at touchdown.
    TouchdownVxMax,
    /// Most negative sink rate at touchdown.
    TouchdownVzMin,
    /// Least negative sink rate at touchdown (no climb).
    TouchdownVzMax,
    /// Smallest pitch at touchdown.
    TouchdownThetaMin,
    /// Largest pitch at touchdown (tail strike).
    TouchdownThetaMax,
    /// Smallest angle of attack at touchdown.
    TouchdownAlphaMin,
    /// Stop within the runway.
    StopDistance,
    /// Largest pitch-rate magnitude at nose-gear contact.
    NoseContactQ,
}

/// The limits of the airborne path, in the order of the elastic path
/// outputs' slacks.
pub const AIR_PATH_LIMITS: [Limit; 6] =
    [Limit::AlphaMax, Limit::AlphaMin, Limit::MachMax, Limit::NzMax, Limit::GearClearance, Limit::QMax];

/// The touchdown limits.
pub const TOUCHDOWN_LIMITS: [Limit; 6] = [
    Limit::TouchdownVxMax,
    Limit::TouchdownVzMin,
    Limit::TouchdownVzMax,
    Limit::TouchdownThetaMin,
    Limit::TouchdownThetaMax,
    Limit::TouchdownAlphaMin,
];

impl Limit {
    /// The limit's name: the name of its margin in results files.
    pub fn name(self) -> &'static str {
        match self {
            Limit::AlphaMax => "alpha_max_deg",
            Limit::AlphaMin => "alpha_min_deg",
            Limit::MachMax => "mach_max",
            Limit::NzMax => "nz_max",
            Limit::QMax => "q_max_degps",
            Limit::GearClearance => "gear_clearance_m",
            Limit::TouchdownVxMax => "touchdown_vx_max_mps",
            Limit::TouchdownVzMin => "touchdown_vz_min_mps",
            Limit::TouchdownVzMax => "touchdown_vz_max_mps",
            Limit::TouchdownThetaMin => "touchdown_theta_min_deg",
            Limit::TouchdownThetaMax => "touchdown_theta_max_deg",
            Limit::TouchdownAlphaMin => "touchdown_alpha_min_deg",
            Limit::StopDistance => "stop_distance_m",
            Limit::NoseContactQ => "nose_contact_q_degps",
        }
    }

    /// The unit the limit is written in.
    pub fn unit(self) -> &'static str {
        crate::model::unit_of(self.name()).0
    }

    /// SI (rad, rad/s) per unit of the file.
    pub fn si_per_unit(self) -> f64 {
        match self.unit() {
            "deg" | "deg/s" => RAD_PER_DEG,
            _ => 1.0,
        }
    }

    /// The slack's typical size in SI: the margin scale of its name.
    pub fn scale_si(self) -> f64 {
        margin_scale(self.name()) * self.si_per_unit()
    }

    /// The slack's name among the NLP's parameters.
    pub fn param_name(self) -> String {
        format!("slack.{}", self.name())
    }

    /// The limit's value in the problem (in its unit), and whether it
    /// bounds its quantity from above.
    pub fn value(self, l: &Limits) -> (f64, bool) {
        let t = &l.touchdown;
        match self {
            Limit::AlphaMax => (l.alpha_deg[1], true),
            Limit::AlphaMin => (l.alpha_deg[0], false),
            Limit::MachMax => (l.mach_max, true),
            Limit::NzMax => (l.nz_max, true),
            Limit::QMax => (l.q_max_degps, true),
            Limit::GearClearance => (0.0, false),
            Limit::TouchdownVxMax => (t.vx_max_mps, true),
            Limit::TouchdownVzMin => (t.vz_range_mps[0], false),
            Limit::TouchdownVzMax => (t.vz_range_mps[1], true),
            Limit::TouchdownThetaMin => (t.theta_range_deg[0], false),
            Limit::TouchdownThetaMax => (t.theta_range_deg[1], true),
            Limit::TouchdownAlphaMin => (t.alpha_min_deg, false),
            Limit::StopDistance => (l.stop_distance_max_m, true),
            Limit::NoseContactQ => (l.nose_contact_q_max_degps, true),
        }
    }

    /// The violation of a slack `amount` (in the limit's unit): where the
    /// limit would have to be for the landing to meet it.
    pub fn violation(self, amount: f64, l: &Limits) -> Violation {
        let (value, upper) = self.value(l);
        Violation {
            limit: self.name().into(),
            amount,
            unit: self.unit().into(),
            limit_value: value,
            needed: if upper { value + amount } else { value - amount },
        }
    }

    /// True when a slack of `amount` (in the limit's unit) counts as a
    /// violation: beyond 1e-6 of the limit's typical size, the constraints'
    /// own tolerance.
    pub fn violated(self, amount: f64) -> bool {
        amount > 1e-6 * margin_scale(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_carry_their_margin_names_units_and_scales() {
        assert_eq!(Limit::StopDistance.unit(), "m");
        assert_eq!(Limit::StopDistance.scale_si(), 1000.0);
        assert_eq!(Limit::NoseContactQ.unit(), "deg/s");
        assert!((Limit::AlphaMax.scale_si() - 10f64.to_radians()).abs() < 1e-15);
        assert_eq!(Limit::NzMax.unit(), "");
        assert_eq!(Limit::MachMax.scale_si(), 1.0);
        assert_eq!(Limit::GearClearance.scale_si(), 1.0);
        let l = Limits::default();
        let v = Limit::StopDistance.violation(43.5, &l);
        assert_eq!((v.limit_value, v.needed, v.unit.as_str()), (2629.0, 2672.5, "m"));
        let v = Limit::TouchdownVzMin.violation(1.5, &l);
        assert_eq!(v.needed, -5.5, "a lower limit moves down");
        assert!(Limit::StopDistance.violated(0.01) && !Limit::StopDistance.violated(1e-4));
    }
}
