//! Trim, linearization and modes against the thesis (section 5.6) and the AVCAAF truth model.

use mavid::dynamics::{rk4_step, Plant, StateVec};
use mavid::environment::Atmosphere;
use mavid::linear::decoupled::{self, Axes};
use mavid::linear::jacobian::{self, iy, Ctl, Linear};
use mavid::linear::modes::{analyze, Analysis, Scales};
use mavid::linear::trim::{self, Condition, TrimError, Turn};
use mavid::model::Aircraft;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

const TRUTH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/flight_logs/avcaaf/avcaaf_truth.toml"
);

fn truth() -> Aircraft {
    mavid::model::load(Path::new(TRUTH)).expect("truth model").0
}

fn names(s: &str) -> Vec<String> {
    s.split(',').map(str::to_string).collect()
}

/// Thesis Alon at alpha = 5 deg (section 5.6.1).
fn alon() -> DMatrix<f64> {
    DMatrix::from_row_slice(
        4,
        4,
        &[
            -0.1799, 0.4617, 0.0, -9.81, //
            -1.1198, -9.4678, 13.0, 0.0, //
            0.0942, -1.8271, -3.2945, 0.0, //
            0.0, 0.0, 1.0, 0.0,
        ],
    )
}

/// Thesis Alat at alpha = 5 deg (section 5.6.2), states beta, p, r, phi.
fn alat() -> DMatrix<f64> {
    DMatrix::from_row_slice(
        4,
        4,
        &[
            -0.7661, -0.0074, -0.0578, 0.7546, //
            -111.8602, -13.1591, 10.8419, 0.0, //
            157.6609, 0.2247, -3.6182, 0.0, //
            0.0, 1.0, 0.0, 0.0,
        ],
    )
}

fn thesis_scales() -> Scales {
    Scales {
        v0: Some(13.0),
        b: Some(0.6096),
        c: Some(0.093),
    }
}

/// Agreement with a thesis figure to 4 significant digits: within half a unit of the 4th
/// significant digit, or of the last printed digit where the thesis prints fewer (it prints
/// four decimals: 0.0664 has three significant digits).
fn agrees4(mine: f64, thesis: f64) -> bool {
    let e = thesis.abs().log10().floor() as i32;
    let tol = (0.5 * 10f64.powi(e - 3)).max(0.5e-4);
    (mine - thesis).abs() <= tol
}

fn print_table(title: &str, an: &Analysis) {
    println!(
        "{title}\n{:<14} {:>12} {:>10}",
        "mode", "wn (rad/s)", "zeta"
    );
    for m in &an.modes {
        println!("{:<14} {:>12.4} {:>10.4}", m.name, m.wn, m.zeta);
    }
}

fn print_vectors(an: &Analysis) {
    for m in &an.modes {
        let cells: Vec<String> = m
            .eigenvector
            .iter()
            .map(|c| format!("{} {:.4} {:.2}deg", c.state, c.magnitude, c.phase_deg))
            .collect();
        println!("  {:<12} {}", m.name, cells.join(", "));
    }
}

#[test]
fn table_5_6_longitudinal_modes_from_the_thesis_alon() {
    let an = analyze(&alon(), &names("u,w,q,theta"), &thesis_scales()).unwrap();
    print_table("Table 5-6 (mavid)", &an);
    print_vectors(&an);
    let expect = [
        ("phugoid", 0.7173, 0.0664),
        ("short period", 7.4846, 0.8582),
    ];
    assert_eq!(an.modes.len(), 2);
    for (name, wn, zeta) in expect {
        let m = an.mode(name).unwrap_or_else(|| panic!("no {name}"));
        assert!(agrees4(m.wn, wn), "{name} wn {} vs {wn}", m.wn);
        assert!(agrees4(m.zeta, zeta), "{name} zeta {} vs {zeta}", m.zeta);
    }
    // Table 5-7, non-dimensional, theta = 1 at 0 deg; u/u0, w/u0, q c/(2 u0) of the thesis.
    // Its phugoid column mixes the two conjugate eigenvectors (u and q phases of lambda with
    // negative imaginary part, w of the positive one: no eigenvector of a real matrix does
    // that), so the phugoid phases are compared in magnitude only; mavid reports the
    // eigenvector of the eigenvalue with positive imaginary part throughout.
    let sp = an.mode("short period").unwrap();
    let ph = an.mode("phugoid").unwrap();
    let t57 = [
        (
            sp,
            [
                (0.1518, -8.22),
                (1.5590, 98.00),
                (0.0268, 149.12),
                (1.0, 0.0),
            ],
        ),
        (
            ph,
            [
                (1.0264, -102.05),
                (0.0478, -69.12),
                (0.0026, -93.81),
                (1.0, 0.0),
            ],
        ),
    ];
    for (m, cells) in t57 {
        for (c, (mag, ph)) in m.eigenvector.iter().zip(cells) {
            assert!(
                (c.magnitude - mag).abs() < 6e-4 * mag.max(0.1) + 5e-5,
                "{} {}: {} vs {mag}",
                m.name,
                c.state,
                c.magnitude
            );
            let dph = if m.name == "phugoid" {
                c.phase_deg.abs() - f64::abs(ph)
            } else {
                c.phase_deg - ph
            };
            assert!(
                dph.abs() < 0.02,
                "{} {}: {} vs {ph}",
                m.name,
                c.state,
                c.phase_deg
            );
        }
    }
}

