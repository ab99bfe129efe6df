//! Frequency-domain analysis: low-order equivalent systems recovered exactly from a known
//! system, frequency responses of the JSBSim flights against the truth's linear model.

mod common;

use mavid::freq::{fit_loes, LoesMethod, LoesSpec};
use std::f64::consts::TAU;

/// A tapered multisine: harmonics k / 20 s between 0.1 and 3 Hz with Schroeder phases, on
/// from 1 s to 41 s with 2 s cosine tapers, zero outside.
fn input(t: f64) -> f64 {
    if !(1.0..=41.0).contains(&t) {
        return 0.0;
    }
    let taper = |x: f64| 0.5 - 0.5 * (std::f64::consts::PI * x.clamp(0.0, 2.0) / 2.0).cos();
    let env = taper(t - 1.0).min(taper(41.0 - t));
    let (k0, k1) = (2, 60);
    let m = (k1 - k0 + 1) as f64;
    let s: f64 = (k0..=k1)
        .map(|k| {
            let i = (k - k0) as f64;
            (TAU * k as f64 / 20.0 * t - std::f64::consts::PI * i * i / m).cos()
        })
        .sum();
    env * s / m.sqrt()
}

/// y of K wn^2 e^(-tau s) / (s^2 + 2 zeta wn s + wn^2) for the input above, RK4 at 1 ms on
/// the input's exact values, sampled every 10 ms over 50 s.
fn second_order(k: f64, wn: f64, zeta: f64, tau: f64) -> (Vec<f64>, Vec<f64>) {
    let h = 1e-3;
    let f = |t: f64, x: [f64; 2]| {
        [
            x[1],
            k * wn * wn * input(t - tau) - 2.0 * zeta * wn * x[1] - wn * wn * x[0],
        ]
    };
    let (mut x, mut u, mut y) = ([0.0; 2], Vec::new(), Vec::new());
    for i in 0..50_000 {
        let t = i as f64 * h;
        if i % 10 == 0 {
            u.push(input(t));
            y.push(x[0]);
        }
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
        let k1 = f(t, x);
        let k2 = f(t + h / 2.0, add(x, k1, h / 2.0));
        let k3 = f(t + h / 2.0, add(x, k2, h / 2.0));
        let k4 = f(t + h, add(x, k3, h));
        x = [
            x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ];
    }
    (u, y)
}

#[test]
fn a_delayed_second_order_system_is_recovered_within_a_percent() {
    let (k, wn, zeta, tau) = (2.0, 6.0, 0.5, 0.08);
    let (u, y) = second_order(k, wn, zeta, tau);
    let want_num = [k * wn * wn];
    let want_den = [1.0, 2.0 * zeta * wn, wn * wn];
    for method in [LoesMethod::EquationError, LoesMethod::OutputError] {
        let spec = LoesSpec {
            num: 0,
            den: 2,
            delay: true,
            method,
        };
        let r = fit_loes(&u, &y, 0.01, (0.1, 3.0), &[], spec).unwrap();
        println!(
            "{method:?}: num {:?} den {:?} tau {:.5} (sigma {:?}, {:.2e}), residual {:.2e}, modes {:?}",
            r.num, r.den, r.tau, r.sigma.num, r.sigma.tau, r.fit.residual, r.modes
        );
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(
            rel(r.num[0], want_num[0]) < 0.01,
            "{method:?} num {:?}",
            r.num
        );
        for (got, want) in r.den.iter().zip(want_den).skip(1) {
            assert!(rel(*got, want) < 0.01, "{method:?} den {:?}", r.den);
        }
        assert_eq!(r.den[0], 1.0);
        assert!(rel(r.tau, tau) < 0.01, "{method:?} tau {}", r.tau);
        assert!((r.modes[0].wn - wn).abs() < 0.01 * wn && (r.modes[0].zeta - zeta).abs() < 0.01);
    }
}

