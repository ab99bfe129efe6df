//! Modal analysis of a state matrix: eigenvalues and eigenvectors (faer), each mode named from
//! its eigenvector content, with natural frequency, damping, period and time to half or double
//! amplitude, and the eigenvector in polar form normalised as in thesis Tables 5-7, 5-10, 5-11.
//!
//! **Neutral states.** A state nothing depends on (its column of A is zero: north and east
//! position; heading once they are set aside) adds an eigenvalue 0 and nothing else. Such states
//! (a column counts as zero when each of its entries is below 1e-7 of the largest other entry
//! of its row, and of 1)
//! are taken out one by one before the eigen-decomposition, reported as neutral modes named after
//! the state ("north", "east", "heading", "altitude"), and their components of the other
//! eigenvectors are put back afterwards (`x_j = A[j,:] x / lambda`). This keeps the defective
//! (Jordan) zero eigenvalue of heading driving east position out of the eigensolver.
//!
//! **Naming.** Each component is turned into an angle-equivalent magnitude: velocities over the
//! reference speed V0, angles as they are, rates over |lambda|, positions times |lambda| / V0.
//! Longitudinal content (u, w or alpha, theta or q, h) is weighed against lateral content (v or
//! beta, phi or p, psi or r). Longitudinal oscillations: "short period" when the angle of attack
//! content exceeds the speed content, else "phugoid". A real mode that is almost all altitude
//! (see `is_altitude`) is the "altitude" (density) mode. Lateral: an oscillation is the
//! "dutch roll" (a second one, with less sideslip, "roll-spiral"); a real mode
//! is "roll" when its bank content exceeds its heading content, "spiral" otherwise, "sideslip"
//! when sideslip dominates both. Names that would repeat get " 2", " 3".
//!
//! **Figures.** Complex pair lambda = sigma +- i omega_d: wn = |lambda|, zeta = -sigma / wn,
//! period 2 pi / omega_d. Real lambda: wn = |lambda|, zeta = -sign(lambda) (the thesis' tables:
//! an unstable spiral has zeta = -1). Time to half amplitude ln 2 / |sigma| when sigma < 0, to
//! double ln 2 / sigma when sigma > 0.
//!
//! **Eigenvectors.** Shown in the thesis' non-dimensional states when the scales are known:
//! u, v, w over V0; p, r times b / (2 V0); q times c / (2 V0); angles as they are; positions over
//! b. Each is scaled so that its reference component has magnitude 1 and phase 0: theta for the
//! longitudinal modes, phi for roll and dutch roll, psi for spiral (as Tables 5-7, 5-10, 5-11),
//! the state itself for neutral modes, h for altitude. Without that state the rate stands in
//! (q for theta, p for phi, r for psi), and failing that the largest component.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{evd_real, evd_scratch, ComputeEigenvectors};
use faer::{Mat, Par};
use nalgebra::DMatrix;
type Complex64 = nalgebra::Complex<f64>;
use serde::Serialize;
use std::f64::consts::{LN_2, TAU};

/// An entry of A at most this fraction of its row's largest other entry (and of 1) is zero
/// when neutral states are looked for.
const NEUTRAL_TOLERANCE: f64 = 1e-7;

/// The states mavid knows how to read in an eigenvector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Body-axis velocity u (m/s), forward.
    U,
    /// Body-axis velocity v (m/s), right.
    V,
    /// Body-axis velocity w (m/s), down.
    W,
    /// Airspeed V (m/s), state name "V".
    Airspeed,
    /// Angle of attack alpha (rad).
    Alpha,
    /// Sideslip angle beta (rad).
    Beta,
    /// Roll rate p (rad/s).
    P,
    /// Pitch rate q (rad/s).
    Q,
    /// Yaw rate r (rad/s).
    R,
    /// Bank angle phi (rad).
    Phi,
    /// Pitch angle theta (rad).
    Theta,
    /// Heading psi (rad).
    Psi,
    /// North position n (m).
    North,
    /// East position e (m).
    East,
    /// Altitude h (m), up positive.
    Height,
    /// Down position d = -h (m).
    Down,
}

