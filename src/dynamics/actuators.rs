//! Actuator model from `[actuators]`: commands are turned into the positions the aerodynamics see
//! through, in this order,
//!
//! 1. the pure `delay` of the commands (a delay line, linear interpolation between entries);
//! 2. the position limits `de_limit`, `dr_limit` (throttle clamped to 0..1);
//! 3. the first-order `lag` (mavid's extension): a lag state l follows the limited, delayed
//!    command c as dl/dt = (c - l) / lag, updated exactly for c held over the step
//!    (l += (c - l) (1 - exp(-dt / lag)));
//! 4. the `rate_limit`: the position moves toward l by at most rate_limit * dt per step.
//!
//! The lag and the rate limit act on the surfaces only; the throttle is delayed and clamped.
//! A servo with both is thus a linear first-order response whose output slews no faster than
//! the rate limit.

use super::eom::Surfaces;
use crate::model::Actuators;
use std::collections::VecDeque;

/// Actuator state: current surface positions, the lag state and the delay line of past commands.
#[derive(Debug, Clone)]
pub struct ActuatorModel {
    /// The aircraft file's `[actuators]` block: limits (rad), rate limit (rad/s), delay and lag (s).
    pub spec: Actuators,
    pos: Surfaces,
    /// Output of the lag (before the rate limit).
    lagged: Surfaces,
    /// (time, command) pairs not yet older than the delay needs (with a delay; without one
    /// only the initial command, never read).
    line: VecDeque<(f64, Surfaces)>,
}

impl ActuatorModel {
    /// Surfaces start at the (limited) initial command, so a trimmed start is not disturbed.
    pub fn new(spec: Actuators, t0: f64, initial: Surfaces) -> ActuatorModel {
        let mut a = ActuatorModel {
            spec,
            pos: Surfaces::default(),
            lagged: Surfaces::default(),
            line: VecDeque::new(),
        };
        a.pos = a.limit(initial);
        a.lagged = a.pos;
        a.line.push_back((t0, initial));
        a
    }

    /// Current positions.
    pub fn position(&self) -> Surfaces {
        self.pos
    }

    /// Clamps to the position limits (and throttle to 0..1).
    #[inline]
    pub fn limit(&self, c: Surfaces) -> Surfaces {
        let clamp = |v: f64, lim: Option<f64>| lim.map_or(v, |l| v.clamp(-l, l));
        Surfaces {
            de_l: clamp(c.de_l, self.spec.de_limit),
            de_r: clamp(c.de_r, self.spec.de_limit),
            dr: clamp(c.dr, self.spec.dr_limit),
            thr: c.thr.clamp(0.0, 1.0),
        }
    }

    /// Takes the command issued at time `t` and advances the positions over a step `dt`:
    /// the command delayed by `delay` (linear interpolation in the delay line) is limited,
    /// followed with the first-order `lag` and approached at no more than `rate_limit`.
    pub fn step(&mut self, t: f64, cmd: Surfaces, dt: f64) -> Surfaces {
        let delay = self.spec.delay.unwrap_or(0.0);
        let target = if delay == 0.0 {
            // Without a delay the command in force is this one; the line is never read.
            cmd
        } else {
            self.line.push_back((t, cmd));
            self.delayed(t - delay)
        };
        let target = self.limit(target);
        self.lagged = match self.spec.lag.filter(|&l| l > 0.0) {
            None => target,
            Some(lag) => {
                let k = -(-dt / lag).exp_m1();
                let f = |l: f64, c: f64| l + (c - l) * k;
                Surfaces {
                    de_l: f(self.lagged.de_l, target.de_l),
                    de_r: f(self.lagged.de_r, target.de_r),
                    dr: f(self.lagged.dr, target.dr),
                    thr: target.thr,
                }
            }
        };
        let target = self.lagged;
        let max = self.spec.rate_limit.map_or(f64::INFINITY, |r| r * dt);
        let mv = |from: f64, to: f64| from + (to - from).clamp(-max, max);
        self.pos = Surfaces {
            de_l: mv(self.pos.de_l, target.de_l),
            de_r: mv(self.pos.de_r, target.de_r),
            dr: mv(self.pos.dr, target.dr),
            thr: target.thr,
        };
        self.pos
    }

