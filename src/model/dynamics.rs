//! Equations of motion of every phase (`docs/model.md`), written once over
//! [`Jet`]: with `Jet<0>` they are the simulator's right-hand sides, with
//! jets seeded on states and controls they give the exact Jacobians and
//! Hessians that the collocation NLP needs.
//!
//! Frames: Earth x downrange, z up; body xb forward, zb up; pitch `theta`
//! nose-up positive; moment of a force (Fxb, Fzb) applied at (rx, rz):
//! `M = rx Fzb - rz Fxb`.
//!
//! - Airborne, states `[x, z, vx, vz, theta, q, db, de]`, controls
//!   `[ddb, dde]`: `x' = vx, z' = vz, vx' = Fx/m, vz' = Fz/m - g,
//!   theta' = q, q' = M_cg/Iy, db' = ddb, de' = dde` with
//!   `Fx = -D cos(gamma) - L sin(gamma)`, `Fz = -D sin(gamma) + L cos(gamma)`,
//!   `M_cg = qbar S cbar (Cm + Cmq q cbar / (2V)) + M_transfer`.
//! - Derotation, states `[x, vx, theta, q, db, de]`, pivoting about the main
//!   gear P: `m vx' = Fx - mu_roll N` with the quasi-static normal load
//!   `N = m g - Fz` (the CG's vertical acceleration is *not* added to N),
//!   and the exact moment balance about P
//!   `(Iy + m rx^2) q' = M_cg + rx (Fz - m g) - rz Fx + m rz (vx' + rx q^2)`.
//! - Braking roll, states `[x, vx, db, de]` at `theta = 0`, `q = 0`:
//!   `m vx' = -D - mu_brake N`, `N = m g - L`.
//!
//! On the ground the aerodynamics see `gamma = 0`, `alpha = theta`,
//! `V = vx`, with density and gravity at the CG's height `runway + rz`.

use super::aero::{Aero, AeroFactors, Condition, Edges};
use super::atmosphere::{air, air_offset, gravity};
use super::jet::Jet;
use super::vehicle::{SurfaceLimits, Vehicle, VehicleJets};
use serde::{Deserialize, Serialize};

/// Airborne state count.
pub const AIR_NX: usize = 8;
/// Derotation state count.
pub const DEROT_NX: usize = 6;
/// Braking state count.
pub const BRAKE_NX: usize = 4;
/// Control count of every phase (deflection rates).
pub const NU: usize = 2;

/// Airborne state indices.
pub mod air_ix {
    /// Downrange, m.
    pub const X: usize = 0;
    /// Altitude of the CG above mean sea level, m.
    pub const Z: usize = 1;
    /// Horizontal velocity, m/s.
    pub const VX: usize = 2;
    /// Vertical velocity, m/s.
    pub const VZ: usize = 3;
    /// Pitch attitude, rad.
    pub const THETA: usize = 4;
    /// Pitch rate, rad/s.
    pub const Q: usize = 5;
    /// Body flap, rad.
    pub const DB: usize = 6;
    /// Elevon, rad.
    pub const DE: usize = 7;
}

/// Derotation state indices: `[x, vx, theta, q, db, de]`.
pub mod derot_ix {
    /// Runway distance of the CG from the touchdown point, m.
    pub const X: usize = 0;
    /// Horizontal velocity of the CG, m/s.
    pub const VX: usize = 1;
    /// Pitch attitude, rad.
    pub const THETA: usize = 2;
    /// Pitch rate, rad/s.
    pub const Q: usize = 3;
    /// Body flap, rad.
    pub const DB: usize = 4;
    /// Elevon, rad.
    pub const DE: usize = 5;
}

/// Braking state indices: `[x, vx, db, de]`.
pub mod brake_ix {
    /// Runway distance of the CG from the touchdown point, m.
    pub const X: usize = 0;
    /// Horizontal velocity, m/s.
    pub const VX: usize = 1;
    /// Body flap, rad.
    pub const DB: usize = 2;
    /// Elevon, rad.
    pub const DE: usize = 3;
}

/// Control indices of every phase: the deflection rates.
pub mod u_ix {
    /// Body-flap rate, rad/s.
    pub const DDB: usize = 0;
    /// Elevon rate, rad/s.
    pub const DDE: usize = 1;
}

/// The environment: runway and optional effects.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Environment {
    /// Runway elevation above mean sea level, m (Santa Maria: 94).
    pub runway_elevation_m: f64,
    /// Apply the database's ground-effect increments (h/b of the main gear).
    pub ground_effect: bool,
    /// Wind along the runway axis (calm by default, and then not written).
    #[serde(skip_serializing_if = "Wind::is_calm")]
    pub wind: Wind,
    /// The air's temperature above the ISA's at every altitude, K, at the
    /// ISA's pressure (0 by default, and then not written).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub temperature_offset_k: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            runway_elevation_m: 94.0,
            ground_effect: false,
            wind: Wind::default(),
            temperature_offset_k: 0.0,
        }
    }
}

/// Wind along the runway axis (`docs/model.md`, "Wind"): the air moves
/// at `-headwind(h)` along x, `h` the CG's height above the runway.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Wind {
    /// Headwind component at the reference height, m/s (negative: a
    /// tailwind); at every height without `shear`.
    pub headwind_mps: f64,
    /// How the wind falls off towards the ground.
    pub shear: Option<Shear>,
}

/// A boundary-layer wind profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shear {
    /// The profile's form.
    pub profile: ShearProfile,
    /// Height above the runway where the wind is `headwind_mps`, m.
    #[serde(default = "Shear::default_reference")]
    pub reference_height_m: f64,
    /// Log profile: roughness length, m.
    #[serde(default = "Shear::default_roughness")]
    pub roughness_m: f64,
    /// Power law: exponent.
    #[serde(default = "Shear::default_exponent")]
    pub exponent: f64,
}

