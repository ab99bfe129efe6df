//! Which refining method a set of logs needs: output error in still or steady air, the
//! filter-error method in turbulence, told by the logs' gust level
//! ([`crate::airdata::gust_rms`]).

use super::identify::Method;
use crate::airdata::{gust_level, TREND_WINDOW, TURBULENT_GUST_RMS};
use crate::ingest::FlightLog;

/// The refining method for `logs`: the filter-error method when any log's gust level
/// reaches [`TURBULENT_GUST_RMS`], output error otherwise, and the reason.
pub fn choose_method(logs: &[FlightLog]) -> (Method, String) {
    let worst = logs
        .iter()
        .filter_map(gust_level)
        .fold(None, |m: Option<f64>, g| Some(m.map_or(g, |m| m.max(g))));
    match worst {
        Some(g) if g >= TURBULENT_GUST_RMS => (
            Method::FilterError,
            format!(
                "turbulence: the wind history (inertial minus air-relative velocity) varies by {g:.2} m/s RMS about its {TREND_WINDOW} s running mean (>= {TURBULENT_GUST_RMS})"
            ),
        ),
        Some(g) => (
            Method::OutputError,
            format!(
                "still or steady air: the wind history varies by {g:.2} m/s RMS about its {TREND_WINDOW} s running mean (< {TURBULENT_GUST_RMS})"
            ),
        ),
        None => (
            Method::OutputError,
            "no log has inertial velocity or position: turbulence cannot be seen, output error"
                .to_string(),
        ),
    }
}
