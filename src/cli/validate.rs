//! `mavid validate AIRCRAFT --log LOG... [--reinit S] [--out sim.csv] [--json]`

use super::args::{load_aircraft, InputArg};
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::environment::Atmosphere;
use mavid::format::push_num;
use mavid::ident::filter_error::ProcessNoise;
use mavid::io::write_output;
use mavid::validate::{own_filter, validate, ValidateOptions, ValidateReport, CHANNELS};
use mavid::validate::{summary, Asked};
use std::path::PathBuf;

/// Validate a model against flight logs: fly it with the logged surfaces and throttle, compare
/// with the logged states, and say where and under which conditions the two disagree.
///
/// Per channel (V, alpha, beta, p, q, r, phi, theta, ax, ay, az): RMS error, R^2 and fit % =
/// 100 (1 - ||e|| / ||y - mean y||) against the logged signal, and Theil's inequality
/// coefficient U = rms(e) / (rms(y) + rms(yhat)) with y the Fourier-smoothed logged signal and
/// y, yhat both taken about the log's measured mean (so trim values such as V = 13 m/s do not
/// make U small, and sensor noise does not set it); 0 is a perfect match, 1 none. The overall
/// Theil U is the mean of the eleven channel U's; the noise floor is the U the noise left in
/// the smoothed log alone would give. Also the equation-error residual of each coefficient,
/// the worst time windows and the flight conditions (throttle, alpha, sideslip, roll rate,
/// control inputs) where the error concentrates.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The model to validate (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    #[command(flatten)]
    pub logs: super::logs::LogArgs,
    /// Restart the simulation from the log's smoothed state every SECONDS (0 = never: one
    /// open-loop run). This is what makes an unstable model comparable (the AVCAAF spiral mode
    /// doubles in about 1.1 s), and the error then measures how well the model predicts the
    /// flight over SECONDS from a known state.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    pub reinit: f64,
    /// Length (s) of the windows used to locate the disagreement.
    #[arg(long, default_value_t = 2.0)]
    pub window: f64,
    /// Integration steps per log sample.
    #[arg(long, default_value_t = 5)]
    pub substeps: usize,
    /// How logged surfaces are rebuilt between samples (auto: as identify chooses).
    #[arg(long, value_enum, default_value = "auto")]
    pub between_samples: InputArg,
    /// Write measured and simulated time histories here (CSV: t, log, reinit, then NAME and
    /// NAME_sim for every channel).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Exit with status 1 when the overall Theil U is above this.
    #[arg(long)]
    pub max_theil: Option<f64>,
    /// Fly the model in still air. By default it flies through the wind the log shows
    /// (derivative of n, e, d minus the air-relative velocity), so a steady wind or
    /// turbulence does not count as model error.
    #[arg(long)]
    pub still_air: bool,
    /// Judge the model by its filter's one-sample-ahead predictions instead of its simulation:
    /// the filter-error method's Kalman filter carries the gusts, with the model's own process
    /// noise (estimated first). For turbulent logs, where the simulation's error is mostly the
    /// gusts' and the pilot's answers to them; the overall U is then the channels' geometric
    /// mean, and --reinit only sets the segments the windows and conditions use.
    #[arg(long)]
    pub filter: bool,
    /// JSON on stdout: channels.<name>.{rms,theil,r2,fit_percent,...}, overall.theil,
    /// coefficients.<coef>.{rms,r2}, windows[], conditions[], wind[].
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &ValidateArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    let ac = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    if !(a.reinit >= 0.0 && a.reinit.is_finite()) {
        return unusable(format!(
            "--reinit must be 0 (never) or a positive number of seconds, got {}",
            a.reinit
        ));
    }
    if !(a.window > 0.0 && a.window.is_finite()) {
        return unusable(format!("--window must be positive, got {}", a.window));
    }
    if a.substeps == 0 {
        return unusable("--substeps must be at least 1");
    }
    if let Some(m) = a.max_theil.filter(|m| !(m.is_finite() && *m >= 0.0)) {
        return unusable(format!(
            "--max-theil must be a number of at least 0, got {m}"
        ));
    }
    let super::logs::Loaded { specs, logs, .. } = match a.logs.load(&ac) {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let input = a.between_samples.model(&ac);
    let vopts = ValidateOptions {
        reinit: (a.reinit > 0.0).then_some(a.reinit),
        input,
        atmosphere: Atmosphere::Standard1976,
        substeps: a.substeps,
        window: a.window,
        wind_from_log: !a.still_air,
        ..ValidateOptions::default()
    };
    let mut vopts = vopts;
    if a.filter {
        if !a.json {
            eprintln!("mavid: validate: estimating the filter's process noise");
        }
        vopts.predictor = match own_filter(&ac, &logs, &vopts, &ProcessNoise::default()) {
            Ok(p) => p,
            Err(e) => return unusable(e),
        };
    }
    let r = match validate(&ac, &logs, &vopts) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    let unscored: Vec<&str> = r
        .channels
        .iter()
        .filter(|c| !c.theil.is_finite())
        .map(|c| c.name.as_str())
        .collect();
    if !unscored.is_empty() || !r.overall_theil.is_finite() {
        return unusable(format!(
            "the model cannot be scored: Theil U is not finite for {} (a channel with missing values throughout, or a simulation that left the flight envelope)",
            if unscored.is_empty() { "the overall score".to_string() } else { unscored.join(", ") }
        ));
    }
    if let Some(out) = &a.out {
        if let Err(e) = write_output(out, time_histories(&r).as_bytes(), a.force) {
            return unusable(e);
        }
    }
    let sources: Vec<String> = specs.iter().map(|s| s.path.display().to_string()).collect();
    if a.json {
        print_json(&summary(
            &r,
            Asked {
                aircraft: &a.aircraft,
                logs: &sources,
                reinit: vopts.reinit,
                out: a.out.as_deref(),
            },
        ));
    } else {
        print_human(&r, a);
    }
    match a.max_theil {
        Some(m) if r.overall_theil > m || r.overall_theil.is_nan() => {
            eprintln!(
                "mavid: overall Theil U {:.4} is above --max-theil {m}",
                r.overall_theil
            );
            Status::Failed
        }
        _ => Status::Success,
    }
}

