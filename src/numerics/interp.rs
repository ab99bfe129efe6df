//! Interpolation in sampled signals (`t` increasing): linear, zero-order hold and
//! "each sample ends its interval", one call at a time or with a cursor for increasing times.

/// Linear interpolation in a sampled signal (`t` increasing), held constant outside; NaN for
/// an empty signal.
pub fn interp(t: &[f64], y: &[f64], at: f64) -> f64 {
    let n = t.len();
    if n == 0 {
        return f64::NAN;
    }
    if at <= t[0] {
        return y[0];
    }
    if at >= t[n - 1] {
        return y[n - 1];
    }
    let i = t.partition_point(|&x| x <= at);
    let (t0, t1) = (t[i - 1], t[i]);
    y[i - 1] + (y[i] - y[i - 1]) * (at - t0) / (t1 - t0)
}

/// A cursor for interpolating many increasing times in one pass (O(1) per call; a time
/// earlier than the last one restarts the search from the first sample). Each method returns
/// NaN for an empty signal and holds the end values outside it.
#[derive(Debug, Clone, Default)]
pub struct Cursor {
    i: usize,
}

impl Cursor {
    /// The sample in force at `at` (zero-order hold: each value held until the next sample).
    pub fn hold(&mut self, t: &[f64], y: &[f64], at: f64) -> f64 {
        match t.len() {
            0 => f64::NAN,
            _ => y[self.hold_index(t, at).0],
        }
    }

    /// The value of the first sample at or after `at` (each sample stands for the interval
    /// that ends at it).
    pub fn next(&mut self, t: &[f64], y: &[f64], at: f64) -> f64 {
        match t.len() {
            0 => f64::NAN,
            _ => y[self.next_index(t, at).0],
        }
    }

    /// The index of the sample [`Cursor::hold`] returns at `at` (`t` not empty), and a time
    /// before which every later time gets the same index.
    pub fn hold_index(&mut self, t: &[f64], at: f64) -> (usize, f64) {
        let n = t.len();
        let end = |i: usize| t.get(i + 1).copied().unwrap_or(f64::INFINITY);
        if at <= t[0] {
            return (0, end(0));
        }
        if self.i >= n || t[self.i] > at {
            self.i = 0;
        }
        while self.i + 1 < n && t[self.i + 1] <= at {
            self.i += 1;
        }
        (self.i, end(self.i))
    }

    /// The index of the sample [`Cursor::next`] returns at `at` (`t` not empty), and a time
    /// before which every later time gets the same index.
    pub fn next_index(&mut self, t: &[f64], at: f64) -> (usize, f64) {
        let n = t.len();
        if at <= t[0] {
            return (0, t[0].next_up());
        }
        if at > t[n - 1] {
            return (n - 1, f64::INFINITY);
        }
        if self.i >= n || t[self.i] > at {
            self.i = 0;
        }
        while self.i + 1 < n && t[self.i + 1] < at {
            self.i += 1;
        }
        // t[i] < at <= t[i + 1]: the same index up to and including t[i + 1].
        let i = (self.i + 1).min(n - 1);
        (i, t[i].next_up())
    }

    /// Linear interpolation between the samples around `at` (held constant outside).
    pub fn interp(&mut self, t: &[f64], y: &[f64], at: f64) -> f64 {
        let n = t.len();
        if n == 0 {
            return f64::NAN;
        }
        if at <= t[0] {
            return y[0];
        }
        if at >= t[n - 1] {
            return y[n - 1];
        }
        if self.i >= n || t[self.i] > at {
            self.i = 0;
        }
        while self.i + 1 < n && t[self.i + 1] <= at {
            self.i += 1;
        }
        let i = self.i;
        y[i] + (y[i + 1] - y[i]) * (at - t[i]) / (t[i + 1] - t[i])
    }
}
