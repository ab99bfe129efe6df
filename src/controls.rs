//! The control inputs in conventions.md's terms: elevator, rudder and throttle, at one instant
//! ([`Surfaces`]) and as time histories ([`ControlSchedule`]). A base module that the
//! flight-log reader ([`crate::ingest`], which reads schedules from tables) and the equations
//! of motion ([`crate::dynamics`]) both use.

use crate::numerics::interp::Cursor;

/// Surface positions and throttle the aerodynamics see (after the actuators).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Surfaces {
    /// Left elevator, trailing edge down positive (rad).
    pub de_l: f64,
    /// Right elevator, trailing edge down positive (rad).
    pub de_r: f64,
    /// Rudder, trailing edge left positive (rad).
    pub dr: f64,
    /// Throttle 0..1.
    pub thr: f64,
}

impl Surfaces {
    /// de_sym = (de_l + de_r) / 2 (conventions.md).
    pub fn de_sym(&self) -> f64 {
        0.5 * (self.de_l + self.de_r)
    }
    /// de_asy = (de_l - de_r) / 2 (conventions.md).
    pub fn de_asy(&self) -> f64 {
        0.5 * (self.de_l - self.de_r)
    }
    /// From symmetric and anti-symmetric elevator: de_l = de_sym + de_asy, de_r = de_sym - de_asy.
    pub fn from_sym(de_sym: f64, de_asy: f64, dr: f64, thr: f64) -> Surfaces {
        Surfaces {
            de_l: de_sym + de_asy,
            de_r: de_sym - de_asy,
            dr,
            thr,
        }
    }
}

/// One control time history, shared (a flight log's own column serves without a copy).
pub type Samples = std::sync::Arc<Vec<f64>>;

/// Control time histories (t, de_l, de_r, dr, thr), linearly interpolated. Elevators may be
/// given as de_l/de_r or as de_sym/de_asy.
#[derive(Debug, Clone)]
pub struct ControlSchedule {
    /// Sample times (s), increasing.
    pub t: Samples,
    /// Left elevator at each sample, trailing edge down positive (rad).
    pub de_l: Samples,
    /// Right elevator at each sample, trailing edge down positive (rad).
    pub de_r: Samples,
    /// Rudder at each sample, trailing edge left positive (rad).
    pub dr: Samples,
    /// Throttle at each sample, 0..1.
    pub thr: Samples,
    /// How values between samples are reconstructed.
    pub between: Between,
    cursor: Cursor,
}

/// Reconstruction of a sampled control signal between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Between {
    /// Linear interpolation between neighbouring samples.
    #[default]
    Linear,
    /// Each sample holds until the next one (a command log: the value sent at t_k acts on
    /// [t_k, t_k+1)).
    Hold,
    /// Each sample is the value over the interval that ends at it ((t_k-1, t_k]): a log that
    /// records a commanded position once the servo has reached it. Through a rate-limited
    /// actuator this is a ramp towards the next sample, then a hold.
    Next,
}

impl Between {
    /// The mode's name in options and reports: "linear", "hold" or "next".
    pub fn name(self) -> &'static str {
        match self {
            Between::Linear => "linear",
            Between::Hold => "hold",
            Between::Next => "next",
        }
    }
}

impl ControlSchedule {
    /// A schedule from its columns (all of one length, `t` increasing; s, rad, rad, rad, 0..1),
    /// linearly interpolated until [`ControlSchedule::between`] says otherwise.
    pub fn new(
        t: impl Into<Samples>,
        de_l: impl Into<Samples>,
        de_r: impl Into<Samples>,
        dr: impl Into<Samples>,
        thr: impl Into<Samples>,
    ) -> Self {
        ControlSchedule {
            t: t.into(),
            de_l: de_l.into(),
            de_r: de_r.into(),
            dr: dr.into(),
            thr: thr.into(),
            between: Between::Linear,
            cursor: Cursor::default(),
        }
    }

    /// Time span covered (first, last).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The controls at time `at` (linear interpolation or hold; held outside the span).
    pub fn at(&mut self, at: f64) -> Surfaces {
        if let Some((s, _)) = self.held(at) {
            return s;
        }
        let mut c = self.cursor.clone();
        let t = &self.t;
        let mut f = |y: &[f64]| c.interp(t, y, at);
        let s = Surfaces {
            de_l: f(&self.de_l),
            de_r: f(&self.de_r),
            dr: f(&self.dr),
            thr: f(&self.thr),
        };
        self.cursor = c;
        s
    }

    /// For a held reconstruction ([`Between::Hold`] or [`Between::Next`]) of a schedule with
    /// samples, the controls at time `at` and a time before which every later time gets the
    /// same controls (the next switch); None for linear interpolation.
    pub fn held(&mut self, at: f64) -> Option<(Surfaces, f64)> {
        if self.t.is_empty() {
            return None;
        }
        let (i, until) = match self.between {
            Between::Linear => return None,
            Between::Hold => self.cursor.hold_index(&self.t, at),
            Between::Next => self.cursor.next_index(&self.t, at),
        };
        let s = Surfaces {
            de_l: self.de_l[i],
            de_r: self.de_r[i],
            dr: self.dr[i],
            thr: self.thr[i],
        };
        Some((s, until))
    }
}
