//! The result of [`super::discover`] as JSON with stable keys (what `mavid discover --json`
//! prints and the pipeline stores).

use super::DiscoverResult;
use serde_json::{json, Map, Value};
use std::path::Path;

/// The result as JSON with stable keys.
pub fn summary_json(r: &DiscoverResult, out: Option<&Path>) -> Value {
    let effects: Vec<Value> = r
        .effects
        .iter()
        .map(|e| {
            json!({
                "name": e.name,
                "coef": e.coef,
                "term": e.term,
                "kind": e.kind,
                "value": e.value,
                "sigma": e.sigma,
                "previous": e.previous,
                "evidence": e.evidence,
            })
        })
        .collect();
    let mut coefs = Map::new();
    for c in &r.coefficients {
        coefs.insert(
            c.coef.clone(),
            json!({"rms_before": c.rms_before, "rms_after": c.rms_after, "signal_rms": c.signal_rms}),
        );
    }
    let channels = |rep: &crate::validate::ValidateReport| -> Value {
        let mut m = Map::new();
        for c in &rep.channels {
            m.insert(
                c.name.clone(),
                json!({"rms": c.rms, "theil": c.theil, "r2": c.r2}),
            );
        }
        Value::Object(m)
    };
    json!({
        "effects": effects,
        "rejected": r.rejected,
        "gap_before": r.gap_before,
        "gap_after": r.gap_after,
        "nothing_missing": r.aircraft.is_none(),
        "coefficients": coefs,
        "channels_before": channels(&r.before),
        "channels_after": channels(&r.after),
        "input": {"between": r.input.between.name(), "actuators": r.input.actuators},
        "passes": r.passes,
        "revision": r.aircraft.as_ref().map(|a| a.revision),
        "out": r.aircraft.as_ref().and(out).map(|p| p.display().to_string()),
    })
}