/// Accepted state names (case-sensitive, as conventions.md writes them).
pub const STATE_NAMES: &str = "u, v, w, V, alpha, beta, p, q, r, phi, theta, psi, n, e, h, d";

impl Kind {
    /// The kind of a state name of [`STATE_NAMES`]; `None` for any other name.
    pub fn parse(s: &str) -> Option<Kind> {
        Some(match s {
            "u" => Kind::U,
            "v" => Kind::V,
            "w" => Kind::W,
            "V" => Kind::Airspeed,
            "alpha" => Kind::Alpha,
            "beta" => Kind::Beta,
            "p" => Kind::P,
            "q" => Kind::Q,
            "r" => Kind::R,
            "phi" => Kind::Phi,
            "theta" => Kind::Theta,
            "psi" => Kind::Psi,
            "n" => Kind::North,
            "e" => Kind::East,
            "h" => Kind::Height,
            "d" => Kind::Down,
            _ => return None,
        })
    }
}

/// Reference quantities for naming and for the non-dimensional eigenvectors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scales {
    /// Reference (trim) speed V0, m/s. When absent it is read from the matrix (the u0 of
    /// w_dot = ... + u0 q, or -u0 of v_dot = ... - u0 r) if it can be; eigenvectors stay
    /// dimensional.
    pub v0: Option<f64>,
    /// Span b (m), for p and r.
    pub b: Option<f64>,
    /// Mean chord c (m), for q.
    pub c: Option<f64>,
}

/// One eigenvector component in polar form.
#[derive(Debug, Clone, Serialize)]
pub struct Component {
    /// State name, as given to [`analyze`].
    pub state: String,
    /// Magnitude relative to the reference component (non-dimensional states when the scales are
    /// known, see the module docs).
    pub magnitude: f64,
    /// Phase in degrees, (-180, 180].
    pub phase_deg: f64,
}

/// One mode: a real eigenvalue or a complex pair (reported once, positive imaginary part).
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// The mode's name ("short period", "phugoid", "dutch roll", "roll", "spiral", a neutral state's
    /// name, ...; module docs).
    pub name: String,
    /// [re, im].
    pub eigenvalue: [f64; 2],
    /// Natural frequency wn = |lambda| (rad/s); for a real mode the magnitude of the eigenvalue.
    pub wn: f64,
    /// Damping ratio -sigma / wn; -sign(lambda) for a real mode (-1 for an unstable one).
    pub zeta: f64,
    /// Damped period 2 pi / omega_d (s), oscillatory modes only.
    pub period: Option<f64>,
    /// Time to half amplitude (s), stable modes only.
    pub time_to_half: Option<f64>,
    /// Time to double amplitude (s), unstable modes only.
    pub time_to_double: Option<f64>,
    /// Whether the mode is a complex pair.
    pub oscillatory: bool,
    /// The state whose component is 1 at phase 0.
    pub reference: String,
    /// Whether the components are the non-dimensional ones (see the module docs).
    pub nondimensional: bool,
    /// The scaled eigenvector, one component per state in the order of the analysis' states.
    pub eigenvector: Vec<Component>,
    /// The same eigenvector in SI units, [re, im] per state, same scaling.
    #[serde(skip)]
    pub raw: Vec<Complex64>,
}

/// Modes of one state matrix.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// State names of the analysed matrix, in order.
    pub states: Vec<String>,
    /// Reference speed used for naming (given or read from the matrix).
    pub v0: Option<f64>,
    /// The modes (complex pairs once), neutral modes included.
    pub modes: Vec<Mode>,
}

impl Analysis {
    /// The first mode of that exact name, if any.
    pub fn mode(&self, name: &str) -> Option<&Mode> {
        self.modes.iter().find(|m| m.name == name)
    }
}

