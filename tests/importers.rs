//! Importers on real (tests/data) and faithfully formatted files, values checked against
//! the files; frame conversions and the products-of-inertia sign convention.

use mavid::ingest::mass::{self, Frame, Products};
use mavid::ingest::{avl, tornado};
use mavid::ingest::{AngleUnit, ControlMap, DerivativeSet};
use mavid::model::{Coef, Monomial, Regressor};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::path::{Path, PathBuf};

fn sample(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(p)
}
fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}
fn val(s: &DerivativeSet, c: Coef, t: &str) -> f64 {
    s.get(c, &Monomial::parse(t).unwrap())
        .unwrap_or_else(|| panic!("{}: no {c} {t}", s.file))
        .value
}
fn ctl(key: &str, to: Regressor, sign: f64) -> ControlMap {
    ControlMap {
        key: key.into(),
        to,
        sign,
    }
}

#[test]
fn tornado_c182_sample() {
    let p = sample("tornado/c182_q1_texport.txt");
    let s = tornado::read(&p, &[ctl("1", Regressor::DeSym, 1.0)], AngleUnit::PerRad).unwrap();
    // Values as in the file, converted from Tornado's x aft / z up frame.
    assert_eq!(val(&s, Coef::CL, "alpha"), 5.242109);
    assert_eq!(val(&s, Coef::Cm, "alpha"), -1.061327);
    assert_eq!(val(&s, Coef::CY, "beta"), -0.270660);
    assert_eq!(val(&s, Coef::Cn, "beta"), 0.114901); // file -0.114901
    assert_eq!(val(&s, Coef::Cl, "beta"), -0.021774); // file 0.021774
    assert_eq!(val(&s, Coef::Cl, "p_hat"), -0.513189); // two flips
    assert_eq!(val(&s, Coef::CY, "r_hat"), 0.258761); // file -0.258761
    assert_eq!(val(&s, Coef::Cn, "r_hat"), -0.111564);
    assert_eq!(val(&s, Coef::CL, "de_sym"), 0.809423);
    assert_eq!(val(&s, Coef::Cm, "de_sym"), 0.100193);
    // The pitch-rate block repeats the roll block (Tornado bug): no q_hat terms, and said so.
    assert!(s
        .get(Coef::Cm, &Monomial::parse("q_hat").unwrap())
        .is_none());
    assert!(s.notes.iter().any(|n| n.contains("texport bug")));
    // Constant term: CL at alpha = 0.077947 minus CL_a alpha.
    let c0 = val(&s, Coef::CL, "1");
    assert!((c0 - (0.407153 - 5.242109 * 0.077947)).abs() < 1e-12);
    assert_eq!(s.reference.s, Some(16.528230));
    assert_eq!(s.reference.b, Some(11.0));
    assert_eq!(s.reference.c, Some(1.527419));
    assert!((s.reference.alpha - 0.077947).abs() < 1e-15);
    // Columns 2..4 were not mapped: reported.
    assert_eq!(s.controls.len(), 3);
}

#[test]
fn tornado_errors_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.txt");
    std::fs::write(
        &bad,
        "%Tornado exported result data. \n%Alpha derivatives: \n\n5.2x\t    % CL_a \n",
    )
    .unwrap();
    let e = tornado::read(&bad, &[], AngleUnit::PerRad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.txt") && e.contains("line 4") && e.contains("CL_a"),
        "{e}"
    );
}