/// The truth's linear response (12-state model at trim in level flight at the record's mean
/// airspeed and altitude) from `input` to `output` at `f_hz`, its input taken as the log
/// holds its surfaces: each sample the value over the interval that ends at it (`next`, half
/// a sample ahead of its instant).
fn truth_response(
    rec: &mavid::freq::Record,
    (output, input): (&str, &str),
    f_hz: &[f64],
) -> Vec<mavid::freq::C64> {
    let (ac, _) = mavid::model::load(&common::flight("avcaaf_truth.toml")).unwrap();
    let cond = mavid::freq::model_condition(rec, None, None).unwrap();
    let between = (mavid::controls::Between::Next, rec.dt);
    let (h, trim) =
        mavid::freq::held_model_response(&ac, (output, input), cond, between, f_hz).unwrap();
    assert_eq!(trim.between_samples, "next");
    h
}

/// One response of the noisy JSBSim flight's multisine: input and output channel, the
/// output's samples and the inputs' (the primary first, then the three others the response
/// is conditioned on).
struct Pair {
    input: &'static str,
    output: &'static str,
    y: Vec<f64>,
    u: Vec<Vec<f64>>,
}

impl Pair {
    /// The inputs' samples, the primary first.
    fn inputs(&self) -> Vec<&[f64]> {
        self.u.iter().map(|c| &c[..]).collect()
    }
}

/// The noisy JSBSim flight over its multisine (45-75 s) and its q / de_sym and p / de_asy
/// responses' channels.
fn multisine_pairs() -> (mavid::freq::Record, Vec<Pair>) {
    let spec = mavid::ingest::LogSpec::parse(common::flight("noisy.csv.gz").to_str().unwrap());
    let rec = mavid::freq::Record::read(&spec, Some(45.0), Some(75.0)).unwrap();
    let pairs = [
        ("de_sym", "q", ["de_asy", "dr", "thr"]),
        ("de_asy", "p", ["de_sym", "dr", "thr"]),
    ]
    .into_iter()
    .map(|(input, output, others)| Pair {
        input,
        output,
        y: rec.channel(output).unwrap(),
        u: std::iter::once(input)
            .chain(others)
            .map(|c| rec.channel(c).unwrap())
            .collect(),
    })
    .collect();
    (rec, pairs)
}

/// The phase error (deg) allowed where the estimate's random error is small.
const MAX_PHASE_DEG: f64 = 5.0;

/// How measured points agree with the truth's linear response wherever their coherence is at
/// least 0.8.
struct Agreement {
    /// Points with a coherence of at least 0.8.
    used: usize,
    /// Worst magnitude error (dB).
    worst_db: f64,
    /// Worst phase error (deg).
    worst_deg: f64,
    /// Worst phase error as a share of the allowed: [`MAX_PHASE_DEG`], or two random errors
    /// where those are larger.
    worst_ratio: f64,
}

fn agreement_with_truth(
    rec: &mavid::freq::Record,
    (output, input): (&str, &str),
    pts: &[mavid::freq::Point],
) -> Agreement {
    let f: Vec<f64> = pts.iter().map(|p| p.f_hz).collect();
    let truth = truth_response(rec, (output, input), &f);
    let mut a = Agreement {
        used: 0,
        worst_db: 0.0,
        worst_deg: 0.0,
        worst_ratio: 0.0,
    };
    for (p, h) in pts.iter().zip(&truth) {
        if p.coherence >= 0.8 {
            a.used += 1;
            let deg = (p.h / h).arg().to_degrees().abs();
            let allowed = MAX_PHASE_DEG.max(2.0 * p.random_error.to_degrees());
            a.worst_db = a
                .worst_db
                .max((p.magnitude_db - 20.0 * h.norm().log10()).abs());
            a.worst_deg = a.worst_deg.max(deg);
            a.worst_ratio = a.worst_ratio.max(deg / allowed);
        }
    }
    a
}

