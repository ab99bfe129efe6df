//! mavid's own test flights (src/testflight) checked against the independent engine: the same
//! truth, manoeuvre and pilot flown by JSBSim made flight_logs/avcaaf/clean.csv.gz (and the
//! noisy and turbulent files). Also: the README's resulting ranges, the quiet trimmed start, the
//! noise statistics, turbulence and its seed, commands against positions, the lag in the
//! aircraft file, ingest reading the CSV, and the command line.

mod common;

use common::flight;
use mavid::dynamics::COLUMNS;
use mavid::dynamics::{ActuatorModel, Sample};
use mavid::environment::Turbulence;
use mavid::ingest::FlightLog;
use mavid::ingest::{load_log, LoadOptions, LogSpec};
use mavid::testflight::{
    add_noise, fly, fly_standard, range, samples_to_log, EdgeTiming, FlightOptions, LoggedSurfaces,
    StandardManoeuvre, TestFlight, NOISE_SIGMAS,
};
use std::path::Path;
use std::sync::OnceLock;

fn truth() -> mavid::model::Aircraft {
    mavid::model::load(&flight("avcaaf_truth.toml")).unwrap().0
}

fn reference(name: &str) -> FlightLog {
    FlightLog::read(&flight(&format!("{name}.gz"))).unwrap()
}

/// The clean flight with the table's exact edges, and with the reference generator's rounding.
fn clean(timing: EdgeTiming) -> &'static TestFlight {
    static EXACT: OnceLock<TestFlight> = OnceLock::new();
    static REF: OnceLock<TestFlight> = OnceLock::new();
    let cell = match timing {
        EdgeTiming::Exact => &EXACT,
        EdgeTiming::Reference => &REF,
    };
    cell.get_or_init(|| {
        let m = StandardManoeuvre::new().with_timing(timing);
        fly(&truth(), &m, &FlightOptions::default()).unwrap()
    })
}

struct Agreement {
    channel: &'static str,
    swing: f64,
    max: f64,
    rms: f64,
}

/// Per channel: max and rms |a - b| over the swing of b.
fn compare(a: &FlightLog, b: &FlightLog) -> Vec<Agreement> {
    assert_eq!(a.len(), b.len());
    COLUMNS[1..]
        .iter()
        .map(|&c| {
            let (x, y) = (a.col(c), b.col(c));
            let lo = y.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let swing = hi - lo;
            let (mut mx, mut ss) = (0.0f64, 0.0);
            for (p, q) in x.iter().zip(y) {
                mx = mx.max((p - q).abs());
                ss += (p - q).powi(2);
            }
            let rms = (ss / x.len() as f64).sqrt();
            Agreement {
                channel: c,
                swing,
                max: mx / swing,
                rms: rms / swing,
            }
        })
        .collect()
}

fn print(title: &str, rows: &[Agreement]) {
    println!("{title}\nchannel   swing        max/swing   rms/swing");
    for a in rows {
        println!(
            "{:<8}  {:<11.5}  {:<10.3e}  {:.3e}",
            a.channel, a.swing, a.max, a.rms
        );
    }
}