#[test]
fn tornado_avcaaf_file_gives_the_thesis_values() {
    let maps = [
        ctl("1", Regressor::DeSym, 1.0),
        ctl("2", Regressor::DeAsy, 1.0),
        ctl("3", Regressor::Dr, 1.0),
    ];
    let s = tornado::read(
        &repo("tornado/avcaaf_texport.txt"),
        &maps,
        AngleUnit::PerRad,
    )
    .unwrap();
    for (c, t, v) in [
        (Coef::Cm, "q_hat", -6.0391),
        (Coef::CY, "p_hat", -0.2920),
        (Coef::CY, "r_hat", 0.7587),
        (Coef::Cn, "p_hat", 0.0190),
        (Coef::Cn, "r_hat", -0.3061),
        (Coef::Cl, "p_hat", -0.3857),
        (Coef::Cl, "r_hat", 0.3178),
        (Coef::CL, "alpha", 4.4486),
        (Coef::Cm, "alpha", -0.3519),
        (Coef::CD, "alpha", 0.4639),
        (Coef::CY, "alpha", 0.0),
        (Coef::CL, "1", 0.5204),
        (Coef::CD, "1", 0.0166),
        (Coef::Cm, "1", 0.1112),
        (Coef::CL, "de_sym", 0.9009),
        (Coef::Cm, "de_sym", -1.6461),
        (Coef::CD, "de_sym", 0.0274),
        (Coef::CY, "dr", 0.6929),
        (Coef::Cl, "dr", 0.0284),
        (Coef::Cn, "dr", -0.3239),
        (Coef::CY, "de_asy", 0.6859),
        (Coef::Cl, "de_asy", -0.0280),
        (Coef::Cn, "de_asy", -0.2883),
        (Coef::CY, "beta", -0.7121),
        (Coef::Cl, "beta", -0.0769),
        (Coef::Cn, "beta", 0.31274),
    ] {
        assert!(
            (val(&s, c, t) - v).abs() < 1e-12,
            "{c} {t}: {} vs {v}",
            val(&s, c, t)
        );
    }
    // NaN fields make no term.
    assert!(s.get(Coef::CL, &Monomial::parse("beta").unwrap()).is_none());
}

#[test]
fn avl_classic_st() {
    let p = sample("avl/AVLWrapper_b737.st");
    let raw = avl::parse_raw(&std::fs::read_to_string(&p).unwrap(), "b737").unwrap();
    assert_eq!(raw.get("CLa"), Some(7.299206));
    assert_eq!(raw.get("Sref"), Some(1260.0));
    assert_eq!(raw.get("Xref"), Some(65.269));
    assert_eq!(raw.get("Cmd4"), Some(-0.071575));
    assert_eq!(raw.get("Cnb"), Some(0.244427)); // not the "Clb Cnr / Clr Cnb" ratio line
    assert_eq!(
        raw.controls,
        vec!["slat", "flap", "aileron", "elevator", "rudder"]
    );
    let maps = [
        ctl("elevator", Regressor::DeSym, 1.0),
        ctl("d5", Regressor::Dr, -1.0),
    ];
    let s = avl::read(&p, &maps, AngleUnit::PerDeg).unwrap();
    let a = 1.91840f64.to_radians();
    assert_eq!(val(&s, Coef::CL, "alpha"), 7.299206);
    assert_eq!(val(&s, Coef::Cm, "q_hat"), -84.906515);
    // Stability-axis Cl', Cn' rotated to body axes.
    let clb = a.cos() * -0.276089 - a.sin() * 0.244427;
    assert!((val(&s, Coef::Cl, "beta") - clb).abs() < 1e-12);
    // Roll damping rotated: R M R^T, first entry.
    let (c, sn) = (a.cos(), a.sin());
    let m = [[-0.570732, 0.226779], [-0.034837, -0.491477]];
    let lp = c * (c * m[0][0] - sn * m[0][1]) - sn * (c * m[1][0] - sn * m[1][1]);
    assert!((val(&s, Coef::Cl, "p_hat") - lp).abs() < 1e-12);
    // Elevator per degree -> per radian; rudder with the declared sign.
    assert!((val(&s, Coef::Cm, "de_sym") - (-0.071575f64).to_degrees()).abs() < 1e-9);
    assert!((val(&s, Coef::CY, "dr") - 0.009405f64.to_degrees()).abs() < 1e-9);
    assert!(s.notes.iter().any(|n| n.contains("not mapped")));
}

#[test]
fn avl_352_machine_readable_st() {
    let p = sample("avl/AVLWrapper_avl352_supra.st");
    let raw = avl::parse_raw(&std::fs::read_to_string(&p).unwrap(), "supra").unwrap();
    assert_eq!(raw.get("CLa"), "5.888838331295490".parse().ok());
    assert_eq!(raw.get("Cmq"), Some(-1.700620677501793E+01));
    assert_eq!(raw.get("Sref"), Some(1.034e3));
    assert_eq!(raw.get("CLd03"), Some(7.092245908174205E-03));
    assert_eq!(raw.controls, vec!["flap", "aileron", "elevator", "rudder"]);
    let s = avl::read(
        &p,
        &[ctl("elevator", Regressor::DeSym, 1.0)],
        AngleUnit::PerDeg,
    )
    .unwrap();
    assert!((val(&s, Coef::CL, "de_sym") - 7.092245908174205E-03f64.to_degrees()).abs() < 1e-12);
    assert_eq!(
        Some(val(&s, Coef::CD, "alpha")),
        "1.520627308869970E-01".parse().ok()
    );
    assert!((s.reference.alpha - 3.709608961378886f64.to_radians()).abs() < 1e-15);
    let e = avl::parse_raw("  Alpha =  abc\n", "x.st")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 1") && e.contains("Alpha"), "{e}");
}