/// The form of a [`Shear`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShearProfile {
    /// `W(h) = W_ref ln(h / z0) / ln(h_ref / z0)`.
    Log,
    /// `W(h) = W_ref (h / h_ref)^p`.
    Power,
}

impl Shear {
    /// The meteorological standard height of surface wind, 10 m.
    fn default_reference() -> f64 {
        10.0
    }
    /// Roughness of open flat terrain with low grass, 0.03 m.
    fn default_roughness() -> f64 {
        0.03
    }
    /// The 1/7 power law of a neutral boundary layer over open terrain.
    fn default_exponent() -> f64 {
        1.0 / 7.0
    }
}

/// Heights are floored smoothly, `h_eff = sqrt(h^2 + H_FLOOR^2)` (the
/// reference height too), so that a shear profile and its derivatives stay
/// finite at and below the runway, where NLP iterates can go; above 10 m
/// it changes `h` by under 0.5 %.
pub const H_FLOOR_M: f64 = 1.0;

impl Wind {
    /// No wind at any height.
    pub fn is_calm(&self) -> bool {
        self.headwind_mps == 0.0
    }

    /// The headwind at CG height `h` above the runway, m/s.
    pub fn headwind<const N: usize>(&self, h: Jet<N>) -> Jet<N> {
        let w = self.headwind_mps;
        match self.shear {
            None => Jet::constant(w),
            Some(s) => {
                // The reference height floored the same way, so that the
                // wind there is exactly `headwind_mps`.
                let h = (h.sq() + H_FLOOR_M * H_FLOOR_M).sqrt();
                let h_ref = s.reference_height_m.hypot(H_FLOOR_M);
                match s.profile {
                    ShearProfile::Log => (h / s.roughness_m).ln() * (w / (h_ref / s.roughness_m).ln()),
                    ShearProfile::Power => (h / h_ref).powf(s.exponent) * w,
                }
            }
        }
    }
}

impl Environment {
    /// The along-runway component of the air-relative velocity of a
    /// vehicle moving at ground speed `vx` with its CG at altitude `z`.
    /// Exactly `vx` in calm air.
    pub fn air_vx<const N: usize>(&self, vx: Jet<N>, z: Jet<N>) -> Jet<N> {
        if self.wind.is_calm() {
            vx
        } else {
            vx + self.wind.headwind(z - self.runway_elevation_m)
        }
    }
}

/// Vehicle, aerodynamics and environment: everything the equations need.
#[derive(Debug, Clone)]
pub struct Model {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Its aerodynamics.
    pub aero: Aero,
    /// The environment.
    pub env: Environment,
    /// The landing gear's drag increment (the database's `dCD_gear_down`)
    /// in derotation and braking, where the gear is down (the problem's
    /// `landing.gear_drag`; see docs/model.md).
    pub gear_drag: bool,
    /// The control surfaces' travel and rate limits.
    pub surfaces: SurfaceLimits,
    /// Uncertainty of the aerodynamics (a dispersed world's; `None`: the
    /// database as it is).
    pub uncertainty: Option<AeroFactors>,
    /// The turbulence's gust at this instant (a flown world's; calm in
    /// every NLP).
    pub gust: Gust,
}

/// A turbulent gust: the air's velocity beyond the steady wind, m/s, along
/// the runway (`u`, positive against the flight: a headwind gust) and up
/// (`w`, positive up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gust {
    /// Along the runway, towards the vehicle (adds airspeed), m/s.
    pub u: f64,
    /// Up, m/s.
    pub w: f64,
}

impl Gust {
    /// No gust.
    pub const CALM: Gust = Gust { u: 0.0, w: 0.0 };
}

/// The four phases and their equations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseKind {
    /// Airborne, on the glide slope.
    Glide,
    /// Airborne, flaring to touchdown.
    Flare,
    /// Main gear on the runway, nose up.
    Derotation,
    /// All gear down, braking.
    Braking,
}

/// How a state is written in files: name with unit, and the factor from SI.
pub type Named = (&'static str, f64);

use super::DEG_PER_RAD;

impl PhaseKind {
    /// The descent's phases, in flight order.
    pub const DESCENT: [PhaseKind; 2] = [PhaseKind::Glide, PhaseKind::Flare];
    /// The landing's phases, in order.
    pub const LANDING: [PhaseKind; 2] = [PhaseKind::Derotation, PhaseKind::Braking];
    /// Every phase of a flight, glide to stop.
    pub const ALL: [PhaseKind; 4] =
        [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking];

    /// Phase name in files.
    pub fn name(self) -> &'static str {
        match self {
            PhaseKind::Glide => "glide",
            PhaseKind::Flare => "flare",
            PhaseKind::Derotation => "derotation",
            PhaseKind::Braking => "braking",
        }
    }

    /// Number of states.
    pub fn nx(self) -> usize {
        match self {
            PhaseKind::Glide | PhaseKind::Flare => AIR_NX,
            PhaseKind::Derotation => DEROT_NX,
            PhaseKind::Braking => BRAKE_NX,
        }
    }

    /// True for glide and flare.
    pub fn airborne(self) -> bool {
        matches!(self, PhaseKind::Glide | PhaseKind::Flare)
    }

    /// State names (with units) and factors from SI.
    pub fn states(self) -> &'static [Named] {
        const AIR: [Named; 8] = [
            ("x_m", 1.0),
            ("z_m", 1.0),
            ("vx_mps", 1.0),
            ("vz_mps", 1.0),
            ("theta_deg", DEG_PER_RAD),
            ("q_degps", DEG_PER_RAD),
            ("bodyflap_deg", DEG_PER_RAD),
            ("elevon_deg", DEG_PER_RAD),
        ];
        const DEROT: [Named; 6] = [
            ("x_m", 1.0),
            ("vx_mps", 1.0),
            ("theta_deg", DEG_PER_RAD),
            ("q_degps", DEG_PER_RAD),
            ("bodyflap_deg", DEG_PER_RAD),
            ("elevon_deg", DEG_PER_RAD),
        ];
        const BRAKE: [Named; 4] =
            [("x_m", 1.0), ("vx_mps", 1.0), ("bodyflap_deg", DEG_PER_RAD), ("elevon_deg", DEG_PER_RAD)];
        match self {
            PhaseKind::Glide | PhaseKind::Flare => &AIR,
            PhaseKind::Derotation => &DEROT,
            PhaseKind::Braking => &BRAKE,
        }
    }

    /// Control names (with units) and factors from SI.
    pub fn controls(self) -> &'static [Named] {
        &[("bodyflap_rate_degps", DEG_PER_RAD), ("elevon_rate_degps", DEG_PER_RAD)]
    }
}

