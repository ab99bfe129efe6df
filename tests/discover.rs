//! `mavid discover` on data in which an effect is hidden: mavid flies its own
//! test flights (the standard manoeuvre of flight_logs/avcaaf/README.md with its pilot and
//! noise level 1) from a truth model, and discover gets a base model without the effect.
//! Each case: the effect is named, its value is within 20 % of the truth, and the validation
//! gap (overall Theil U) at least halves; the control case adds nothing. Plus the
//! independent engine's no_pitch_damping flight. In light turbulence the gap is the filter's
//! (each model's one-sample-ahead predictions with its own process noise) and a model cannot
//! beat the truth by much: there the effects are named within 20 %, no derivative changes
//! sign, and the gap ends within 5 % of the true model's own; the true model, flown by
//! mavid or by JSBSim, gets nothing added.

mod common;

use common::flight as reference;
use mavid::discover::{discover, DiscoverOptions, DiscoverResult, GapMeasure, Kind};
use mavid::environment::Turbulence;
use mavid::ingest::FlightLog;
use mavid::model::{AeroTerm, Aircraft, Coef, Monomial};
use mavid::testflight::{fly_standard, FlightOptions, LoggedSurfaces};

fn truth() -> Aircraft {
    mavid::model::load(&reference("avcaaf_truth.toml"))
        .expect("truth model loads")
        .0
}

fn set(ac: &mut Aircraft, coef: Coef, term: &str, value: f64) {
    let m = Monomial::parse(term).unwrap();
    match ac.aero.iter_mut().find(|t| t.coef == coef && t.term == m) {
        Some(t) => t.value = value,
        None => ac.aero.push(AeroTerm {
            coef,
            term: m,
            value,
            sigma: None,
            source: None,
        }),
    }
    ac.canonicalize();
}

fn remove(ac: &mut Aircraft, coef: Coef, term: &str) {
    let m = Monomial::parse(term).unwrap();
    ac.aero.retain(|t| !(t.coef == coef && t.term == m));
}

fn flight(
    truth: &Aircraft,
    seed: u64,
    turbulence: Turbulence,
    surfaces: LoggedSurfaces,
) -> FlightLog {
    let opts = FlightOptions {
        noise_level: 1.0,
        seed,
        turbulence,
        surfaces,
        ..FlightOptions::default()
    };
    fly_standard(truth, &opts)
        .expect("the test flight flies")
        .flight_log()
}

fn run(base: &Aircraft, log: FlightLog, what: &str) -> DiscoverResult {
    let r = discover(
        base,
        &[log],
        &[what.to_string()],
        &DiscoverOptions::default(),
        "test",
        &mut |_| {},
    )
    .expect("discover runs");
    println!("== {what}: gap {:.4} -> {:.4}", r.gap_before, r.gap_after);
    for e in &r.effects {
        println!(
            "  found  {:<40} {:>3} {:<12} {:>10.5} +- {:.1e}  (resid -{:.1} %, gap -{:.1} %, {})",
            e.name,
            e.coef,
            e.term,
            e.value,
            e.sigma,
            100.0 * e.evidence.residual_reduction,
            100.0 * e.evidence.gap_reduction,
            e.evidence.method
        );
    }
    for x in &r.rejected {
        println!(
            "  reject {:<40} {:>3} {:<12} {}",
            x.name, x.coef, x.term, x.reason
        );
    }
    r
}

/// The effect named `name` is there with a value within 20 % of `value`, and the gap halved.
fn assert_found(r: &DiscoverResult, name: &str, value: f64) {
    assert_found_value(r, name, value);
    assert!(
        r.gap_after <= 0.5 * r.gap_before,
        "gap {} -> {}: not halved",
        r.gap_before,
        r.gap_after
    );
    assert!(r.aircraft.is_some(), "a new revision is made");
}

#[test]
fn missing_pitch_damping() {
    let t = truth();
    let mut base = t.clone();
    remove(&mut base, Coef::Cm, "q_hat");
    let r = run(
        &base,
        flight(&t, 11, Turbulence::None, LoggedSurfaces::Positions),
        "no pitch damping",
    );
    assert_found(&r, "pitch damping", -6.0391);
    let a = r.aircraft.as_ref().unwrap();
    assert_eq!(a.revision, base.revision + 1);
    assert!(a
        .history
        .last()
        .unwrap()
        .changes
        .iter()
        .any(|c| c.contains("pitch damping")));
}

#[test]
fn propwash_on_the_elevator() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "de_sym*thr", -1.2);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 12, Turbulence::None, LoggedSurfaces::Positions),
        "propwash",
    );
    assert_found(&r, "propwash on the elevator", -1.2);
}