#[test]
fn table_5_9_lateral_modes_from_the_thesis_alat() {
    let an = analyze(&alat(), &names("beta,p,r,phi"), &thesis_scales()).unwrap();
    print_table("Table 5-9 (mavid)", &an);
    print_vectors(&an);
    let expect = [
        ("spiral", 2.0888, -1.0),
        ("dutch roll", 5.7078, 0.4526),
        ("roll", 14.4649, 1.0),
    ];
    assert_eq!(an.modes.len(), 3);
    for (name, wn, zeta) in expect {
        let m = an.mode(name).unwrap_or_else(|| panic!("no {name}"));
        assert!(agrees4(m.wn, wn), "{name} wn {} vs {wn}", m.wn);
        assert!(agrees4(m.zeta, zeta), "{name} zeta {} vs {zeta}", m.zeta);
    }
    // With psi (psi_dot = r) the eigenvectors of Tables 5-10 and 5-11.
    let mut a5 = DMatrix::zeros(5, 5);
    a5.view_mut((0, 0), (4, 4)).copy_from(&alat());
    a5[(4, 2)] = 1.0;
    let an5 = analyze(&a5, &names("beta,p,r,phi,psi"), &thesis_scales()).unwrap();
    print_vectors(&an5);
    assert!(an5.mode("heading").is_some_and(|m| m.wn == 0.0));
    let roll = an5.mode("roll").unwrap();
    let spiral = an5.mode("spiral").unwrap();
    let dr = an5.mode("dutch roll").unwrap();
    let close = |m: &mavid::linear::modes::Mode, k: usize, mag: f64, ph: f64| {
        let c = &m.eigenvector[k];
        let dph = ((c.phase_deg - ph + 540.0) % 360.0) - 180.0;
        assert!(
            (c.magnitude - mag).abs() < 2e-3 * mag.max(0.05) + 1e-4 && dph.abs() < 1.0,
            "{} {}: {} {} vs {mag} {ph}",
            m.name,
            c.state,
            c.magnitude,
            c.phase_deg
        );
    };
    // Table 5-10 (roll, spiral) and 5-11 (dutch roll): p, r, phi, psi. The tables' "v" is
    // beta / u0 (0.0045 = 0.0581 / 13 for the roll mode): beta divided once more by u0.
    for (m, v) in [(roll, 0.0045), (spiral, 0.0057), (dr, 0.0160)] {
        let b = m.eigenvector[0].magnitude / 13.0;
        assert!((b - v).abs() < 0.6e-4, "{}: beta/u0 {b} vs {v}", m.name);
    }
    for (k, mag, ph) in [
        (1, 0.3392, 180.0),
        (2, 0.0268, 0.0),
        (3, 1.0, 0.0),
        (4, 0.0791, 180.0),
    ] {
        close(roll, k, mag, ph);
    }
    for (k, mag, ph) in [
        (1, 0.0220, 0.0),
        (2, 0.0490, 0.0),
        (3, 0.4502, 0.0),
        (4, 1.0, 0.0),
    ] {
        close(spiral, k, mag, ph);
    }
    for (k, mag, ph) in [
        (1, 0.1338, 116.91),
        (2, 0.1446, 162.61),
        (3, 1.0, 0.0),
        (4, 1.0801, 45.70),
    ] {
        close(dr, k, mag, ph);
    }
}