/// The strongest check: the whole 90 s closed-loop flight against JSBSim's, every channel.
///
/// Measured (max / rms of |mavid - JSBSim| over the channel's swing), with the reference
/// generator's edge rounding: V 0.07 / 0.017 %, alpha 0.28 / 0.05 %, beta 0.36 / 0.08 %,
/// p 0.39 / 0.08 %, q 0.45 / 0.07 %, r 0.40 / 0.08 %, phi 0.17 / 0.03 %, theta 0.13 / 0.03 %,
/// psi 0.15 / 0.03 %, ax 0.22 / 0.04 %, ay 0.36 / 0.07 %, az 0.29 / 0.05 %, de_l 0.15 / 0.03 %,
/// de_r 0.14 / 0.03 %, dr 1e-6 (formatting), thr 3e-6 (formatting), u, v, w like V, beta,
/// alpha, n, e 2e-5 / 1.5e-4, h 0.03 %: the 0.4 % of the README's open-loop check (JSBSim's
/// integrator), kept there over 90 s by the pilot. rho differs by 1.5e-5 kg/m^3, the last
/// digit of the file's %.6g (its swing is only 0.0016).
///
/// With the table's exact edges, 6 of the 45 pulse edges come 10 ms earlier than in the
/// reference files (see testflight::manoeuvre): the surfaces then differ by a whole pulse
/// step for one frame (up to 31 % of their swing) and the lateral states by up to 5.5 %.
#[test]
fn clean_flight_tracks_jsbsim_on_every_channel() {
    let reference = reference("clean.csv");
    let exact = compare(&clean(EdgeTiming::Exact).flight_log(), &reference);
    print("table's exact edges", &exact);
    let rounded = compare(&clean(EdgeTiming::Reference).flight_log(), &reference);
    print("reference generator's edge rounding", &rounded);
    for a in &rounded {
        let (max, rms) = match a.channel {
            // The file's %.6g: 1.21329 has a last digit of 1e-5 kg/m^3.
            "rho" => {
                assert!(a.max * a.swing < 2e-5, "rho off by {}", a.max * a.swing);
                continue;
            }
            "dr" | "thr" => (1e-5, 1e-5),
            "n" | "e" => (1e-3, 1e-3),
            _ => (0.007, 0.0015),
        };
        assert!(
            a.max < max && a.rms < rms,
            "{}: max {:.3e}, rms {:.3e} of the swing {}",
            a.channel,
            a.max,
            a.rms,
            a.swing
        );
    }
    for a in &exact {
        let limit = match a.channel {
            "rho" | "thr" | "n" | "d" | "h" | "V" | "u" => 0.02,
            "de_l" | "de_r" | "dr" => 0.4,
            "e" => 0.2,
            _ => 0.08,
        };
        assert!(a.max < limit, "{}: {:.3e}", a.channel, a.max);
    }
}

/// With exact edges the flights differ only because of the 6 edges the reference generator
/// rounded late: the manoeuvre inputs differ in exactly one 10 ms frame at each, and outside
/// the few frames after each the surfaces agree to the pilot's response to the states that
/// this moved (2.8e-3 rad at worst).
#[test]
fn exact_edges_differ_from_the_reference_only_at_the_rounded_edges() {
    let (exact, rounded) = (
        StandardManoeuvre::new(),
        StandardManoeuvre::new().with_timing(EdgeTiming::Reference),
    );
    let differing: Vec<f64> = (0..9001)
        .map(|k| (10 * k) as f64 * 1e-3)
        .filter(|&t| exact.at(t, 0.3) != rounded.at(t, 0.3))
        .collect();
    let expected = [8.45, 17.2, 25.7, 27.7, 35.9, 37.9];
    assert_eq!(differing.len(), 6, "{differing:?}");
    for (d, e) in differing.iter().zip(expected) {
        assert!((d - e).abs() < 1e-9, "{differing:?}");
    }
    let reference = reference("clean.csv");
    let f = clean(EdgeTiming::Exact).flight_log();
    let late = [8.45, 17.2, 25.7, 27.7, 35.9, 37.9];
    let t = reference.t();
    let mut worst_elsewhere = (0.0f64, 0.0);
    let mut worst_at_edges: f64 = 0.0;
    for c in ["de_l", "de_r", "dr"] {
        let (x, y) = (f.col(c), reference.col(c));
        for i in 0..t.len() {
            let d = (x[i] - y[i]).abs();
            let at_edge = late.iter().any(|&e| t[i] > e + 1e-6 && t[i] < e + 0.055);
            if at_edge {
                worst_at_edges = worst_at_edges.max(d);
            } else if d > worst_elsewhere.0 {
                worst_elsewhere = (d, t[i]);
            }
        }
    }
    println!(
        "surfaces: worst |difference| in the frames after the 6 rounded edges {worst_at_edges:.4} rad, elsewhere {:.2e} rad (t = {} s)",
        worst_elsewhere.0, worst_elsewhere.1
    );
    assert!(worst_at_edges > 0.03);
    assert!(worst_elsewhere.0 < 5e-3, "{worst_elsewhere:?}");
}

