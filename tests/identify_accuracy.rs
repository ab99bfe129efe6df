//! Identification accuracy on the JSBSim flights of the AVCAAF truth model
//! (flight_logs/avcaaf): starting from the truth's term list with every value set to zero,
//! equation error then output error must recover the primary derivatives (local slopes at
//! trim and the damping and control derivatives: common::accuracy).

mod common;

use common::accuracy::{assert_within, ee_primaries, identify_logs, primaries, print_table};
use common::flight;
use mavid::ident::identify::{IdentifyResult, Method};
use mavid::ingest::FlightLog;
use mavid::model::Aircraft;

fn truth() -> Aircraft {
    mavid::model::load(&flight("avcaaf_truth.toml")).unwrap().0
}

fn identify(file: &str) -> IdentifyResult {
    identify_with(file, Method::OutputError)
}

fn identify_with(file: &str, method: Method) -> IdentifyResult {
    let log = FlightLog::read(&flight(file)).unwrap();
    identify_logs(&truth(), &[log], &[file.to_string()], method)
}

#[test]
fn clean_log_gives_the_truth_within_2_percent() {
    let r = identify("clean.csv.gz");
    let rows = primaries(&truth(), &r);
    print_table("clean.csv", &r, &rows);
    assert_within(&rows, 0.02, f64::INFINITY);
}

#[test]
fn noisy_log_within_10_percent_and_3_sigma_and_what_turbulence_costs() {
    let noisy = identify("noisy.csv.gz");
    let rows = primaries(&truth(), &noisy);
    print_table("noisy.csv", &noisy, &rows);
    assert_within(&rows, 0.10, 3.0);
    // Light Dryden turbulence moves the air the aircraft flies through: process noise. Output
    // error flies the model open loop between segment starts and cannot explain it; its
    // lateral estimates run away (measured once: Cl p_hat -16.9 against -0.386). Equation
    // error uses the measured states, but the aerodynamics saw body rates minus gust rates,
    // which no log has: its damping derivatives are biased too (measured: Cl p_hat -0.081).
    // What turbulence costs, reported: the table below, and moment-equation residuals well
    // above the noisy flight's with the same sensor noise (Cl 8.7x, Cm 1.5x, Cn 2.4x).
    let ee_noisy = identify_with("noisy.csv.gz", Method::EquationError);
    let ee_turb = identify_with("turbulent.csv.gz", Method::EquationError);
    print_table(
        "noisy.csv, equation error only",
        &ee_noisy,
        &ee_primaries(&truth(), &ee_noisy),
    );
    print_table(
        "turbulent.csv, equation error only (reported, not asserted)",
        &ee_turb,
        &ee_primaries(&truth(), &ee_turb),
    );
    for c in ["Cl", "Cm", "Cn"] {
        let rms = |r: &IdentifyResult| r.ee.iter().find(|f| f.coef == c).unwrap().rms;
        println!(
            "{c}: equation-error residual rms noisy {:.3e}, turbulent {:.3e}",
            rms(&ee_noisy),
            rms(&ee_turb)
        );
        assert!(
            rms(&ee_turb) > 1.2 * rms(&ee_noisy),
            "{c}: turbulence should show in the residuals"
        );
    }
}