fn trim13() -> (Aircraft, Plant, trim::Trim) {
    let ac = truth();
    let plant = Plant::new(&ac, Atmosphere::Standard1976);
    let t = trim::trim(&ac, &plant, &Condition::level(13.0, 100.0)).expect("trim");
    (ac, plant, t)
}

#[test]
fn avcaaf_trim_matches_the_flight_test_readme() {
    let (_, plant, t) = trim13();
    println!(
        "trim: alpha {:.6} deg theta {:.6} deg de_sym {:.7} thr {:.6} residual {:.2e} ({} it)",
        t.alpha.to_degrees(),
        t.theta.to_degrees(),
        t.de_sym,
        t.thr,
        t.residual,
        t.iterations
    );
    assert!(t.residual < 1e-8, "residual {}", t.residual);
    // README: alpha = theta = 9.2411 deg, de_sym = -0.041453, thr = 0.28301: five significant
    // digits, truncated (not rounded) - each value lies within one unit of its last digit.
    let within = |v: f64, lo: f64, hi: f64| v >= lo && v < hi;
    assert!(within(t.alpha.to_degrees(), 9.2411, 9.2412));
    assert!(within(t.theta.to_degrees(), 9.2411, 9.2412));
    assert!(within(-t.de_sym, 0.041453, 0.041454));
    assert!(within(t.thr, 0.28301, 0.28302));
    assert!(t.beta.abs() < 1e-10 && t.de_asy.abs() < 1e-10 && t.dr.abs() < 1e-10);
    // The plant itself is at rest in the trim (independent of the solver's own residual).
    let e = plant.evaluate(&t.state(), &t.surfaces(), &Default::default());
    for i in 3..13 {
        assert!(e.xdot[i].abs() < 1e-8, "x_dot[{i}] = {}", e.xdot[i]);
    }
}

#[test]
fn turning_and_climbing_trims_are_steady() {
    let ac = truth();
    let plant = Plant::new(&ac, Atmosphere::Standard1976);
    let mut c = Condition::level(14.0, 100.0);
    c.turn = Turn::Bank(20f64.to_radians());
    let t = trim::trim(&ac, &plant, &c).expect("banked turn");
    assert!(t.residual < 1e-8);
    // Coordinated: psi_dot = g tan(phi) / V to first order in beta.
    let expect = mavid::G0 * t.phi.tan() / 14.0;
    assert!(
        (t.turn_rate - expect).abs() < 0.02 * expect,
        "{} vs {expect}",
        t.turn_rate
    );
    let e = plant.evaluate(&t.state(), &t.surfaces(), &Default::default());
    assert!(e.specific_force.y.abs() < 1e-8);
    // Given the rate instead: the same turn back.
    let mut c2 = c;
    c2.turn = Turn::Rate(t.turn_rate);
    let t2 = trim::trim(&ac, &plant, &c2).expect("rate turn");
    assert!((t2.phi - 20f64.to_radians()).abs() < 1e-8);
    // The modes of the banked turn keep their names: the slow altitude mode, which also drifts
    // the heading in a turn, is not taken for a second spiral.
    let r = mavid::linear::analyze(&ac, Atmosphere::Standard1976, &c, Axes::Stability).unwrap();
    print_table("AVCAAF, 14 m/s, 20 deg bank", &r.full);
    for name in [
        "short period",
        "phugoid",
        "dutch roll",
        "roll",
        "spiral",
        "altitude",
        "heading",
    ] {
        assert!(r.full.mode(name).is_some(), "turn: no {name}");
    }
    assert!(r.full.modes.iter().all(|m| !m.name.ends_with(" 2")));
    let mut c3 = Condition::level(13.0, 100.0);
    c3.gamma = 3f64.to_radians();
    let t3 = trim::trim(&ac, &plant, &c3).expect("climb");
    let hdot = t3.condition.speed * (t3.theta - t3.alpha).sin();
    assert!((hdot - 13.0 * 3f64.to_radians().sin()).abs() < 1e-8);
    assert!(t3.thr > 0.28301);
}