/// Why a state matrix could not be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    /// The matrix is not square (rows, columns).
    #[error("the matrix is {rows} x {cols}; a state matrix must be square")]
    NotSquare {
        /// Rows of the matrix.
        rows: usize,
        /// Columns of the matrix.
        cols: usize,
    },
    /// The number of state names differs from the matrix size.
    #[error("{names} state names for a {n} x {n} matrix")]
    Count {
        /// Number of state names given.
        names: usize,
        /// Size of the matrix.
        n: usize,
    },
    /// A state name not in [`STATE_NAMES`].
    #[error("unknown state \"{0}\" (known: {STATE_NAMES})")]
    UnknownState(String),
    /// A state name given twice.
    #[error("state \"{0}\" appears twice")]
    Duplicate(String),
    /// A NaN or infinite entry (0-based row, column).
    #[error("the matrix has a non-finite entry at row {row}, column {col}")]
    NotFinite {
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
    },
    /// Velocity or position states without a reference speed V0 given or readable from the matrix.
    #[error("the states include velocities (u, v, w or V) but no reference speed: pass it (--speed) or include the u0 entry (w_dot from q, v_dot from r)")]
    NoSpeed,
    /// An eigenvalue or eigenvector entry came out NaN or infinite: the finite entries are too
    /// large for the decomposition in double precision.
    #[error(
        "the eigen-decomposition overflows (largest entry magnitude {largest:e}): scale the matrix"
    )]
    Overflow {
        /// The largest entry magnitude of the matrix.
        largest: f64,
    },
    /// faer's eigensolver did not converge.
    #[error("the eigen-decomposition did not converge")]
    NoConvergence,
}

