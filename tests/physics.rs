//! Conservation laws and singularity-free attitude: figures fixed by mechanics alone.

mod common;

use common::{avcaaf_mass, body};
use mavid::dynamics::{dcm_body_from_ned, euler_from_quat, quat_from_euler};
use mavid::dynamics::{rk4_step, Air, Plant, State, Surfaces};
use mavid::environment::Atmosphere;
use mavid::model::{Coef, MassProps};
use mavid::G0;
use nalgebra::Vector3;

fn state_at(x: &mavid::dynamics::StateVec) -> State {
    State::from_vec(x)
}

/// Inertial angular momentum C^T J omega and rotational kinetic energy omega . J omega / 2.
fn momentum_energy(plant: &Plant, x: &mavid::dynamics::StateVec) -> (Vector3<f64>, f64) {
    let s = state_at(x);
    let h_body = plant.inertia * s.omega;
    let h_ned = dcm_body_from_ned(&s.quat).transpose() * h_body;
    (h_ned, 0.5 * s.omega.dot(&h_body))
}

#[test]
fn torque_free_tumbling_conserves_momentum_and_energy() {
    // No aerodynamic terms and no thrust: only gravity, which acts through the CG.
    let a = body(avcaaf_mass(), &[]);
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let s0 = State::from_flight(
        13.0,
        0.1,
        0.0,
        [0.2, 0.1, 0.3],
        Vector3::new(2.0, -1.5, 1.0),
        Vector3::new(0.0, 0.0, -100.0),
        Vector3::zeros(),
    );
    let mut x = s0.to_vec();
    let (h0, e0) = momentum_energy(&plant, &x);
    let (dt, air, u) = (1e-3, Air::default(), Surfaces::default());
    let mut worst_h: f64 = 0.0;
    let mut worst_e: f64 = 0.0;
    for _ in 0..10_000 {
        x = rk4_step(&plant, &x, &u, &air, dt);
        let (h, e) = momentum_energy(&plant, &x);
        worst_h = worst_h.max((h - h0).norm() / h0.norm());
        worst_e = worst_e.max(((e - e0) / e0).abs());
    }
    // The motion is a real tumble: the body rates changed direction.
    let w = state_at(&x).omega;
    assert!(
        (w - Vector3::new(2.0, -1.5, 1.0)).norm() > 0.1,
        "no tumbling: {w}"
    );
    println!("torque-free 10 s: |dH|/|H| = {worst_h:.2e}, dE/E = {worst_e:.2e}");
    assert!(worst_h < 1e-9, "angular momentum drift {worst_h:e}");
    assert!(worst_e < 1e-9, "rotational energy drift {worst_e:e}");
}

#[test]
fn drag_free_thrust_free_glide_conserves_energy() {
    // Lift only (CD = 0, no thrust): lift is normal to the air-relative velocity, so in still
    // air 1/2 m V^2 + m g h is constant while the aircraft pitches and climbs or dives.
    let a = body(
        avcaaf_mass(),
        &[
            (Coef::CL, "1", 0.2),
            (Coef::CL, "alpha", 5.0),
            (Coef::Cm, "alpha", -0.8),
            (Coef::Cm, "1", 0.05),
            (Coef::Cm, "q_hat", -6.0),
            (Coef::Cl, "p_hat", -0.4),
            (Coef::Cn, "beta", 0.3),
            (Coef::Cl, "beta", -0.08),
        ],
    );
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let m = a.mass.m;
    let energy = |x: &mavid::dynamics::StateVec| {
        let s = state_at(x);
        0.5 * m * s.vel.norm_squared() - m * G0 * s.pos.z
    };
    let mut x = State::from_flight(
        13.0,
        0.05,
        0.03,
        [0.3, 0.0, 0.0],
        Vector3::new(0.2, 0.3, 0.0),
        Vector3::new(0.0, 0.0, -100.0),
        Vector3::zeros(),
    )
    .to_vec();
    let e0 = energy(&x);
    let h0 = -x[2];
    let mut worst: f64 = 0.0;
    let (mut hmin, mut hmax) = (h0, h0);
    for _ in 0..10_000 {
        x = rk4_step(&plant, &x, &Surfaces::default(), &Air::default(), 1e-3);
        worst = worst.max(((energy(&x) - e0) / e0).abs());
        hmin = hmin.min(-x[2]);
        hmax = hmax.max(-x[2]);
    }
    println!("glide 10 s: altitude {hmin:.2} .. {hmax:.2} m, dE/E = {worst:.2e}");
    // Potential and kinetic energy were really exchanged (the phugoid moves metres).
    assert!(
        hmax - hmin > 1.0,
        "altitude barely changed: {hmin} .. {hmax}"
    );
    assert!(worst < 1e-9, "energy drift {worst:e}");
}

