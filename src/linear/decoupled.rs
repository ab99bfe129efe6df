//! The thesis' decoupled models (section 5.6) taken from the full Jacobian, and the dimensional
//! stability derivatives of Tables 5-5 and 5-8 both read from those models and computed from
//! the textbook formulas (Nelson, the thesis' ref. \[31\]).
//!
//! Longitudinal: states (u, w, q, theta), input de_sym. Lateral-directional: states
//! (beta, p, r, phi, psi), inputs (de_asy, dr); beta replaces v through the linearised
//! beta = asin(v / V). Both are the corresponding rows and columns of the full 12-state model,
//! in stability axes by default (as the thesis writes them: x along the trim airspeed, so that
//! w0 = 0 and theta0 = gamma) or in body axes.
//!
//! Reading the derivatives from the models: Xu = `Alon[u,u]`, ..., Mq = `Alon[q,q]` (these include
//! any Mw_dot terms, as the thesis' Alon rows do), Y_beta = V0 `Alat[beta,beta]`,
//! Y_p = V0 `Alat[beta,p]`, Y_r = V0 (`Alat[beta,r]` + 1), L_beta = `Alat[p,beta]`, ... The textbook
//! formulas use the trim coefficients and the model's coefficient slopes at trim, in stability
//! axes (Cl, Cn and the rates p, r rotated by alpha0), stability-axis Ixx, Iyy, Izz, and no
//! products of inertia; CLu = CDu = Cmu = 0 because no aerodynamic term depends on V. Where the
//! two disagree the textbook model leaves something out: the thrust's speed slope and tilt, the
//! lift due to pitch rate (Zq), the products of inertia (which couple L and N), or the coupling
//! with the other axis.

use super::jacobian::{iy, Linear, NU, NY};
use crate::dynamics::{Air, Plant};
use crate::model::{Coef, Regressor};
use crate::numerics::diff::central_difference;
use crate::G0;
use nalgebra::{DMatrix, Matrix3, SMatrix};
use serde::Serialize;

/// Axes of the decoupled models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Axes {
    /// Stability axes: body axes rotated by the trim alpha0 about body y, x along the trim airspeed
    /// (w0 = 0, theta0 = gamma), as the thesis writes the decoupled models.
    #[default]
    Stability,
    /// Body axes of the full Jacobian (x forward, y right, z down).
    Body,
}

impl Axes {
    /// The name printed and written in the JSON: "stability" or "body".
    pub fn name(self) -> &'static str {
        match self {
            Axes::Stability => "stability",
            Axes::Body => "body",
        }
    }
}

/// A linear state-space model with named states and inputs.
#[derive(Debug, Clone)]
pub struct Model {
    /// State names, in the order of the rows and columns of `a`.
    pub states: Vec<String>,
    /// Input names, in the order of the columns of `b`.
    pub inputs: Vec<String>,
    /// State matrix A (SI: 1/s, m/s, m/s^2 per rad, as the states' units make it).
    pub a: DMatrix<f64>,
    /// Input matrix B (state derivative per rad of surface, or per unit throttle).
    pub b: DMatrix<f64>,
}

