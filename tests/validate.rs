//! `mavid validate` on the JSBSim reference flights (flight_logs/avcaaf): the truth model
//! scores near zero on the clean flight and at the noise floor on the noisy one, a model
//! without pitch damping scores clearly worse in the pitch channels, and the condition finder
//! names the flight condition where the physics puts the error.

mod common;

use common::flight;
use mavid::ingest::FlightLog;
use mavid::model::{AeroTerm, Aircraft, Coef, Monomial};
use mavid::validate::{validate, ValidateOptions, ValidateReport};
use serde_json::Value;
use std::process::{Command, Output};

fn model(rel: &str) -> Aircraft {
    let (ac, warnings) = mavid::model::load(&flight(rel)).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    ac
}

fn log(rel: &str) -> FlightLog {
    FlightLog::read(&flight(rel)).unwrap()
}

fn run(ac: &Aircraft, rel: &str) -> ValidateReport {
    let t0 = std::time::Instant::now();
    let r = validate(ac, &[log(rel)], &ValidateOptions::default()).unwrap();
    println!(
        "{} against {rel}: {:.2} s (dev profile)",
        ac.name,
        t0.elapsed().as_secs_f64()
    );
    r
}

fn print(label: &str, r: &ValidateReport) {
    println!("{label}");
    println!("channel   Theil U   noise U       RMS       R^2   fit %");
    for c in &r.channels {
        println!(
            "{:<7} {:>9.4} {:>9.4} {:>9.3e} {:>9.5} {:>7.1}",
            c.name, c.theil, c.theil_noise, c.rms, c.r2, c.fit_percent
        );
    }
    println!(
        "overall Theil U {:.4}, noise floor {:.4}",
        r.overall_theil, r.overall_noise_floor
    );
    for c in &r.coefficients {
        println!("  {} residual rms {:.3e}  R^2 {:.4}", c.coef, c.rms, c.r2);
    }
    for f in r.conditions.iter().take(3) {
        println!("  {}", f.text);
    }
}

fn channel<'a>(r: &'a ValidateReport, name: &str) -> &'a mavid::validate::ChannelStats {
    r.channels.iter().find(|c| c.name == name).unwrap()
}

#[test]
fn truth_against_its_clean_flight_is_near_perfect() {
    let r = run(&model("avcaaf_truth.toml"), "clean.csv.gz");
    print("truth vs clean.csv", &r);
    let names: Vec<&str> = r.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        ["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "ax", "ay", "az"]
    );
    // Measured 0.0012: JSBSim's integrator and the 100 Hz reconstruction of its surface
    // motion.
    assert!(r.overall_theil < 0.003, "overall U {}", r.overall_theil);
    for ch in ["p", "q", "r"] {
        assert!(
            channel(&r, ch).r2 > 0.99,
            "{ch}: R^2 {}",
            channel(&r, ch).r2
        );
    }
    for c in &r.channels {
        assert!(c.r2 > 0.999, "{}: R^2 {}", c.name, c.r2);
        assert!(c.fit_percent > 97.0, "{}: fit {}", c.name, c.fit_percent);
    }
    for c in &r.coefficients {
        assert!(c.r2 > 0.99, "{}: equation-error R^2 {}", c.coef, c.r2);
    }
    assert!(!r.diverged);
    // 2 s restarts over 90 s: t = 0, 2, ..., 90.
    assert_eq!(r.reinit_times.len(), 46);
    assert_eq!(r.t.len(), 9001);
    assert_eq!(r.measured.len(), 11);
    assert_eq!(r.simulated[4].len(), 9001);
    let share: f64 = r.windows.iter().map(|w| w.share).sum();
    assert!((share - 1.0).abs() < 1e-9, "window shares sum to {share}");
    assert!(r.windows.windows(2).all(|w| w[0].share >= w[1].share));
}

#[test]
fn truth_against_its_noisy_flight_is_at_the_noise_floor() {
    let r = run(&model("avcaaf_truth.toml"), "noisy.csv.gz");
    print("truth vs noisy.csv", &r);
    // Measured: U 0.0191 against a floor of 0.0129 (the noise left in the smoothed log); the
    // rest is that the starts carry the same noise, which the simulation then propagates.
    assert!(
        r.overall_theil < 2.0 * r.overall_noise_floor,
        "U {} against a floor of {}",
        r.overall_theil,
        r.overall_noise_floor
    );
    assert!(r.overall_theil > 0.8 * r.overall_noise_floor);
    // The measurement noise itself is found (noisy.csv: sigma 0.003 rad/s on p, q, r).
    for ch in ["p", "q", "r"] {
        let c = channel(&r, ch);
        assert!((c.noise - 0.003).abs() < 0.0006, "{ch}: noise {}", c.noise);
        assert!(c.r2 > 0.99, "{ch}: R^2 {}", c.r2);
    }
    // No flight condition stands out much for the right model.
    assert!(
        r.conditions.iter().all(|c| c.ratio < 2.5),
        "{:?}",
        r.conditions.first()
    );
}