#[test]
fn failed_trims_say_why() {
    let ac = truth();
    let plant = Plant::new(&ac, Atmosphere::Standard1976);
    // 8 m/s needs about -0.48 rad of elevator; the limit is 0.349.
    match trim::trim(&ac, &plant, &Condition::level(8.0, 100.0)) {
        Err(TrimError::Failed { reasons, closest }) => {
            assert!(
                reasons.iter().any(|r| r.contains("elevator saturated")),
                "{reasons:?}"
            );
            assert!(closest.de_sym < -0.349);
        }
        other => panic!("expected elevator saturation, got {other:?}"),
    }
    // 18 m/s: T = thr (3.2 - 0.16 V) is 0.32 N at full throttle, less than the drag.
    match trim::trim(&ac, &plant, &Condition::level(18.0, 100.0)) {
        Err(TrimError::Failed { reasons, closest }) => {
            assert!(
                reasons.iter().any(|r| r.contains("throttle saturated")),
                "{reasons:?}"
            );
            assert!(closest.thr > 1.0 && closest.residual < 1e-9);
        }
        other => panic!("expected throttle saturation, got {other:?}"),
    }
    // A lift curve that peaks at CL 0.62: 10 m/s needs CL of about 1.5.
    let text = std::fs::read_to_string(TRUTH)
        .unwrap()
        .replace("value = 10.5381", "value = -15.0");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("stall.toml");
    std::fs::write(&p, text).unwrap();
    let (stall, _) = mavid::model::load(&p).unwrap();
    let sp = Plant::new(&stall, Atmosphere::Standard1976);
    match trim::trim(&stall, &sp, &Condition::level(10.0, 100.0)) {
        Err(TrimError::Failed { reasons, .. }) => {
            assert!(
                reasons.iter().any(|r| r.contains("CL maximum")),
                "{reasons:?}"
            );
        }
        other => panic!("expected past CL max, got {other:?}"),
    }
}

fn lin13() -> (Aircraft, Plant, trim::Trim, Linear) {
    let (ac, plant, t) = trim13();
    let lin = jacobian::linearize(&plant, &t);
    (ac, plant, t, lin)
}

#[test]
fn jacobian_is_stable_to_step_size_and_agrees_with_richardson() {
    let (_, plant, t, lin) = lin13();
    assert!(lin.check < 1e-7, "Richardson vs central: {}", lin.check);
    let y0 = lin.y0;
    let u0 = Ctl::from(t.controls());
    let big = lin.a.amax().max(lin.b.amax());
    for f in [0.1, 10.0] {
        let l2 = jacobian::linearize_at(&plant, &y0, &u0, f);
        let da = (l2.a - lin.a).amax() / big;
        let db = (l2.b - lin.b).amax() / big;
        println!("step x{f}: max change {da:.2e} (A), {db:.2e} (B)");
        assert!(da < 1e-7 && db < 1e-7, "step x{f}: {da} {db}");
    }
    // Known entries: w_dot from q is u0 (+ Zq), theta_dot from q is cos(phi) = 1.
    assert!((lin.a[(iy::THETA, iy::Q)] - 1.0).abs() < 1e-9);
    assert!((lin.a[(iy::U, iy::THETA)] + mavid::G0 * t.theta.cos()).abs() < 1e-7);
    // h_dot = -w_dot... kinematics: h_dot = u sin(theta) - w cos(theta) at phi = 0.
    assert!((lin.a[(iy::H, iy::U)] - t.theta.sin()).abs() < 1e-9);
}

/// Longitudinal and lateral doublets through the nonlinear plant and the linear models.
fn doublet(t: f64, amp: f64, start: f64, half: f64) -> f64 {
    if t >= start && t < start + half {
        amp
    } else if t >= start + half && t < start + 2.0 * half {
        -amp
    } else {
        0.0
    }
}

