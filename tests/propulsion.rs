//! Propulsion geometry (the optional `[propulsion]` keys: thrust line, motor torque, rotor
//! gyroscopics) through every stage that uses it, each with a figure mechanics fixes: the
//! equations of motion, trim, linearization, identification and the aircraft file.

mod common;

use common::accuracy::{ee_primaries, identify_logs, print_table, Row};
use common::{avcaaf_mass, body, flight};
use mavid::dynamics::{Air, Plant, State, Surfaces};
use mavid::environment::Atmosphere;
use mavid::ident::identify::Method;
use mavid::linear::jacobian::{iy, linearize};
use mavid::linear::trim::{trim, Condition};
use mavid::model::{Aircraft, MassProps, Propulsion};
use nalgebra::{Matrix3, Vector3};

/// An AVCAAF-sized body with no aerodynamic terms, no products of inertia, thrust 2 N at full
/// throttle whatever the speed.
fn bare(p: impl Fn(&mut Propulsion)) -> Aircraft {
    let mass = MassProps {
        ixy: 0.0,
        ixz: 0.0,
        iyz: 0.0,
        ..avcaaf_mass()
    };
    let mut a = body(mass, &[]);
    a.propulsion = Propulsion::polynomial(2.0, 0.0, 0.0);
    p(&mut a.propulsion);
    a
}

/// Body-axis specific force and angular acceleration of `a` at 13 m/s, throttle `thr`, body
/// rates `omega`.
fn response(a: &Aircraft, thr: f64, omega: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let plant = Plant::new(a, Atmosphere::Standard1976);
    let s = State::from_flight(
        13.0,
        0.0,
        0.0,
        [0.0; 3],
        omega,
        Vector3::new(0.0, 0.0, -100.0),
        Vector3::zeros(),
    );
    let u = Surfaces {
        thr,
        ..Surfaces::default()
    };
    let e = plant.evaluate(&s.to_vec(), &u, &Air::default());
    let x = e.xdot;
    let p = mavid::dynamics::ix::P;
    (e.specific_force, Vector3::new(x[p], x[p + 1], x[p + 2]))
}

#[test]
fn each_propulsion_term_gives_its_textbook_force_and_angular_acceleration() {
    let m = avcaaf_mass();
    let (ixx, iyy, izz) = (m.ixx, m.iyy, m.izz);
    let close = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() <= 1e-12 * (1.0 + b.norm());
    let thr = 0.5;
    let t = 2.0 * thr;
    // Today's model: T / m along x, no angular acceleration.
    let (f, w) = response(&bare(|_| {}), thr, Vector3::zeros());
    assert!(close(f, Vector3::new(t / m.m, 0.0, 0.0)) && w == Vector3::zeros());
    // A thrust line 4.6 cm below the CG: q_dot = z T / Iyy, nose up.
    let (_, w) = response(
        &bare(|p| p.offset = [0.0, 0.0, 0.046]),
        thr,
        Vector3::zeros(),
    );
    assert!(close(w, Vector3::new(0.0, 0.046 * t / iyy, 0.0)), "{w}");
    // Tilted up 5 deg: the force turns by 5 deg, its magnitude stays.
    let e: f64 = 5f64.to_radians();
    let (f, _) = response(&bare(|p| p.angle = e), thr, Vector3::zeros());
    assert!(
        close(f, Vector3::new(e.cos(), 0.0, -e.sin()) * t / m.m),
        "{f}"
    );
    // Motor torque -0.01 m per newton: p_dot = -0.01 T / Ixx.
    let (_, w) = response(
        &bare(|p| p.torque_per_thrust = -0.01),
        thr,
        Vector3::zeros(),
    );
    assert!(close(w, Vector3::new(-0.01 * t / ixx, 0.0, 0.0)), "{w}");
    // Rotor 2e-5 kg m^2 at 1500 rad/s, pitching up at 1 rad/s: r_dot = q h / Izz plus the
    // rigid body's own omega x J omega (zero for a rate about one principal axis).
    let gyro = |p: &mut Propulsion| {
        p.rotor_inertia = 2e-5;
        p.rotor_speed = 1500.0;
    };
    let (_, w) = response(&bare(gyro), thr, Vector3::new(0.0, 1.0, 0.0));
    let h = 2e-5 * 1500.0 * thr;
    assert!(close(w, Vector3::new(0.0, 0.0, h / izz)), "{w}");
}