impl Model {
    /// Plain-number right-hand side and derived quantities of any phase.
    pub fn rhs(&self, kind: PhaseKind, x: &[f64], u: &[f64], gear_down: bool) -> (Vec<f64>, Derived<0>) {
        let j = |v: &[f64], i: usize| Jet::<0>::constant(v[i]);
        let uj = [j(u, 0), j(u, 1)];
        match kind {
            PhaseKind::Glide | PhaseKind::Flare => {
                let r = self.airborne(&std::array::from_fn(|i| j(x, i)), &uj, gear_down);
                (r.f.iter().map(|v| v.v).collect(), r.derived)
            }
            PhaseKind::Derotation => {
                let r = self.derotation(&std::array::from_fn(|i| j(x, i)), &uj);
                (r.f.iter().map(|v| v.v).collect(), r.derived)
            }
            PhaseKind::Braking => {
                let r = self.braking(&std::array::from_fn(|i| j(x, i)), &uj);
                (r.f.iter().map(|v| v.v).collect(), r.derived)
            }
        }
    }
}

/// Quantities derived along a trajectory (all phases).
#[derive(Debug, Clone, Copy)]
pub struct Derived<const N: usize> {
    /// Angle of attack, rad.
    pub alpha: Jet<N>,
    /// Flight-path angle, rad.
    pub gamma: Jet<N>,
    /// Airspeed, m/s.
    pub airspeed: Jet<N>,
    /// Mach number.
    pub mach: Jet<N>,
    /// Dynamic pressure, Pa.
    pub qbar: Jet<N>,
    /// Lift (with XLD), N.
    pub lift: Jet<N>,
    /// Drag, N.
    pub drag: Jet<N>,
    /// Load factor normal to the flight path, `L / (m g)`.
    pub nz: Jet<N>,
    /// Body-axis load factor, aerodynamic force along zb over weight.
    pub nz_body: Jet<N>,
    /// Main-gear height above the runway, m (0 on the ground).
    pub gear_height: Jet<N>,
    /// Normal load on the gear, N (0 airborne).
    pub normal_load: Jet<N>,
    /// Table edges passed.
    pub edges: Edges,
    /// How far outside the aerodynamic data the point reached (fraction of
    /// an axis' span; 0 inside).
    pub excursion: f64,
}

impl<const N: usize> Derived<N> {
    /// Lift over drag.
    pub fn lift_over_drag(&self) -> f64 {
        self.lift.v / self.drag.v
    }
}

/// What a phase's right-hand side returns.
#[derive(Debug, Clone, Copy)]
pub struct Rhs<const N: usize, const NX: usize> {
    /// State derivatives.
    pub f: [Jet<N>; NX],
    /// Derived quantities.
    pub derived: Derived<N>,
}

/// The flight condition the aerodynamics see: the CG's altitude, the
/// airspeed and the air-relative path's direction (`cos`, `sin` of its
/// angle), the angle of attack, the attitude and pitch rate, the
/// deflections, the main gear's height and whether it is down.
#[derive(Clone, Copy)]
struct AeroState<const N: usize> {
    z: Jet<N>,
    airspeed: Jet<N>,
    cos_g: Jet<N>,
    sin_g: Jet<N>,
    alpha: Jet<N>,
    theta: Jet<N>,
    q: Jet<N>,
    db: Jet<N>,
    de: Jet<N>,
    gear_height: Jet<N>,
    gear_down: bool,
}

impl<const N: usize> AeroState<N> {
    /// On the runway: the air moves along it (`gamma = 0`), so the angle of
    /// attack is the pitch, and the gear is on the ground.
    fn on_ground(
        z: Jet<N>,
        airspeed: Jet<N>,
        theta: Jet<N>,
        q: Jet<N>,
        db: Jet<N>,
        de: Jet<N>,
        gear_down: bool,
    ) -> Self {
        let (one, zero) = (Jet::constant(1.0), Jet::constant(0.0));
        AeroState {
            z,
            airspeed,
            cos_g: one,
            sin_g: zero,
            alpha: theta,
            theta,
            q,
            db,
            de,
            gear_height: zero,
            gear_down,
        }
    }
}

/// Forces and moment of the aerodynamics at one condition.
struct AeroForces<const N: usize> {
    fx: Jet<N>,
    fz: Jet<N>,
    m_cg: Jet<N>,
    lift: Jet<N>,
    drag: Jet<N>,
    fzb: Jet<N>,
    mach: Jet<N>,
    qbar: Jet<N>,
    edges: Edges,
    excursion: f64,
}