/// A box of 8 point masses at (+-a/2, +-b/2, +-c/2), rotated by theta about z then phi about x.
fn corners(
    m: f64,
    dims: [f64; 3],
    rot: &Rotation3<f64>,
    at: Vector3<f64>,
) -> Vec<(f64, Vector3<f64>)> {
    let mut v = Vec::new();
    for sx in [-0.5, 0.5] {
        for sy in [-0.5, 0.5] {
            for sz in [-0.5, 0.5] {
                let p = Vector3::new(sx * dims[0], sy * dims[1], sz * dims[2]);
                v.push((m / 8.0, at + rot * p));
            }
        }
    }
    v
}

#[test]
fn rotated_box_has_known_products_and_frames_flip_them() {
    let (m, dims) = (2.0, [0.4, 0.2, 0.1]);
    let theta: f64 = 0.3;
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), theta);
    let at = Vector3::new(0.1, -0.05, 0.02);
    let pts = corners(m, dims, &rot, at);
    // Point masses: integral x'^2 dm = m a^2 / 4 in the box's own axes.
    // Rotating by theta about z: Ixy = integral(x y dm) = cos sin (m a^2/4 - m b^2/4).
    let ixy = theta.cos() * theta.sin() * m * (dims[0].powi(2) - dims[1].powi(2)) / 4.0;
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("name,mass,x_mm,y_mm,z_mm\n");
    for (i, (mi, p)) in pts.iter().enumerate() {
        csv.push_str(&format!(
            "c{i},{mi},{},{},{}\n",
            p.x * 1e3,
            p.y * 1e3,
            p.z * 1e3
        ));
    }
    let f = dir.path().join("box.csv");
    std::fs::write(&f, &csv).unwrap();
    let body = mass::read_components(&f, Frame::body(), Products::Integral).unwrap();
    let b = body.to_body().unwrap();
    println!(
        "box in body axes: Ixy = {:.6e} (expected {:.6e}), Ixz = {:.2e}, Iyz = {:.2e}",
        b.ixy, ixy, b.ixz, b.iyz
    );
    assert!((b.ixy - ixy).abs() < 1e-12, "{} vs {ixy}", b.ixy);
    assert!(b.ixz.abs() < 1e-12 && b.iyz.abs() < 1e-12);
    assert!((body.mass - m).abs() < 1e-12);
    assert!((body.cg.unwrap() - at).norm() < 1e-12);
    // Ixx = integral (y^2 + z^2).
    let ixx: f64 = pts
        .iter()
        .map(|(mi, p)| mi * ((p.y - at.y).powi(2) + (p.z - at.z).powi(2)))
        .sum();
    assert!((b.ixx - ixx).abs() < 1e-12);
    // The same numbers declared in a CAD frame x aft, y right, z up: x and z flip, so Ixy and
    // Iyz change sign, Ixz keeps it.
    let cad = mass::read_components(
        &f,
        Frame::parse("x=aft y=right z=up").unwrap(),
        Products::Integral,
    )
    .unwrap();
    let c = cad.to_body().unwrap();
    assert!((c.ixy + ixy).abs() < 1e-12);
    assert!((c.ixx - b.ixx).abs() < 1e-15 && (c.izz - b.izz).abs() < 1e-15);
    // A tilted box (phi about x as well) gives Iyz and Ixz; check against J = R J0 R^T.
    let rot2 = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.2) * rot;
    let pts2 = corners(m, dims, &rot2, Vector3::zeros());
    let mut csv2 = String::from("name,mass,x,y,z\n");
    for (i, (mi, p)) in pts2.iter().enumerate() {
        csv2.push_str(&format!("c{i},{mi},{},{},{}\n", p.x, p.y, p.z));
    }
    let f2 = dir.path().join("box2.csv");
    std::fs::write(&f2, &csv2).unwrap();
    let t = mass::read_components(&f2, Frame::body(), Products::Integral)
        .unwrap()
        .to_body()
        .unwrap();
    let s2 = |k: usize| m * dims[k].powi(2) / 4.0;
    let j0 = Matrix3::from_diagonal(&Vector3::new(s2(1) + s2(2), s2(0) + s2(2), s2(0) + s2(1)));
    let r = rot2.matrix();
    let j = r * j0 * r.transpose();
    assert!((t.ixz + j[(0, 2)]).abs() < 1e-12 && (t.iyz + j[(1, 2)]).abs() < 1e-12);
    assert!(
        t.iyz.abs() > 1e-4,
        "tilted box should have a y-z product: {}",
        t.iyz
    );
}