fn names(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

fn in_axes(
    lin: &Linear,
    axes: Axes,
) -> (
    SMatrix<f64, NY, NY>,
    SMatrix<f64, NY, NU>,
    SMatrix<f64, NY, 1>,
) {
    match axes {
        Axes::Stability => lin.stability(),
        Axes::Body => (lin.a, lin.b, lin.y0),
    }
}

fn pick(
    a: &SMatrix<f64, NY, NY>,
    b: &SMatrix<f64, NY, NU>,
    s: &[usize],
    u: &[usize],
) -> (DMatrix<f64>, DMatrix<f64>) {
    (
        DMatrix::from_fn(s.len(), s.len(), |i, j| a[(s[i], s[j])]),
        DMatrix::from_fn(s.len(), u.len(), |i, j| b[(s[i], u[j])]),
    )
}

/// Longitudinal model (u, w, q, theta; de_sym): those rows and columns of the full Jacobian, in
/// `axes`.
pub fn longitudinal(lin: &Linear, axes: Axes) -> Model {
    let (a, b, _) = in_axes(lin, axes);
    let (a, b) = pick(&a, &b, &[iy::U, iy::W, iy::Q, iy::THETA], &[0]);
    Model {
        states: names(&["u", "w", "q", "theta"]),
        inputs: names(&["de_sym"]),
        a,
        b,
    }
}

/// The full model's A and B in `axes` with the state v replaced by beta (rad), through the
/// linearised beta = asin(v / V) at the trim; the other states are unchanged.
///
/// Panics at beta = 90 deg, where the transform is singular.
pub fn with_beta(lin: &Linear, axes: Axes) -> (SMatrix<f64, NY, NY>, SMatrix<f64, NY, NU>) {
    let (a, b, y0) = in_axes(lin, axes);
    let (u, v, w) = (y0[iy::U], y0[iy::V], y0[iy::W]);
    let vt = (u * u + v * v + w * w).sqrt();
    let cb = (1.0 - (v / vt).powi(2)).sqrt();
    let mut m = SMatrix::<f64, NY, NY>::identity();
    m[(iy::V, iy::U)] = -v * u / (vt.powi(3) * cb);
    m[(iy::V, iy::V)] = cb / vt;
    m[(iy::V, iy::W)] = -v * w / (vt.powi(3) * cb);
    let mi = m
        .try_inverse()
        .expect("beta transform invertible away from beta = 90 deg");
    (m * a * mi, m * b)
}

/// Lateral-directional model (beta, p, r, phi, psi; de_asy, dr): those rows and columns of the
/// full Jacobian in `axes`, v replaced by beta ([`with_beta`]).
pub fn lateral(lin: &Linear, axes: Axes) -> Model {
    let (a, b) = with_beta(lin, axes);
    let (a, b) = pick(&a, &b, &[iy::V, iy::P, iy::R, iy::PHI, iy::PSI], &[1, 2]);
    Model {
        states: names(&["beta", "p", "r", "phi", "psi"]),
        inputs: names(&["de_asy", "dr"]),
        a,
        b,
    }
}

/// One dimensional derivative, both ways.
#[derive(Debug, Clone, Serialize)]
pub struct Derivative {
    /// The derivative's name in the thesis' notation ("Xu", "Mq", "L_beta", "N_dr", ...).
    pub name: &'static str,
    /// Read from the decoupled model of the full Jacobian (stability axes).
    pub jacobian: f64,
    /// From the textbook formula of Table 5-5 / 5-8.
    pub textbook: f64,
}

/// The textbook side: derivatives and the models they build.
#[derive(Debug, Clone)]
pub struct Textbook {
    /// The dimensional derivatives (name, value; SI), in the order of [`from_models`].
    pub derivatives: Vec<(&'static str, f64)>,
    /// Longitudinal model (u, w, q, theta; de_sym) built from the textbook derivatives.
    pub lon: Model,
    /// Lateral-directional model (beta, p, r, phi, psi; de_asy, dr) built from the textbook
    /// derivatives.
    pub lat: Model,
}

/// Regressor step of the coefficient slopes (rad, or the nondimensional rate).
const SLOPE_STEP: f64 = 1e-6;

/// Coefficient slopes at trim in stability axes, by central differences on the aero model.
struct Slopes<'a> {
    plant: &'a Plant,
    x0: [f64; Regressor::COUNT],
    alpha0: f64,
}

impl Slopes<'_> {
    /// Coefficients with the lateral rates given in stability axes and Cl, Cn returned in
    /// stability axes.
    fn coefs(&self, x: &[f64; Regressor::COUNT]) -> [f64; 6] {
        let (s, c) = self.alpha0.sin_cos();
        let mut xb = *x;
        let (ps, rs) = (x[Regressor::PHat.index()], x[Regressor::RHat.index()]);
        xb[Regressor::PHat.index()] = c * ps - s * rs;
        xb[Regressor::RHat.index()] = s * ps + c * rs;
        let mut k = self.plant.aero.coefficients(&xb);
        let (cl, cn) = (k[Coef::Cl.index()], k[Coef::Cn.index()]);
        k[Coef::Cl.index()] = c * cl + s * cn;
        k[Coef::Cn.index()] = -s * cl + c * cn;
        k
    }

    fn d(&self, coef: Coef, r: Regressor) -> f64 {
        let c = |x: &[f64; Regressor::COUNT]| self.coefs(x)[coef.index()];
        central_difference(c, &self.x0, r.index(), SLOPE_STEP)
    }
}

