//! Actuator model from [actuators]: pure delay of the commands, rate limit, position limits.
//! Commands are turned into the positions the aerodynamics see; throttle is only clamped to 0..1.

use super::eom::Surfaces;
use crate::model::Actuators;
use std::collections::VecDeque;

/// Actuator state: current surface positions and the delay line of past commands.
#[derive(Debug, Clone)]
pub struct ActuatorModel {
    pub spec: Actuators,
    pos: Surfaces,
    /// (time, command) pairs not yet older than the delay needs.
    line: VecDeque<(f64, Surfaces)>,
}

impl ActuatorModel {
    /// Surfaces start at the (limited) initial command, so a trimmed start is not disturbed.
    pub fn new(spec: Actuators, t0: f64, initial: Surfaces) -> ActuatorModel {
        let mut a = ActuatorModel {
            spec,
            pos: Surfaces::default(),
            line: VecDeque::new(),
        };
        a.pos = a.limit(initial);
        a.line.push_back((t0, initial));
        a
    }

    /// Current positions.
    pub fn position(&self) -> Surfaces {
        self.pos
    }

    /// Clamps to the position limits (and throttle to 0..1).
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
    /// the command delayed by `delay` (linear interpolation in the delay line) is limited and
    /// approached at no more than `rate_limit`.
    pub fn step(&mut self, t: f64, cmd: Surfaces, dt: f64) -> Surfaces {
        self.line.push_back((t, cmd));
        let target = self.delayed(t - self.spec.delay.unwrap_or(0.0));
        let target = self.limit(target);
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
}