impl<const N: usize> AeroForces<N> {
    /// Derived quantities on the runway (gamma 0, alpha = theta, `va` the
    /// airspeed).
    fn on_ground(&self, theta: Jet<N>, va: Jet<N>, weight: Jet<N>, normal: Jet<N>) -> Derived<N> {
        let zero = Jet::constant(0.0);
        Derived {
            alpha: theta,
            gamma: zero,
            airspeed: va,
            mach: self.mach,
            qbar: self.qbar,
            lift: self.lift,
            drag: self.drag,
            nz: self.lift / weight,
            nz_body: self.fzb / weight,
            gear_height: zero,
            normal_load: normal,
            edges: self.edges,
            excursion: self.excursion,
        }
    }
}

impl Model {
    /// Height of the CG above the main-gear contact point, `rz(theta)`, and
    /// the forward distance of the CG from it, `rx(theta)` (Earth frame).
    pub fn gear_arm<const N: usize>(&self, theta: Jet<N>) -> (Jet<N>, Jet<N>) {
        self.gear_arm_of(&self.vehicle.jets(), theta)
    }

    /// [`Model::gear_arm`] of the vehicle `veh`.
    pub fn gear_arm_of<const N: usize>(&self, veh: &VehicleJets<N>, theta: Jet<N>) -> (Jet<N>, Jet<N>) {
        let [lx, lz] = veh.main_gear;
        let (s, c) = (theta.sin(), theta.cos());
        let rx = c * (-lx) + s * lz;
        let rz = s * (-lx) - c * lz;
        (rx, rz)
    }

    /// Main-gear height above the runway for CG altitude `z`.
    pub fn gear_height<const N: usize>(&self, z: Jet<N>, theta: Jet<N>) -> Jet<N> {
        self.gear_height_of(&self.vehicle.jets(), z, theta)
    }

    /// [`Model::gear_height`] of the vehicle `veh`.
    pub fn gear_height_of<const N: usize>(&self, veh: &VehicleJets<N>, z: Jet<N>, theta: Jet<N>) -> Jet<N> {
        z - self.gear_arm_of(veh, theta).1 - self.env.runway_elevation_m
    }

    /// Aerodynamic forces (Earth frame) and moment about the CG in the
    /// flight condition `s`.
    fn aero_forces<const N: usize>(&self, veh: &VehicleJets<N>, s: &AeroState<N>) -> AeroForces<N> {
        let AeroState { z, airspeed: v, cos_g, sin_g, alpha, theta, q, db, de, gear_height, gear_down } = *s;
        let atm = air_offset(z, self.env.temperature_offset_k);
        let qbar = atm.rho * v.sq() * 0.5;
        let mach = v / atm.sound_speed;
        let h_over_b = self.env.ground_effect.then(|| gear_height / veh.span);
        let c = self.aero.coefficients_with(
            &Condition { mach, alpha, elevon: de, bodyflap: db, h_over_b, gear_down },
            self.uncertainty.as_ref(),
        );
        let qs = qbar * veh.wing_area;
        let lift = qs * c.cl * veh.xld;
        let drag = qs * c.cd;
        let fx = -(drag * cos_g) - lift * sin_g;
        let fz = lift * cos_g - drag * sin_g;
        let (st, ct) = (theta.sin(), theta.cos());
        let fxb = fx * ct + fz * st;
        let fzb = fz * ct - fx * st;
        let [rx, rz] = veh.mrp;
        let transfer = fzb * rx - fxb * rz;
        let damping = c.cmq * q * (veh.cbar * 0.5) / v;
        let m_cg = qs * veh.cbar * (c.cm + damping) + transfer;
        AeroForces { fx, fz, m_cg, lift, drag, fzb, mach, qbar, edges: c.edges, excursion: c.excursion }
    }

    /// Airborne right-hand side (glide and flare).
    pub fn airborne<const N: usize>(
        &self,
        x: &[Jet<N>; AIR_NX],
        u: &[Jet<N>; NU],
        gear_down: bool,
    ) -> Rhs<N, AIR_NX> {
        self.airborne_of(&self.vehicle.jets(), x, u, gear_down)
    }

    /// [`Model::airborne`] of the vehicle `veh`.
    pub fn airborne_of<const N: usize>(
        &self,
        veh: &VehicleJets<N>,
        x: &[Jet<N>; AIR_NX],
        u: &[Jet<N>; NU],
        gear_down: bool,
    ) -> Rhs<N, AIR_NX> {
        let [_, z, vx, vz, theta, q, db, de] = *x;
        // The aerodynamics see the air-relative velocity, the kinematics
        // the inertial one; gamma (the glide slope) is the inertial path.
        let (ax, az) = if self.gust == Gust::CALM {
            (self.env.air_vx(vx, z), vz)
        } else {
            (self.env.air_vx(vx, z) + self.gust.u, vz - self.gust.w)
        };
        let v = (ax.sq() + az.sq()).sqrt();
        let gamma_air = az.atan2(&ax);
        let calm = self.env.wind.is_calm() && self.gust == Gust::CALM;
        let gamma = if calm { gamma_air } else { vz.atan2(&vx) };
        let alpha = theta - gamma_air;
        let (cos_g, sin_g) = (ax / v, az / v);
        let gear_height = self.gear_height_of(veh, z, theta);
        let s = AeroState { z, airspeed: v, cos_g, sin_g, alpha, theta, q, db, de, gear_height, gear_down };
        let a = self.aero_forces(veh, &s);
        let g = gravity(z);
        let m = veh.mass;
        let weight = g * m;
        let f = [vx, vz, a.fx / m, a.fz / m - g, q, a.m_cg / veh.iy, u[0], u[1]];
        let derived = Derived {
            alpha,
            gamma,
            airspeed: v,
            mach: a.mach,
            qbar: a.qbar,
            lift: a.lift,
            drag: a.drag,
            nz: a.lift / weight,
            nz_body: a.fzb / weight,
            gear_height,
            normal_load: Jet::constant(0.0),
            edges: a.edges,
            excursion: a.excursion,
        };
        Rhs { f, derived }
    }