#[test]
fn avcaaf_mass_files() {
    let comp = mass::read_components(
        &repo("mass/avcaaf_components.csv"),
        Frame::body(),
        Products::Integral,
    )
    .unwrap();
    assert!((comp.mass - 0.5099).abs() < 1e-12, "{}", comp.mass);
    assert!(comp.tensor.is_none());
    let rep = mass::read_report(
        &repo("mass/avcaaf.m_p"),
        Frame::parse("x=fwd y=left z=up").unwrap(),
        Products::Integral,
    )
    .unwrap();
    assert!((rep.mass - 0.5099).abs() < 1e-15);
    let b = rep.to_body().unwrap();
    // Table 5-2 after the frame conversion (as flight_logs/avcaaf/avcaaf_truth.toml).
    for (got, want) in [
        (b.ixx, 1.127e-3),
        (b.iyy, 6.604e-3),
        (b.izz, 7.130e-3),
        (b.ixy, 3.920e-5),
        (b.ixz, 3.798e-4),
        (b.iyz, -9.670e-6),
    ] {
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
    }
}

#[test]
fn mass_input_errors_name_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.csv");
    std::fs::write(&f, "name,mass_g,x,y,z\na,10,0,0,0\nb,ten,0,0,0\n").unwrap();
    let e = mass::read_components(&f, Frame::body(), Products::Integral)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.csv") && e.contains("line 3") && e.contains("mass_g"),
        "{e}"
    );
    let r = dir.path().join("r.m_p");
    std::fs::write(&r, "MASS = 1.0 KILOGRAM\nINERTIA at CENTER OF GRAVITY with respect to _X coordinate frame:  (KILOGRAM * MM^2)\nINERTIA TENSOR:\nIxx Ixy Ixz 1 0 0\nIyx Iyy Iyz 0 x 0\nIzx Izy Izz 0 0 1\n").unwrap();
    let e = mass::read_report(&r, Frame::body(), Products::Tensor)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 5") && e.contains("Iyy"), "{e}");
    assert!(Frame::parse("x=fwd y=right z=up").is_err()); // left-handed
    assert!(Frame::parse("x=fwd y=fwd z=down").is_err());
}

#[test]
fn report_units_and_tensor_convention() {
    // Tensor-form entries in KILOGRAM * MM^2 about the origin, CG given: moved to the CG.
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path().join("t.m_p");
    std::fs::write(
        &r,
        "MASS = 2.0000000e+03 GRAM\n\nCENTER OF GRAVITY with respect to _X coordinate frame:\nX Y Z   1.0000000e+02  0.0000000e+00  0.0000000e+00  MM\n\nINERTIA with respect to _X coordinate frame:  (KILOGRAM * MM^2)\n\nINERTIA TENSOR:\nIxx Ixy Ixz  1.0e+03 -5.0e+01 0.0\nIyx Iyy Iyz -5.0e+01  3.0e+04 0.0\nIzx Izy Izz  0.0 0.0  3.0e+04\n",
    )
    .unwrap();
    let d = mass::read_report(&r, Frame::body(), Products::Tensor).unwrap();
    let b = d.to_body().unwrap();
    assert!((d.mass - 2.0).abs() < 1e-12);
    // Iyy at CG = 3e4 kg mm^2 - 2 kg * (100 mm)^2 = 1e4 kg mm^2 = 1e-2 kg m^2.
    assert!((b.iyy - 1e-2).abs() < 1e-12, "{}", b.iyy);
    // Tensor entry -50 kg mm^2 means integral(x y dm) = +5e-5 kg m^2.
    assert!((b.ixy - 5e-5).abs() < 1e-15, "{}", b.ixy);
}

