//! `mavid loes LOG[:MAP] --input CH --output CH --num N --den D [--delay] [--band LO,HI]
//! [--method ee|oe|response] [--json]`

use super::freqresp::{ChannelArgs, Channels};
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::freq::{fit_loes, frequency_response, log_grid, Loes, LoesMethod, LoesSpec, Options};
use serde::Serialize;

/// Highest numerator and denominator order accepted.
const MAX_ORDER: usize = 8;
/// Frequencies of the measured response the response fit uses.
const RESPONSE_POINTS: usize = 60;

/// Fit a low-order equivalent system H(s) = (b_N s^N + ... + b_0) / (s^D + ... + a_0)
/// e^(-tau s) to a log's input and output in the frequency domain (docs/frequency.md).
#[derive(Debug, Args)]
pub struct LoesArgs {
    #[command(flatten)]
    pub channels: ChannelArgs,
    /// Numerator order N.
    #[arg(long)]
    pub num: usize,
    /// Denominator order D (monic).
    #[arg(long)]
    pub den: usize,
    /// Fit a pure time delay too.
    #[arg(long)]
    pub delay: bool,
    /// The cost: equation error or output error on the Fourier transforms, or the
    /// coherence-weighted fit to the frequency response (CIFER's cost).
    #[arg(long, value_enum, default_value = "oe")]
    pub method: MethodArg,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `--method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Equation error.
    Ee,
    /// Output error.
    Oe,
    /// Coherence-weighted frequency-response fit.
    Response,
}

/// `mavid loes --json`.
#[derive(Debug, Serialize)]
struct LoesSummary<'a> {
    log: &'a str,
    input: &'a str,
    output: &'a str,
    band_hz: [f64; 2],
    method: &'static str,
    #[serde(flatten)]
    loes: &'a Loes,
}

pub fn run(a: &LoesArgs) -> Status {
    if a.num > MAX_ORDER || a.den > MAX_ORDER || a.den == 0 {
        return unusable(format!(
            "--num and --den must be at most {MAX_ORDER}, --den at least 1"
        ));
    }
    let Channels { rec, x, y, band } = match a.channels.read() {
        Ok(v) => v,
        Err(e) => return unusable(e),
    };
    let (method, name) = match a.method {
        MethodArg::Ee => (LoesMethod::EquationError, "ee"),
        MethodArg::Oe => (LoesMethod::OutputError, "oe"),
        MethodArg::Response => (LoesMethod::Response, "response"),
    };
    let response = if method == LoesMethod::Response {
        let opts = Options {
            freqs: log_grid(band.0, band.1, RESPONSE_POINTS),
            windows: Vec::new(),
        };
        frequency_response(&x, &y, rec.dt, &opts)
    } else {
        Vec::new()
    };
    let spec = LoesSpec {
        num: a.num,
        den: a.den,
        delay: a.delay,
        method,
    };
    let r = match fit_loes(&x, &y, rec.dt, band, &response, spec) {
        Ok(r) => r,
        Err(e) => return unusable(format!("{}: {e}", rec.file)),
    };
    let ch = &a.channels;
    if a.json {
        print_json(&LoesSummary {
            log: &rec.file,
            input: &ch.input,
            output: &ch.output,
            band_hz: [band.0, band.1],
            method: name,
            loes: &r,
        });
    } else {
        print_human(&ch.output, &ch.input, &r);
    }
    Status::Success
}

fn print_human(output: &str, input: &str, r: &Loes) {
    println!("{output} / {input} = (num) / (den) e^(-tau s), highest power first");
    let mut rows = Vec::new();
    let n = r.num.len();
    for (i, (v, s)) in r.num.iter().zip(&r.sigma.num).enumerate() {
        rows.push(vec![format!("num s^{}", n - 1 - i), g6(*v), g6(*s)]);
    }
    let d = r.den.len();
    for (i, (v, s)) in r.den.iter().zip(&r.sigma.den).enumerate() {
        rows.push(vec![format!("den s^{}", d - 1 - i), g6(*v), g6(*s)]);
    }
    rows.push(vec!["tau (s)".into(), g6(r.tau), g6(r.sigma.tau)]);
    print!("{}", table(&["coefficient", "value", "sigma"], &rows));
    for m in &r.modes {
        println!(
            "mode: wn {} rad/s, zeta {} (root {} {:+}i)",
            g6(m.wn),
            g6(m.zeta),
            g6(m.re),
            g6(m.im)
        );
    }
    println!(
        "fit: cost {}, output residual {} over {} frequencies",
        g6(r.fit.cost),
        g6(r.fit.residual),
        r.fit.points
    );
}