    /// Whether a [`ActuatorModel::step`] with the command `cmd` would leave every state as it
    /// is: no delay (the delay line then holds only the latest command), and the lag state and
    /// the positions already at the limited command. A caller may skip such a step: the
    /// positions after it are the same bit for bit (a move of zero, a lag update of zero).
    pub fn settled_on(&self, cmd: Surfaces) -> bool {
        let target = self.limit(cmd);
        self.spec.delay.unwrap_or(0.0) == 0.0 && self.pos == target && self.lagged == target
    }

    /// The command in force at time `td` (older than everything: the first command).
    fn delayed(&mut self, td: f64) -> Surfaces {
        while self.line.len() >= 2 && self.line[1].0 <= td {
            self.line.pop_front();
        }
        let (t0, c0) = self.line[0];
        if self.line.len() == 1 || td <= t0 {
            return c0;
        }
        let (t1, c1) = self.line[1];
        let f = ((td - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let l = |a: f64, b: f64| a + (b - a) * f;
        Surfaces {
            de_l: l(c0.de_l, c1.de_l),
            de_r: l(c0.de_r, c1.de_r),
            dr: l(c0.dr, c1.dr),
            thr: l(c0.thr, c1.thr),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> Actuators {
        Actuators {
            de_limit: Some(0.35),
            dr_limit: Some(0.44),
            rate_limit: Some(4.5),
            delay: Some(0.0605),
            lag: None,
        }
    }

    #[test]
    fn rate_limit_position_limit_and_delay() {
        let dt = 1e-3;
        let mut a = ActuatorModel::new(spec(), 0.0, Surfaces::default());
        let step = Surfaces {
            de_l: 1.0,
            de_r: -1.0,
            dr: 0.2,
            thr: 2.0,
        };
        let mut first_move = None;
        for k in 0..400 {
            let p = a.step(k as f64 * dt, step, dt);
            if first_move.is_none() && p.dr != 0.0 {
                first_move = Some(k);
            }
        }
        // Delay 60.5 ms: the command of t = 0 arrives in the step that starts at 61 ms.
        assert_eq!(first_move, Some(61));
        let p = a.position();
        assert_eq!(p.de_l, 0.35);
        assert_eq!(p.de_r, -0.35);
        assert!((p.dr - 0.2).abs() < 1e-12);
        assert_eq!(p.thr, 1.0);
        let mut a = ActuatorModel::new(spec(), 0.0, Surfaces::default());
        for k in 0..100 {
            a.step(k as f64 * dt, step, dt);
        }
        // Rate limit 4.5 rad/s: 39 steps of motion (61..=99) move 39 * 4.5 mrad.
        assert!(
            (a.position().de_l - 39.0 * 4.5e-3).abs() < 1e-9,
            "{}",
            a.position().de_l
        );
    }

    /// A unit step on every surface from rest, `n` steps of 1 ms; positions after each step.
    fn step_response(spec: Actuators, n: usize) -> Vec<Surfaces> {
        let mut a = ActuatorModel::new(spec, 0.0, Surfaces::default());
        let cmd = Surfaces {
            de_l: 0.2,
            de_r: -0.2,
            dr: 0.2,
            thr: 0.5,
        };
        (0..n).map(|k| a.step(k as f64 * 1e-3, cmd, 1e-3)).collect()
    }

    #[test]
    fn lag_reaches_63_percent_at_one_time_constant() {
        let spec = Actuators {
            lag: Some(0.05),
            ..Actuators::default()
        };
        let r = step_response(spec, 200);
        // After 50 steps of 1 ms (t = 50 ms = one time constant): 1 - 1/e.
        let share = r[49].de_l / 0.2;
        assert!((share - (1.0 - (-1f64).exp())).abs() < 1e-12, "{share}");
        assert!((share - 0.632).abs() < 5e-4);
        assert!(
            (r[49].de_r / -0.2 - share).abs() < 1e-12 && (r[49].dr / 0.2 - share).abs() < 1e-12
        );
        // Throttle is not lagged.
        assert_eq!(r[0].thr, 0.5);
        // Three time constants: 95 %.
        assert!((r[149].dr / 0.2 - (1.0 - (-3f64).exp())).abs() < 1e-12);
        // No lag, or lag 0: the step passes at once.
        for lag in [None, Some(0.0)] {
            let r = step_response(
                Actuators {
                    lag,
                    ..Actuators::default()
                },
                2,
            );
            assert_eq!(r[0].de_l, 0.2);
        }
    }

    #[test]
    fn delay_then_limits_then_lag_then_rate_limit() {
        // Delay 20 ms then lag 50 ms: nothing moves before the delay, 63.2 % one time constant
        // after it.
        let spec = Actuators {
            delay: Some(0.02),
            lag: Some(0.05),
            ..Actuators::default()
        };
        let r = step_response(spec, 200);
        assert!(r[..20].iter().all(|p| p.de_l == 0.0));
        assert!(r[20].de_l > 0.0);
        // The first move is in the step starting at 20 ms; 50 steps later (index 69) 1 - 1/e.
        assert!((r[69].de_l / 0.2 - (1.0 - (-1f64).exp())).abs() < 1e-12);
        // The position limit acts before the lag: the lag approaches the limit, not the command.
        let spec = Actuators {
            de_limit: Some(0.1),
            lag: Some(0.05),
            ..Actuators::default()
        };
        let r = step_response(spec, 50);
        assert!((r[49].de_l / 0.1 - (1.0 - (-1f64).exp())).abs() < 1e-12);
        // The rate limit acts after the lag: a fast lag (its initial slope 0.2 / 0.01 = 20
        // rad/s) behind a 1 rad/s rate limit moves exactly 1 mrad per step from the first step
        // (a rate limit before the lag would start with a lagged ramp, far less).
        let spec = Actuators {
            rate_limit: Some(1.0),
            lag: Some(0.01),
            ..Actuators::default()
        };
        let r = step_response(spec, 300);
        for (k, p) in r.iter().enumerate().take(100) {
            assert!(
                (p.de_l - (k + 1) as f64 * 1e-3).abs() < 1e-12,
                "{k} {}",
                p.de_l
            );
        }
        assert!((r[299].de_l - 0.2).abs() < 1e-9);
    }

    /// Held commands (each for 25 steps of 1 ms) through the actuators with and without the
    /// settled steps skipped: the same positions bit for bit, with and without a lag; a delay
    /// is never settled.
    #[test]
    fn skipping_settled_steps_changes_nothing() {
        let held = |k: usize| {
            let j = (k / 25) as f64;
            Surfaces {
                de_l: 0.05 * (0.3 * j).sin(),
                de_r: -0.04 * (0.2 * j).cos(),
                dr: 0.06 * (0.25 * j).sin(),
                thr: 0.5 + 0.6 * (0.9 * j).sin(),
            }
        };
        for lag in [None, Some(0.004)] {
            let spec = Actuators { lag, ..spec() };
            let spec = Actuators {
                delay: None,
                ..spec
            };
            let (mut full, mut skip) = (
                ActuatorModel::new(spec, 0.0, held(0)),
                ActuatorModel::new(spec, 0.0, held(0)),
            );
            let mut skipped = 0;
            for k in 0..2000 {
                let (t, c) = (k as f64 * 1e-3, held(k));
                let a = full.step(t, c, 1e-3);
                let b = if skip.settled_on(c) {
                    skipped += 1;
                    skip.position()
                } else {
                    skip.step(t, c, 1e-3)
                };
                assert_eq!(a, b, "step {k}, lag {lag:?}");
            }
            // Without a lag the positions reach a held command exactly (the rate limit's last
            // move lands on it) and most steps are skipped.
            if lag.is_none() {
                assert!(skipped > 1000, "{skipped} of 2000 steps skipped");
            }
        }
        let a = ActuatorModel::new(spec(), 0.0, held(0));
        assert!(!a.settled_on(held(0)));
    }
}
