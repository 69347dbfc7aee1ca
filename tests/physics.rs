//! Physics pinned by routes independent of the code under test: the impact
//! map by conservation of angular momentum about the main-gear contact,
//! written here in world-frame vectors; the braking roll by the closed-form
//! stopping distance of a constant-coefficient vehicle under friction and
//! drag; the gear-drag switch by its effect on both; and the wind by the
//! direction of its effect on the roll.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use touchdown::io::problem::Problem;
use touchdown::io::results::{Results, Verdict};
use touchdown::model::aero::Condition;
use touchdown::model::jet::Jet;
use touchdown::solve::{solve_problem, SolveOptions};

fn landing() -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json")).unwrap()
}

#[test]
fn the_impact_map_conserves_angular_momentum_about_the_gear_contact() {
    let p = landing();
    let v = &p.model.vehicle;
    let (m, iy) = (v.mass_kg, v.iy_kgm2);
    for (theta_deg, q_degps, vx, vz) in
        [(13.12, 0.3, 100.0, -0.587), (8.0, -1.0, 90.0, -2.5), (2.0, 2.0, 80.0, -1.0)]
    {
        let theta = f64::to_radians(theta_deg);
        let q = f64::to_radians(q_degps);
        // The gear contact in world axes (x forward along the runway, z up)
        // relative to the CG: the body-axis point rotated nose-up by theta.
        let [gx, gz] = v.main_gear_m;
        let contact = [gx * theta.cos() - gz * theta.sin(), gx * theta.sin() + gz * theta.cos()];
        let r = [-contact[0], -contact[1]]; // CG relative to the contact
                                            // Planar angular momentum about the contact, counter-clockwise (nose
                                            // up) positive: I w + m (r x v).
        let h = |w: f64, vcg: [f64; 2]| iy * w + m * (r[0] * vcg[1] - r[1] * vcg[0]);
        let (qp, vzp) = p.model.impact(Jet::<0>::constant(theta), Jet::constant(q), Jet::constant(vz));
        let (qp, vzp) = (qp.v, vzp.v);
        // The impulse acts at the contact: no moment about it. Horizontal
        // velocity is unchanged (no friction impulse).
        let before = h(q, [vx, vz]);
        let after = h(qp, [vx, vzp]);
        assert!((before - after).abs() <= 1e-9 * before.abs().max(1.0), "{before} vs {after}");
        // After the impact the contact does not move vertically: v_P = v_CG + w x (P - CG).
        let contact_vz = vzp + qp * contact[0];
        assert!(contact_vz.abs() < 1e-12, "contact sinks at {contact_vz} m/s after impact");
        // A sink rate makes the nose pitch down (the CG is ahead of the gear).
        assert!(qp < q);
    }
}

/// Braking distance of a vehicle with constant CL and CD on the runway:
/// `m dv/dt = -(mu m g + (rho S / 2) (CD - mu CL) v^2)` integrates to
/// `s = m / (2 B) ln((A + B v0^2) / (A + B v1^2))` with `A = mu m g` and
/// `B = rho S (CD - mu CL) / 2`.
fn hand_braking_distance(p: &Problem, res: &Results) -> f64 {
    let braking = res.phases.iter().find(|ph| ph.name == "braking").unwrap();
    let (v0, v1) = (braking.states["vx_mps"][0], *braking.states["vx_mps"].last().unwrap());
    let de = braking.states["elevon_deg"][0].to_radians();
    let db = braking.states["bodyflap_deg"][0].to_radians();
    let c = p.model.aero.coefficients::<0>(&Condition {
        // Below the database's lowest Mach (0.25) the coefficients are held.
        mach: 0.1.into(),
        alpha: 0.0.into(),
        elevon: de.into(),
        bodyflap: db.into(),
        h_over_b: None,
        gear_down: p.file.landing.gear_drag,
    });
    let v = &p.model.vehicle;
    // ISA troposphere at the runway (geometric = geopotential to 1.5e-5 here).
    let h = p.model.env.runway_elevation_m;
    let rho = 101_325.0 / (287.05287 * 288.15)
        * (1.0 - 0.0065 * h / 288.15).powf(9.80665 / (287.05287 * 0.0065) - 1.0);
    let mu = v.mu_brake;
    let a = mu * v.mass_kg * 9.80665;
    let b = 0.5 * rho * v.wing_area_m2 * (c.cd.v - mu * c.cl.v);
    v.mass_kg / (2.0 * b) * ((a + b * v0 * v0) / (a + b * v1 * v1)).ln()
}