/// README "Resulting ranges (clean flight)": alpha 5.4 to 11.9 deg, beta -9.2 to 8.0 deg,
/// V 11.6 to 14.5 m/s, phi +-21 deg, h 99 to 113 m, thr 0.15 to 0.80. JSBSim's clean.csv
/// itself gives phi -20.5 .. 20.7 deg (the README's "+-21" rounds outward).
#[test]
fn readme_ranges_are_reproduced() {
    let deg = 180.0 / std::f64::consts::PI;
    let check = |f: &TestFlight, tol_deg: f64, what: &str| {
        let s = &f.truth;
        let (a0, a1) = range(s, |x| x.alpha * deg);
        let (b0, b1) = range(s, |x| x.beta * deg);
        let (v0, v1) = range(s, |x| x.v);
        let (p0, p1) = range(s, |x| x.phi * deg);
        let (h0, h1) = range(s, |x| -x.d);
        let (t0, t1) = range(s, |x| x.surfaces.thr);
        println!(
            "{what}: alpha {a0:.2} .. {a1:.2} deg, beta {b0:.2} .. {b1:.2} deg, V {v0:.2} .. {v1:.2} m/s, phi {p0:.2} .. {p1:.2} deg, h {h0:.2} .. {h1:.2} m, thr {t0:.4} .. {t1:.4}"
        );
        let near = |x: f64, r: f64, tol: f64, n: &str| {
            assert!(
                (x - r).abs() <= tol,
                "{what}: {n} {x} vs README {r} (+-{tol})"
            )
        };
        // README values are printed to 0.1: +-0.05 for the rounding plus the tolerance.
        near(a0, 5.4, 0.05 + tol_deg, "alpha min");
        near(a1, 11.9, 0.05 + tol_deg, "alpha max");
        near(b0, -9.2, 0.05 + tol_deg, "beta min");
        near(b1, 8.0, 0.05 + tol_deg, "beta max");
        near(v0, 11.6, 0.06, "V min");
        near(v1, 14.5, 0.06, "V max");
        near(p0, -20.5, 0.5 + tol_deg, "phi min");
        near(p1, 20.7, 0.5 + tol_deg, "phi max");
        near(h0, 99.0, 0.5, "h min");
        near(h1, 113.0, 0.5, "h max");
        assert!((t0 - 0.15).abs() < 1e-12 && (t1 - 0.8).abs() < 1e-12);
        let lim = 0.349;
        let (e0, e1) = range(s, |x| x.surfaces.de_l.abs().max(x.surfaces.de_r.abs()));
        assert!(
            e0 >= 0.0 && e1 < lim / 2.0,
            "surfaces well inside their limits: {e1}"
        );
    };
    // The rounded edges' flight matches JSBSim to 0.36 % of beta's 17 deg swing: 0.07 deg.
    check(clean(EdgeTiming::Reference), 0.1, "reference edges");
    // Exact edges move the lateral extremes by up to 5 % of their swing (0.9 deg of beta).
    check(clean(EdgeTiming::Exact), 1.0, "exact edges");
}

/// README: "The first 2 s are input-free (drift < 2e-5 in every logged state when clean)".
#[test]
fn trimmed_start_is_quiet_for_two_seconds() {
    let f = clean(EdgeTiming::Exact);
    let log = f.flight_log();
    let first = log.t().iter().take_while(|&&t| t <= 2.0 + 1e-9).count();
    assert_eq!(first, 201);
    let mut worst = ("", 0.0f64);
    for c in [
        "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l",
        "de_r", "dr", "thr", "u", "v", "w", "e", "d", "h", "rho",
    ] {
        let x = log.col(c);
        let drift = x[..first]
            .iter()
            .map(|v| (v - x[0]).abs())
            .fold(0.0, f64::max);
        if drift > worst.1 {
            worst = (c, drift);
        }
        assert!(drift < 2e-5, "{c} drifts by {drift}");
    }
    println!(
        "largest drift over the first 2 s: {} by {:.2e}",
        worst.0, worst.1
    );
    // The start is the trim of the README: alpha = theta = 9.2411 deg, de_sym = -0.041453,
    // thr = 0.28301 (clean.csv: 0.283014).
    let tr = &f.trim;
    assert!((tr.alpha.to_degrees() - 9.2411).abs() < 2e-4);
    assert!((tr.alpha - tr.theta).abs() < 1e-12);
    assert!((tr.de_sym + 0.041453).abs() < 2e-6);
    assert!((tr.thr - 0.283014).abs() < 2e-6);
    assert!(tr.phi == 0.0 && tr.psi == 0.0 && (f.truth[0].d + 100.0).abs() < 1e-12);
    assert!((f.truth[0].v - 13.0).abs() < 1e-12);
}