/// Eigenvalues and right eigenvectors of a real square matrix (faer, sequential); a complex
/// pair is returned as both conjugates, each with its eigenvector. Errors with
/// [`ModesError::NoConvergence`].
pub fn eigen(a: &DMatrix<f64>) -> Result<(Vec<Complex64>, Vec<Vec<Complex64>>), ModesError> {
    let n = a.nrows();
    if n == 0 {
        return Ok((vec![], vec![]));
    }
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let par = Par::Seq;
    let mut buf = MemBuffer::new(evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    evd_real(
        m.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        Some(u.as_mut()),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| ModesError::NoConvergence)?;
    // Real Schur form convention: a complex pair occupies columns j, j+1 as re, im parts.
    let (mut vals, mut vecs) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut j = 0;
    while j < n {
        let im = s_im.column_vector()[j];
        let re = s_re.column_vector()[j];
        if im == 0.0 || j + 1 == n {
            vals.push(Complex64::new(re, 0.0));
            vecs.push((0..n).map(|i| Complex64::new(u[(i, j)], 0.0)).collect());
            j += 1;
        } else {
            let v: Vec<Complex64> = (0..n)
                .map(|i| Complex64::new(u[(i, j)], u[(i, j + 1)]))
                .collect();
            vals.push(Complex64::new(re, im));
            vecs.push(v.clone());
            vals.push(Complex64::new(re, -im));
            vecs.push(v.iter().map(|c| c.conj()).collect());
            j += 2;
        }
    }
    Ok((vals, vecs))
}

/// Parses state names into their kinds; errors on an unknown or a repeated name.
pub fn parse_states(names: &[String]) -> Result<Vec<Kind>, ModesError> {
    let mut kinds = Vec::with_capacity(names.len());
    for (i, s) in names.iter().enumerate() {
        let k = Kind::parse(s).ok_or_else(|| ModesError::UnknownState(s.clone()))?;
        if names[..i].contains(s) {
            return Err(ModesError::Duplicate(s.clone()));
        }
        kinds.push(k);
    }
    Ok(kinds)
}

/// The full analysis of `a` with states `names`: neutral states set aside, eigen-decomposition,
/// naming, figures and scaled eigenvectors (module docs). Errors when `a` is not square or not
/// finite, the names do not match it, or velocities or positions come without a reference speed.
pub fn analyze(
    a: &DMatrix<f64>,
    names: &[String],
    scales: &Scales,
) -> Result<Analysis, ModesError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(ModesError::NotSquare {
            rows: n,
            cols: a.ncols(),
        });
    }
    if names.len() != n {
        return Err(ModesError::Count {
            names: names.len(),
            n,
        });
    }
    for i in 0..n {
        for j in 0..n {
            if !a[(i, j)].is_finite() {
                return Err(ModesError::NotFinite { row: i, col: j });
            }
        }
    }
    let kinds = parse_states(names)?;
    let find = |k: Kind| kinds.iter().position(|&x| x == k);
    let has_velocity = kinds
        .iter()
        .any(|k| matches!(k, Kind::U | Kind::V | Kind::W | Kind::Airspeed));
    let v0 = scales
        .v0
        .or_else(|| match (find(Kind::W), find(Kind::Q)) {
            (Some(w), Some(q)) if a[(w, q)].abs() > 0.0 => Some(a[(w, q)].abs()),
            _ => None,
        })
        .or_else(|| match (find(Kind::V), find(Kind::R)) {
            (Some(v), Some(r)) if a[(v, r)].abs() > 0.0 => Some(a[(v, r)].abs()),
            _ => None,
        });
    let positions = kinds
        .iter()
        .any(|k| matches!(k, Kind::North | Kind::East | Kind::Height | Kind::Down));
    if (has_velocity || positions) && v0.is_none() {
        return Err(ModesError::NoSpeed);
    }

    // Set aside neutral states (zero columns), repeatedly. An entry counts as zero against
    // its own row's other entries, so one large entry elsewhere does not zero a column.
    let row_scale = |i: usize, j: usize, active: &[usize]| {
        active
            .iter()
            .filter(|&&k| k != j)
            .fold(1.0_f64, |m, &k| m.max(a[(i, k)].abs()))
    };
    let mut active: Vec<usize> = (0..n).collect();
    let mut removed: Vec<usize> = Vec::new();
    loop {
        let pick = active.iter().copied().find(|&j| {
            active.len() > 1
                && active
                    .iter()
                    .all(|&i| a[(i, j)].abs() <= NEUTRAL_TOLERANCE * row_scale(i, j, &active))
        });
        match pick {
            Some(j) => {
                active.retain(|&x| x != j);
                removed.push(j);
            }
            None => break,
        }
    }
    let m = active.len();
    let reduced = DMatrix::from_fn(m, m, |i, j| a[(active[i], active[j])]);
    let (vals, vecs) = eigen(&reduced)?;

    let mut raw_modes: Vec<(Complex64, Vec<Complex64>, Option<usize>)> = Vec::new();
    for (lam, vr) in vals.iter().zip(vecs.iter()) {
        if lam.im < 0.0 {
            continue;
        }
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        for (k, &i) in active.iter().enumerate() {
            x[i] = vr[k];
        }
        if lam.norm() > 0.0 {
            for &j in removed.iter().rev() {
                let s: Complex64 = (0..n).map(|k| a[(j, k)] * x[k]).sum();
                x[j] = s / lam;
            }
        }
        // A zero eigenvector is the decomposition's underflow, as a NaN one is its overflow.
        let vector = x.iter().all(|z| z.is_finite()) && x.iter().any(|z| z.norm() > 0.0);
        if !(lam.is_finite() && vector) {
            return Err(ModesError::Overflow {
                largest: a.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            });
        }
        raw_modes.push((*lam, x, None));
    }
    for &j in &removed {
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        x[j] = Complex64::new(1.0, 0.0);
        raw_modes.push((Complex64::new(0.0, 0.0), x, Some(j)));
    }

    let v0n = v0.unwrap_or(1.0);
    let mut modes: Vec<Mode> = raw_modes
        .into_iter()
        .map(|(lam, x, neutral)| {
            let name = match neutral {
                Some(j) => neutral_name(kinds[j], &names[j]),
                None => classify(lam, &x, &kinds, v0n),
            };
            build_mode(name, lam, x, names, &kinds, scales, v0)
        })
        .collect();
    resolve_names(&mut modes, &kinds, v0n);
    modes.sort_by(|p, q| {
        p.wn.partial_cmp(&q.wn)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(p.name.cmp(&q.name))
    });
    Ok(Analysis {
        states: names.to_vec(),
        v0,
        modes,
    })
}