#[test]
fn passes_through_the_vertical_without_a_singularity() {
    // Diagonal inertia, so a pure pitch rate stays constant and the nose elevation (in the
    // vertical plane) is exactly theta0 + q t; Euler angles would be singular at 90 deg.
    let mass = MassProps {
        ixy: 0.0,
        ixz: 0.0,
        iyz: 0.0,
        ..avcaaf_mass()
    };
    let a = body(mass, &[]);
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let theta0 = 89.9_f64.to_radians();
    let q = 0.5;
    let mut x = State::from_flight(
        13.0,
        0.0,
        0.0,
        [0.0, theta0, 0.0],
        Vector3::new(0.0, q, 0.0),
        Vector3::new(0.0, 0.0, -100.0),
        Vector3::zeros(),
    )
    .to_vec();
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for k in 1..=1000 {
        x = rk4_step(&plant, &x, &Surfaces::default(), &Air::default(), dt);
        let s = state_at(&x);
        let nose = dcm_body_from_ned(&s.quat).transpose() * Vector3::x();
        let elevation = (-nose.z).atan2(nose.x);
        let expected = theta0 + q * k as f64 * dt;
        worst = worst.max((elevation - expected).abs());
        assert!(s.euler().iter().all(|v| v.is_finite()));
    }
    // After 1 s the nose is 118.55 deg up: past the vertical, Euler angles flipped.
    let e = euler_from_quat(&state_at(&x).quat);
    println!(
        "vertical pass: worst elevation error {worst:.2e} rad; final Euler {:?} deg",
        e.map(f64::to_degrees)
    );
    assert!(worst < 1e-9, "elevation error {worst:e}");
    let el = theta0 + q;
    assert!((e[1] - (std::f64::consts::PI - el)).abs() < 1e-9);
    assert!((e[0].abs() - std::f64::consts::PI).abs() < 1e-9);
    assert!((e[2] - std::f64::consts::PI).abs() < 1e-9);
}

#[test]
fn alpha_dot_terms_are_solved_without_an_algebraic_loop() {
    // With CL = CL0 + CLa alpha + CLad alpha_dot_hat, the implicit equation is solved exactly:
    // the alpha_dot the plant returns equals the one its forces were computed with.
    let terms = [
        (Coef::CL, "1", 0.2),
        (Coef::CL, "alpha", 5.0),
        (Coef::CL, "alpha_dot_hat", 1.5),
        (Coef::Cm, "alpha", -0.8),
        (Coef::Cm, "alpha_dot_hat", -4.0),
    ];
    let a = body(avcaaf_mass(), &terms);
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let x = State::from_flight(
        13.0,
        0.15,
        0.0,
        [0.0, 0.0, 0.0],
        Vector3::new(0.0, 0.4, 0.0),
        Vector3::new(0.0, 0.0, -100.0),
        Vector3::zeros(),
    )
    .to_vec();
    let e = plant.evaluate(&x, &Surfaces::default(), &Air::default());
    let consistent = plant.evaluate_with(&x, &Surfaces::default(), &Air::default(), e.alpha_dot);
    assert!(
        e.alpha_dot.abs() > 0.1,
        "test state should have a real alpha_dot"
    );
    assert!((consistent.alpha_dot - e.alpha_dot).abs() < 1e-12);
    let expected_hat = e.alpha_dot * a.geometry.c / (2.0 * 13.0);
    assert!((e.regressors[5] - expected_hat).abs() < 1e-12);
}

#[test]
fn quaternion_from_euler_matches_level_flight_gravity() {
    // Level attitude: specific force of a body at rest in the air is zero, gravity is +z.
    let q = quat_from_euler(0.0, 0.0, 1.0);
    let c = dcm_body_from_ned(&q);
    assert!((c * Vector3::z() - Vector3::z()).norm() < 1e-15);
}
