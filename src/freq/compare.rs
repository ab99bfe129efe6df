//! A measured frequency response beside an aircraft's linear one: the 12-state model of
//! `mavid linearize` at trim in straight level flight (at the record's mean airspeed and
//! altitude unless given), its input taken between samples as the log holds it
//! ([`super::transform::reconstruction_factor`]), and how far the two are apart where the
//! measurement is coherent.

use super::channels::Record;
use super::response::{model_response, multi_input_response, Options, Point};
use super::transform::{log_grid, reconstruction_factor, C64};
use crate::controls::Between;
use crate::linear::jacobian::{INPUTS, STATES};
use crate::model::Aircraft;
use serde::Serialize;

/// Altitude (m) of the model's trim when neither it nor the record's `h` is given.
pub const DEFAULT_ALTITUDE: f64 = 100.0;

/// Partial coherence from which a measured point is compared with the model.
pub const MIN_COHERENCE: f64 = 0.8;

/// Log-spaced frequencies of a compared response when none are asked for.
pub const DEFAULT_POINTS: usize = 60;

/// "OUTPUT/INPUT" (`q/de_sym`) split into the output and the input channel.
pub fn response_pair(s: &str) -> Result<(&str, &str), String> {
    s.split_once('/')
        .map(|(o, i)| (o.trim(), i.trim()))
        .filter(|(o, i)| !o.is_empty() && !i.is_empty())
        .ok_or_else(|| format!("{s:?}: expected OUTPUT/INPUT (q/de_sym)"))
}

/// Where the model was linearized and how its input was taken between samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelTrim {
    /// Trim airspeed (m/s).
    pub speed: f64,
    /// Trim altitude (m).
    pub altitude: f64,
    /// The input's reconstruction between samples ("linear", "hold", "next").
    pub between_samples: &'static str,
}

/// How far the measured response is from the model's at the points of coherence at least
/// [`MIN_COHERENCE`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Agreement {
    /// Points compared.
    pub coherent_points: usize,
    /// Largest |magnitude difference| (dB).
    pub worst_magnitude_db: f64,
    /// Largest |phase difference| (deg).
    pub worst_phase_deg: f64,
}

/// One point of a model's response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelPoint {
    /// Frequency (Hz).
    pub f_hz: f64,
    /// 20 log10 |H| (dB).
    pub magnitude_db: f64,
    /// Phase (deg), within 180 deg of the measured one at the same frequency.
    pub phase_deg: f64,
}

/// A response measured from a record beside a model's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The input channel.
    pub input: String,
    /// The output channel.
    pub output: String,
    /// The inputs the measured response is conditioned on.
    pub others: Vec<String>,
    /// The band (Hz).
    pub band_hz: [f64; 2],
    /// The model's trim and input reconstruction.
    pub trim: ModelTrim,
    /// How far apart the two are where the measurement is coherent.
    pub agreement: Agreement,
    /// The measured response.
    pub points: Vec<Point>,
    /// The model's, at the same frequencies.
    pub model: Vec<ModelPoint>,
}

/// The response of `output` to `input` (a surface input, [`INPUTS`]) over `rec` on `points`
/// log-spaced frequencies of `band` (Hz), conditioned on the other surface inputs, beside
/// `aircraft`'s linear response at the record's mean airspeed and altitude with the input
/// reconstructed between samples as `between` says.
pub fn compare(
    rec: &Record,
    aircraft: &Aircraft,
    (output, input): (&str, &str),
    band: (f64, f64),
    points: usize,
    between: Between,
) -> Result<Comparison, String> {
    let others: Vec<String> = INPUTS
        .iter()
        .filter(|&&n| n != input)
        .map(|n| n.to_string())
        .collect();
    let x = rec.channel(input)?;
    let y = rec.channel(output)?;
    let rest = others
        .iter()
        .map(|c| rec.channel(c))
        .collect::<Result<Vec<_>, _>>()?;
    let inputs: Vec<&[f64]> = std::iter::once(&x[..])
        .chain(rest.iter().map(|c| &c[..]))
        .collect();
    let opts = Options {
        freqs: log_grid(band.0, band.1, points),
        windows: Vec::new(),
    };
    let measured = multi_input_response(&inputs, &y, rec.dt, &opts);
    if measured.is_empty() {
        return Err(format!(
            "{}: {output}/{input}: no frequency of {}-{} Hz is resolved by the record",
            rec.file, band.0, band.1
        ));
    }
    let f: Vec<f64> = measured.iter().map(|p| p.f_hz).collect();
    let cond = model_condition(rec, None, None)?;
    let (h, trim) = held_model_response(aircraft, (output, input), cond, (between, rec.dt), &f)?;
    Ok(Comparison {
        input: input.to_string(),
        output: output.to_string(),
        others,
        band_hz: [band.0, band.1],
        trim,
        agreement: agreement(&measured, &h),
        model: model_points(&measured, &h),
        points: measured,
    })
}