    /// Derotation right-hand side: main gear on the runway, nose up.
    pub fn derotation<const N: usize>(&self, x: &[Jet<N>; DEROT_NX], u: &[Jet<N>; NU]) -> Rhs<N, DEROT_NX> {
        self.derotation_of(&self.vehicle.jets(), x, u)
    }

    /// [`Model::derotation`] of the vehicle `veh`.
    pub fn derotation_of<const N: usize>(
        &self,
        veh: &VehicleJets<N>,
        x: &[Jet<N>; DEROT_NX],
        u: &[Jet<N>; NU],
    ) -> Rhs<N, DEROT_NX> {
        let [_, vx, theta, q, db, de] = *x;
        let (rx, rz) = self.gear_arm_of(veh, theta);
        let z = rz + self.env.runway_elevation_m;
        let va = self.env.air_vx(vx, z) + self.gust.u;
        let s = AeroState::on_ground(z, va, theta, q, db, de, self.gear_drag);
        let a = self.aero_forces(veh, &s);
        let g = gravity(z);
        let m = veh.mass;
        let weight = g * m;
        let normal = weight - a.fz;
        let vx_dot = (a.fx - normal * veh.mu_roll) / m;
        let inertia = rx.sq() * m + veh.iy;
        let q_dot = (a.m_cg + rx * (a.fz - weight) - rz * a.fx + rz * (vx_dot + rx * q.sq()) * m) / inertia;
        Rhs { f: [vx, vx_dot, q, q_dot, u[0], u[1]], derived: a.on_ground(theta, va, weight, normal) }
    }

    /// Braking-roll right-hand side: all gear down at `theta = 0`.
    pub fn braking<const N: usize>(&self, x: &[Jet<N>; BRAKE_NX], u: &[Jet<N>; NU]) -> Rhs<N, BRAKE_NX> {
        self.braking_of(&self.vehicle.jets(), x, u)
    }

    /// [`Model::braking`] of the vehicle `veh`.
    pub fn braking_of<const N: usize>(
        &self,
        veh: &VehicleJets<N>,
        x: &[Jet<N>; BRAKE_NX],
        u: &[Jet<N>; NU],
    ) -> Rhs<N, BRAKE_NX> {
        let [_, vx, db, de] = *x;
        let zero = Jet::constant(0.0);
        let (_, rz) = self.gear_arm_of(veh, zero);
        let z = rz + self.env.runway_elevation_m;
        let va = self.env.air_vx(vx, z) + self.gust.u;
        let s = AeroState::on_ground(z, va, zero, zero, db, de, self.gear_drag);
        let a = self.aero_forces(veh, &s);
        let g = gravity(z);
        let m = veh.mass;
        let weight = g * m;
        let normal = weight - a.lift;
        let vx_dot = (-a.drag - normal * veh.mu_brake) / m;
        Rhs { f: [vx, vx_dot, u[0], u[1]], derived: a.on_ground(zero, va, weight, normal) }
    }

    /// The derotation state right after main-gear contact: runway `x = 0`,
    /// `vx`, pitch and deflections continuous, the pitch rate through the
    /// impact map ([`Model::impact`]). The pitch is held at 1e-6 rad or more
    /// so that a touchdown at zero pitch still starts a derotation (its
    /// nose-contact event is a falling crossing of zero).
    pub fn after_impact(&self, td: &[f64; AIR_NX]) -> [f64; DEROT_NX] {
        use air_ix as a;
        let (qp, _) =
            self.impact(Jet::<0>::constant(td[a::THETA]), Jet::constant(td[a::Q]), Jet::constant(td[a::VZ]));
        [0.0, td[a::VX], td[a::THETA].max(1e-6), qp.v, td[a::DB], td[a::DE]]
    }

    /// The main-gear impact map (`docs/model.md`): from the pre-impact pitch,
    /// pitch rate and sink rate to the post-impact pitch rate and CG
    /// vertical velocity, conserving angular momentum about the gear.
    pub fn impact<const N: usize>(&self, theta: Jet<N>, q: Jet<N>, vz: Jet<N>) -> (Jet<N>, Jet<N>) {
        self.impact_of(&self.vehicle.jets(), theta, q, vz)
    }

    /// [`Model::impact`] of the vehicle `veh`.
    pub fn impact_of<const N: usize>(
        &self,
        veh: &VehicleJets<N>,
        theta: Jet<N>,
        q: Jet<N>,
        vz: Jet<N>,
    ) -> (Jet<N>, Jet<N>) {
        let (rx, _) = self.gear_arm_of(veh, theta);
        let (m, iy) = (veh.mass, veh.iy);
        let q_plus = (q * iy + rx * vz * m) / (rx.sq() * m + iy);
        (q_plus, rx * q_plus)
    }

