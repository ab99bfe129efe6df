//! Bounds on the work a command may be asked to do: what a micro air vehicle can fly and what
//! the machine can hold. A request beyond them is refused with a sentence before any work
//! starts, never an allocation abort or a run without end. docs/robustness.md lists them.

/// Longest flight simulated or resampled (s): 24 h, many times any MAV's endurance.
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Most samples a simulation, test flight or resampled log may hold: 10 million rows of about
/// 30 channels is 2.4 GB of f64.
pub const MAX_SAMPLES: f64 = 1e7;

/// Most integration steps of one simulation or flight: 10^9 RK4 steps take hours.
pub const MAX_STEPS: f64 = 1e9;

/// Farthest a mission's waypoint may be from its start (m): 100 km, beyond any MAV's radio
/// and battery.
pub const MAX_MISSION_RADIUS_M: f64 = 100_000.0;

/// Longest mission path over all laps (m): 2,000 km, more than a day of flight at 20 m/s.
pub const MAX_MISSION_LENGTH_M: f64 = 2_000_000.0;

/// Highest waypoint or start altitude (m): 20 km, above where any propeller MAV flies.
pub const MAX_ALTITUDE_M: f64 = 20_000.0;

/// Checks a run of `duration` s at `rate` samples per second with `dt` s steps against
/// [`MAX_DURATION_S`], [`MAX_SAMPLES`] and [`MAX_STEPS`]; `what` names the run in the error
/// ("the simulation"). Values must already be finite and positive.
pub fn check_run(what: &str, duration: f64, rate: f64, dt: f64) -> Result<(), String> {
    if duration > MAX_DURATION_S {
        return Err(format!(
            "{what}: a duration of {duration} s is longer than the {MAX_DURATION_S} s (24 h) mavid simulates"
        ));
    }
    let samples = duration * rate;
    if samples > MAX_SAMPLES {
        return Err(format!(
            "{what}: {duration} s at {rate} Hz is {samples:.3e} samples, more than the {MAX_SAMPLES:.0e} mavid holds; lower the rate or the duration"
        ));
    }
    let steps = duration / dt;
    if steps > MAX_STEPS {
        return Err(format!(
            "{what}: {duration} s in steps of {dt} s is {steps:.3e} integration steps, more than the {MAX_STEPS:.0e} allowed; use a larger step"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_day_at_100_hz_in_millisecond_steps_is_allowed_and_beyond_each_bound_is_not() {
        assert!(check_run("run", 86_400.0, 100.0, 1e-3).is_ok());
        assert!(check_run("run", 1e9, 100.0, 1e-3)
            .unwrap_err()
            .contains("24 h"));
        assert!(check_run("run", 90.0, 1e9, 1e-3)
            .unwrap_err()
            .contains("samples"));
        assert!(check_run("run", 90.0, 100.0, 1e-12)
            .unwrap_err()
            .contains("steps"));
    }
}