fn neutral_name(k: Kind, name: &str) -> String {
    match k {
        Kind::North => "north".into(),
        Kind::East => "east".into(),
        Kind::Psi => "heading".into(),
        Kind::Height | Kind::Down => "altitude".into(),
        _ => format!("{name} neutral"),
    }
}

/// Angle-equivalent content of an eigenvector (see the module docs).
#[derive(Debug, Clone, Copy, Default)]
struct Content {
    speed: f64,
    aoa: f64,
    pitch: f64,
    alt: f64,
    north: f64,
    slip: f64,
    bank: f64,
    yaw: f64,
    east: f64,
}

fn content(lam: Complex64, x: &[Complex64], kinds: &[Kind], v0: f64) -> Content {
    let l = lam.norm().max(1e-12);
    let mut c = Content::default();
    for (k, z) in kinds.iter().zip(x) {
        let m = z.norm();
        let (slot, v) = match k {
            Kind::U | Kind::Airspeed => (&mut c.speed, m / v0),
            Kind::W => (&mut c.aoa, m / v0),
            Kind::Alpha => (&mut c.aoa, m),
            Kind::V => (&mut c.slip, m / v0),
            Kind::Beta => (&mut c.slip, m),
            Kind::Theta => (&mut c.pitch, m),
            Kind::Q => (&mut c.pitch, m / l),
            Kind::Phi => (&mut c.bank, m),
            Kind::P => (&mut c.bank, m / l),
            Kind::Psi => (&mut c.yaw, m),
            Kind::R => (&mut c.yaw, m / l),
            Kind::Height | Kind::Down => (&mut c.alt, m * l / v0),
            Kind::North => (&mut c.north, m * l / v0),
            Kind::East => (&mut c.east, m * l / v0),
        };
        *slot = slot.max(v);
    }
    c
}

impl Content {
    fn lon(&self) -> f64 {
        self.speed.powi(2)
            + self.aoa.powi(2)
            + self.pitch.powi(2)
            + self.alt.powi(2)
            + self.north.powi(2)
    }
    fn lat(&self) -> f64 {
        self.slip.powi(2) + self.bank.powi(2) + self.yaw.powi(2) + self.east.powi(2)
    }
}

/// The altitude (density) mode: a real mode that changes the altitude h by metres while the
/// velocity ratios and attitude angles change by about 1e-4 per metre. It is recognised by
/// |h| / V0 (seconds per metre ~ 1/V0) exceeding ten times the largest of |u|/V0, |v|/V0,
/// |w|/V0, |alpha|, |beta|, |phi|, |theta|; rates and the integrals psi, n, e are left out,
/// since in a turn the slow altitude change also drifts the heading.
fn is_altitude(x: &[Complex64], kinds: &[Kind], v0: f64) -> bool {
    let mut h: f64 = 0.0;
    let mut rest: f64 = 0.0;
    for (k, z) in kinds.iter().zip(x) {
        let m = z.norm();
        match k {
            Kind::Height | Kind::Down => h = h.max(m / v0),
            Kind::U | Kind::V | Kind::W | Kind::Airspeed => rest = rest.max(m / v0),
            Kind::Alpha | Kind::Beta | Kind::Phi | Kind::Theta => rest = rest.max(m),
            _ => {}
        }
    }
    h > 10.0 * rest
}