/// Max |nonlinear - linear| over max |nonlinear| for each listed output of `model` ("lon",
/// "lat" in stability axes, "full" in body axes), simulating `secs` s from trim with input `k`
/// (0 de_sym, 2 dr) given a doublet of `amp_deg` with halves of `half` s from t = 0.1 s. Both
/// RK4 at 1 ms with the input held over each step.
fn compare(
    k: usize,
    amp_deg: f64,
    half: f64,
    secs: f64,
    outputs: &[(&str, usize)],
    model: &str,
) -> Vec<(String, f64, f64)> {
    let (_, plant, t, lin) = lin13();
    let dt = 1e-3;
    let steps = (secs / dt).round() as usize;
    let amp = amp_deg.to_radians();
    let mut x: StateVec = t.state();
    let base = t.surfaces();
    let tr = lin.stability_transform();
    let (lon, lat) = (
        decoupled::longitudinal(&lin, Axes::Stability),
        decoupled::lateral(&lin, Axes::Stability),
    );
    let (am, bm, sel, ucol): (DMatrix<f64>, DMatrix<f64>, Vec<usize>, usize) = match model {
        "lon" => (lon.a, lon.b, vec![iy::U, iy::W, iy::Q, iy::THETA], 0),
        "lat" => (lat.a, lat.b, vec![iy::V, iy::P, iy::R, iy::PHI, iy::PSI], 1),
        _ => (
            lin.a_dyn(),
            DMatrix::from_fn(12, 4, |i, j| lin.b[(i, j)]),
            (0..12).collect(),
            k,
        ),
    };
    let v0 = lin.v0();
    let to_model = |d: &jacobian::Y| -> DVector<f64> {
        let s = if model == "full" { *d } else { tr * d };
        let mut v = DVector::from_iterator(sel.len(), sel.iter().map(|&i| s[i]));
        if model == "lat" {
            v[0] /= v0; // beta = v / V0 at beta0 = 0
        }
        v
    };
    let mut z = DVector::<f64>::zeros(am.nrows());
    let (mut nl, mut lv) = (vec![], vec![]);
    for i in 0..steps {
        let tm = (i as f64 + 0.5) * dt;
        let du = doublet(tm, amp, 0.1, half);
        let mut s = base;
        if k == 0 {
            s.de_l += du;
            s.de_r += du;
        } else {
            s.dr += du;
        }
        nl.push(to_model(&lin.deviation(&x, i as f64 * dt)));
        lv.push(z.clone());
        x = rk4_step(&plant, &x, &s, &Default::default(), dt);
        let f = |z: &DVector<f64>| &am * z + bm.column(ucol) * du;
        let k1 = f(&z);
        let k2 = f(&(&z + &k1 * (dt / 2.0)));
        let k3 = f(&(&z + &k2 * (dt / 2.0)));
        let k4 = f(&(&z + &k3 * dt));
        z += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
    }
    outputs
        .iter()
        .map(|(name, j)| {
            let peak = nl.iter().fold(0.0_f64, |m, v| m.max(v[*j].abs()));
            let err = nl
                .iter()
                .zip(&lv)
                .fold(0.0_f64, |m, (a, b)| m.max((a[*j] - b[*j]).abs()));
            (name.to_string(), peak, err / peak)
        })
        .collect()
}

const LON_OUT: [(&str, usize); 4] = [("u", 0), ("w", 1), ("q", 2), ("theta", 3)];
const FULL_LON_OUT: [(&str, usize); 4] = [
    ("u", iy::U),
    ("w", iy::W),
    ("q", iy::Q),
    ("theta", iy::THETA),
];

fn show(label: &str, r: &[(String, f64, f64)]) {
    for (name, peak, rel) in r {
        println!(
            "{label}: {name} peak {peak:.4e}, max error {:.2}% of peak",
            rel * 100.0
        );
    }
}

