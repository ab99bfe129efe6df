//! `mavid freqresp LOG[:MAP] --input CH --output CH [--band LO,HI] [--out FR.csv] [--plot
//! FR.svg] [--json]` and the channel arguments `mavid loes` shares.

use super::simulate::BetweenArg;
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::freq::{
    bandwidth, held_model_response, log_grid, model_condition, model_points, multi_input_response,
    periodic_response, Bandwidth, ModelPoint, ModelTrim, Options, Periodic, Point, Record,
};
use mavid::ingest::LogSpec;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Outputs that are attitudes: their responses get the ADS-33 bandwidth and phase delay.
const ATTITUDES: [&str; 6] = ["phi", "theta", "psi", "phi_deg", "theta_deg", "psi_deg"];

/// Where the channels come from and which band: shared by freqresp and loes.
#[derive(Debug, Args)]
pub struct ChannelArgs {
    /// The log: any flight log mavid reads (LOG:MAP with a column or servo map), or a CSV with
    /// a `t` column whose other columns are channels, used as they are.
    pub log: String,
    /// Input channel (a column; de_sym and de_asy are derived from de_l, de_r).
    #[arg(long)]
    pub input: String,
    /// Output channel.
    #[arg(long)]
    pub output: String,
    /// Frequency band LO,HI (Hz).
    #[arg(long, value_name = "LO,HI")]
    pub band: Option<String>,
    /// Use the samples from this time on (s).
    #[arg(long)]
    pub from: Option<f64>,
    /// Use the samples up to this time (s).
    #[arg(long)]
    pub to: Option<f64>,
}

/// What [`ChannelArgs::read`] gives: the record, the input and output samples, the band (Hz).
pub struct Channels {
    /// The record the channels come from.
    pub rec: Record,
    /// Input samples.
    pub x: Vec<f64>,
    /// Output samples.
    pub y: Vec<f64>,
    /// The band (Hz).
    pub band: (f64, f64),
}

impl ChannelArgs {
    /// The record, the input and output samples and the band (Hz).
    pub fn read(&self) -> Result<Channels, String> {
        let rec = Record::read(&LogSpec::parse(&self.log), self.from, self.to)?;
        let x = rec.channel(&self.input)?;
        let y = rec.channel(&self.output)?;
        let band = self.band.as_deref().map(parse_band).transpose()?;
        let band = rec.band(band).map_err(|e| format!("--band: {e}"))?;
        Ok(Channels { rec, x, y, band })
    }
}

/// "LO,HI" in Hz, 0 < LO < HI.
pub fn parse_band(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("--band {s:?}: expected LO,HI in Hz with 0 < LO < HI");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let (lo, hi) = (
        a.trim().parse::<f64>().map_err(|_| bad())?,
        b.trim().parse::<f64>().map_err(|_| bad())?,
    );
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(bad());
    }
    Ok((lo, hi))
}

