//! The landing problem's point models: what each phase contributes at one
//! collocation point (dynamics, path outputs, cost integrand), built on the
//! physics of [`crate::model::dynamics`].
//!
//! In every phase the controls are the deflection rates and enter the
//! dynamics linearly (`db' = ddb`, `de' = dde`) and the cost as
//! `w (ddb^2 + dde^2)`; they are declared as linear and quadratic terms, so
//! the jets are seeded on the states (and parameters) only.

use crate::model::dynamics::{Model, PhaseKind};
use crate::model::jet::Jet;
use crate::transcription::PointModel;
use std::sync::Arc;

/// Airborne path outputs: alpha (rad), Mach, nz, main-gear height (m).
pub const AIR_PATH: [&str; 4] = ["alpha", "mach", "nz", "gear_height"];

/// Glide or flare at one point. `z = [x, z, vx, vz, theta, q, db, de, ddb,
/// dde, gamma0]` (gamma0 only in the glide).
pub struct AirPoint {
    /// The physics.
    pub model: Arc<Model>,
    /// True in the flare.
    pub flare: bool,
    /// Gear down (drag).
    pub gear_down: bool,
    /// Rate-regularisation weight.
    pub rate_weight: f64,
    /// Flare-law weight, time constant (s), touchdown sink rate (m/s).
    pub flare_law: (f64, f64, f64),
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
}

impl AirPoint {
    /// A glide (`flare = false`) or flare point model.
    pub fn new(
        model: Arc<Model>,
        flare: bool,
        gear_down: bool,
        rate_weight: f64,
        flare_law: (f64, f64, f64),
    ) -> Self {
        AirPoint {
            model,
            flare,
            gear_down,
            rate_weight,
            flare_law,
            linear: [(6, 8, 1.0), (7, 9, 1.0)],
            quadratic: [(8, rate_weight), (9, rate_weight)],
        }
    }
}

impl PointModel for AirPoint {
    fn nx(&self) -> usize {
        8
    }
    fn nu(&self) -> usize {
        2
    }
    fn n_params(&self) -> usize {
        usize::from(!self.flare)
    }
    fn n_path(&self) -> usize {
        AIR_PATH.len()
    }
    fn jet_inputs(&self) -> &[usize] {
        if self.flare {
            &[1, 2, 3, 4, 5, 6, 7]
        } else {
            &[1, 2, 3, 4, 5, 6, 7, 10]
        }
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; 8] = std::array::from_fn(|i| z[i]);
        let r = self.model.airborne(&x, &[z[8], z[9]], self.gear_down);
        f.copy_from_slice(&r.f);
        let d = r.derived;
        path[0] = d.alpha;
        path[1] = d.mach;
        path[2] = d.nz;
        path[3] = d.gear_height;
        let rates = (z[8].sq() + z[9].sq()) * self.rate_weight;
        if self.flare {
            let (w, tau, sink) = self.flare_law;
            let vz_ref = -(d.gear_height / tau) - sink;
            (z[3] - vz_ref).sq() * w + rates
        } else {
            (d.gamma - z[10]).sq() + rates
        }
    }
}

/// Derotation at one point: `z = [x, vx, theta, q, db, de, ddb, dde]`;
/// path output: the normal load N (newtons).
pub struct DerotationPoint {
    /// The physics.
    pub model: Arc<Model>,
    /// Target pitch rate, rad/s.
    pub q0: f64,
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
}

impl DerotationPoint {
    /// The derotation point model with target rate `q0` and rate weight.
    pub fn new(model: Arc<Model>, q0: f64, rate_weight: f64) -> Self {
        DerotationPoint {
            model,
            q0,
            linear: [(4, 6, 1.0), (5, 7, 1.0)],
            quadratic: [(6, rate_weight), (7, rate_weight)],
        }
    }
}

impl PointModel for DerotationPoint {
    fn nx(&self) -> usize {
        6
    }
    fn nu(&self) -> usize {
        2
    }
    fn n_path(&self) -> usize {
        1
    }
    fn jet_inputs(&self) -> &[usize] {
        &[1, 2, 3, 4, 5]
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; 6] = std::array::from_fn(|i| z[i]);
        let r = self.model.derotation(&x, &[z[6], z[7]]);
        f.copy_from_slice(&r.f);
        path[0] = r.derived.normal_load;
        let w = self.quadratic[0].1;
        (z[3] - self.q0).sq() + (z[6].sq() + z[7].sq()) * w
    }
}

/// Braking roll at one point: `z = [x, vx, db, de, ddb, dde]`; path
/// output: the normal load N.
pub struct BrakingPoint {
    /// The physics.
    pub model: Arc<Model>,
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
}

impl BrakingPoint {
    /// The braking point model with the rate weight.
    pub fn new(model: Arc<Model>, rate_weight: f64) -> Self {
        BrakingPoint {
            model,
            linear: [(2, 4, 1.0), (3, 5, 1.0)],
            quadratic: [(4, rate_weight), (5, rate_weight)],
        }
    }
}

impl PointModel for BrakingPoint {
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        2
    }
    fn n_path(&self) -> usize {
        1
    }
    fn jet_inputs(&self) -> &[usize] {
        &[1, 2, 3]
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; 4] = std::array::from_fn(|i| z[i]);
        let r = self.model.braking(&x, &[z[4], z[5]]);
        f.copy_from_slice(&r.f);
        path[0] = r.derived.normal_load;
        (z[4].sq() + z[5].sq()) * self.quadratic[0].1
    }
}

/// The SPEC §3.4 state scales of each phase (also the verification scales).
pub fn state_scales(kind: PhaseKind) -> Vec<f64> {
    match kind {
        PhaseKind::Glide => vec![1e4, 1e4, 100.0, 100.0, 0.5, 0.1, 0.2, 0.3],
        PhaseKind::Flare => vec![1e4, 1e3, 100.0, 10.0, 0.2, 0.05, 0.2, 0.3],
        PhaseKind::Derotation => vec![1e3, 100.0, 0.1, 0.02, 0.2, 0.3],
        PhaseKind::Braking => vec![1e3, 100.0, 0.2, 0.3],
    }
}