fn classify(lam: Complex64, x: &[Complex64], kinds: &[Kind], v0: f64) -> String {
    let c = content(lam, x, kinds, v0);
    let osc = lam.im != 0.0;
    if !osc && is_altitude(x, kinds, v0) {
        return "altitude".into();
    }
    if c.lon() >= c.lat() {
        if c.aoa > c.speed {
            "short period".into()
        } else {
            "phugoid".into()
        }
    } else if osc {
        "dutch roll".into()
    } else if c.slip > c.bank.max(c.yaw) {
        "sideslip".into()
    } else if c.bank >= c.yaw {
        "roll".into()
    } else {
        "spiral".into()
    }
}

/// Makes names unique: two lateral oscillations (the one with more sideslip per bank keeps
/// "dutch roll", the other is "roll-spiral"); two real lateral modes both read as roll or both
/// as spiral (the one with more bank per heading is the roll); other repeats get " 2", " 3".
fn resolve_names(modes: &mut [Mode], kinds: &[Kind], v0: f64) {
    let c = |m: &Mode| {
        content(
            Complex64::new(m.eigenvalue[0], m.eigenvalue[1]),
            &m.raw,
            kinds,
            v0,
        )
    };
    let idx = |modes: &[Mode], names: &[&str]| -> Vec<usize> {
        (0..modes.len())
            .filter(|&i| names.contains(&modes[i].name.as_str()))
            .collect()
    };
    let dr = idx(modes, &["dutch roll"]);
    if dr.len() == 2 {
        let r = |i: usize| {
            let k = c(&modes[i]);
            k.slip / k.bank.max(1e-300)
        };
        let other = if r(dr[0]) >= r(dr[1]) { dr[1] } else { dr[0] };
        modes[other].name = "roll-spiral".into();
    }
    let rs = idx(modes, &["roll", "spiral"]);
    if rs.len() == 2 && modes[rs[0]].name == modes[rs[1]].name {
        let r = |i: usize| {
            let k = c(&modes[i]);
            k.bank / k.yaw.max(1e-300)
        };
        let (roll, spiral) = if r(rs[0]) >= r(rs[1]) {
            (rs[0], rs[1])
        } else {
            (rs[1], rs[0])
        };
        modes[roll].name = "roll".into();
        modes[spiral].name = "spiral".into();
    }
    for i in 0..modes.len() {
        let mut k = 1;
        for j in 0..i {
            if modes[j].name == modes[i].name
                || modes[j].name.starts_with(&format!("{} ", modes[i].name))
                    && modes[j].name[modes[i].name.len() + 1..]
                        .parse::<u32>()
                        .is_ok()
            {
                k += 1;
            }
        }
        if k > 1 {
            modes[i].name = format!("{} {k}", modes[i].name);
        }
    }
}