/// The model's response `model` at `points`' frequencies as [`ModelPoint`]s, phases near the
/// measured ones.
pub fn model_points(points: &[Point], model: &[C64]) -> Vec<ModelPoint> {
    points
        .iter()
        .zip(model)
        .zip(phases_near(points, model))
        .map(|((p, h), phase_deg)| ModelPoint {
            f_hz: p.f_hz,
            magnitude_db: 20.0 * h.norm().log10(),
            phase_deg,
        })
        .collect()
}

/// The trim airspeed (m/s) and altitude (m): as given, else the record's mean `V` and `h`
/// ([`DEFAULT_ALTITUDE`] without an `h`); errors when no speed is given and the record has
/// no `V`.
pub fn model_condition(
    rec: &Record,
    speed: Option<f64>,
    altitude: Option<f64>,
) -> Result<(f64, f64), String> {
    let mean = |c: &str| {
        rec.channel(c)
            .ok()
            .filter(|v| !v.is_empty())
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
    };
    let speed = match speed {
        Some(v) => v,
        None => mean("V").ok_or_else(|| {
            format!(
                "{}: the model's trim needs a speed: the record has no `V` channel",
                rec.file
            )
        })?,
    };
    Ok((
        speed,
        altitude.or_else(|| mean("h")).unwrap_or(DEFAULT_ALTITUDE),
    ))
}

/// The response of `aircraft`'s linear model from `input` (de_sym, de_asy, dr, thr) to
/// `output` (u v w p q r phi theta psi) at trim in level flight at `speed`, `altitude`, at
/// each of `f_hz`, times the reconstruction factor of `between` for samples `dt` apart: the
/// response from the logged input's samples.
pub fn held_model_response(
    aircraft: &Aircraft,
    (output, input): (&str, &str),
    (speed, altitude): (f64, f64),
    (between, dt): (Between, f64),
    f_hz: &[f64],
) -> Result<(Vec<C64>, ModelTrim), String> {
    let iu = INPUTS
        .iter()
        .position(|&n| n == input)
        .ok_or_else(|| format!("the model's input must be one of {}", INPUTS.join(", ")))?;
    let iy = STATES[..9]
        .iter()
        .position(|&n| n == output)
        .ok_or_else(|| {
            format!(
                "the model's output must be one of {}",
                STATES[..9].join(", ")
            )
        })?;
    let cond = crate::linear::trim::Condition::level(speed, altitude);
    let h = model_response(aircraft, &cond, (iy, iu), f_hz).map_err(|e| e.to_string())?;
    let held = h
        .iter()
        .zip(f_hz)
        .map(|(h, &f)| h * reconstruction_factor(between, f, dt))
        .collect();
    let trim = ModelTrim {
        speed,
        altitude,
        between_samples: between.name(),
    };
    Ok((held, trim))
}

/// [`Agreement`] of `points` with `model` (the model's response at the points' frequencies).
pub fn agreement(points: &[Point], model: &[C64]) -> Agreement {
    let mut a = Agreement {
        coherent_points: 0,
        worst_magnitude_db: 0.0,
        worst_phase_deg: 0.0,
    };
    for (p, h) in points.iter().zip(model) {
        if p.coherence >= MIN_COHERENCE {
            a.coherent_points += 1;
            let db = (p.magnitude_db - 20.0 * h.norm().log10()).abs();
            a.worst_magnitude_db = a.worst_magnitude_db.max(db);
            a.worst_phase_deg = a.worst_phase_deg.max((p.h / h).arg().to_degrees().abs());
        }
    }
    a
}

/// The model's phase (deg) at each point, within 180 deg of the measured one (so that it
/// follows the measured curve's unwrapping).
pub fn phases_near(points: &[Point], model: &[C64]) -> Vec<f64> {
    points
        .iter()
        .zip(model)
        .map(|(p, h)| p.phase_deg + (h / p.h).arg().to_degrees())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(f_hz: f64, h: C64, coherence: f64) -> Point {
        Point {
            f_hz,
            magnitude_db: 20.0 * h.norm().log10(),
            phase_deg: h.arg().to_degrees(),
            coherence,
            random_error: 0.0,
            window_s: 10.0,
            h,
        }
    }

    /// Only coherent points count; the worst differences are those of the points' ratios.
    #[test]
    fn agreement_compares_the_coherent_points() {
        let model = [C64::new(1.0, 0.0), C64::new(0.0, 1.0), C64::new(2.0, 0.0)];
        let points = [
            point(1.0, C64::from_polar(1.1, 0.05), 0.9),
            point(2.0, C64::from_polar(1.0, 1.0), 0.95),
            point(3.0, C64::new(20.0, 0.0), 0.5),
        ];
        let a = agreement(&points, &model);
        assert_eq!(a.coherent_points, 2);
        assert!((a.worst_magnitude_db - 20.0 * 1.1f64.log10()).abs() < 1e-12);
        let d = (1.0 - std::f64::consts::FRAC_PI_2).abs().to_degrees();
        assert!((a.worst_phase_deg - d).abs() < 1e-9);
    }
}