#[test]
fn control_delay_of_60_ms() {
    let mut t = truth();
    t.actuators.delay = Some(0.06);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 13, Turbulence::None, LoggedSurfaces::Commands),
        "60 ms delay",
    );
    assert_found(&r, "delay", 0.06);
    assert!(
        r.effects.iter().all(|e| e.kind != Kind::Lag),
        "a delay is not a lag"
    );
    let e = r.effects.iter().find(|e| e.kind == Kind::Delay).unwrap();
    assert!(e.coef.is_empty() && e.term.is_empty());
}

/// Unsteady downwash strong enough to matter in simulation: -10 (a long tail arm), so that the
/// base model's validation gap is about twice the truth's noise floor. A gap cannot halve below
/// the floor: see `unsteady_downwash_typical_size` for a textbook-sized effect.
#[test]
fn control_lag_of_50_ms() {
    let mut t = truth();
    t.actuators.lag = Some(0.05);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 19, Turbulence::None, LoggedSurfaces::Commands),
        "50 ms lag",
    );
    assert_found(&r, "lag", 0.05);
    assert!(
        r.effects.iter().all(|e| e.kind != Kind::Delay),
        "a lag is not a delay"
    );
}

#[test]
fn unsteady_downwash() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "alpha_dot_hat", -10.0);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 14, Turbulence::None, LoggedSurfaces::Positions),
        "alpha_dot -10",
    );
    assert_found(&r, "unsteady downwash (pitch)", -10.0);
}

/// A textbook-sized unsteady downwash (Cm_alpha_dot about 0.4-0.7 of Cm_q): named, valued
/// within 20 %, and the gap falls; with noise level 1 the base model is only about 1.3x the
/// truth's validation floor, so the gap cannot halve and that is not asserted.
#[test]
fn unsteady_downwash_typical_size() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "alpha_dot_hat", -4.0);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 14, Turbulence::None, LoggedSurfaces::Positions),
        "alpha_dot -4",
    );
    let e = r
        .effects
        .iter()
        .find(|e| e.name.contains("unsteady downwash (pitch)"))
        .expect("named");
    assert!((e.value + 4.0).abs() < 0.8, "value {}", e.value);
    assert!(
        r.gap_after < 0.85 * r.gap_before,
        "gap {} -> {}",
        r.gap_before,
        r.gap_after
    );
}

#[test]
fn wrong_roll_damping() {
    let t = truth();
    let mut base = t.clone();
    set(&mut base, Coef::Cl, "p_hat", -0.5 * 0.3857);
    let r = run(
        &base,
        flight(&t, 15, Turbulence::None, LoggedSurfaces::Positions),
        "roll damping halved",
    );
    assert_found(&r, "roll damping", -0.3857);
    let e = r
        .effects
        .iter()
        .find(|e| e.name.contains("roll damping"))
        .unwrap();
    assert_eq!(e.kind, Kind::Correction);
}

#[test]
fn side_force_and_yaw_bias() {
    let mut t = truth();
    set(&mut t, Coef::Cn, "1", 0.004);
    set(&mut t, Coef::CY, "1", 0.01);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 16, Turbulence::None, LoggedSurfaces::Positions),
        "asymmetry",
    );
    assert_found(&r, "yawing-moment bias", 0.004);
    assert_found(&r, "side-force bias", 0.01);
}

/// Two effects in light turbulence, the surface commands logged: a 60 ms control delay and
/// propwash on the elevator.
#[test]
fn delay_and_propwash_in_turbulence() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "de_sym*thr", -1.2);
    t.actuators.delay = Some(0.06);
    let base = truth();
    let log = flight(&t, 17, Turbulence::Light, LoggedSurfaces::Commands);
    let r = run(&base, log.clone(), "delay and propwash, light turbulence");
    assert_found_value(&r, "delay", 0.06);
    assert_found_value(&r, "propwash on the elevator", -1.2);
    assert_no_reversal(&r);
    assert_gap_near_truth(&r, truth_gap(&t, &log, &r));
}

#[test]
fn nothing_missing_adds_nothing() {
    let t = truth();
    let r = run(
        &t,
        flight(&t, 18, Turbulence::None, LoggedSurfaces::Positions),
        "control case",
    );
    assert!(r.effects.is_empty(), "found {:?}", r.effects);
    assert!(r.aircraft.is_none());
    assert_eq!(r.gap_after, r.gap_before);
}

#[test]
fn independent_engine_no_pitch_damping() {
    let dir = reference("no_pitch_damping");
    let base = mavid::model::load(&dir.join("base.toml")).unwrap().0;
    let log = FlightLog::read(&dir.join("flight.csv.gz")).unwrap();
    let r = run(&base, log, "JSBSim no_pitch_damping");
    assert_found(&r, "pitch damping", -6.0391);
}

