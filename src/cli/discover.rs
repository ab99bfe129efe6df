//! `mavid discover AIRCRAFT --log LOG... --out augmented.toml [--json]`

use super::args::{load_aircraft, InputArg, SmootherArg};
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::discover::{discover, summary, DiscoverOptions, DiscoverResult, Kind};
use std::path::PathBuf;

/// Find what the model is missing against flight logs, name it, add it, and show the gap shrink.
///
/// Searches a library of physically named effects (rate damping and cross-coupling, unsteady
/// downwash, propwash and thrust, nonlinear and coupled terms, asymmetry biases), corrections
/// of the model's own terms, a control delay and sensor biases. An effect is kept when it is
/// significant (stepwise regression on the equation-error residual), holds on a held-out part
/// of the log, has the sign physics expects, and lowers the validation gap (overall Theil U of
/// `mavid validate`). Writes a new revision whose history names what was discovered.
#[derive(Debug, Args)]
pub struct DiscoverArgs {
    pub aircraft: PathBuf,
    #[command(flatten)]
    pub logs: super::logs::LogArgs,
    #[arg(long, value_enum, default_value = "fourier")]
    pub smoother: SmootherArg,
    #[arg(long, value_enum, default_value = "auto")]
    pub between_samples: InputArg,
    /// F-to-enter of the stepwise selection (coloured-residual sigmas).
    #[arg(long, default_value_t = 20.0)]
    pub f_enter: f64,
    /// Smallest change an effect must make to its coefficient, as a fraction of the
    /// coefficient's RMS variation in the flight.
    #[arg(long, default_value_t = 0.02)]
    pub min_effect: f64,
    /// Smallest relative reduction of the validation gap an effect must give.
    #[arg(long, default_value_t = 0.02)]
    pub min_gap_reduction: f64,
    /// Longest command delay scanned (s).
    #[arg(long, default_value_t = 0.25)]
    pub max_delay: f64,
    /// Do not search the control path (delay).
    #[arg(long)]
    pub no_control_path: bool,
    /// Do not search sensor biases.
    #[arg(long)]
    pub no_sensors: bool,
    /// Keep the equation-error values (skip the output-error refinement).
    #[arg(long)]
    pub no_refine: bool,
    /// Validation: re-initialise from the log every SECONDS.
    #[arg(long, default_value_t = 2.0)]
    pub reinit: f64,
    /// Write the augmented model here (a new revision); nothing is written when nothing
    /// significant is missing.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Write the before/after validation time histories (t, then measured/before/after per
    /// channel) here.
    #[arg(long)]
    pub histories: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &DiscoverArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref(), a.histories.as_deref()], a.force) {
        return s;
    }
    let ac = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let super::logs::Loaded { specs, logs, .. } = match a.logs.load(&ac) {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let mut opts = DiscoverOptions {
        smoother: a.smoother.smoother(),
        input: a.between_samples.model(&ac),
        f_enter: a.f_enter,
        min_effect: a.min_effect,
        min_gap_reduction: a.min_gap_reduction,
        max_delay: a.max_delay,
        control_path: !a.no_control_path,
        sensors: !a.no_sensors,
        refine: !a.no_refine,
        ..DiscoverOptions::default()
    };
    opts.validate.reinit = (a.reinit > 0.0).then_some(a.reinit);
    let sources: Vec<String> = specs.iter().map(|s| s.path.display().to_string()).collect();
    let command = "mavid discover".to_string();
    let quiet = a.json;
    let t0 = std::time::Instant::now();
    let mut progress = |s: &str| {
        if !quiet {
            let line = format!("mavid: discover [{:6.1} s] {s}", t0.elapsed().as_secs_f64());
            mavid::progress::note(&line);
        }
    };
    let r = match discover(&ac, &logs, &sources, &opts, &command, &mut progress) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    if let (Some(out), Some(m)) = (&a.out, &r.aircraft) {
        if let Err(e) = mavid::model::save(m, out, a.force) {
            return unusable(e);
        }
    }
    if let Some(h) = &a.histories {
        if let Err(e) = write_histories(h, &r, a.force) {
            return unusable(e);
        }
    }
    if a.json {
        print_json(&summary(&r, a.out.as_deref()));
    } else {
        print!("{}", human(&r, a.out.as_ref()));
    }
    Status::Success
}

fn value_text(kind: Kind, v: f64) -> String {
    match kind {
        Kind::Delay | Kind::Lag => format!("{:.1} ms", v * 1e3),
        _ => g6(v),
    }
}