#[test]
fn a_model_without_pitch_damping_scores_clearly_worse() {
    let truth = run(
        &model("no_pitch_damping/truth.toml"),
        "no_pitch_damping/flight.csv.gz",
    );
    let base = run(
        &model("no_pitch_damping/base.toml"),
        "no_pitch_damping/flight.csv.gz",
    );
    print("truth.toml vs no_pitch_damping/flight.csv", &truth);
    print(
        "base.toml (no Cm q_hat) vs no_pitch_damping/flight.csv",
        &base,
    );
    println!("channel   U base / U truth");
    let mut ratios: Vec<(String, f64)> = base
        .channels
        .iter()
        .zip(&truth.channels)
        .map(|(b, t)| (b.name.clone(), b.theil / t.theil))
        .collect();
    for (n, q) in &ratios {
        println!("{n:<7} {q:>8.2}");
    }
    let overall = base.overall_theil / truth.overall_theil;
    println!(
        "overall: {:.4} / {:.4} = {overall:.2}x",
        base.overall_theil, truth.overall_theil
    );
    // Measured 0.0620 / 0.0197 = 3.1x.
    assert!(overall >= 2.0, "only {overall:.2}x worse");
    // The pitch channels carry it; the lateral ones hardly move.
    for ch in ["q", "theta", "alpha"] {
        let q = ratios.iter().find(|r| r.0 == ch).unwrap().1;
        assert!(q > 2.0, "{ch}: only {q:.2}x");
    }
    for ch in ["beta", "phi", "ay"] {
        let q = ratios.iter().find(|r| r.0 == ch).unwrap().1;
        assert!(q < 1.3, "{ch}: {q:.2}x");
    }
    ratios.sort_by(|a, b| b.1.total_cmp(&a.1));
    assert_eq!(ratios[0].0, "q", "{ratios:?}");
    let mut worst: Vec<(&str, f64)> = base
        .channels
        .iter()
        .map(|c| (c.name.as_str(), c.theil))
        .collect();
    worst.sort_by(|a, b| b.1.total_cmp(&a.1));
    let top: Vec<&str> = worst.iter().take(4).map(|w| w.0).collect();
    for ch in ["q", "theta", "alpha"] {
        assert!(top.contains(&ch), "worst channels {top:?}");
    }
    // The equation error names the coefficient: only Cm's residual grows.
    for (b, t) in base.coefficients.iter().zip(&truth.coefficients) {
        let g = b.rms / t.rms;
        println!(
            "{} residual rms {:.3e} -> {:.3e} ({g:.2}x)",
            b.coef, t.rms, b.rms
        );
        if b.coef == "Cm" {
            assert!(g > 1.5, "Cm residual only {g:.2}x");
        } else {
            assert!(g < 1.05, "{}: {g:.2}x", b.coef);
        }
    }
    // Pitch damping matters where the aircraft pitches: the elevator inputs.
    let top = &base.conditions[0];
    println!("top finding: {}", top.text);
    assert_eq!(top.condition, "elevator inputs");
    assert!(top.ratio > 3.0);
}

#[test]
fn the_condition_finder_names_high_throttle_for_a_throttle_moment() {
    // A Cm that depends on throttle where the aircraft's does not: Cm += k (thr - thr_trim)
    // (k thr, and -k thr_trim in the constant), so the model is right at the trim throttle
    // and wrong in proportion to the throttle's departure from it: the physics puts the
    // error at thr = 0.8 (20-30 s) and, five times smaller, at thr = 0.15.
    let mut ac = model("avcaaf_truth.toml");
    let k = 0.03;
    let one = Monomial::parse("1").unwrap();
    ac.aero
        .iter_mut()
        .find(|t| t.coef == Coef::Cm && t.term == one)
        .unwrap()
        .value -= k * 0.283014;
    ac.aero.push(AeroTerm {
        coef: Coef::Cm,
        term: Monomial::parse("thr").unwrap(),
        value: k,
        sigma: None,
        source: None,
    });
    let r = run(&ac, "noisy.csv.gz");
    print("truth + Cm k (thr - thr_trim) vs noisy.csv", &r);
    let top = &r.conditions[0];
    assert_eq!(top.condition, "high throttle", "{:?}", r.conditions);
    assert!(top.ratio > 5.0, "{}", top.text);
    assert!(top.text.contains("larger at high throttle (thr > 0."));
    // The worst windows are those of the thr = 0.8 leg.
    for w in r.windows.iter().take(3) {
        assert!(
            w.start >= 20.0 && w.end <= 30.5,
            "window {} - {}",
            w.start,
            w.end
        );
        assert!(w.conditions.iter().any(|c| c == "high throttle"));
    }
    // Equation error puts it in Cm.
    let cm = r.coefficients.iter().find(|c| c.coef == "Cm").unwrap();
    let cl = r.coefficients.iter().find(|c| c.coef == "CL").unwrap();
    println!("Cm residual {:.3e}, CL {:.3e}", cm.rms, cl.rms);
    assert!(cm.rms > 2.0 * 0.00225, "Cm residual {}", cm.rms);
}