#[test]
fn moments_move_from_the_reference_point_to_the_cg() {
    use mavid::ingest::{transfer_to_cg, Derivative};
    let d = |c: Coef, t: &str, v: f64| Derivative {
        coef: c,
        term: Monomial::parse(t).unwrap(),
        value: v,
        field: String::new(),
    };
    let mut s = DerivativeSet {
        derivatives: vec![
            d(Coef::CL, "alpha", 5.0),
            d(Coef::Cm, "alpha", -0.5),
            d(Coef::CY, "beta", -0.7),
            d(Coef::Cn, "beta", 0.3),
        ],
        ..Default::default()
    };
    // Reference point 0.01 m ahead of the CG, chord 0.1: lift there pitches the nose up,
    // Cm_alpha += 0.1 * 5 = 0.5; side force there yaws: Cn_beta += (0.01 / 0.6) * -0.7.
    transfer_to_cg(&mut s, [0.01, 0.0, 0.0], 0.6, 0.1);
    assert!((val(&s, Coef::Cm, "alpha") - 0.0).abs() < 1e-12);
    assert!((val(&s, Coef::Cn, "beta") - (0.3 - 0.7 * 0.01 / 0.6)).abs() < 1e-12);
    assert!((val(&s, Coef::CL, "alpha") - 5.0).abs() < 1e-15);
}

#[test]
fn avl_stability_to_body_rotation_matches_avls_own_body_axis_output() {
    // The same B737 run written by AVL both as .st (stability axes) and .sb (body axes,
    // "Standard axis orientation, X fwd, Z down"): rotating the .st derivatives by alpha must
    // give the .sb numbers (to the 6 printed decimals). Clv, Cnv are per v/V, i.e. per beta.
    let st = avl::read(&sample("avl/AVLWrapper_b737.st"), &[], AngleUnit::PerDeg).unwrap();
    let sb_text = std::fs::read_to_string(sample("avl/AVLWrapper_b737.sb")).unwrap();
    let sb = avl::parse_raw(&sb_text, "b737.sb").unwrap();
    for (coef, term, field) in [
        (Coef::Cl, "beta", "Clv"),
        (Coef::Cn, "beta", "Cnv"),
        (Coef::Cl, "p_hat", "Clp"),
        (Coef::Cl, "r_hat", "Clr"),
        (Coef::Cn, "p_hat", "Cnp"),
        (Coef::Cn, "r_hat", "Cnr"),
        (Coef::CY, "p_hat", "CYp"),
        (Coef::CY, "r_hat", "CYr"),
        (Coef::Cm, "q_hat", "Cmq"),
    ] {
        let ours = val(&st, coef, term);
        let avl_body = sb.get(field).unwrap();
        println!("{coef} {term:6}: .st rotated {ours:10.6}   .sb {field} {avl_body:10.6}");
        assert!(
            (ours - avl_body).abs() < 2e-6,
            "{coef} {term}: {ours} vs {field} = {avl_body}"
        );
    }
    // A .sb is not a stability file: refused by name.
    for sb in ["avl/AVLWrapper_b737.sb", "avl/AVLWrapper_aircraft-1.sb"] {
        let e = avl::read(&sample(sb), &[], AngleUnit::PerDeg).unwrap_err();
        assert!(
            e.to_string().contains("give the .sb as its body_axes"),
            "{e}"
        );
    }
}