/// The human summary.
pub fn human(r: &DiscoverResult, out: Option<&PathBuf>) -> String {
    let mut s = String::new();
    if r.effects.is_empty() {
        s.push_str("Nothing significant is missing: no candidate effect passed the tests; the model is unchanged.\n");
    } else {
        s.push_str("Effects found:\n");
        let rows: Vec<Vec<String>> = r
            .effects
            .iter()
            .map(|e| {
                vec![
                    e.name.clone(),
                    if e.coef.is_empty() {
                        "-".into()
                    } else {
                        format!("{} {}", e.coef, e.term)
                    },
                    value_text(e.kind, e.value),
                    value_text(e.kind, e.sigma),
                    e.previous.map_or("-".into(), |p| value_text(e.kind, p)),
                    format!("{:.1}", 100.0 * e.evidence.residual_reduction),
                    format!("{:.1}", 100.0 * e.evidence.gap_reduction),
                    e.evidence
                        .windows
                        .iter()
                        .map(|w| format!("{:.0}-{:.0} s", w.start, w.end))
                        .collect::<Vec<_>>()
                        .join(", "),
                    e.evidence.method.clone(),
                ]
            })
            .collect();
        s.push_str(&table(
            &[
                "effect",
                "term",
                "value",
                "sigma",
                "before",
                "resid -%",
                "gap -%",
                "acts most in",
                "method",
            ],
            &rows,
        ));
    }
    let measure = match r.gap_measure {
        mavid::discover::GapMeasure::Simulation => "simulation",
        mavid::discover::GapMeasure::Filter => "filter predictions",
    };
    s.push_str(&format!(
        "\nValidation gap (overall Theil U, {measure}; {}): {:.4} before, {:.4} after ({:+.1} %)\n",
        r.gap_reason,
        r.gap_before,
        r.gap_after,
        100.0 * (r.gap_after - r.gap_before) / r.gap_before.max(f64::MIN_POSITIVE)
    ));
    let rows: Vec<Vec<String>> = r
        .before
        .channels
        .iter()
        .zip(&r.after.channels)
        .map(|(b, a)| {
            vec![
                b.name.clone(),
                g6(b.rms),
                g6(a.rms),
                format!("{:.4}", b.theil),
                format!("{:.4}", a.theil),
            ]
        })
        .collect();
    s.push_str(&table(
        &["channel", "RMS before", "RMS after", "U before", "U after"],
        &rows,
    ));
    let rows: Vec<Vec<String>> = r
        .coefficients
        .iter()
        .map(|c| {
            vec![
                c.coef.clone(),
                g6(c.rms_before),
                g6(c.rms_after),
                g6(c.signal_rms),
            ]
        })
        .collect();
    s.push_str("\nEquation-error residual per coefficient:\n");
    s.push_str(&table(
        &["coef", "RMS before", "RMS after", "signal RMS"],
        &rows,
    ));
    if !r.rejected.is_empty() {
        s.push_str("\nConsidered and set aside:\n");
        let rows: Vec<Vec<String>> = r
            .rejected
            .iter()
            .map(|x| {
                vec![
                    x.name.clone(),
                    if x.coef.is_empty() {
                        "-".into()
                    } else {
                        format!("{} {}", x.coef, x.term)
                    },
                    x.reason.clone(),
                ]
            })
            .collect();
        s.push_str(&table(&["candidate", "term", "reason"], &rows));
    }
    match (&r.aircraft, out) {
        (Some(a), Some(p)) => s.push_str(&format!(
            "\nWrote revision {} to {}\n",
            a.revision,
            p.display()
        )),
        (Some(a), None) => s.push_str(&format!(
            "\nRevision {} not written (no --out)\n",
            a.revision
        )),
        _ => {}
    }
    s
}

/// Before/after validation time histories: t, then for each channel measured, before, after.
fn write_histories(
    path: &std::path::Path,
    r: &DiscoverResult,
    force: bool,
) -> Result<(), mavid::io::OutputError> {
    let names: Vec<&str> = r.before.channels.iter().map(|c| c.name.as_str()).collect();
    let mut text = String::from("t");
    for n in &names {
        text.push_str(&format!(",{n}_measured,{n}_before,{n}_after"));
    }
    text.push('\n');
    let n = r.before.t.len().min(r.after.t.len());
    for i in 0..n {
        mavid::format::push_num(&mut text, r.before.t[i]);
        for k in 0..names.len() {
            for v in [
                r.before.measured[k][i],
                r.before.simulated[k][i],
                r.after.simulated[k][i],
            ] {
                text.push(',');
                mavid::format::push_num(&mut text, v);
            }
        }
        text.push('\n');
    }
    mavid::io::write_output(path, text.as_bytes(), force)
}