/// Textbook derivatives (Tables 5-5, 5-8) and the Alon, Blon, Alat, Blat they make.
pub fn textbook(plant: &Plant, lin: &Linear) -> Textbook {
    let x = super::jacobian::plant_state(&lin.y0);
    let e = plant.evaluate(&x, &super::jacobian::surfaces(&lin.u0), &Air::default());
    let alpha0 = e.alpha;
    // Regressors at trim with the lateral rates in stability axes.
    let mut x0 = e.regressors;
    {
        let (s, c) = alpha0.sin_cos();
        let (pb, rb) = (x0[Regressor::PHat.index()], x0[Regressor::RHat.index()]);
        x0[Regressor::PHat.index()] = c * pb + s * rb;
        x0[Regressor::RHat.index()] = -s * pb + c * rb;
    }
    let sl = Slopes { plant, x0, alpha0 };
    let k0 = sl.coefs(&x0);
    let g = plant.geometry;
    let m = plant.mass.m;
    let u0 = e.airspeed;
    let q = e.qbar;
    let qs = q * g.s;
    let (sa, ca) = alpha0.sin_cos();
    let r = Matrix3::new(ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca);
    let js = r * plant.inertia * r.transpose();
    let (ix, iyy, iz) = (js[(0, 0)], js[(1, 1)], js[(2, 2)]);
    use Coef::*;
    use Regressor as R;
    let (cl0, cd0) = (k0[CL.index()], k0[CD.index()]);
    let xu = -(2.0 * cd0) * qs / (m * u0);
    let xw = -(sl.d(CD, R::Alpha) - cl0) * qs / (m * u0);
    let zu = -(2.0 * cl0) * qs / (m * u0);
    let zw = -(sl.d(CL, R::Alpha) + cd0) * qs / (m * u0);
    let mu = 0.0;
    let mw = sl.d(Cm, R::Alpha) * qs * g.c / (u0 * iyy);
    let mwd = sl.d(Cm, R::AlphaDotHat) * g.c / (2.0 * u0) * qs * g.c / (u0 * iyy);
    let mq = sl.d(Cm, R::QHat) * g.c / (2.0 * u0) * qs * g.c / iyy;
    let xde = -sl.d(CD, R::DeSym) * qs / m;
    let zde = -sl.d(CL, R::DeSym) * qs / m;
    let mde = sl.d(Cm, R::DeSym) * qs * g.c / iyy;
    let yb = qs * sl.d(CY, R::Beta) / m;
    let yp = qs * g.b * sl.d(CY, R::PHat) / (2.0 * m * u0);
    let yr = qs * g.b * sl.d(CY, R::RHat) / (2.0 * m * u0);
    let lb = qs * g.b * sl.d(Cl, R::Beta) / ix;
    let lp = qs * g.b * g.b * sl.d(Cl, R::PHat) / (2.0 * ix * u0);
    let lr = qs * g.b * g.b * sl.d(Cl, R::RHat) / (2.0 * ix * u0);
    let nb = qs * g.b * sl.d(Cn, R::Beta) / iz;
    let np = qs * g.b * g.b * sl.d(Cn, R::PHat) / (2.0 * iz * u0);
    let nr = qs * g.b * g.b * sl.d(Cn, R::RHat) / (2.0 * iz * u0);
    let yda = qs * sl.d(CY, R::DeAsy) / m;
    let ydr = qs * sl.d(CY, R::Dr) / m;
    let lda = qs * g.b * sl.d(Cl, R::DeAsy) / ix;
    let ldr = qs * g.b * sl.d(Cl, R::Dr) / ix;
    let nda = qs * g.b * sl.d(Cn, R::DeAsy) / iz;
    let ndr = qs * g.b * sl.d(Cn, R::Dr) / iz;

    // Pitch of the stability frame at trim.
    let (_, _, y0s) = lin.stability();
    let th0 = y0s[iy::THETA];
    let (st, ct) = th0.sin_cos();
    #[rustfmt::skip]
    let lon_a = DMatrix::from_row_slice(4, 4, &[
        xu,            xw,            0.0,           -G0 * ct,
        zu,            zw,            u0,            -G0 * st,
        mu + mwd * zu, mw + mwd * zw, mq + mwd * u0, 0.0,
        0.0,           0.0,           1.0,           0.0,
    ]);
    let lon_b = DMatrix::from_row_slice(4, 1, &[xde, zde, mde + mwd * zde, 0.0]);
    #[rustfmt::skip]
    let lat_a = DMatrix::from_row_slice(5, 5, &[
        yb / u0, yp / u0, -(1.0 - yr / u0), G0 * ct / u0, 0.0,
        lb,      lp,      lr,               0.0,          0.0,
        nb,      np,      nr,               0.0,          0.0,
        0.0,     1.0,     st / ct,          0.0,          0.0,
        0.0,     0.0,     1.0 / ct,         0.0,          0.0,
    ]);
    #[rustfmt::skip]
    let lat_b = DMatrix::from_row_slice(5, 2, &[
        yda / u0, ydr / u0,
        lda,      ldr,
        nda,      ndr,
        0.0,      0.0,
        0.0,      0.0,
    ]);
    Textbook {
        derivatives: vec![
            ("Xu", xu),
            ("Xw", xw),
            ("Zu", zu),
            ("Zw", zw),
            ("Mu", mu + mwd * zu),
            ("Mw", mw + mwd * zw),
            ("Mq", mq + mwd * u0),
            ("X_de_sym", xde),
            ("Z_de_sym", zde),
            ("M_de_sym", mde + mwd * zde),
            ("Y_beta", yb),
            ("Y_p", yp),
            ("Y_r", yr),
            ("L_beta", lb),
            ("L_p", lp),
            ("L_r", lr),
            ("N_beta", nb),
            ("N_p", np),
            ("N_r", nr),
            ("Y_de_asy", yda),
            ("Y_dr", ydr),
            ("L_de_asy", lda),
            ("L_dr", ldr),
            ("N_de_asy", nda),
            ("N_dr", ndr),
        ],
        lon: Model {
            states: names(&["u", "w", "q", "theta"]),
            inputs: names(&["de_sym"]),
            a: lon_a,
            b: lon_b,
        },
        lat: Model {
            states: names(&["beta", "p", "r", "phi", "psi"]),
            inputs: names(&["de_asy", "dr"]),
            a: lat_a,
            b: lat_b,
        },
    }
}