#[test]
fn one_open_loop_run_and_several_logs() {
    let ac = model("avcaaf_truth.toml");
    let a = FlightLog::read(&flight("clean.csv.gz"))
        .unwrap()
        .segment(0.0, 10.0)
        .unwrap();
    let b = FlightLog::read(&flight("noisy.csv.gz"))
        .unwrap()
        .segment(20.0, 30.0)
        .unwrap();
    let open = validate(
        &ac,
        std::slice::from_ref(&a),
        &ValidateOptions {
            reinit: None,
            ..ValidateOptions::default()
        },
    )
    .unwrap();
    println!("open loop over 10 s: U {:.4}", open.overall_theil);
    assert_eq!(open.reinit_times, vec![0.0]);
    assert!(open.overall_theil < 0.02);
    let both = validate(&ac, &[a, b], &ValidateOptions::default()).unwrap();
    assert_eq!(both.log_starts, vec![0, 1001]);
    assert_eq!(both.t.len(), 2002);
    assert_eq!(both.reinit_times.len(), 12);
    assert!(both.windows.iter().any(|w| w.log == 1));
    let bad = validate(
        &ac,
        &[log("clean.csv.gz")],
        &ValidateOptions {
            reinit: Some(0.0),
            ..ValidateOptions::default()
        },
    );
    assert!(bad.is_err());
}

fn mavid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn cli_json_has_the_stable_keys_and_writes_the_time_histories() {
    let truth = flight("avcaaf_truth.toml");
    let clean = flight("clean.csv.gz");
    let dir = std::env::temp_dir().join(format!("mavid-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sim.csv");
    let o = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        clean.to_str().unwrap(),
        "--to",
        "20",
        "--reinit",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    for ch in [
        "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "ax", "ay", "az",
    ] {
        for key in ["rms", "theil", "r2", "fit_percent"] {
            assert!(v["channels"][ch][key].is_number(), "channels.{ch}.{key}");
        }
    }
    assert!(v["overall"]["theil"].as_f64().unwrap() < 0.01);
    assert!(v["overall"]["noise_floor"].is_number());
    for c in ["CL", "CD", "CY", "Cl", "Cm", "Cn"] {
        assert!(
            v["coefficients"][c]["rms"].is_number(),
            "coefficients.{c}.rms"
        );
        assert!(
            v["coefficients"][c]["r2"].is_number(),
            "coefficients.{c}.r2"
        );
    }
    let w = v["windows"].as_array().unwrap();
    assert_eq!(w.len(), 10);
    for key in ["start", "end", "theil", "share", "channels", "conditions"] {
        assert!(!w[0][key].is_null(), "windows[].{key}");
    }
    let c = v["conditions"].as_array().unwrap();
    assert!(!c.is_empty());
    for key in ["condition", "ratio", "text"] {
        assert!(!c[0][key].is_null(), "conditions[].{key}");
    }
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,log,reinit,V,V_sim,alpha,alpha_sim"));
    assert!(header.ends_with("az,az_sim"));
    assert_eq!(lines.count(), 2001);
    // The human form: the table and the findings.
    let h = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        clean.to_str().unwrap(),
        "--to",
        "20",
    ]);
    assert_eq!(h.status.code(), Some(0), "{}", stderr(&h));
    let text = String::from_utf8_lossy(&h.stdout);
    for s in ["Theil U", "fit %", "overall Theil U", "worst windows", "Cm"] {
        assert!(text.contains(s), "missing {s}:\n{text}");
    }
    // --max-theil fails the run when the model is worse.
    let f = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        clean.to_str().unwrap(),
        "--to",
        "20",
        "--max-theil",
        "0.0001",
    ]);
    assert_eq!(f.status.code(), Some(1), "{}", stderr(&f));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_bad_input_is_exit_2_with_a_clear_error() {
    let truth = flight("avcaaf_truth.toml");
    let o = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        "/nonexistent/flight.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("/nonexistent/flight.csv"),
        "{}",
        stderr(&o)
    );

    let o = mavid(&[
        "validate",
        "/nonexistent/model.toml",
        "--log",
        flight("clean.csv.gz").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("/nonexistent/model.toml"),
        "{}",
        stderr(&o)
    );

    // A log without the q column.
    let dir = std::env::temp_dir().join(format!("mavid-validate-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = mavid::ingest::read_text(&flight("clean.csv.gz")).unwrap();
    let mut lines = src.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let qi = header.iter().position(|h| *h == "q").unwrap();
    let drop = |l: &str| {
        l.split(',')
            .enumerate()
            .filter(|(i, _)| *i != qi)
            .map(|(_, x)| x)
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut text = drop(&header.join(","));
    text.push('\n');
    for l in lines.take(500) {
        text.push_str(&drop(l));
        text.push('\n');
    }
    let bad = dir.join("no_q.csv");
    std::fs::write(&bad, text).unwrap();
    let o = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    println!("missing column: {e}");
    assert!(e.contains("no_q.csv") && e.contains('q'), "{e}");

    let o = mavid(&[
        "validate",
        truth.to_str().unwrap(),
        "--log",
        bad.to_str().unwrap(),
        "--reinit=-1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--reinit"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