#[test]
fn avl_constant_terms_leave_out_the_trim_deflections_of_the_mapped_controls() {
    // AVL trims with its controls: the constant term is the coefficient with mavid's controls
    // at zero. By hand from the B737 .st: Cmtot 0, Cma -1.884644 at alpha 1.91840 deg, the
    // elevator (d4) at 0.89680 deg with Cmd4 -0.071575 per deg.
    let b737 = sample("avl/AVLWrapper_b737.st");
    let elevator = [ctl("elevator", Regressor::DeSym, 1.0)];
    let s = avl::read(&b737, &elevator, AngleUnit::PerDeg).unwrap();
    let a = 1.91840f64.to_radians();
    let by_hand = 0.0 - (-1.884644) * a - (-0.071575) * 0.89680;
    let cm0 = val(&s, Coef::Cm, "1");
    assert!((cm0 - by_hand).abs() < 1e-12, "{cm0} vs {by_hand}");
    assert!((cm0 - 0.1273).abs() < 5e-5, "{cm0}");
    // CL: CLtot 0.54444 - CLa alpha - CLd4 d4.
    let cl0 = 0.54444 - 7.299206 * a - 0.015022 * 0.89680;
    assert!((val(&s, Coef::CL, "1") - cl0).abs() < 1e-12);
    // An unmapped elevator keeps its deflection inside the constant term.
    let s = avl::read(&b737, &[], AngleUnit::PerDeg).unwrap();
    assert!((val(&s, Coef::Cm, "1") - 1.884644 * a).abs() < 1e-12);
    // The Supra (AVL 3.52): Cmtot ~ 0, Cma -0.6890394, alpha 3.7096090 deg, elevator (d03)
    // at -0.9818777 deg with Cmd03 -0.03042236 per deg.
    let supra = sample("avl/AVLWrapper_avl352_supra.st");
    let s = avl::read(&supra, &elevator, AngleUnit::PerDeg).unwrap();
    let a = 3.709608961378886f64.to_radians();
    let by_hand = -3.89011739487799E-16
        - (-6.890394233604423E-01) * a
        - (-3.042235899570256E-02) * (-9.818777433702485E-01);
    let cm0 = val(&s, Coef::Cm, "1");
    assert!((cm0 - by_hand).abs() < 1e-12, "{cm0} vs {by_hand}");
    assert!((cm0 - 0.0147).abs() < 5e-5, "{cm0}");
}

#[test]
fn derivatives_a_file_lacks_are_listed_as_absent_not_zero() {
    // The classic .st layout prints no CD derivatives; the texport's pitch-rate block is the
    // roll-rate block again (Tornado's export bug).
    let s = avl::read(&sample("avl/AVLWrapper_b737.st"), &[], AngleUnit::PerDeg).unwrap();
    let absent = |s: &DerivativeSet, c: Coef, t: &str| {
        let m = Monomial::parse(t).unwrap();
        s.absent.iter().any(|a| a.coef == c && a.term == m) && s.get(c, &m).is_none()
    };
    for t in ["alpha", "beta", "p_hat", "q_hat", "r_hat"] {
        assert!(absent(&s, Coef::CD, t), "CD {t}");
    }
    assert!(!absent(&s, Coef::CL, "alpha"));
    let s = avl::read(
        &sample("avl/AVLWrapper_avl352_supra.st"),
        &[],
        AngleUnit::PerDeg,
    )
    .unwrap();
    assert!(s.absent.is_empty(), "{:?}", s.absent);
    let t = tornado::read(
        &sample("tornado/c182_q1_texport.txt"),
        &[],
        AngleUnit::PerRad,
    )
    .unwrap();
    for c in Coef::ALL {
        assert!(absent(&t, c, "q_hat"), "{c} q_hat");
    }
}

#[test]
fn avl_mass_file_gives_mass_cg_and_inertia_in_body_axes() {
    // allegro.mass: 13 items in grams and inches (Lunit = 0.0254 m, Munit = 0.001 kg), AVL's
    // axes x aft, y right, z up. Figures from an independent sum over the file's rows:
    // M = 514 g, CG (0.0873286, 0, 0.0124035) m in AVL's axes, inertia about the CG by the
    // parallel-axis theorem.
    use mavid::ingest::avl_input;
    let md = avl_input::read_mass(&sample("avl/allegro.mass"), Products::Integral).unwrap();
    assert!((md.mass - 0.514).abs() < 1e-12);
    let cg = md.cg_body().unwrap();
    assert!((cg.x + 0.087_328_560_311_284).abs() < 1e-12, "{cg}");
    assert!(cg.y.abs() < 1e-15 && (cg.z + 0.012_403_501_945_525).abs() < 1e-12);
    let b = md.to_body().unwrap();
    assert!((b.ixx - 0.063_915_633_433_696_5).abs() < 1e-12, "{b:?}");
    assert!((b.iyy - 0.019_656_801_052_831).abs() < 1e-12);
    assert!((b.izz - 0.082_788_655_459_135).abs() < 1e-12);
    // integral(x z dm): both axes flip between AVL's frame and the body's, so the sign stays.
    assert!((b.ixz - 7.207_913_285_914e-4).abs() < 1e-12);
    assert!(b.ixy.abs() < 1e-15 && b.iyz.abs() < 1e-15);

    // Multiplier and adder lines apply to the lines after them; units are required.
    let text = "Lunit = 1 m\nMunit = 1 kg\n* 2 1 1 1 1 1 1\n+ 0 0.5 0 0 0 0 0\n1 0 0 0 0 0 0\n* 1 1 1 1 1 1 1\n+ 0 0 0 0 0 0 0\n2 -1 0 0 0 0 0 ! nose\n";
    let md = avl_input::parse_mass(text, "t.mass", Products::Integral).unwrap();
    assert_eq!(md.mass, 4.0);
    // Items at x = 0.5 (2 kg) and -1 (2 kg): CG at x = -0.25 aft-positive, Iyy = 2 (0.75^2) * 2.
    assert!((md.cg.unwrap().x + 0.25).abs() < 1e-15);
    assert!((md.to_body().unwrap().iyy - 2.25).abs() < 1e-12);
    for (text, want) in [
        ("1 0 0 0 0 0 0\n", "before the Lunit and Munit lines"),
        (
            "Lunit = 1 furlong\nMunit = 1 kg\n1 0 0 0 0 0 0\n",
            "furlong",
        ),
        (
            "Lunit = 1 m\nMunit = 1 kg\n1 0 0 0 0 0 0 0\n",
            "7 (no products of inertia) or 10",
        ),
        (
            "Lunit = 1 m\nMunit = 1 kg\n1 0 x 0 0 0 0\n",
            "line 3, field \"y\"",
        ),
        (
            "Lunit = 1 m\nMunit = 1 kg\n-1 0 0 0 0 0 0\n",
            "negative mass",
        ),
    ] {
        let e = avl_input::parse_mass(text, "t.mass", Products::Integral)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.mass") && e.contains(want), "{e}");
    }
}

