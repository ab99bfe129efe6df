//! `mavid design-input --channels de_sym,de_asy,dr --band LO,HI --duration S --amplitude
//! A1,A2,A3 --aircraft A --speed V [--altitude H] [--out INPUTS.csv] [--json]`

use super::args::load_aircraft;
use super::freqresp::parse_band;
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::freq::design_multisine;
use mavid::linear::trim::{trim, Condition};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The channels a design may drive.
const CHANNELS: [&str; 4] = ["de_sym", "de_asy", "dr", "thr"];
/// Sample interval of the written inputs (s).
const DT: f64 = 0.01;

/// Design orthogonal multisine inputs (each channel its own harmonics of 1/T, phases of low
/// relative peak factor) and write them as absolute commands about the aircraft's trim, a
/// control CSV for `mavid simulate --inputs` (docs/frequency.md).
#[derive(Debug, Args)]
pub struct DesignInputArgs {
    /// Channels, comma-separated: de_sym, de_asy, dr, thr.
    #[arg(long, value_delimiter = ',', required = true)]
    pub channels: Vec<String>,
    /// Band LO,HI (Hz).
    #[arg(long, value_name = "LO,HI")]
    pub band: String,
    /// Length and period of the input (s).
    #[arg(long)]
    pub duration: f64,
    /// Periods written one after the other (the first lets the response to the start die
    /// out; `mavid freqresp --period DURATION` averages the others).
    #[arg(long, default_value_t = 1)]
    pub periods: usize,
    /// Peak amplitude of each channel (rad, or throttle), comma-separated, one per channel.
    #[arg(long, value_delimiter = ',', required = true)]
    pub amplitude: Vec<f64>,
    /// The aircraft whose trim the inputs are written about.
    #[arg(long)]
    pub aircraft: PathBuf,
    /// Trim airspeed (m/s).
    #[arg(long)]
    pub speed: f64,
    /// Trim altitude (m).
    #[arg(long, default_value_t = 100.0)]
    pub altitude: f64,
    /// Write the control CSV (t, de_l, de_r, dr, thr) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One channel in `--json`.
#[derive(Debug, Serialize)]
struct ChannelSummary<'a> {
    name: &'a str,
    amplitude: f64,
    harmonics: &'a [usize],
    frequencies_hz: Vec<f64>,
    relative_peak_factor: f64,
    relative_peak_factor_schroeder: f64,
}

/// `mavid design-input --json`.
#[derive(Debug, Serialize)]
struct DesignSummary<'a> {
    duration: f64,
    /// Periods written to --out.
    periods: usize,
    dt: f64,
    band_hz: [f64; 2],
    trim: [f64; 4],
    channels: Vec<ChannelSummary<'a>>,
    out: Option<String>,
}

fn check(a: &DesignInputArgs) -> Result<(), String> {
    for (i, c) in a.channels.iter().enumerate() {
        if !CHANNELS.contains(&c.as_str()) {
            return Err(format!(
                "--channels: {c:?} is not one of {}",
                CHANNELS.join(", ")
            ));
        }
        if a.channels[..i].contains(c) {
            return Err(format!("--channels: {c} twice"));
        }
    }
    if a.amplitude.len() != a.channels.len() {
        return Err(format!(
            "--amplitude: {} values for {} channels",
            a.amplitude.len(),
            a.channels.len()
        ));
    }
    if a.amplitude.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
        return Err("--amplitude: each must be positive".into());
    }
    if !(a.duration > 0.0 && a.duration <= 3600.0) {
        return Err("--duration must be positive (s, at most an hour)".into());
    }
    if a.periods == 0 || a.duration * a.periods as f64 > 3600.0 {
        return Err(
            "--periods must be at least 1, and --duration times --periods at most an hour".into(),
        );
    }
    if !(a.speed > 0.0 && a.speed.is_finite()) {
        return Err("--speed must be positive (m/s)".into());
    }
    Ok(())
}

pub fn run(a: &DesignInputArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    if let Err(e) = check(a) {
        return unusable(e);
    }
    let band = match parse_band(&a.band) {
        Ok(b) if b.1 < 0.5 / DT => b,
        Ok(_) => {
            return unusable(format!(
                "--band: the upper edge must be below {} Hz",
                0.5 / DT
            ))
        }
        Err(e) => return unusable(e),
    };
    let ac = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let plant = Plant::new(&ac, Atmosphere::Standard1976);
    let t = match trim(&ac, &plant, &Condition::level(a.speed, a.altitude)) {
        Ok(t) => t,
        Err(e) => return unusable(format!("{}: {e}", a.aircraft.display())),
    };
    let d = match design_multisine(band, a.duration, DT, &a.amplitude) {
        Ok(d) => d,
        Err(e) => return unusable(e),
    };
    let trim_u = [t.de_sym, t.de_asy, t.dr, t.thr];
    if let Some(p) = &a.out {
        let text = control_csv(&a.channels, &d, trim_u, a.periods);
        if let Err(e) = mavid::io::write_output(p, text.as_bytes(), a.force) {
            return unusable(e);
        }
    }
    let channels: Vec<ChannelSummary> = a
        .channels
        .iter()
        .zip(&d.channels)
        .map(|(n, c)| ChannelSummary {
            name: n,
            amplitude: c.amplitude,
            harmonics: &c.harmonics,
            frequencies_hz: c.harmonics.iter().map(|&k| k as f64 / d.duration).collect(),
            relative_peak_factor: c.rpf,
            relative_peak_factor_schroeder: c.rpf_schroeder,
        })
        .collect();
    if a.json {
        print_json(&DesignSummary {
            duration: d.duration,
            periods: a.periods,
            dt: d.dt,
            band_hz: [band.0, band.1],
            trim: trim_u,
            channels,
            out: a.out.as_ref().map(|p| p.display().to_string()),
        });
    } else {
        let rows: Vec<Vec<String>> = channels
            .iter()
            .map(|c| {
                vec![
                    c.name.to_string(),
                    g6(c.amplitude),
                    c.harmonics.len().to_string(),
                    format!(
                        "{:.3}-{:.3}",
                        c.frequencies_hz[0],
                        c.frequencies_hz[c.frequencies_hz.len() - 1]
                    ),
                    format!("{:.3}", c.relative_peak_factor),
                    format!("{:.3}", c.relative_peak_factor_schroeder),
                ]
            })
            .collect();
        print!(
            "{}",
            table(
                &[
                    "channel",
                    "amplitude",
                    "harmonics",
                    "f (Hz)",
                    "RPF",
                    "RPF Schroeder"
                ],
                &rows
            )
        );
    }
    Status::Success
}

/// The control CSV: t, de_l, de_r, dr, thr, the designed signals added to the trim, one row
/// per sample over `periods` periods and one at their end (the period's start value again).
fn control_csv(
    names: &[String],
    d: &mavid::freq::Design,
    trim_u: [f64; 4],
    periods: usize,
) -> String {
    let n = d.channels[0].signal.len();
    let mut s = String::from("t,de_l,de_r,dr,thr\n");
    for i in 0..=n * periods {
        let mut u = trim_u;
        for (name, c) in names.iter().zip(&d.channels) {
            let k = CHANNELS.iter().position(|x| x == name).expect("checked");
            u[k] += c.signal[i % n];
        }
        let [sym, asy, dr, thr] = u;
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            i as f64 * d.dt,
            sym + asy,
            sym - asy,
            dr,
            thr
        );
    }
    s
}