/// Frequency response of one channel to another from a log: magnitude, phase, coherence and
/// random error on a log-spaced grid, averaged over overlapping windows of several lengths
/// (docs/frequency.md).
#[derive(Debug, Args)]
pub struct FreqrespArgs {
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Frequencies on the log-spaced grid.
    #[arg(long, default_value_t = 100, conflicts_with = "period")]
    pub points: usize,
    /// Other inputs the response is conditioned on (comma-separated channels): what they do to
    /// the output is taken out, and the coherence is the input's partial coherence (a
    /// multi-input estimate, as CIFER's MISO option).
    #[arg(long, value_delimiter = ',')]
    pub others: Vec<String>,
    /// Window lengths (s), comma-separated; default a composite of five (half the record,
    /// a quarter, ...).
    #[arg(long, value_delimiter = ',', conflicts_with = "period")]
    pub windows: Vec<f64>,
    /// The input is periodic with this period (s), a multisine flown for whole periods: the
    /// response is estimated at the input's own harmonics of 1/PERIOD from whole periods,
    /// without windows (so neither `--points` nor `--windows` with it).
    #[arg(long)]
    pub period: Option<f64>,
    /// With --period: whole periods left out at the start, while the response to the input's
    /// start dies out.
    #[arg(long, default_value_t = mavid::freq::periodic::TRANSIENT_PERIODS, requires = "period")]
    pub transient_periods: usize,
    /// Compare with this aircraft's linear model (12 states, at trim in straight level flight
    /// at --speed and --altitude): its response for the same input (de_sym, de_asy, dr, thr)
    /// and output (a state: u v w p q r phi theta psi) goes into the JSON and the plot.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Trim airspeed of --model (m/s); default the record's mean `V`.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Trim altitude of --model (m); default the record's mean `h`, else 100.
    #[arg(long)]
    pub altitude: Option<f64>,
    /// How the logged input acts between its samples, applied to --model's response (the
    /// samples' transform times the reconstruction's: `next` a lead of half a sample, `hold`
    /// a lag of half a sample, `linear` none).
    #[arg(long, value_enum, default_value = "linear")]
    pub between_samples: BetweenArg,
    /// Write the points as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a Bode plot with coherence (SVG) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `mavid freqresp --json`.
#[derive(Debug, Serialize)]
struct FreqrespSummary<'a> {
    log: &'a str,
    input: &'a str,
    output: &'a str,
    /// The inputs the response is conditioned on.
    others: &'a [String],
    band_hz: [f64; 2],
    dt: f64,
    duration: f64,
    points: &'a [Point],
    /// "windows" (the composite of overlapping windows) or "periodic" (--period).
    estimator: &'static str,
    /// --period (s), null with windows.
    period: Option<f64>,
    /// Whole periods averaged with --period, null with windows.
    periods_averaged: Option<usize>,
    /// ADS-33 bandwidth and phase delay, for attitude outputs whose phase reaches -180 deg.
    bandwidth: Option<Bandwidth>,
    /// The --model's response at the same frequencies: f_hz, magnitude_db, phase_deg.
    model: Option<Vec<ModelPoint>>,
    /// Where --model was linearized and how its input was taken between samples.
    model_trim: Option<ModelTrim>,
}

/// The --model's response at the points' frequencies (phases near the measured ones) and its
/// trim.
fn model_response(
    a: &FreqrespArgs,
    rec: &Record,
    points: &[Point],
) -> Result<Option<(Vec<ModelPoint>, ModelTrim)>, String> {
    let Some(path) = &a.model else {
        return Ok(None);
    };
    let ac = mavid::model::load(path).map_err(|e| e.to_string())?.0;
    let cond = model_condition(rec, a.speed, a.altitude)?;
    let f: Vec<f64> = points.iter().map(|p| p.f_hz).collect();
    let ch = &a.channels;
    let between = a.between_samples.into();
    let (h, trim) = held_model_response(&ac, (&ch.output, &ch.input), cond, (between, rec.dt), &f)
        .map_err(|e| format!("--model {}: {e}", path.display()))?;
    Ok(Some((model_points(points, &h), trim)))
}

pub fn run(a: &FreqrespArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref(), a.plot.as_deref()], a.force) {
        return s;
    }
    let Channels { rec, x, y, band } = match a.channels.read() {
        Ok(v) => v,
        Err(e) => return unusable(e),
    };
    if a.points < 2 || a.windows.iter().any(|w| !(*w > 0.0 && w.is_finite())) {
        return unusable("--points must be at least 2 and --windows positive lengths (s)");
    }
    if a.period.is_some_and(|p| !(p > 0.0 && p.is_finite())) {
        return unusable("--period must be a positive length (s)");
    }
    let mut others = Vec::new();
    for c in &a.others {
        match rec.channel(c) {
            Ok(v) => others.push(v),
            Err(e) => return unusable(e),
        }
    }
    let inputs: Vec<&[f64]> = std::iter::once(&x[..])
        .chain(others.iter().map(|c| &c[..]))
        .collect();
    let (points, periods_averaged) = match estimate(a, &inputs, &y, rec.dt, band) {
        Ok(v) => v,
        Err(e) => return unusable(format!("{}: {e}", rec.file)),
    };
    if points.is_empty() {
        return unusable(format!(
            "{}: no frequency of the band is resolved by the record ({} s): lower the band or use longer windows",
            rec.file,
            g6(rec.duration())
        ));
    }
    let ch = &a.channels;
    let bw = ATTITUDES
        .contains(&ch.output.as_str())
        .then(|| bandwidth(&points))
        .flatten();
    let (model, model_trim) = match model_response(a, &rec, &points) {
        Ok(Some((m, t))) => (Some(m), Some(t)),
        Ok(None) => (None, None),
        Err(e) => return unusable(e),
    };
    if let Err(e) = write_products(a, &points, model.as_deref()) {
        return unusable(e);
    }
    if a.json {
        print_json(&FreqrespSummary {
            log: &rec.file,
            input: &ch.input,
            output: &ch.output,
            others: &a.others,
            band_hz: [band.0, band.1],
            dt: rec.dt,
            duration: rec.duration(),
            points: &points,
            estimator: if a.period.is_some() {
                "periodic"
            } else {
                "windows"
            },
            period: a.period,
            periods_averaged,
            bandwidth: bw,
            model,
            model_trim,
        });
    } else {
        print_human(&ch.output, &ch.input, &points, bw);
    }
    Status::Success
}