#[test]
fn from_one_touchdown_a_tailwind_lengthens_the_roll() {
    // Same touchdown ground speed and attitude: a tailwind lowers the
    // airspeed of the whole roll, so less aerodynamic drag stops the
    // vehicle and the stopping distance grows; a headwind, the reverse.
    let mut stops = Vec::new();
    for w in [-10.0, -5.0, 0.0] {
        let mut p = landing();
        p.file.environment.wind.headwind_mps = w;
        p.model.env.wind.headwind_mps = w;
        let r = solve_problem(&p, SolveOptions::default()).unwrap();
        assert_eq!(r.verdict, Some(Verdict::Feasible), "headwind {w} m/s");
        assert!(r.verification.as_ref().unwrap().max_local_error <= 1e-3);
        stops.push(r.stop.unwrap().distance_m);
    }
    assert!(stops[0] > stops[1] + 1.0 && stops[1] > stops[2] + 1.0, "{stops:?} m at -10, -5, 0 m/s");
}

#[test]
fn a_sheared_tailwind_case_verifies_and_flies_the_log_law_s_airspeed() {
    let p =
        Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_wind_shear.json"))
            .unwrap();
    let r = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(r.verdict, Some(Verdict::Feasible), "{:?}", r.notes);
    let ver = r.verification.as_ref().unwrap();
    assert!(ver.max_local_error <= 1e-3 && ver.max_constraint_violation <= 1e-6);
    // The airspeed along the descent from the log law written out here:
    // W(h) = -8 ln(h/z0) / ln(10/z0), z0 = 0.03 m, heights floored as
    // sqrt(h^2 + 1 m^2) (docs/model.md, "Wind").
    let law = |h: f64| -8.0 * (h.hypot(1.0) / 0.03).ln() / (10f64.hypot(1.0) / 0.03).ln();
    let mut checked = 0;
    for ph in r.phases.iter().filter(|p| p.name == "glide" || p.name == "flare") {
        let (vx, vz, z) = (&ph.states["vx_mps"], &ph.states["vz_mps"], &ph.states["z_m"]);
        for (k, v) in ph.derived["airspeed_mps"].iter().enumerate().step_by(7) {
            let want = (vx[k] + law(z[k] - 94.0)).hypot(vz[k]);
            assert!((v - want).abs() <= 1e-9 * want, "{} point {k}: {v} vs {want} m/s", ph.name);
            checked += 1;
        }
    }
    assert!(checked > 20);
    // A tailwind aloft: the descent flies slower through the air than over
    // the ground.
    let glide = &r.phases[0];
    assert!(glide.derived["airspeed_mps"][10] < glide.states["vx_mps"][10].hypot(glide.states["vz_mps"][10]));
}

#[test]
fn without_the_gear_drag_the_landing_stops_further_as_the_hand_formula_says() {
    let with = landing();
    let mut without = landing();
    without.file.landing.gear_drag = false;
    without.model.gear_drag = false;
    let r_with = solve_problem(&with, SolveOptions::default()).unwrap();
    let r_without = solve_problem(&without, SolveOptions::default()).unwrap();
    assert_eq!((r_with.verdict, r_without.verdict), (Some(Verdict::Feasible), Some(Verdict::Feasible)));
    let (s_with, s_without) = (r_with.stop.clone().unwrap(), r_without.stop.clone().unwrap());
    assert!(
        s_without.distance_m > s_with.distance_m + 50.0,
        "{} vs {}",
        s_without.distance_m,
        s_with.distance_m
    );
    assert!(s_without.derotation_time_s > s_with.derotation_time_s, "{s_without:?} vs {s_with:?}");
    for (p, r, s) in [(&with, &r_with, &s_with), (&without, &r_without, &s_without)] {
        let solved = s.distance_m - s.derotation_distance_m;
        let hand = hand_braking_distance(p, r);
        assert!(
            (solved - hand).abs() <= 0.02 * hand,
            "gear drag {}: braking {solved} m, hand {hand} m",
            p.model.gear_drag
        );
    }
    // The switch is echoed in the results' problem.
    assert_eq!(r_without.problem["landing"]["gear_drag"], serde_json::json!(false));
}