fn channel(s: &Sample, c: &str) -> f64 {
    match c {
        "V" => s.v,
        "alpha" => s.alpha,
        "beta" => s.beta,
        "p" => s.p,
        "q" => s.q,
        "r" => s.r,
        "phi" => s.phi,
        "theta" => s.theta,
        "psi" => s.psi,
        "ax" => s.ax,
        "ay" => s.ay,
        "az" => s.az,
        _ => unreachable!(),
    }
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// The noisy flight: std of noisy - clean per channel is the README's sigma (9001 samples:
/// the sample std is within 0.75 % 1-sigma, asserted within 3 %), the mean is zero, u, v, w
/// follow the noisy V, alpha, beta, and the noise-free columns are untouched. JSBSim's own
/// noisy.csv - clean.csv gives the same sigmas.
#[test]
fn noise_has_the_readme_sigmas() {
    let ac = truth();
    let noisy = fly_standard(
        &ac,
        &FlightOptions {
            noise_level: 1.0,
            seed: 1,
            ..FlightOptions::default()
        },
    )
    .unwrap();
    let clean = clean(EdgeTiming::Exact);
    assert_eq!(noisy.truth, clean.truth, "noise must not change the flight");
    let (jn, jc) = (reference("noisy.csv"), reference("clean.csv"));
    println!("channel  sigma    mavid std  mavid mean   JSBSim std");
    for (c, sigma) in NOISE_SIGMAS {
        let d: Vec<f64> = noisy
            .samples
            .iter()
            .zip(&clean.samples)
            .map(|(a, b)| channel(a, c) - channel(b, c))
            .collect();
        let (m, s) = mean_std(&d);
        let dj: Vec<f64> = jn
            .col(c)
            .iter()
            .zip(jc.col(c))
            .map(|(a, b)| a - b)
            .collect();
        let (_, sj) = mean_std(&dj);
        println!("{c:<7}  {sigma:<7}  {s:<9.5}  {m:<+11.2e}  {sj:.5}");
        assert!(
            (s / sigma - 1.0).abs() < 0.03,
            "{c}: std {s} vs sigma {sigma}"
        );
        assert!(
            m.abs() < 4.0 * sigma / (d.len() as f64).sqrt(),
            "{c}: mean {m}"
        );
        assert!((sj / sigma - 1.0).abs() < 0.03, "JSBSim {c}: {sj}");
    }
    for (s, t) in noisy.samples.iter().zip(&clean.samples) {
        let (sa, ca) = s.alpha.sin_cos();
        let (sb, cb) = s.beta.sin_cos();
        assert!((s.u - s.v * ca * cb).abs() < 1e-12);
        assert!((s.vv - s.v * sb).abs() < 1e-12);
        assert!((s.w - s.v * sa * cb).abs() < 1e-12);
        assert_eq!(s.surfaces, t.surfaces);
        assert_eq!((s.t, s.n, s.e, s.d, s.rho), (t.t, t.n, t.e, t.d, t.rho));
    }
    // The level scales the sigmas linearly; the seed picks the draw.
    let half = add_noise(&clean.truth, 0.5, 1);
    let d: Vec<f64> = half
        .iter()
        .zip(&clean.truth)
        .map(|(a, b)| a.q - b.q)
        .collect();
    let dn: Vec<f64> = noisy
        .samples
        .iter()
        .zip(&clean.truth)
        .map(|(a, b)| a.q - b.q)
        .collect();
    for (a, b) in d.iter().zip(&dn) {
        assert!((a - 0.5 * b).abs() < 1e-15);
    }
    assert_eq!(add_noise(&clean.truth, 1.0, 1), noisy.samples);
    assert_ne!(add_noise(&clean.truth, 1.0, 2), noisy.samples);
}

/// Light turbulence: the flight differs from the still-air one by what light turbulence does,
/// repeats bit for bit with its seed and changes with another seed. JSBSim's turbulent.csv
/// (light, with noise) against clean.csv is the yardstick for the size.
#[test]
fn turbulence_differs_and_repeats_with_its_seed() {
    let ac = truth();
    let opts = |seed| FlightOptions {
        turbulence: Turbulence::Light,
        noise_level: 1.0,
        seed,
        ..FlightOptions::default()
    };
    let a = fly_standard(&ac, &opts(2)).unwrap();
    let b = fly_standard(&ac, &opts(2)).unwrap();
    let c = fly_standard(&ac, &opts(3)).unwrap();
    assert_eq!(a.samples, b.samples, "same seed, same flight");
    assert_ne!(a.truth, c.truth, "another seed, another flight");
    let clean = clean(EdgeTiming::Exact);
    let (jt, jc) = (reference("turbulent.csv"), reference("clean.csv"));
    println!("channel  rms(turbulent - clean): mavid seed 2, seed 3, JSBSim");
    let rms = |x: &[f64], y: &[f64]| {
        (x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
    };
    for ch in ["V", "alpha", "beta", "p", "q", "r", "phi", "theta"] {
        let col = |f: &TestFlight| f.samples.iter().map(|s| channel(s, ch)).collect::<Vec<_>>();
        let clean_col: Vec<f64> = clean.samples.iter().map(|s| channel(s, ch)).collect();
        let (ra, rc) = (rms(&col(&a), &clean_col), rms(&col(&c), &clean_col));
        let rj = rms(jt.col(ch), jc.col(ch));
        println!("{ch:<7}  {ra:.4}  {rc:.4}  {rj:.4}");
        // Well above the noise (which alone gives its sigma) and of JSBSim's order.
        let sigma = NOISE_SIGMAS.iter().find(|n| n.0 == ch).unwrap().1;
        assert!(ra > 2.0 * sigma, "{ch}: {ra}");
        assert!(
            ra / rj > 0.2 && ra / rj < 5.0,
            "{ch}: mavid {ra} vs JSBSim {rj}"
        );
    }
}

/// Logging commands instead of positions changes nothing in the flight, and the positions are
/// exactly the commands (held between rows) through the truth's actuator model: here with a
/// 60 ms delay and a 30 ms lag on top of the file's limits.
#[test]
fn commands_and_positions_differ_exactly_by_the_actuator_model() {
    let mut ac = truth();
    ac.actuators.delay = Some(0.06);
    ac.actuators.lag = Some(0.03);
    let fly_as = |surfaces| {
        fly_standard(
            &ac,
            &FlightOptions {
                surfaces,
                duration: 40.0,
                ..FlightOptions::default()
            },
        )
        .unwrap()
    };
    let pos = fly_as(LoggedSurfaces::Positions);
    let cmd = fly_as(LoggedSurfaces::Commands);
    let mut worst_gap: f64 = 0.0;
    for (p, c) in pos.samples.iter().zip(&cmd.samples) {
        let mut pc = *c;
        pc.surfaces = p.surfaces;
        assert_eq!(&pc, p, "only the surface columns may differ");
        worst_gap = worst_gap.max((p.surfaces.dr - c.surfaces.dr).abs());
    }
    assert!(worst_gap > 0.05, "delay and lag must show: {worst_gap}");
    // Replay the logged commands through the actuator model at the plant rate.
    let dt = 1e-3;
    let mut act = ActuatorModel::new(ac.actuators, 0.0, pos.trim.surfaces());
    let mut worst: f64 = 0.0;
    for k in 0..cmd.samples.len() - 1 {
        for j in 0..10 {
            act.step((10 * k + j) as f64 * dt, cmd.samples[k].surfaces, dt);
        }
        let (a, b) = (act.position(), pos.samples[k + 1].surfaces);
        for d in [a.de_l - b.de_l, a.de_r - b.de_r, a.dr - b.dr, a.thr - b.thr] {
            worst = worst.max(d.abs());
        }
    }
    println!("positions vs commands through the actuator model: worst {worst:.1e} rad (raw gap {worst_gap:.3} rad)");
    assert!(worst < 1e-12, "{worst}");
}

/// mavid's ingest reads the written CSV as it reads the JSBSim logs, value for value.
#[test]
fn ingest_reads_the_csv() {
    let f = clean(EdgeTiming::Exact);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.csv");
    f.write_csv_file(&path, false).unwrap();
    let log = FlightLog::read(&path).unwrap();
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    assert_eq!(log.len(), 9001);
    let jsb = reference("clean.csv");
    assert_eq!(
        log.table.names(),
        jsb.table.names(),
        "the reference logs' columns"
    );
    let mem = f.flight_log();
    for c in COLUMNS {
        assert_eq!(log.col(c), mem.col(c), "{c} round-trips exactly");
    }
    let loaded = load_log(
        &LogSpec::parse(path.to_str().unwrap()),
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(loaded.col("q"), mem.col("q"));
    assert_eq!(samples_to_log(&f.samples).col("psi"), mem.col("psi"));
    // psi is continuous (unwrapped), as in the README: no 2 pi jumps while flying near north.
    let psi = log.col("psi");
    assert!(psi.windows(2).all(|w| (w[1] - w[0]).abs() < 0.1));
    assert!(psi.iter().any(|&p| p < 0.0));
}

#[test]
fn lag_is_read_validated_and_written() {
    let text = std::fs::read_to_string(flight("avcaaf_truth.toml")).unwrap();
    let with = |v: &str| text.replacen("delay = 0.0", &format!("delay = 0.0\nlag = {v}"), 1);
    let r = mavid::model::check_str(&with("0.03"), Path::new("lag.toml"));
    assert!(r.errors.is_empty() && r.warnings.is_empty(), "{r:?}");
    let a = r.aircraft.unwrap();
    assert_eq!(a.actuators.lag, Some(0.03));
    let canon = a.to_toml();
    assert!(canon.contains("delay = 0.0\nlag = 0.03\n"), "{canon}");
    let back = mavid::model::check_str(&canon, Path::new("canon.toml"));
    assert_eq!(back.aircraft.unwrap(), a);
    assert_eq!(truth().actuators.lag, None);
    assert!(!truth().to_toml().contains("lag"));
    for bad in ["-0.01", "nan", "inf", "\"fast\""] {
        let r = mavid::model::check_str(&with(bad), Path::new("bad.toml"));
        assert!(
            r.errors.iter().any(|e| e.contains("[actuators].lag")),
            "{bad}: {:?}",
            r.errors
        );
    }
    let r = mavid::model::check_str(&with("30.0"), Path::new("slow.toml"));
    assert!(r.errors.is_empty());
    assert!(
        r.warnings.iter().any(|w| w.contains("[actuators].lag")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn command_line_writes_the_log_and_reports_the_flight() {
    use std::process::Command;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.csv");
    let truth = flight("avcaaf_truth.toml");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "testflight",
            truth.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_mavid"))
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&[
        "--duration",
        "10",
        "--noise",
        "1",
        "--seed",
        "4",
        "--turbulence",
        "light",
        "--surfaces",
        "commands",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["rows"], 1001);
    assert_eq!(v["out"], out.to_str().unwrap());
    assert_eq!(v["turbulence"], "light");
    assert_eq!(v["surfaces"], "commands");
    assert!((v["trim"]["alpha"].as_f64().unwrap().to_degrees() - 9.2411).abs() < 2e-4);
    assert!((v["trim"]["thr"].as_f64().unwrap() - 0.283014).abs() < 2e-6);
    for k in ["alpha", "beta", "V", "phi", "thr"] {
        let (lo, hi) = (
            v["ranges"][k]["min"].as_f64().unwrap(),
            v["ranges"][k]["max"].as_f64().unwrap(),
        );
        assert!(lo <= hi, "{k}");
    }
    let log = FlightLog::read(&out).unwrap();
    assert_eq!(log.len(), 1001);
    // The same flight from the library.
    let f = fly_standard(
        &mavid::model::load(&truth).unwrap().0,
        &FlightOptions {
            duration: 10.0,
            noise_level: 1.0,
            seed: 4,
            turbulence: Turbulence::Light,
            surfaces: LoggedSurfaces::Commands,
            ..FlightOptions::default()
        },
    )
    .unwrap();
    assert_eq!(log.col("alpha"), f.flight_log().col("alpha"));
    // The log is there now: refused without --force, replaced with it.
    let o = run(&["--duration", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("already exists"));
    assert_eq!(FlightLog::read(&out).unwrap().len(), 1001);
    // Human output, and unusable input.
    let o = run(&["--duration", "3", "--force"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("range"));
    assert_eq!(FlightLog::read(&out).unwrap().len(), 301);
    let o = run(&["--noise", "-1", "--force"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("noise"));
    let o = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args([
            "testflight",
            "/nonexistent.toml",
            "--force",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The truths of the discover cases (each effect hidden in the AVCAAF truth) fly the
/// whole manoeuvre under the pilot, with noise, and stay in a sane envelope.
#[test]
fn hidden_effect_truths_fly_the_whole_manoeuvre() {
    use mavid::model::{AeroTerm, Coef, Monomial};
    let with = |terms: &[(Coef, &str, f64)]| {
        let mut a = truth();
        for &(coef, term, value) in terms {
            let term = Monomial::parse(term).unwrap();
            a.aero.retain(|t| !(t.coef == coef && t.term == term));
            a.aero.push(AeroTerm {
                coef,
                term,
                value,
                sigma: None,
                source: None,
            });
        }
        a
    };
    let mut delayed = truth();
    delayed.actuators.delay = Some(0.06);
    let mut lagged = truth();
    lagged.actuators.lag = Some(0.04);
    let no_pitch_damping = mavid::model::load(&flight("no_pitch_damping/base.toml"))
        .unwrap()
        .0;
    let cases = [
        (
            "no pitch damping (base.toml)",
            no_pitch_damping,
            Turbulence::None,
            LoggedSurfaces::Positions,
        ),
        (
            "propwash on the elevator",
            with(&[(Coef::Cm, "de_sym*thr", -0.8)]),
            Turbulence::None,
            LoggedSurfaces::Positions,
        ),
        (
            "60 ms delay",
            delayed,
            Turbulence::None,
            LoggedSurfaces::Commands,
        ),
        (
            "40 ms lag",
            lagged,
            Turbulence::None,
            LoggedSurfaces::Commands,
        ),
        (
            "alpha_dot",
            with(&[
                (Coef::Cm, "alpha_dot_hat", -4.0),
                (Coef::CL, "alpha_dot_hat", 1.5),
            ]),
            Turbulence::None,
            LoggedSurfaces::Positions,
        ),
        (
            "roll damping halved",
            with(&[(Coef::Cl, "p_hat", -0.19)]),
            Turbulence::None,
            LoggedSurfaces::Positions,
        ),
        (
            "side-force / yaw bias",
            with(&[(Coef::CY, "1", 0.01), (Coef::Cn, "1", 0.002)]),
            Turbulence::None,
            LoggedSurfaces::Positions,
        ),
        (
            "two effects in turbulence",
            with(&[(Coef::Cm, "de_sym*thr", -0.8), (Coef::Cl, "p_hat", -0.19)]),
            Turbulence::Light,
            LoggedSurfaces::Positions,
        ),
        (
            "moderate turbulence",
            truth(),
            Turbulence::Moderate,
            LoggedSurfaces::Positions,
        ),
    ];
    for (name, ac, turbulence, surfaces) in cases {
        let f = fly_standard(
            &ac,
            &FlightOptions {
                noise_level: 1.0,
                seed: 5,
                turbulence,
                surfaces,
                ..FlightOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        let deg = 180.0 / std::f64::consts::PI;
        let (a0, a1) = range(&f.truth, |x| x.alpha * deg);
        let (b0, b1) = range(&f.truth, |x| x.beta * deg);
        let (p0, p1) = range(&f.truth, |x| x.phi * deg);
        let (v0, v1) = range(&f.truth, |x| x.v);
        println!("{name:<30} alpha {a0:6.2} .. {a1:5.2}  beta {b0:6.2} .. {b1:5.2}  phi {p0:6.1} .. {p1:5.1} deg  V {v0:5.2} .. {v1:5.2}");
        assert_eq!(f.samples.len(), 9001, "{name}");
        assert!(a0 > -5.0 && a1 < 20.0, "{name}: alpha {a0} .. {a1}");
        assert!(b0 > -25.0 && b1 < 25.0 && p0 > -60.0 && p1 < 60.0, "{name}");
        assert!(v0 > 8.0 && v1 < 20.0, "{name}: V {v0} .. {v1}");
    }
}

/// A truth with an asymmetry trims with de_asy and dr; the pilot holds them, so the start is
/// as quiet as the symmetric truth's.
#[test]
fn biased_truth_starts_trimmed() {
    use mavid::model::{AeroTerm, Coef, Monomial};
    let mut a = truth();
    for (coef, v) in [(Coef::CY, 0.01), (Coef::Cn, 0.002), (Coef::Cl, -0.001)] {
        a.aero.push(AeroTerm {
            coef,
            term: Monomial::parse("1").unwrap(),
            value: v,
            sigma: None,
            source: None,
        });
    }
    let f = fly_standard(
        &a,
        &FlightOptions {
            duration: 2.0,
            ..FlightOptions::default()
        },
    )
    .unwrap();
    assert!(
        f.trim.dr.abs() > 1e-3 && f.trim.de_asy.abs() > 1e-4,
        "{:?}",
        f.trim
    );
    let log = f.flight_log();
    for c in [
        "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ay",
    ] {
        let x = log.col(c);
        let drift = x.iter().map(|v| (v - x[0]).abs()).fold(0.0, f64::max);
        assert!(drift < 2e-5, "{c} drifts by {drift}");
    }
}

/// A commands log replays through mavid's open-loop simulator: the truth's own actuator model
/// (here a 60 ms delay and a 40 ms lag) turns the held commands back into the flight (to
/// 4e-13 over 20 s).
#[test]
fn commands_log_replays_through_simulate() {
    use mavid::controls::{Between, ControlSchedule};
    use mavid::dynamics::{simulate, InitialCondition, SimConfig};
    use mavid::environment::Atmosphere;
    let mut ac = truth();
    ac.actuators.delay = Some(0.06);
    ac.actuators.lag = Some(0.04);
    let f = fly_standard(
        &ac,
        &FlightOptions {
            surfaces: LoggedSurfaces::Commands,
            duration: 20.0,
            ..FlightOptions::default()
        },
    )
    .unwrap();
    let log = f.flight_log();
    let mut inputs = ControlSchedule::from_table(&log.table).unwrap();
    inputs.between = Between::Hold;
    let cfg = SimConfig {
        dt: 1e-3,
        rate: 100.0,
        duration: 20.0,
        atmosphere: Atmosphere::Standard1976,
        wind_ned: nalgebra::Vector3::zeros(),
        bypass_actuators: false,
    };
    let sim = simulate(
        &ac,
        &InitialCondition::from_log(&log, 0, 100.0),
        &mut inputs,
        &cfg,
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (s, t) in sim.samples.iter().zip(&f.truth) {
        for (a, b) in [
            (s.q, t.q),
            (s.p, t.p),
            (s.r, t.r),
            (s.alpha, t.alpha),
            (s.beta, t.beta),
        ] {
            worst = worst.max((a - b).abs());
        }
    }
    println!("replay of the commands log: worst rate/angle error {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}