#[test]
fn elevator_doublet_nonlinear_matches_the_linear_models() {
    // A tiny doublet checks the linearization itself: every state to 0.5 % of its peak.
    for (model, outs) in [("full", &FULL_LON_OUT), ("lon", &LON_OUT)] {
        let r = compare(0, 0.001, 0.25, 6.0, outs, model);
        show(
            &format!("0.001 deg elevator doublet, 0.25 s halves, {model}"),
            &r,
        );
        for (name, _, rel) in &r {
            assert!(*rel < 0.005, "{model} {name}: {rel}");
        }
    }
    // 1 deg, short doublet (0.05 s halves): alpha, q and theta to 3 % of their peaks. The
    // speed, barely excited by so short a doublet, is set by second-order terms (8 %).
    for (model, outs) in [("full", &FULL_LON_OUT), ("lon", &LON_OUT)] {
        let r = compare(0, 1.0, 0.05, 6.0, outs, model);
        show(
            &format!("1 deg elevator doublet, 0.05 s halves, {model}"),
            &r,
        );
        for (name, _, rel) in &r[1..] {
            assert!(*rel < 0.03, "{model} {name}: {rel}");
        }
    }
    // 1 deg with 0.25 s halves moves alpha by 1.3 deg, over which this model's Cm slope
    // changes by half (Cm has alpha^2 and alpha^3 terms): the mismatch is second order,
    // halving with the amplitude (w, q, theta; u's error is of the order of u itself).
    let r1 = compare(0, 1.0, 0.25, 3.0, &FULL_LON_OUT, "full");
    let r2 = compare(0, 0.5, 0.25, 3.0, &FULL_LON_OUT, "full");
    show("1 deg elevator doublet, 0.25 s halves, full", &r1);
    show("0.5 deg elevator doublet, 0.25 s halves, full", &r2);
    for (a, b) in r1.iter().zip(&r2).skip(1) {
        let ratio = a.2 / b.2;
        assert!((ratio - 2.0).abs() < 0.3, "{}: error ratio {ratio}", a.0);
    }
}

#[test]
fn rudder_doublet_nonlinear_matches_the_linear_models() {
    let lat_out: [(&str, usize); 4] = [("beta", 0), ("p", 1), ("r", 2), ("phi", 3)];
    let full_out: [(&str, usize); 4] = [("v", iy::V), ("p", iy::P), ("r", iy::R), ("phi", iy::PHI)];
    for (model, outs) in [("lat", &lat_out), ("full", &full_out)] {
        let r = compare(2, 1.0, 0.25, 2.0, outs, model);
        show(&format!("1 deg rudder doublet, 0.25 s halves, {model}"), &r);
        for (name, _, rel) in &r {
            assert!(*rel < 0.03, "{model} {name}: {rel}");
        }
    }
}

#[test]
fn avcaaf_modes_are_named_and_consistent_across_models() {
    let ac = truth();
    let r = mavid::linear::analyze(
        &ac,
        Atmosphere::Standard1976,
        &Condition::level(13.0, 100.0),
        Axes::Stability,
    )
    .unwrap();
    print_table("AVCAAF full 12-state", &r.full);
    print_vectors(&r.full);
    print_table("AVCAAF longitudinal", &r.lon_modes);
    print_table("AVCAAF lateral", &r.lat_modes);
    for name in [
        "short period",
        "phugoid",
        "dutch roll",
        "roll",
        "spiral",
        "heading",
        "north",
        "east",
        "altitude",
    ] {
        assert!(r.full.mode(name).is_some(), "full model has no {name}");
    }
    // Decoupled and full models agree on the modes to a few percent (weak coupling).
    for (an, names) in [
        (&r.lon_modes, &["short period", "phugoid"][..]),
        (&r.lat_modes, &["dutch roll", "roll", "spiral"][..]),
    ] {
        for n in names {
            let a = an.mode(n).unwrap();
            let b = r.full.mode(n).unwrap();
            assert!(
                (a.wn - b.wn).abs() < 0.05 * b.wn,
                "{n}: {} vs {}",
                a.wn,
                b.wn
            );
        }
    }
    // The README's unstable spiral: +0.62 1/s.
    let s = r.full.mode("spiral").unwrap();
    assert!(
        (s.eigenvalue[0] - 0.62).abs() < 0.01,
        "spiral {}",
        s.eigenvalue[0]
    );
    assert_eq!(s.zeta, -1.0);
    // Derivatives: both columns present and the static ones close where the textbook is exact.
    let plant = Plant::new(&ac, Atmosphere::Standard1976);
    let d = decoupled::derivatives(&plant, &r.linear);
    for x in &d {
        println!(
            "{:<10} jacobian {:>12.5} textbook {:>12.5}",
            x.name, x.jacobian, x.textbook
        );
    }
    let get = |n: &str| d.iter().find(|x| x.name == n).unwrap();
    for n in ["Zw", "Mw", "Mq", "M_de_sym", "Y_beta", "Z_de_sym"] {
        let x = get(n);
        assert!(
            (x.jacobian - x.textbook).abs() < 0.05 * x.textbook.abs(),
            "{n}: {} vs {}",
            x.jacobian,
            x.textbook
        );
    }
}