#[test]
fn a_derotation_step_matches_newton_euler_about_the_centre_of_mass() {
    use touchdown::model::dynamics::PhaseKind;
    let p = landing();
    let v = &p.model.vehicle;
    let (m, iy, mu) = (v.mass_kg, v.iy_kgm2, v.mu_roll);
    let [gx, gz] = v.main_gear_m;
    for (theta_deg, q_degps, vx, db_deg, de_deg) in
        [(13.0, 0.3, 99.0, 0.0, 0.0), (8.0, -2.0, 92.0, -5.0, -10.0), (3.0, -4.0, 85.0, 10.0, 5.0)]
    {
        let (theta, q) = (f64::to_radians(theta_deg), f64::to_radians(q_degps));
        let (db, de) = (f64::to_radians(db_deg), f64::to_radians(de_deg));
        // CG relative to the gear contact P, world axes: the body-axis gear
        // point rotated nose-up by theta, negated.
        let (rx, rz) = (-(gx * theta.cos() - gz * theta.sin()), -(gx * theta.sin() + gz * theta.cos()));
        // The aerodynamic force and moment at the CG: the airborne equations
        // of the same vehicle at the same attitude, speed and height, flying
        // level (gamma = 0, so alpha = theta), give Fx / m, Fz / m - g and
        // M_cg / Iy.
        let z_cg = rz + p.model.env.runway_elevation_m;
        let g = 9.80665 * (6_356_766.0 / (6_356_766.0 + z_cg)).powi(2);
        let (fa, _) =
            p.model.rhs(PhaseKind::Flare, &[0.0, z_cg, vx, 0.0, theta, q, db, de], &[0.0, 0.0], true);
        let (fx, fz, m_cg) = (m * fa[2], m * (fa[3] + g), iy * fa[5]);
        // Newton-Euler of the rigid body with P on the runway (the gear
        // force at P: N up, rolling friction -mu N), unknowns q', N and P's
        // acceleration a:
        //   m (a - rz q' - rx q^2) = Fx - mu N          (x)
        //   m (rx q' - rz q^2)     = Fz - m g + N       (z)
        //   Iy q'                  = M_cg - rx N - mu rz N   (about the CG)
        // Eliminating N with (z) gives q' directly.
        let k = rx + mu * rz;
        let qd = (m_cg - k * (m * g - fz - m * rz * q * q)) / (iy + k * m * rx);
        let n = m * (rx * qd - rz * q * q) - fz + m * g;
        let ax_cg = (fx - mu * n) / m;
        // The model's derotation step: quasi-static N = m g - Fz, i.e. the
        // CG's vertical acceleration m (rx q' - rz q^2) left out of N.
        let (fd, d) = p.model.rhs(PhaseKind::Derotation, &[0.0, vx, theta, q, db, de], &[0.0, 0.0], true);
        let z_acc = rx * qd - rz * q * q;
        assert!((d.normal_load.v - (n - m * z_acc)).abs() <= 1e-6 * m * g, "N {} vs {n}", d.normal_load.v);
        // What that leaves out moves vx' by mu z_acc and q' by the pivot's
        // share of it: bounded by those terms, both tiny.
        assert!((fd[1] - ax_cg).abs() <= 1.01 * mu * z_acc.abs() + 1e-9, "vx' {} vs {ax_cg}", fd[1]);
        let dq_bound =
            m * rz.abs() * mu * z_acc.abs() / (iy + m * rx * rx) + 1.01 * (k * m * z_acc).abs() / iy;
        assert!((fd[3] - qd).abs() <= dq_bound + 1e-9, "q' {} vs {qd} (bound {dq_bound})", fd[3]);
        assert!((fd[3] - qd).abs() <= 1e-2 * qd.abs().max(1e-3), "q' {} vs {qd}", fd[3]);
    }
}

#[test]
fn the_guess_law_flies_the_airspeed_so_a_strong_tailwind_still_reaches_the_runway() {
    use touchdown::sim::guess::GuessLaw;
    // A 30 m/s tailwind: a law that read the ground speed as airspeed
    // commanded too little angle of attack and never reached the flare
    // (a sweep case without a verdict). Flying the airspeed, it lands, and
    // its angle of attack in the glide is the air-relative one.
    let p =
        Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_sequential.json"))
            .unwrap();
    let mut f = p.file.clone();
    f.environment.wind.headwind_mps = -30.0;
    let p = Problem::from_file(f, &p.path).unwrap();
    let flight = GuessLaw::from_problem(&p).fly_problem(&p).expect("the guess law reaches the runway");
    assert_eq!(flight.phases.len(), 4);
    let glide = &flight.phases[0];
    let k = glide.t.len() / 2;
    let (vx, vz, theta) = (glide.x[k][2], glide.x[k][3], glide.x[k][4]);
    let alpha_air = theta - vz.atan2(vx - 30.0);
    assert!(alpha_air.to_degrees() > 0.0 && alpha_air.to_degrees() < 25.0, "{} deg", alpha_air.to_degrees());
}