/// Derivatives read from the decoupled stability-axis models (see the module docs); `u0` is the
/// trim airspeed V0 (m/s) that scales the Y derivatives.
pub fn from_models(lon: &Model, lat: &Model, u0: f64) -> Vec<(&'static str, f64)> {
    let (a, b) = (&lon.a, &lon.b);
    let (l, lb) = (&lat.a, &lat.b);
    vec![
        ("Xu", a[(0, 0)]),
        ("Xw", a[(0, 1)]),
        ("Zu", a[(1, 0)]),
        ("Zw", a[(1, 1)]),
        ("Mu", a[(2, 0)]),
        ("Mw", a[(2, 1)]),
        ("Mq", a[(2, 2)]),
        ("X_de_sym", b[(0, 0)]),
        ("Z_de_sym", b[(1, 0)]),
        ("M_de_sym", b[(2, 0)]),
        ("Y_beta", u0 * l[(0, 0)]),
        ("Y_p", u0 * l[(0, 1)]),
        ("Y_r", u0 * (l[(0, 2)] + 1.0)),
        ("L_beta", l[(1, 0)]),
        ("L_p", l[(1, 1)]),
        ("L_r", l[(1, 2)]),
        ("N_beta", l[(2, 0)]),
        ("N_p", l[(2, 1)]),
        ("N_r", l[(2, 2)]),
        ("Y_de_asy", u0 * lb[(0, 0)]),
        ("Y_dr", u0 * lb[(0, 1)]),
        ("L_de_asy", lb[(1, 0)]),
        ("L_dr", lb[(1, 1)]),
        ("N_de_asy", lb[(2, 0)]),
        ("N_dr", lb[(2, 1)]),
    ]
}

/// Every dimensional derivative both ways: read from the stability-axis decoupled models and
/// from the textbook formulas, in the order of [`from_models`].
pub fn derivatives(plant: &Plant, lin: &Linear) -> Vec<Derivative> {
    let lon = longitudinal(lin, Axes::Stability);
    let lat = lateral(lin, Axes::Stability);
    let jac = from_models(&lon, &lat, lin.v0());
    let tb = textbook(plant, lin);
    jac.into_iter()
        .zip(tb.derivatives)
        .map(|((name, j), (_, t))| Derivative {
            name,
            jacobian: j,
            textbook: t,
        })
        .collect()
}