    /// Elevon (rad) that trims the pitch moment about the CG at `q = 0` for
    /// a given Mach, angle of attack (rad), body flap (rad) and altitude,
    /// within the database's elevon coverage; `None` when no deflection in
    /// `[lo, hi]` trims.
    pub fn trim_elevon(&self, mach: f64, alpha: f64, bodyflap: f64, z: f64, lo: f64, hi: f64) -> Option<f64> {
        let a = air(Jet::<0>::constant(z));
        let v = mach * a.sound_speed.v;
        let moment = |de: f64| {
            let x = [
                Jet::<1>::constant(0.0),
                Jet::constant(z),
                Jet::constant(v),
                Jet::constant(0.0),
                Jet::constant(alpha),
                Jet::constant(0.0),
                Jet::constant(bodyflap),
                Jet::variable(de, 0),
            ];
            self.airborne(&x, &[Jet::constant(0.0); 2], false).f[air_ix::Q]
        };
        let (flo, fhi) = (moment(lo).v, moment(hi).v);
        // No bracket, or no moment at all (zero airspeed, a non-finite
        // condition): no trim in the range.
        if !(flo.is_finite() && fhi.is_finite()) || flo == 0.0 || fhi == 0.0 || flo.signum() == fhi.signum() {
            return None;
        }
        // Safeguarded Newton on the bracket [lo, hi].
        let (mut a_, mut b_) = (lo, hi);
        let mut de = 0.5 * (lo + hi);
        for _ in 0..60 {
            let m = moment(de);
            if m.v.abs() < 1e-14 {
                break;
            }
            if m.v.signum() == flo.signum() {
                a_ = de;
            } else {
                b_ = de;
            }
            let newton = de - m.v / m.g[0];
            de = if newton > a_.min(b_) && newton < a_.max(b_) { newton } else { 0.5 * (a_ + b_) };
            if (b_ - a_).abs() < 1e-12 {
                break;
            }
        }
        Some(de)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::aero::Tables;

    pub(crate) fn shuttle() -> Model {
        let tables = Tables::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/aero/shuttle_subsonic.json"
        )))
        .unwrap();
        let vehicle = crate::model::vehicle::VehicleSpec::default().resolve(&tables.vehicle).unwrap();
        let s = |range_deg, rate_degps| crate::model::vehicle::Surface { range_deg, rate_degps };
        Model {
            vehicle,
            aero: Aero::Tables(Box::new(tables)),
            env: Environment::default(),
            gear_drag: true,
            surfaces: SurfaceLimits { elevon: s([-40.0, 20.0], 15.0), bodyflap: s([-11.7, 22.5], 4.5) },
            uncertainty: None,
            gust: Gust::CALM,
        }
    }

    /// A gust is air moving: a headwind gust `u` gives every acceleration
    /// of calm air at ground speed `vx + u`, an updraft `w` those of calm
    /// air at sink rate `vz - w`, while the position moves with the ground
    /// velocity.
    #[test]
    fn a_gust_is_calm_air_at_the_air_relative_velocity() {
        let calm = shuttle();
        let d = 1f64.to_radians();
        let x = [1000.0, 600.0, 150.0, -30.0, -5.0 * d, 0.01, 2.0 * d, -d];
        let u = [0.01, -0.02];
        let (gu, gw) = (4.0, -2.5);
        let mut gusty = calm.clone();
        gusty.gust = Gust { u: gu, w: gw };
        let (f, _) = gusty.rhs(PhaseKind::Glide, &x, &u, false);
        let mut shifted = x;
        shifted[air_ix::VX] += gu;
        shifted[air_ix::VZ] -= gw;
        let (g, _) = calm.rhs(PhaseKind::Glide, &shifted, &u, false);
        for i in [air_ix::VX, air_ix::VZ, air_ix::THETA, air_ix::Q] {
            assert!((f[i] - g[i]).abs() <= 1e-12 * (1.0 + g[i].abs()), "{i}: {} vs {}", f[i], g[i]);
        }
        assert_eq!((f[air_ix::X], f[air_ix::Z]), (x[air_ix::VX], x[air_ix::VZ]));
    }

    /// Forces depend only on the air-relative velocity (Galilean
    /// invariance): with a steady headwind `W` every acceleration at ground
    /// speed `vx` is that of calm air at `vx + W`, in the air and on the
    /// runway, while the position still moves with the ground speed.
    #[test]
    fn a_steady_wind_is_calm_air_at_the_air_relative_velocity() {
        let calm = shuttle();
        for w in [12.0, -7.5] {
            let mut windy = shuttle();
            windy.env.wind.headwind_mps = w;
            let c = Jet::<0>::constant;
            let x = [0.0, 2000.0, 120.0, -15.0, 0.18, 0.01, 0.05, -0.02].map(c);
            let u = [0.01, -0.02].map(c);
            let mut shifted = x;
            shifted[air_ix::VX] = c(120.0 + w);
            let (a, b) = (windy.airborne(&x, &u, false), calm.airborne(&shifted, &u, false));
            assert_eq!(a.f[air_ix::X].v, 120.0, "the position moves with the ground speed");
            for i in [air_ix::VX, air_ix::VZ, air_ix::Q] {
                assert!((a.f[i].v - b.f[i].v).abs() <= 1e-12 * b.f[i].v.abs().max(1.0), "W {w}, state {i}");
            }
            assert!((a.derived.airspeed.v - b.derived.airspeed.v).abs() < 1e-12);
            assert!((a.derived.alpha.v - b.derived.alpha.v).abs() < 1e-15);
            // To second order: every state seeded, the jets agree entry by
            // entry (d(vx + W)/d vx = 1), so the wind's exact Hessian is
            // calm air's.
            let seeded: [Jet<8>; 8] = std::array::from_fn(|i| Jet::variable(x[i].v, i));
            let mut moved = seeded;
            moved[air_ix::VX] = seeded[air_ix::VX] + w;
            let uj = [0.01, -0.02].map(Jet::<8>::constant);
            let (a, b) = (windy.airborne(&seeded, &uj, false), calm.airborne(&moved, &uj, false));
            for i in [air_ix::VX, air_ix::VZ, air_ix::Q] {
                let tol = 1e-11 * (1.0 + b.f[i].h.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())));
                for r in 0..8 {
                    assert!((a.f[i].g[r] - b.f[i].g[r]).abs() <= tol, "W {w}, d f{i} / d x{r}");
                    for c in 0..8 {
                        assert!((a.f[i].h[r][c] - b.f[i].h[r][c]).abs() <= tol, "W {w}, f{i} x{r} x{c}");
                    }
                }
            }
            // The glide slope stays the inertial path.
            assert!((a.derived.gamma.v - (-15.0f64).atan2(120.0)).abs() < 1e-15);
            let xd = [0.0, 80.0, 0.1, -0.02, 0.05, -0.02].map(c);
            let mut xs = xd;
            xs[derot_ix::VX] = c(80.0 + w);
            let (a, b) = (windy.derotation(&xd, &u), calm.derotation(&xs, &u));
            for i in [derot_ix::VX, derot_ix::Q] {
                assert!(
                    (a.f[i].v - b.f[i].v).abs() <= 1e-12 * b.f[i].v.abs().max(1.0),
                    "W {w}, derotation {i}"
                );
            }
            let xb = [0.0, 60.0, 0.05, -0.02].map(c);
            let mut xs = xb;
            xs[1] = c(60.0 + w);
            let (a, b) = (windy.braking(&xb, &u), calm.braking(&xs, &u));
            assert!((a.f[1].v - b.f[1].v).abs() <= 1e-12 * b.f[1].v.abs(), "W {w}, braking");
            assert_eq!(a.f[0].v, 60.0);
        }
    }

    /// The shear profiles against their formulas at heights well above the
    /// floor (where it moves the height by under 0.5 %), exact at the
    /// reference height, and their jets against central differences.
    #[test]
    fn shear_profiles_follow_their_laws_with_exact_derivatives() {
        let log =
            Shear { profile: ShearProfile::Log, reference_height_m: 10.0, roughness_m: 0.03, exponent: 0.0 };
        let power = Shear { profile: ShearProfile::Power, exponent: 1.0 / 7.0, ..log };
        for (shear, law) in [
            (
                log,
                Box::new(|h: f64| 8.0 * (h / 0.03).ln() / (10.0f64 / 0.03).ln()) as Box<dyn Fn(f64) -> f64>,
            ),
            (power, Box::new(|h: f64| 8.0 * (h / 10.0).powf(1.0 / 7.0))),
        ] {
            let wind = Wind { headwind_mps: 8.0, shear: Some(shear) };
            assert!((wind.headwind(Jet::<0>::constant(10.0)).v - 8.0).abs() < 1e-12);
            for h in [20.0, 100.0, 600.0] {
                let got = wind.headwind(Jet::<0>::constant(h)).v;
                assert!(
                    (got - law(h)).abs() < 5e-3 * law(h),
                    "{:?} at {h} m: {got} vs {}",
                    shear.profile,
                    law(h)
                );
            }
            for h in [-3.0, 0.0, 2.5, 40.0] {
                let j = wind.headwind(Jet::<1>::variable(h, 0));
                let f = |x: f64| wind.headwind(Jet::<0>::constant(x)).v;
                let e = 1e-4;
                let d1 = (f(h + e) - f(h - e)) / (2.0 * e);
                let d2 = (f(h + e) - 2.0 * f(h) + f(h - e)) / (e * e);
                assert!(j.v.is_finite() && (j.g[0] - d1).abs() < 1e-6, "{:?} at {h} m", shear.profile);
                assert!((j.h[0][0] - d2).abs() < 1e-4 * d2.abs().max(1.0), "{:?} at {h} m", shear.profile);
            }
        }
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    pub(crate) struct Lcg(pub u64);
    impl Lcg {
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// Checks every output's gradient and Hessian against central
    /// differences of the plain evaluation.
    fn check_fd<const N: usize>(point: [f64; N], f: &dyn Fn(&[Jet<N>; N]) -> Vec<Jet<N>>, what: &str) {
        let jets = f(&Jet::seed(&point));
        for i in 0..N {
            let h = 1e-6 * point[i].abs().max(1.0);
            let (mut p, mut m) = (point, point);
            p[i] += h;
            m[i] -= h;
            let (fp, fm) = (f(&Jet::seed(&p)), f(&Jet::seed(&m)));
            for (k, jet) in jets.iter().enumerate() {
                let fd = (fp[k].v - fm[k].v) / (2.0 * h);
                let tol = 1e-6 * (jet.g[i].abs() + jet.v.abs() * 1e-3 + 1e-9);
                assert!(
                    (jet.g[i] - fd).abs() <= tol,
                    "{what}: d out{k}/d in{i} = {} vs fd {fd} at {point:?}",
                    jet.g[i]
                );
                for j in 0..N {
                    let fd2 = (fp[k].g[j] - fm[k].g[j]) / (2.0 * h);
                    let tol = 1e-5 * (jet.h[i][j].abs() + jet.g[j].abs() * 1e-2 + 1e-9);
                    assert!(
                        (jet.h[i][j] - fd2).abs() <= tol,
                        "{what}: d2 out{k}/d in{i} d in{j} = {} vs fd {fd2} at {point:?}",
                        jet.h[i][j]
                    );
                }
            }
        }
    }

    fn airborne_outputs(model: &Model, v: &[Jet<10>; 10]) -> Vec<Jet<10>> {
        let x: [Jet<10>; 8] = std::array::from_fn(|i| v[i]);
        let r = model.airborne(&x, &[v[8], v[9]], false);
        let d = r.derived;
        let mut out = r.f.to_vec();
        out.extend([d.alpha, d.gamma, d.mach, d.qbar, d.nz, d.nz_body, d.gear_height]);
        out
    }

    #[test]
    fn there_is_no_trim_without_airspeed() {
        let m = shuttle();
        let (lo, hi) = (-40f64.to_radians(), 25f64.to_radians());
        // No moment at all at Mach 0: the elevon bound is no trim.
        assert_eq!(m.trim_elevon(0.0, 0.1, 0.0, 5000.0, lo, hi), None);
        assert!(m.trim_elevon(0.5, 0.1, 0.0, 5000.0, lo, hi).is_some_and(|d| d > lo && d < hi));
    }

    #[test]
    fn airborne_derivatives_match_central_differences_across_the_envelope() {
        let mut model = shuttle();
        let mut rng = Lcg(7);
        for k in 0..40 {
            model.env.ground_effect = k % 2 == 1;
            let z = rng.range(200.0, 16_000.0);
            let v = rng.range(90.0, 260.0);
            let gamma = rng.range(-0.9, 0.1);
            let alpha = rng.range(-0.15, 0.42);
            let p = [
                rng.range(0.0, 5e4),
                z,
                v * gamma.cos(),
                v * gamma.sin(),
                alpha + gamma,
                rng.range(-0.15, 0.15),
                rng.range(-0.18, 0.35),
                rng.range(-0.6, 0.3),
                rng.range(-0.07, 0.07),
                rng.range(-0.2, 0.2),
            ];
            check_fd(p, &|v| airborne_outputs(&model, v), "airborne");
        }
    }

    #[test]
    fn airborne_derivatives_match_central_differences_across_the_table_edges() {
        let mut model = shuttle();
        let rad = |d: f64| d.to_radians();
        let a5000 = crate::model::atmosphere::air(Jet::<0>::constant(5000.0)).sound_speed.v;
        for ge in [false, true] {
            model.env.ground_effect = ge;
            // (Mach, alpha, body flap, elevon) on or across an edge each.
            for off in [-1e-3, -1e-6, 1e-6, 1e-3] {
                // Off the interior knots, where the third derivative jumps.
                for (mach, alpha, db, de) in [
                    (0.98 + off, rad(8.3), rad(3.7), rad(1.3)),
                    (0.63, rad(25.0) + off, rad(3.7), rad(1.3)),
                    (0.63, rad(-10.0) + off, rad(3.7), rad(1.3)),
                    (0.63, rad(8.3), rad(22.5) + off, rad(1.3)),
                    (0.63, rad(8.3), rad(-11.7) + off, rad(1.3)),
                    (0.63, rad(8.3), rad(3.7), rad(20.0) + off),
                    (0.63, rad(8.3), rad(3.7), rad(-40.0) + off),
                ] {
                    let v = mach * a5000;
                    let gamma = rad(-15.0);
                    let z = if ge { 100.0 } else { 5000.0 };
                    let p =
                        [0.0, z, v * gamma.cos(), v * gamma.sin(), alpha + gamma, 0.02, db, de, 0.01, -0.02];
                    check_fd(p, &|v| airborne_outputs(&model, v), "airborne at an edge");
                }
            }
        }
    }

    #[test]
    fn ground_derivatives_match_central_differences() {
        let model = shuttle();
        let mut rng = Lcg(11);
        for _ in 0..30 {
            let p = [
                rng.range(0.0, 2000.0),
                rng.range(5.0, 110.0),
                rng.range(0.0, 0.25),
                rng.range(-0.1, 0.05),
                rng.range(-0.18, 0.35),
                rng.range(-0.6, 0.3),
                rng.range(-0.07, 0.07),
                rng.range(-0.2, 0.2),
            ];
            check_fd(
                p,
                &|v| {
                    let r = model.derotation(&[v[0], v[1], v[2], v[3], v[4], v[5]], &[v[6], v[7]]);
                    let mut out = r.f.to_vec();
                    out.push(r.derived.normal_load);
                    out
                },
                "derotation",
            );
            let b = [p[0], p[1], p[4], p[5], p[6], p[7]];
            check_fd(
                b,
                &|v| {
                    let r = model.braking(&[v[0], v[1], v[2], v[3]], &[v[4], v[5]]);
                    let mut out = r.f.to_vec();
                    out.push(r.derived.normal_load);
                    out
                },
                "braking",
            );
            let i = [p[2], p[3], rng.range(-4.0, 0.0)];
            check_fd(
                i,
                &|v| {
                    let (q, vz) = model.impact(v[0], v[1], v[2]);
                    vec![q, vz]
                },
                "impact",
            );
        }
    }

    #[test]
    fn touchdown_geometry_matches_the_spec() {
        let model = shuttle();
        // The CG is about 5.4 m above the runway at 9 deg pitch.
        let theta = Jet::<0>::constant(9f64.to_radians());
        let (_, rz) = model.gear_arm(theta);
        assert!((rz.v - 5.4).abs() < 0.1, "rz = {}", rz.v);
        // A level vehicle rolls with the CG 5.13 m up.
        let (rx, rz) = model.gear_arm(Jet::<0>::constant(0.0));
        assert!((rz.v - 5.1308).abs() < 1e-12 && (rx.v - 2.3368).abs() < 1e-12);
    }

    #[test]
    fn impact_conserves_angular_momentum_about_the_gear() {
        let model = shuttle();
        let (theta, q, vz) = (0.2, 0.01, -1.0);
        let (qp, vzp) = model.impact(Jet::<0>::constant(theta), Jet::constant(q), Jet::constant(vz));
        let (rx, _) = model.gear_arm(Jet::<0>::constant(theta));
        let (m, iy) = (model.vehicle.mass_kg, model.vehicle.iy_kgm2);
        // H_P = Iy q + m (r x v)_y with only the vertical velocity changing.
        let before = iy * q + m * rx.v * vz;
        let after = iy * qp.v + m * rx.v * vzp.v;
        assert!((before - after).abs() < 1e-6 * before.abs());
        assert!(qp.v < q, "the impact pitches the nose down");
    }
}