#[test]
fn avl_geometry_file_header_and_body_axis_cross_check() {
    use mavid::ingest::avl_input;
    let g = avl_input::read_geometry(&sample("avl/AVLWrapper_supra.avl")).unwrap();
    assert_eq!(g.title, "Supra 3.4m F3J");
    assert_eq!((g.sref, g.cref, g.bref), (1034.0, 7.60, 133.86));
    assert_eq!(g.reference_point, [3.750, 0.0, 1.5]);
    let g = avl_input::read_geometry(&sample("avl/allegro.avl")).unwrap();
    assert_eq!((g.sref, g.cref, g.bref, g.mach), (530.0, 6.6, 78.6, 0.0));
    let e = avl_input::parse_geometry("Plane\n0.0\n0 0 0\n100 x 10\n", "p.avl")
        .unwrap_err()
        .to_string();
    assert!(e.contains("p.avl: line 4, field \"Cref\""), "{e}");

    // The same run as .st and .sb, both layouts: every derivative both print agrees once the
    // .st's are rotated to body axes.
    let raw = |p: &str| avl::parse_raw(&std::fs::read_to_string(sample(p)).unwrap(), p).unwrap();
    for (st, sb, n) in [
        ("avl/AVLWrapper_b737.st", "avl/AVLWrapper_b737.sb", 31),
        (
            "avl/AVLWrapper_avl352_supra.st",
            "avl/AVLWrapper_avl352_supra.sb",
            27,
        ),
    ] {
        let (compared, bad) = avl::body_axis_check(&raw(st), &raw(sb));
        assert!(bad.is_empty(), "{st}: {bad:?}");
        assert_eq!(compared, n, "{st}");
    }
    // A changed .sb value is found and named.
    let mut sb = raw("avl/AVLWrapper_b737.sb");
    sb.values.insert("Cnr".into(), -0.4);
    let (_, bad) = avl::body_axis_check(&raw("avl/AVLWrapper_b737.st"), &sb);
    assert_eq!(bad.len(), 1);
    assert!(bad[0].starts_with("Cnr: the .st gives -0.485"), "{bad:?}");
}

#[test]
fn avl_side_force_per_beta_carries_the_profile_drag() {
    // mavid's CY is along body y with no sideslip rotation of the drag: CY_beta is AVL's
    // body-axis CYv = CYb - CDvis (Supra: -0.2303605 - 0.015), not the stability-axis CYb.
    let s = avl::read(
        &sample("avl/AVLWrapper_avl352_supra.st"),
        &[],
        AngleUnit::PerDeg,
    )
    .unwrap();
    let want = -2.303605444603359E-01 - 1.5E-02;
    assert!((val(&s, Coef::CY, "beta") - want).abs() < 1e-15);
    assert!((val(&s, Coef::CY, "beta") - -2.453605444603358E-01).abs() < 1e-12);
}