fn print_human(r: &ValidateReport, a: &ValidateArgs) {
    use std::fmt::Write as _;
    use std::io::Write as _;
    let mut o = String::new();
    for (i, (rms, used)) in r.wind.iter().enumerate() {
        let _ = writeln!(
            o,
            "log {}: wind fluctuation {rms:.2} m/s RMS: {}",
            i + 1,
            if *used {
                "the model flies through the log's wind"
            } else {
                "still air"
            }
        );
    }
    let _ = writeln!(
        o,
        "input reconstruction: {}{}; {}",
        r.input.between.name(),
        if r.input.actuators {
            " through the actuator model"
        } else {
            ""
        },
        if a.reinit > 0.0 {
            format!(
                "re-initialised from the log every {} s ({} starts)",
                a.reinit,
                r.reinit_times.len()
            )
        } else {
            "one open-loop run".into()
        }
    );
    if r.diverged {
        let _ = writeln!(
            o,
            "the simulation diverged at least once (its last output is held until the next start)"
        );
    }
    let rows: Vec<Vec<String>> = r
        .channels
        .iter()
        .map(|c| {
            vec![
                c.name.clone(),
                c.units.to_string(),
                g6(c.rms),
                format!("{:.4}", c.theil),
                format!("{:.4}", c.r2),
                format!("{:.1}", c.fit_percent),
                format!("{:.4}", c.theil_noise),
            ]
        })
        .collect();
    o.push_str(&table(
        &[
            "channel", "units", "RMS", "Theil U", "R^2", "fit %", "noise U",
        ],
        &rows,
    ));
    let _ = writeln!(
        o,
        "overall Theil U {:.4} (noise floor {:.4})\n",
        r.overall_theil, r.overall_noise_floor
    );
    let _ = writeln!(
        o,
        "equation-error residual (measured coefficient minus the model's; spread = RMS of the measured coefficient about its mean):"
    );
    let rows: Vec<Vec<String>> = r
        .coefficients
        .iter()
        .map(|c| {
            vec![
                c.coef.clone(),
                g6(c.rms),
                g6(c.spread),
                format!("{:.4}", c.r2),
            ]
        })
        .collect();
    o.push_str(&table(&["coef", "RMS", "spread", "R^2"], &rows));
    let _ = writeln!(
        o,
        "\nworst windows (share of the total normalised squared error):"
    );
    let rows: Vec<Vec<String>> = r
        .windows
        .iter()
        .take(5)
        .map(|w| {
            let mut conds = w.conditions.iter().take(3).cloned().collect::<Vec<_>>();
            if w.conditions.len() > 3 {
                conds.push(format!("+{} more", w.conditions.len() - 3));
            }
            vec![
                if r.log_starts.len() > 1 {
                    format!("log {}: {:.2} - {:.2}", w.log, w.start, w.end)
                } else {
                    format!("{:.2} - {:.2}", w.start, w.end)
                },
                format!("{:.1}", 100.0 * w.share),
                format!("{:.4}", w.theil),
                w.channels.join(", "),
                conds.join(", "),
            ]
        })
        .collect();
    o.push_str(&table(
        &["t (s)", "share %", "Theil U", "channels", "conditions"],
        &rows,
    ));
    let _ = writeln!(o, "\nwhere the error concentrates:");
    if r.conditions.iter().all(|c| c.ratio < 1.5) {
        let _ = writeln!(
            o,
            "  no flight condition stands out (every one within 1.5x of the rest of the flight)"
        );
    }
    for c in &r.conditions {
        let _ = writeln!(o, "  {}", c.text);
    }
    if let Some(out) = &a.out {
        let _ = writeln!(o, "wrote {}", out.display());
    }
    // A closed pipe (`| head`) is not worth a panic.
    let _ = std::io::stdout().lock().write_all(o.as_bytes());
}

/// CSV of the measured and simulated time histories.
fn time_histories(r: &ValidateReport) -> String {
    let mut s = String::with_capacity(r.t.len() * 320);
    s.push_str("t,log,reinit");
    for c in CHANNELS {
        s.push_str(&format!(",{c},{c}_sim"));
    }
    s.push('\n');
    let mut log = 0;
    let mut next_reinit = 0;
    for i in 0..r.t.len() {
        while log + 1 < r.log_starts.len() && i >= r.log_starts[log + 1] {
            log += 1;
        }
        let restart = next_reinit < r.reinit_times.len()
            && (r.reinit_times[next_reinit] - r.t[i]).abs() < 1e-9;
        if restart {
            next_reinit += 1;
        }
        push_num(&mut s, r.t[i]);
        s.push_str(&format!(",{log},{}", u8::from(restart)));
        for k in 0..CHANNELS.len() {
            s.push(',');
            push_num(&mut s, r.measured[k][i]);
            s.push(',');
            push_num(&mut s, r.simulated[k][i]);
        }
        s.push('\n');
    }
    s
}
