//! `mavid discover` on data in which an effect is hidden: mavid flies its own
//! test flights (the standard manoeuvre of flight_logs/avcaaf/README.md with its pilot and
//! noise level 1) from a truth model, and discover gets a base model without the effect.
//! Each case: the effect is named, its value is within 20 % of the truth, and the validation
//! gap (overall Theil U) at least halves; the control case adds nothing. Plus the
//! independent engine's no_pitch_damping flight.

mod common;

use common::flight as reference;
use mavid::discover::{discover, DiscoverOptions, DiscoverResult, Kind};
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

/// Two effects in light turbulence: a 60 ms control delay and propwash on the elevator. (Rate
/// damping is the wrong thing to hide here: the aerodynamics see body rates minus gust rates,
/// which no log records, so rate derivatives from a turbulent flight are biased; see the
/// identification notes on turbulent.csv.)
#[test]
fn two_effects_in_turbulence() {
    let mut t = truth();
    set(&mut t, Coef::Cm, "de_sym*thr", -1.2);
    t.actuators.delay = Some(0.06);
    let base = truth();
    let r = run(
        &base,
        flight(&t, 17, Turbulence::Light, LoggedSurfaces::Commands),
        "delay and propwash, light turbulence",
    );
    assert_found(&r, "delay", 0.06);
    assert_found(&r, "propwash on the elevator", -1.2);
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