/// The AVCAAF truth with a thrust line `z` below the CG and a motor torque.
fn truth_with(z: f64, torque_per_thrust: f64) -> Aircraft {
    let mut a = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap().0;
    a.propulsion.offset[2] = z;
    a.propulsion.torque_per_thrust = torque_per_thrust;
    a
}

#[test]
fn trim_balances_the_thrust_moment_with_the_elevator() {
    let cond = Condition::level(13.0, 100.0);
    let trimmed = |a: &Aircraft| {
        let plant = Plant::new(a, Atmosphere::Standard1976);
        let t = trim(a, &plant, &cond).unwrap();
        let e = plant.evaluate(&t.state(), &t.surfaces(), &Air::default());
        (t, e)
    };
    let (t0, _) = trimmed(&truth_with(0.0, 0.0));
    let (t1, e1) = trimmed(&truth_with(0.03, -0.01));
    let g = truth_with(0.0, 0.0).geometry;
    let qs = e1.qbar * g.s;
    // At trim the aerodynamic moments cancel the propulsion's: Cm = -z T / (qbar S c),
    // Cl = -Q / (qbar S b) (the torque about body x, the thrust line being along it).
    let [_, _, _, cl, cm, _] = e1.coefficients;
    let cm_want = -0.03 * e1.thrust / (qs * g.c);
    let cl_want = 0.01 * e1.thrust / (qs * g.b);
    println!(
        "trim: de_sym {:.6} -> {:.6} rad, de_asy {:.6} -> {:.6}, Cm {cm:.6} (want {cm_want:.6}), Cl {cl:.6} (want {cl_want:.6})",
        t0.de_sym, t1.de_sym, t0.de_asy, t1.de_asy
    );
    assert!((cm - cm_want).abs() < 1e-7 && (cl - cl_want).abs() < 1e-7);
    // A thrust line below the CG pitches the nose up: the trim takes more nose-down elevator
    // (trailing edge down positive); the torque rolling it left takes a right-rolling de_asy,
    // negative with this model's Cl_de_asy < 0.
    assert!(
        t1.de_sym > t0.de_sym + 1e-4,
        "{} vs {}",
        t1.de_sym,
        t0.de_sym
    );
    assert!(t0.de_asy.abs() < 1e-9 && t1.de_asy < -1e-4, "{}", t1.de_asy);
}

#[test]
fn linearization_carries_the_gyroscopic_coupling() {
    let base = truth_with(0.0, 0.0);
    let mut spun = base.clone();
    spun.propulsion.rotor_inertia = 2e-5;
    spun.propulsion.rotor_speed = 1500.0;
    let lin = |a: &Aircraft| {
        let plant = Plant::new(a, Atmosphere::Standard1976);
        let t = trim(a, &plant, &Condition::level(13.0, 100.0)).unwrap();
        (linearize(&plant, &t), t.thr, plant.inertia)
    };
    let (l0, _, j) = lin(&base);
    let (l1, thr, _) = lin(&spun);
    // omega_dot gains J^-1 (-omega x h), h = (I Omega thr, 0, 0): d/dq = J^-1 (0, 0, h) and
    // d/dr = J^-1 (0, -h, 0).
    let h = 2e-5 * 1500.0 * thr;
    let ji: Matrix3<f64> = j.try_inverse().unwrap();
    let (dq, dr) = (
        ji * Vector3::new(0.0, 0.0, h),
        ji * Vector3::new(0.0, -h, 0.0),
    );
    for (k, row) in [iy::P, iy::Q, iy::R].into_iter().enumerate() {
        let got_q = l1.a[(row, iy::Q)] - l0.a[(row, iy::Q)];
        let got_r = l1.a[(row, iy::R)] - l0.a[(row, iy::R)];
        println!(
            "row {row}: dA/dq {got_q:.6e} (want {:.6e}), dA/dr {got_r:.6e} (want {:.6e})",
            dq[k], dr[k]
        );
        assert!(
            (got_q - dq[k]).abs() < 1e-6 * (1.0 + dq[k].abs()),
            "row {row}"
        );
        assert!(
            (got_r - dr[k]).abs() < 1e-6 * (1.0 + dr[k].abs()),
            "row {row}"
        );
    }
}

fn cm_cl_rows(rows: &[Row]) -> Vec<&Row> {
    rows.iter()
        .filter(|r| r.name.starts_with("Cm") || r.name.starts_with("Cl"))
        .collect()
}