fn build_mode(
    name: String,
    lam: Complex64,
    x: Vec<Complex64>,
    names: &[String],
    kinds: &[Kind],
    scales: &Scales,
    v0: Option<f64>,
) -> Mode {
    let wn = lam.norm();
    let osc = lam.im != 0.0;
    let zeta = if osc {
        -lam.re / wn
    } else if lam.re > 0.0 {
        -1.0
    } else if lam.re < 0.0 {
        1.0
    } else {
        0.0
    };
    let period = osc.then(|| TAU / lam.im.abs());
    let time_to_half = (lam.re < 0.0).then(|| LN_2 / -lam.re);
    let time_to_double = (lam.re > 0.0).then(|| LN_2 / lam.re);

    // Non-dimensional scale factors, when every needed reference is known.
    let nondim_factor = |k: Kind| -> Option<f64> {
        match k {
            Kind::U | Kind::V | Kind::W | Kind::Airspeed => scales.v0.or(v0).map(|v| 1.0 / v),
            Kind::P | Kind::R => Some(scales.b? / (2.0 * scales.v0.or(v0)?)),
            Kind::Q => Some(scales.c? / (2.0 * scales.v0.or(v0)?)),
            Kind::North | Kind::East | Kind::Height | Kind::Down => scales.b.map(|b| 1.0 / b),
            _ => Some(1.0),
        }
    };
    let factors: Option<Vec<f64>> = kinds.iter().map(|&k| nondim_factor(k)).collect();
    let nondimensional = factors.is_some() && scales.v0.or(v0).is_some();
    let f = factors
        .filter(|_| nondimensional)
        .unwrap_or_else(|| vec![1.0; kinds.len()]);
    let shown: Vec<Complex64> = x.iter().zip(&f).map(|(z, s)| z * s).collect();

    let find = |k: Kind| kinds.iter().position(|&x| x == k);
    let prefs: &[Kind] = if name.starts_with("short period") || name.starts_with("phugoid") {
        &[Kind::Theta, Kind::Q, Kind::Alpha, Kind::W, Kind::U]
    } else if name.starts_with("roll") || name.starts_with("dutch roll") {
        &[Kind::Phi, Kind::P, Kind::Beta, Kind::V]
    } else if name.starts_with("spiral") || name.starts_with("heading") {
        &[Kind::Psi, Kind::R, Kind::Phi]
    } else if name.starts_with("altitude") {
        &[Kind::Height, Kind::Down]
    } else if name.starts_with("north") {
        &[Kind::North]
    } else if name.starts_with("east") {
        &[Kind::East]
    } else if name.starts_with("sideslip") {
        &[Kind::Beta, Kind::V]
    } else {
        &[]
    };
    let largest = (0..shown.len())
        .max_by(|&i, &j| shown[i].norm().total_cmp(&shown[j].norm()))
        .unwrap_or(0);
    let peak = shown.iter().fold(0.0_f64, |m, z| m.max(z.norm()));
    let refi = prefs
        .iter()
        .filter_map(|&k| find(k))
        .find(|&i| shown[i].norm() > 1e-9 * peak)
        .unwrap_or(largest);
    let r = shown[refi];
    let scale = if r.norm() > 0.0 {
        Complex64::new(1.0, 0.0) / r
    } else {
        Complex64::new(1.0, 0.0)
    };
    let eigenvector = shown
        .iter()
        .zip(names)
        .map(|(z, s)| {
            let v = z * scale;
            let mut ph = v.arg().to_degrees();
            if v.norm() < 1e-12 || ph <= -180.0 + 1e-9 {
                ph = if v.norm() < 1e-12 { 0.0 } else { 180.0 };
            }
            Component {
                state: s.clone(),
                magnitude: v.norm(),
                phase_deg: ph,
            }
        })
        .collect();
    let raw = x.iter().map(|z| z * (scale * f[refi])).collect();
    Mode {
        name,
        eigenvalue: [lam.re, lam.im],
        wn,
        zeta,
        period,
        time_to_half,
        time_to_double,
        oscillatory: osc,
        reference: names[refi].clone(),
        nondimensional,
        eigenvector,
        raw,
    }
}