/// The frequency responses of q / de_sym and p / de_asy over the noisy JSBSim flight's
/// multisine (45-75 s), each conditioned on the other three inputs, against the truth's
/// linear model at the segment's mean airspeed and altitude (13.07 m/s, 108 m), wherever the
/// partial coherence is at least 0.8: within 1 dB, and within 5 deg or, where the estimate's
/// own random error is larger than 2.5 deg, within two random errors. Measured: q / de_sym
/// 0.92 dB and 4.95 deg at worst over 38 points; p / de_asy 0.87 dB, and at 1.7-2.1 Hz,
/// where the partial coherence is 0.80-0.86 and the random error 4.2-5.2 deg, up to 7.8 deg
/// (1.7 random errors; the clean flight gives the same). docs/frequency.md has the table.
#[test]
fn jsbsim_multisine_responses_match_the_truth_where_coherent() {
    use mavid::freq::{log_grid, multi_input_response, Options};
    let (rec, pairs) = multisine_pairs();
    for pair in &pairs {
        let (input, output, y) = (pair.input, pair.output, &pair.y);
        let inputs = pair.inputs();
        let opts = Options {
            freqs: log_grid(0.2, 3.0, 60),
            windows: Vec::new(),
        };
        let pts = multi_input_response(&inputs, y, rec.dt, &opts);
        let Agreement {
            used,
            worst_db,
            worst_deg,
            worst_ratio,
        } = agreement_with_truth(&rec, (output, input), &pts);
        println!(
            "{output}/{input}: {used} of {} points with partial coherence >= 0.8; worst {worst_db:.3} dB, {worst_deg:.2} deg, {worst_ratio:.2} of the allowed phase error",
            pts.len()
        );
        assert!(used >= 20, "{output}/{input}: {used} coherent points");
        assert!(
            worst_db < 1.0 && worst_ratio < 1.0,
            "{output}/{input}: {worst_db} dB, {worst_deg} deg ({worst_ratio} of the allowed)"
        );
    }
}

/// The same multisine at its own harmonics: its harmonics are multiples of 0.1 Hz, so it
/// repeats every 10 s, three times over 45-75 s; the first period is left out (the
/// response to the multisine's start) and the other two averaged, each input's response
/// read at its own harmonics with what the others do taken out. Without the windows'
/// resolution bias at the Dutch roll, every point with a coherence of at least 0.8 is within
/// 1 dB and 5 deg of the truth's linear model, with no allowance for the random error.
/// Measured: q / de_sym 9 points, 0.89 dB and 3.9 deg at worst; p / de_asy 9 points, 0.79 dB
/// and 4.8 deg (2.1 Hz).
#[test]
fn jsbsim_multisine_at_its_own_harmonics_matches_the_truth_within_5_deg() {
    use mavid::freq::{periodic_response, Periodic};
    let (rec, pairs) = multisine_pairs();
    for pair in &pairs {
        let (input, output, y) = (pair.input, pair.output, &pair.y);
        let inputs = pair.inputs();
        let periodic = Periodic {
            period: 10.0,
            transient_periods: 1,
            band: (0.2, 3.0),
        };
        let r = periodic_response(&inputs, y, rec.dt, &periodic).unwrap();
        assert_eq!(r.periods_averaged, 2);
        for p in &r.points {
            // Each input's harmonics are 0.3 Hz apart, from 0.2 (de_sym) or 0.3 Hz (de_asy).
            let k = (p.f_hz * 10.0).round() as usize;
            assert_eq!(k % 3, if input == "de_sym" { 2 } else { 0 }, "{p:?}");
        }
        let Agreement {
            used,
            worst_db,
            worst_deg,
            ..
        } = agreement_with_truth(&rec, (output, input), &r.points);
        println!(
            "{output}/{input}: {used} of {} own harmonics with coherence >= 0.8; worst {worst_db:.3} dB, {worst_deg:.2} deg",
            r.points.len()
        );
        assert!(used >= 8, "{output}/{input}: {used} coherent points");
        assert!(
            worst_db < 1.0 && worst_deg < MAX_PHASE_DEG,
            "{output}/{input}: {worst_db} dB, {worst_deg} deg"
        );
    }
}