fn worst(rows: &[&Row]) -> f64 {
    rows.iter()
        .map(|r| ((r.value - r.truth) / r.truth).abs())
        .fold(0.0, f64::max)
}

#[test]
fn identification_takes_the_propulsion_moments_out_of_the_measured_moments() {
    use mavid::testflight::{fly_standard, FlightOptions};
    // A clean flight of the truth whose thrust line sits 3 cm below the CG and whose motor
    // torque rolls it left; the standard manoeuvre steps the throttle 0.15 - 0.8.
    let truth = truth_with(0.03, -0.01);
    let log = fly_standard(&truth, &FlightOptions::default())
        .unwrap()
        .flight_log();
    let names = ["geometry".to_string()];
    let known = identify_logs(
        &truth,
        std::slice::from_ref(&log),
        &names,
        Method::EquationError,
    );
    let known_rows = ee_primaries(&truth, &known);
    print_table("thrust line and torque known", &known, &known_rows);
    // The same flight identified by a model that puts the thrust through the CG.
    let mut through_cg = truth.clone();
    through_cg.propulsion = Propulsion::polynomial(3.2, -0.16, 0.0);
    let unknown = identify_logs(&through_cg, &[log], &names, Method::EquationError);
    let unknown_rows = ee_primaries(&truth, &unknown);
    print_table("thrust through the CG", &unknown, &unknown_rows);
    let (k, u) = (
        worst(&cm_cl_rows(&known_rows)),
        worst(&cm_cl_rows(&unknown_rows)),
    );
    println!("worst Cm/Cl primary error: known {k:.4}, through the CG {u:.4}");
    assert!(k < 0.02, "known geometry: worst {k}");
    assert!(u > 5.0 * k, "the thrust moments should matter: {u} vs {k}");
}

#[test]
fn the_aircraft_file_round_trips_the_optional_keys_and_omits_them_when_absent() {
    let plain = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap().0;
    let text = plain.to_toml();
    assert!(!text.contains("thrust_z") && !text.contains("rotor"));
    let mut geared = truth_with(0.046, -0.012);
    geared.propulsion.angle = 0.05;
    geared.propulsion.rotor_inertia = 1e-5;
    geared.propulsion.rotor_speed = -1200.0;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("geared.toml");
    std::fs::write(&path, geared.to_toml()).unwrap();
    let (back, warnings) = mavid::model::load(&path).unwrap();
    assert_eq!(back.propulsion, geared.propulsion);
    assert!(warnings.is_empty(), "{warnings:?}");
    // Half a rotor is refused, naming the key.
    let half = geared.to_toml().replace("rotor_speed = -1200.0\n", "");
    std::fs::write(&path, half).unwrap();
    let e = mavid::model::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("[propulsion].rotor_inertia") && e.contains("without rotor_speed"),
        "{e}"
    );
}

#[test]
fn a_manifest_passes_the_thrust_line_to_the_built_aircraft_and_refuses_half_a_rotor() {
    use mavid::build;
    let dir = tempfile::tempdir().unwrap();
    let with = |name: &str, keys: &str| {
        common::manifest_copy(dir.path(), name, |t| {
            t.replacen("T2 = 0.0\n", &format!("T2 = 0.0\n{keys}\n"), 1)
        })
    };
    let p = with(
        "geared.toml",
        "thrust_z = { value = 0.046, source = \"CAD: thrust line below the CG\" }\ntorque_per_thrust = -0.01",
    );
    let (ac, _, _) = build::Characterization::read(&p).unwrap().build().unwrap();
    assert_eq!(ac.propulsion.offset, [0.0, 0.0, 0.046]);
    assert_eq!(ac.propulsion.torque_per_thrust, -0.01);
    assert!(ac
        .to_toml()
        .contains("thrust_z = 0.046\ntorque_per_thrust = -0.01\n"));
    let p = with("half.toml", "rotor_speed = 1500.0");
    let e = build::load(&p).unwrap_err();
    assert!(
        e.contains("half.toml")
            && e.contains("[propulsion].rotor_speed")
            && e.contains("without rotor_inertia"),
        "{e}"
    );
    let p = with("typo.toml", "thrust_zz = 0.04");
    let e = build::load(&p).unwrap_err();
    assert!(e.contains("unknown field `thrust_zz`"), "{e}");
}