/// Reads a state matrix from CSV text: one row per line, comma-separated numbers, no header;
/// blank lines and lines starting with '#' are skipped.
pub fn parse_matrix_csv(text: &str) -> Result<DMatrix<f64>, String> {
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let mut row = Vec::new();
        for (col, cell) in t.split(',').enumerate() {
            let c = cell.trim();
            let v: f64 = c.parse().map_err(|_| {
                format!(
                    "line {}, column {}: \"{c}\" is not a number",
                    ln + 1,
                    col + 1
                )
            })?;
            if !v.is_finite() {
                return Err(format!("line {}, column {}: not finite", ln + 1, col + 1));
            }
            row.push(v);
        }
        if let Some(first) = rows.first() {
            if first.len() != row.len() {
                return Err(format!(
                    "line {}: {} values, the first row has {}",
                    ln + 1,
                    row.len(),
                    first.len()
                ));
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err("no rows".into());
    }
    let (r, c) = (rows.len(), rows[0].len());
    if r != c {
        return Err(format!(
            "{r} rows of {c} values; a state matrix must be square"
        ));
    }
    Ok(DMatrix::from_fn(r, c, |i, j| rows[i][j]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(s: &str) -> Vec<String> {
        s.split(',').map(str::to_string).collect()
    }

    #[test]
    fn eigen_of_a_known_matrix() {
        // Rotation-like block with eigenvalues -1 +- 2i, and a real eigenvalue 3.
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, -2.0, -1.0, 0.0, 0.0, 0.0, 3.0]);
        let (vals, vecs) = eigen(&a).unwrap();
        for (l, v) in vals.iter().zip(&vecs) {
            for i in 0..3 {
                let av: Complex64 = (0..3).map(|k| a[(i, k)] * v[k]).sum();
                assert!((av - l * v[i]).norm() < 1e-12);
            }
        }
        let mut re: Vec<f64> = vals.iter().map(|l| l.re).collect();
        re.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!((re[0] + 1.0).abs() < 1e-12 && (re[2] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn real_modes_follow_the_thesis_sign_convention() {
        // Pure roll and a divergent heading-like mode.
        let a = DMatrix::from_row_slice(2, 2, &[-5.0, 0.0, 1.0, 0.0]);
        let an = analyze(&a, &names("p,phi"), &Scales::default()).unwrap();
        let roll = an.mode("roll").expect("roll named");
        assert_eq!(roll.zeta, 1.0);
        assert!((roll.wn - 5.0).abs() < 1e-12);
        assert!((roll.time_to_half.unwrap() - LN_2 / 5.0).abs() < 1e-12);
        let a = DMatrix::from_row_slice(2, 2, &[0.7, 0.0, 1.0, 0.0]);
        let an = analyze(&a, &names("r,psi"), &Scales::default()).unwrap();
        let s = an.mode("spiral").expect("spiral named");
        assert_eq!(s.zeta, -1.0);
        assert!((s.time_to_double.unwrap() - LN_2 / 0.7).abs() < 1e-12);
        // psi is neutral here only once its column is zero: it is (nothing depends on psi).
        assert!(an.mode("heading").is_some());
    }

    #[test]
    fn bad_inputs_are_explained() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        assert!(matches!(
            analyze(&a, &names("u,x"), &Scales::default()),
            Err(ModesError::UnknownState(_))
        ));
        assert!(matches!(
            analyze(&a, &names("phi"), &Scales::default()),
            Err(ModesError::Count { .. })
        ));
        assert!(parse_matrix_csv("1,2\n3").unwrap_err().contains("line 2"));
        assert!(parse_matrix_csv("1,2\n3,x").unwrap_err().contains("\"x\""));
    }

    #[test]
    fn a_finite_matrix_too_large_to_decompose_is_refused() {
        // From fuzzing thesis Table 5-6: theta_dot = q + 1e308 theta gave NaN eigenvectors,
        // and choosing the reference component panicked on them.
        let m = parse_matrix_csv(
            "-0.1799,0.4617,0,-9.81\n-1.1198,-9.4678,13,0\n0.0942,-1.8271,-3.2945,0\n0,0,1,1e308\n",
        )
        .unwrap();
        let scales = Scales {
            v0: Some(13.0),
            b: None,
            c: Some(0.093),
        };
        let e = analyze(&m, &names("u,w,q,theta"), &scales).unwrap_err();
        assert!(
            matches!(e, ModesError::Overflow { largest } if largest == 1e308),
            "{e}"
        );
        assert!(e.to_string().contains("scale the matrix"), "{e}");
    }
}