/// `freqresp --period` says which estimator it used and how many periods it averaged, and
/// refuses a period that is not a whole number of samples, one the record holds too few of,
/// and windows or a log grid beside it.
#[test]
fn freqresp_period_reports_its_estimator_and_refuses_what_it_cannot_use() {
    use common::run_mavid;
    let log = common::flight("noisy.csv.gz");
    let log = log.to_str().unwrap();
    let base = [
        "freqresp",
        log,
        "--input",
        "de_asy",
        "--output",
        "p",
        "--others",
        "de_sym,dr",
        "--from",
        "45",
        "--to",
        "75",
        "--band",
        "0.2,3",
    ];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        run_mavid(&a)
    };
    let o = with(&["--period", "10", "--json"]);
    assert!(o.status.success(), "{}", common::stderr_of(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["estimator"], "periodic");
    assert_eq!(v["period"], 10.0);
    assert_eq!(v["periods_averaged"], 2);
    assert!(v["points"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["window_s"] == 10.0));
    let o = with(&["--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["estimator"], "windows");
    assert!(v["period"].is_null() && v["periods_averaged"].is_null());
    for (extra, says) in [
        (&["--period", "10.005"][..], "not a whole number of samples"),
        (
            &["--period", "10", "--transient-periods", "2"][..],
            "holds 3 whole periods",
        ),
        (&["--period", "0"][..], "--period must be a positive length"),
        (
            &["--period", "10", "--windows", "5"][..],
            "cannot be used with",
        ),
        (
            &["--period", "10", "--points", "50"][..],
            "cannot be used with",
        ),
    ] {
        let o = with(extra);
        assert!(!o.status.success(), "{extra:?}");
        assert!(
            common::stderr_of(&o).contains(says),
            "{extra:?}: {}",
            common::stderr_of(&o)
        );
    }
}

/// LOES q / de_sym (numerator order 1, denominator 2, a delay) over the multisine of a
/// clean testflight whose servos have a pure delay, the surface columns holding the commands:
/// the equivalent delay is the servo delay plus what the second-order fit leaves of the
/// aircraft's own high-frequency lag, so the difference between a 40 ms flight and a
/// delay-free one is the servo delay.
#[test]
fn loes_equivalent_delay_includes_a_servo_delay() {
    use mavid::testflight::{fly_standard, FlightOptions, LoggedSurfaces};
    let tau_of = |delay: f64| {
        let (mut truth, _) = mavid::model::load(&common::flight("avcaaf_truth.toml")).unwrap();
        truth.actuators.delay = Some(delay);
        let opts = FlightOptions {
            surfaces: LoggedSurfaces::Commands,
            ..FlightOptions::default()
        };
        let log = fly_standard(&truth, &opts).unwrap().flight_log();
        let t = log.table.get("t").unwrap();
        let (i0, i1) = (
            t.iter().position(|&x| x >= 45.0).unwrap(),
            t.iter().position(|&x| x >= 75.0).unwrap(),
        );
        let (l, r) = (
            log.table.get("de_l").unwrap(),
            log.table.get("de_r").unwrap(),
        );
        let u: Vec<f64> = (i0..i1).map(|i| 0.5 * (l[i] + r[i])).collect();
        let q = log.table.get("q").unwrap()[i0..i1].to_vec();
        let spec = LoesSpec {
            num: 1,
            den: 2,
            delay: true,
            method: LoesMethod::OutputError,
        };
        let fit = fit_loes(&u, &q, 0.01, (0.4, 3.0), &[], spec).unwrap();
        println!(
            "servo delay {delay} s: tau {:.4} s (sigma {:.4}), num {:?}, den {:?}, residual {:.3}",
            fit.tau, fit.sigma.tau, fit.num, fit.den, fit.fit.residual
        );
        fit.tau
    };
    let (with, without) = (tau_of(0.04), tau_of(0.0));
    assert!(
        with >= 0.04,
        "the equivalent delay {with} s must include the 40 ms"
    );
    assert!(
        ((with - without) - 0.04).abs() < 0.005,
        "{with} - {without} should be the servo delay"
    );
}

#[test]
fn commands_report_the_documented_json_keys() {
    use common::run_mavid;
    let log = common::flight("noisy.csv.gz");
    let log = log.to_str().unwrap();
    let ok = |args: &[&str]| {
        let o = run_mavid(args);
        assert!(o.status.success(), "{args:?}: {}", common::stderr_of(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let window = ["--from", "45", "--to", "75", "--band", "0.3,3"];
    let mut a = vec![
        "freqresp", log, "--input", "de_sym", "--output", "theta", "--json",
    ];
    a.extend(window);
    let v = ok(&a);
    let p = &v["points"][0];
    for k in [
        "f_hz",
        "magnitude_db",
        "phase_deg",
        "coherence",
        "random_error",
    ] {
        assert!(p[k].is_number(), "points[].{k}");
    }
    let mut a = vec![
        "loes", log, "--input", "de_sym", "--output", "q", "--num", "1", "--den", "2", "--delay",
        "--json",
    ];
    a.extend(window);
    let v = ok(&a);
    assert_eq!(v["num"].as_array().unwrap().len(), 2);
    assert_eq!(v["den"].as_array().unwrap().len(), 3);
    assert_eq!(v["den"][0], 1.0);
    for k in ["tau", "fit", "modes", "sigma"] {
        assert!(!v[k].is_null(), "{k}");
    }
    assert_eq!(v["sigma"]["den"].as_array().unwrap().len(), 3);
    // A bad band and an unknown channel are refused, naming them.
    let o = run_mavid(&[
        "loes", log, "--input", "de_sym", "--output", "q", "--num", "0", "--den", "2", "--band",
        "3,1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr_of(&o).contains("--band"));
    let o = run_mavid(&["freqresp", log, "--input", "elevator", "--output", "q"]);
    assert!(
        common::stderr_of(&o).contains("no channel \"elevator\""),
        "{}",
        common::stderr_of(&o)
    );
    // design-input: a control CSV about the trim that mavid simulate flies.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("ms.csv");
    let truth = common::flight("avcaaf_truth.toml");
    let design = |out: &std::path::Path, periods: &str| {
        ok(&[
            "design-input",
            "--channels",
            "de_sym,de_asy,dr",
            "--band",
            "0.2,2",
            "--duration",
            "20",
            "--periods",
            periods,
            "--amplitude",
            "0.03,0.03,0.05",
            "--aircraft",
            truth.to_str().unwrap(),
            "--speed",
            "13",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
    };
    let v = design(&csv, "1");
    for c in v["channels"].as_array().unwrap() {
        let (rpf, schroeder) = (
            c["relative_peak_factor"].as_f64().unwrap(),
            c["relative_peak_factor_schroeder"].as_f64().unwrap(),
        );
        assert!(rpf < schroeder, "{c}");
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,de_l,de_r,dr,thr\n"));
    assert_eq!(text.lines().count(), 1 + 2001);
    // --periods 3: the same period three times over, for `freqresp --period 20`.
    let three = dir.path().join("ms3.csv");
    let v3 = design(&three, "3");
    assert_eq!(v3["periods"], 3);
    // Each row's controls (the columns after t).
    let controls = |t: &str| -> Vec<String> {
        t.lines()
            .skip(1)
            .map(|l| l.split_once(',').unwrap().1.to_string())
            .collect()
    };
    let rows3 = controls(&std::fs::read_to_string(&three).unwrap());
    assert_eq!(rows3.len(), 3 * 2000 + 1);
    let one = controls(&text);
    for i in 0..6001 {
        assert_eq!(rows3[i], one[i % 2000], "row {i}");
    }
    let sim = dir.path().join("sim.csv");
    let o = run_mavid(&[
        "simulate",
        truth.to_str().unwrap(),
        "--inputs",
        csv.to_str().unwrap(),
        "--speed",
        "13",
        "--alpha",
        "9.2411deg",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr_of(&o));
}

/// Frequency-domain equation error on the noisy JSBSim flight over 0.1-3 Hz, from the zeroed
/// truth with the wind tunnel's shape priors (as the time-domain accuracy tests): the
/// primaries within 5% and 3 sigmas. Measured: worst Cm q_hat +2.6% (-0.9 sigma), dCL/dalpha
/// +1.0% (2.1 sigmas), the lateral ones within 0.7%; without the bias compensation for the
/// regressors' noise Cm q_hat is 7.3% and Cn r_hat 5.2% off.
#[test]
fn frequency_domain_equation_error_on_the_noisy_flight() {
    use common::accuracy::{assert_within, ee_primaries, print_table};
    let (truth, r) = identify_noisy(mavid::ident::identify::Method::FrequencyEquationError);
    assert_eq!(r.method.name(), "fdee");
    assert!(r.oe.is_none());
    let rows = ee_primaries(&truth, &r);
    print_table(
        "noisy.csv, frequency-domain equation error, 0.1-3 Hz",
        &r,
        &rows,
    );
    assert_within(&rows, 0.05, 3.0);
    assert_source(&r, "frequency-domain equation error");
}

/// Frequency-domain output error on the noisy JSBSim flight over 0.1-3 Hz from the zeroed
/// truth with the wind tunnel's shape priors, started from the frequency-domain equation
/// error: the primaries against the truth. Measured: worst Cm q_hat 12.8% small, the lateral
/// ones 2.5-6.3%, dCm/dalpha -0.4%; the bound, 13%, is barely above the worst (the estimate
/// moves with its start: 11.6% from the uncompensated equation error). The in-band q residual
/// is 4.3e-3 rad/s against the 0.2 rad/s of the signal (3.4e-2 without the nonlinear
/// remainder in the model).
#[test]
fn frequency_domain_output_error_on_the_noisy_flight() {
    use common::accuracy::{assert_within, primaries, print_table};
    let (truth, r) = identify_noisy(mavid::ident::identify::Method::FrequencyOutputError);
    assert_eq!(r.method.name(), "fdoe");
    let rows = primaries(&truth, &r);
    print_table(
        "noisy.csv, frequency-domain output error, 0.1-3 Hz",
        &r,
        &rows,
    );
    let oe = r.oe.as_ref().unwrap();
    let q_rms = oe.residual_rms.iter().find(|(n, _)| n == "q").unwrap().1;
    assert!(q_rms < 6e-3, "q residual {q_rms} rad/s");
    assert_within(&rows, 0.13, f64::INFINITY);
    assert_source(&r, "frequency-domain output error");
}

/// The truth, and `method` over 0.1-3 Hz on the noisy JSBSim flight from the zeroed truth with
/// the wind tunnel's shape priors (as the time-domain accuracy tests).
fn identify_noisy(
    method: mavid::ident::identify::Method,
) -> (
    mavid::model::Aircraft,
    mavid::ident::identify::IdentifyResult,
) {
    use common::accuracy::{config, zeroed};
    use mavid::ident::identify::{run, IdentifyConfig};
    let truth = mavid::model::load(&common::flight("avcaaf_truth.toml"))
        .unwrap()
        .0;
    let log = mavid::ingest::FlightLog::read(&common::flight("noisy.csv.gz")).unwrap();
    let cfg = IdentifyConfig {
        band: Some((0.1, 3.0)),
        ..config(method)
    };
    let r = run(&zeroed(&truth), &[log], &["noisy.csv".into()], &cfg, "test").unwrap();
    (truth, r)
}

/// The identified revision says where its values came from: Cm q_hat's source names `method`.
fn assert_source(r: &mavid::ident::identify::IdentifyResult, method: &str) {
    let t = r.aircraft.term(
        mavid::model::Coef::Cm,
        &mavid::model::Monomial::parse("q_hat").unwrap(),
    );
    let source = t.unwrap().source.as_deref().unwrap();
    assert!(source.contains(method), "{source}");
}