/// No effect changes the sign of a term the model had.
fn assert_no_reversal(r: &DiscoverResult) {
    for e in &r.effects {
        if let Some(p) = e.previous {
            assert!(
                p * e.value >= 0.0,
                "{} {} {}: {p} -> {} reverses the sign",
                e.name,
                e.coef,
                e.term,
                e.value
            );
        }
    }
}

/// The gap of a turbulent-flight run is the filter's, and it ends within 5 % of `truth_gap`.
fn assert_gap_near_truth(r: &DiscoverResult, truth_gap: f64) {
    assert_eq!(r.gap_measure, GapMeasure::Filter, "{}", r.gap_reason);
    assert!(
        r.gap_after <= 1.05 * truth_gap,
        "gap {} -> {} against the true model's own {truth_gap}",
        r.gap_before,
        r.gap_after
    );
}

/// Light turbulence, two hidden effects: propwash on the elevator missing and the roll damping
/// halved. Equation error alone names the propwash, misses the roll damping and reverses
/// Cl de_asy; the simulation gap rewards that (the pilot's aileron answers to the gusts do
/// not move a model in still air). The true model on the same flight adds nothing, and its
/// gap is the one to reach.
#[test]
fn roll_damping_and_propwash_in_turbulence() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "de_sym*thr", -1.2);
    let log = flight(&t, 23, Turbulence::Light, LoggedSurfaces::Positions);
    let own = run(&t, log.clone(), "true model, light turbulence");
    assert!(own.effects.is_empty(), "found {:?}", own.effects);
    assert_eq!(own.gap_measure, GapMeasure::Filter);
    let mut base = t.clone();
    remove(&mut base, Coef::Cm, "de_sym*thr");
    set(&mut base, Coef::Cl, "p_hat", -0.5 * 0.3857);
    let r = run(&base, log, "propwash and roll damping, light turbulence");
    assert_found_value(&r, "propwash on the elevator", -1.2);
    assert_found_value(&r, "roll damping", -0.3857);
    assert_no_reversal(&r);
    assert_gap_near_truth(&r, own.gap_before);
}

/// Light turbulence, pitch damping missing: equation error gives Cm q_hat +0.37 (the wrong
/// sign) and the filter with the base model's process noise keeps it there; with the noise
/// estimated too it is found.
#[test]
fn missing_pitch_damping_in_turbulence() {
    let t = truth();
    let log = flight(&t, 24, Turbulence::Light, LoggedSurfaces::Positions);
    let mut base = t.clone();
    remove(&mut base, Coef::Cm, "q_hat");
    let r = run(&base, log.clone(), "no pitch damping, light turbulence");
    assert_found_value(&r, "pitch damping", -6.0391);
    assert_no_reversal(&r);
    assert_gap_near_truth(&r, truth_gap(&t, &log, &r));
}

/// The true model on the independent engine's light-turbulence flight: nothing to add.
#[test]
fn independent_engine_turbulence_adds_nothing() {
    let log = FlightLog::read(&reference("turbulent.csv.gz")).unwrap();
    let r = run(&truth(), log, "JSBSim turbulent.csv, true model");
    assert_eq!(r.gap_measure, GapMeasure::Filter, "{}", r.gap_reason);
    assert!(r.effects.is_empty(), "found {:?}", r.effects);
    assert!(r.aircraft.is_none());
}

/// The effect named `name` is there with a value within 20 % of `value`.
fn assert_found_value(r: &DiscoverResult, name: &str, value: f64) {
    let e = r
        .effects
        .iter()
        .find(|e| e.name.contains(name))
        .unwrap_or_else(|| {
            panic!(
                "no effect named \"{name}\" among {:?}",
                r.effects.iter().map(|e| &e.name).collect::<Vec<_>>()
            )
        });
    let err = (e.value - value).abs() / value.abs();
    assert!(
        err < 0.2,
        "{name}: {} against the truth {value} ({:.1} % off)",
        e.value,
        100.0 * err
    );
}

/// The true model's own filter gap on `log` (its process noise estimated), as `r` measured.
fn truth_gap(t: &Aircraft, log: &FlightLog, r: &DiscoverResult) -> f64 {
    use mavid::ident::filter_error::{estimate_noise, ProcessNoise};
    use mavid::ident::output_error::OeConfig;
    use mavid::validate::{validate, Predictor, ValidateOptions};
    let logs = std::slice::from_ref(log);
    let cfg = OeConfig {
        input: r.input,
        ..OeConfig::default()
    };
    let noise = estimate_noise(t, logs, &cfg, &ProcessNoise::default()).unwrap();
    let v = ValidateOptions {
        input: Some(r.input),
        predictor: Predictor::Filter(noise),
        ..ValidateOptions::default()
    };
    let gap = validate(t, logs, &v).unwrap().overall_theil;
    println!("true model's own filter gap {gap:.5}");
    gap
}