/// The points by the estimator asked for (the windows' composite on the log grid, or the
/// periodic input's own harmonics) and, for the periodic one, the periods averaged.
fn estimate(
    a: &FreqrespArgs,
    inputs: &[&[f64]],
    y: &[f64],
    dt: f64,
    band: (f64, f64),
) -> Result<(Vec<Point>, Option<usize>), String> {
    match a.period {
        Some(period) => {
            let spec = Periodic {
                period,
                transient_periods: a.transient_periods,
                band,
            };
            let r =
                periodic_response(inputs, y, dt, &spec).map_err(|e| format!("--period: {e}"))?;
            Ok((r.points, Some(r.periods_averaged)))
        }
        None => {
            let opts = Options {
                freqs: log_grid(band.0, band.1, a.points),
                windows: a.windows.clone(),
            };
            Ok((multi_input_response(inputs, y, dt, &opts), None))
        }
    }
}

fn write_products(
    a: &FreqrespArgs,
    points: &[Point],
    model: Option<&[ModelPoint]>,
) -> Result<(), String> {
    if let Some(p) = &a.out {
        let mut s = String::from("f_hz,magnitude_db,phase_deg,coherence,random_error,window_s\n");
        for q in points {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                q.f_hz, q.magnitude_db, q.phase_deg, q.coherence, q.random_error, q.window_s
            );
        }
        mavid::io::write_output(p, s.as_bytes(), a.force).map_err(|e| e.to_string())?;
    }
    if let Some(p) = &a.plot {
        let ch = &a.channels;
        let curve: Vec<(f64, f64, f64, f64)> = points
            .iter()
            .map(|q| (q.f_hz, q.magnitude_db, q.phase_deg, q.coherence))
            .collect();
        let title = format!("{} / {} from {}", ch.output, ch.input, ch.log);
        let mut curves = vec![("measured", curve)];
        if let Some(m) = model {
            let line = m
                .iter()
                .map(|q| (q.f_hz, q.magnitude_db, q.phase_deg, f64::NAN))
                .collect();
            curves.push(("linear model", line));
        }
        let fig = mavid::report::bode("freqresp", &title, &curves).map_err(|e| e.to_string())?;
        mavid::io::write_output(p, fig.svg.as_bytes(), a.force).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn print_human(output: &str, input: &str, points: &[Point], bw: Option<Bandwidth>) {
    println!("{output} / {input}");
    let rows: Vec<Vec<String>> = points
        .iter()
        .map(|p| {
            vec![
                format!("{:.4}", p.f_hz),
                format!("{:.2}", p.magnitude_db),
                format!("{:.1}", p.phase_deg),
                format!("{:.3}", p.coherence),
                format!("{:.3}", p.random_error),
                g6(p.window_s),
            ]
        })
        .collect();
    print!(
        "{}",
        table(
            &[
                "f (Hz)",
                "|H| (dB)",
                "phase (deg)",
                "coherence",
                "random error",
                "window (s)"
            ],
            &rows
        )
    );
    if let Some(b) = bw {
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
        println!(
            "bandwidth {:.3} rad/s (gain {}, phase {}), w180 {:.3} rad/s, phase delay {} s",
            b.bandwidth,
            opt(b.gain_bandwidth),
            opt(b.phase_bandwidth),
            b.w180,
            opt(b.phase_delay)
        );
    }
}
