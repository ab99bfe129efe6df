//! The report's sections, each made from mavid's own results: the wind-tunnel fits, the
//! source comparison, the mass properties, trim and modes, a replay of a flight log through the
//! model, identification results (given as plain data, [`IdentResults`]), the closed-loop
//! mission track ([`FlightTrack`]), the discrepancy workflow ([`Discrepancy`]) and frequency
//! responses beside the model's ([`crate::freq::Comparison`]).

use super::plots::{self, FitGroup, Phasors, Pole, Trace};
use super::table::Table;
use super::{Figure, ReportError};
use crate::build::{self, Characterization, SourceSpec};
use crate::controls::ControlSchedule;
use crate::dynamics::simulate::{simulate, InitialCondition, SimConfig};
use crate::fit::{self, CoefFit, SweepData};
use crate::format::g6;
use crate::ingest::FlightLog;
use crate::linear::modes::Analysis;
use crate::model::{Aircraft, Coef, Regressor};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

fn err(what: &str, e: impl std::fmt::Display) -> ReportError {
    ReportError::Input(format!("{what}: {e}"))
}

/// A value with its sigma: "5.0342 ± 0.0312", or the value alone.
pub fn with_sigma(v: f64, s: Option<f64>) -> String {
    match s {
        Some(s) if s.is_finite() && s > 0.0 => format!("{} ± {}", g6(v), sig2(s)),
        _ => g6(v),
    }
}

/// Two significant digits (for sigmas).
fn sig2(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        format!("{v:.1e}")
    } else {
        format!("{v:.*}", (1 - mag).max(0) as usize)
    }
}

/// Readable term names: "alpha^2" -> "α²", "de_sym" -> "δe_sym".
pub fn pretty_term(t: &str) -> String {
    t.replace("alpha_dot_hat", "α̇_hat")
        .replace("alpha", "α")
        .replace("beta", "β")
        .replace("de_sym", "δe_sym")
        .replace("de_asy", "δe_asy")
        .replace("dr", "δr")
        .replace("^2", "²")
        .replace("^3", "³")
        .replace("^4", "⁴")
}

// ---------------------------------------------------------------- wind tunnel

/// A fit's value at a point's conditions (alpha, beta, de_sym, de_asy, dr in rad; V in m/s).
pub fn fit_value(f: &CoefFit, cond: &[f64; 6]) -> f64 {
    let mut x = [0.0; Regressor::COUNT];
    x[Regressor::Alpha.index()] = cond[0];
    x[Regressor::Beta.index()] = cond[1];
    x[Regressor::DeSym.index()] = cond[2];
    x[Regressor::DeAsy.index()] = cond[3];
    x[Regressor::Dr.index()] = cond[4];
    f.terms
        .iter()
        .map(|t| match &t.term {
            Some(m) => t.value * m.eval(&x),
            None => t.value * cond[5],
        })
        .sum()
}

/// The fitted equation with sigmas: "CL = −0.151 (±0.0041) + 5.03 (±0.031) α + ...".
pub fn equation(f: &CoefFit) -> String {
    let mut s = format!("{} =", f.coef);
    for (i, t) in f.terms.iter().enumerate() {
        let sign = if t.value < 0.0 {
            "−"
        } else if i == 0 {
            ""
        } else {
            "+"
        };
        let term = if t.name == "1" {
            String::new()
        } else {
            format!(" {}", pretty_term(&t.name))
        };
        s.push_str(&format!(
            " {sign}{} (±{}){term}",
            g6(t.value.abs()),
            sig2(t.sigma)
        ));
    }
    s
}

/// Data, fit and residuals of one coefficient against alpha, one curve per elevator setting
/// (points with beta = de_asy = dr = 0). None when alpha does not vary in those points.
pub fn tunnel_figure(
    source: &str,
    data: &SweepData,
    f: &CoefFit,
) -> Result<Option<Figure>, ReportError> {
    let k = f.coef.index();
    let sym: Vec<&fit::sweep::Point> = data
        .points
        .iter()
        .filter(|p| {
            p.coef[k].is_finite() && p.cond[1] == 0.0 && p.cond[3] == 0.0 && p.cond[4] == 0.0
        })
        .collect();
    let mut settings: Vec<f64> = sym.iter().map(|p| p.cond[2]).collect();
    settings.sort_by(f64::total_cmp);
    settings.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let alphas = |ps: &[&fit::sweep::Point]| {
        let mut a: Vec<f64> = ps.iter().map(|p| p.cond[0]).collect();
        a.sort_by(f64::total_cmp);
        a.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        a
    };
    if alphas(&sym).len() < 3 {
        return Ok(None);
    }
    let mut groups = Vec::new();
    for de in &settings {
        let pts: Vec<&fit::sweep::Point> = sym
            .iter()
            .copied()
            .filter(|p| (p.cond[2] - de).abs() < 1e-9)
            .collect();
        let a = alphas(&pts);
        if a.len() < 3 {
            continue;
        }
        let (a0, a1) = (a[0], a[a.len() - 1]);
        let v_mean = pts.iter().map(|p| p.cond[5]).sum::<f64>() / pts.len() as f64;
        let curve = (0..=120)
            .map(|i| {
                let al = a0 + (a1 - a0) * i as f64 / 120.0;
                let c = [al, 0.0, *de, 0.0, 0.0, v_mean];
                (al.to_degrees(), fit_value(f, &c))
            })
            .collect();
        groups.push(FitGroup {
            label: format!("δe_sym = {} deg", (de.to_degrees() * 100.0).round() / 100.0),
            points: pts
                .iter()
                .map(|p| (p.cond[0].to_degrees(), p.coef[k]))
                .collect(),
            curve,
            residuals: pts
                .iter()
                .map(|p| (p.cond[0].to_degrees(), p.coef[k] - fit_value(f, &p.cond)))
                .collect(),
        });
    }
    if groups.is_empty() {
        return Ok(None);
    }
    let what = match f.coef {
        Coef::CL => "lift coefficient CL",
        Coef::CD => "drag coefficient CD",
        Coef::Cm => "pitching-moment coefficient Cm",
        Coef::CY => "side-force coefficient CY",
        Coef::Cl => "rolling-moment coefficient Cl",
        Coef::Cn => "yawing-moment coefficient Cn",
    };
    let title = format!(
        "Wind tunnel ({source}): {} vs angle of attack, fit and residuals",
        f.coef
    );
    let subtitle = format!(
        "{}   [angles in rad]   R² = {:.4}, RMS = {}, n = {}",
        equation(f),
        f.r2,
        g6(f.rms),
        f.n
    );
    let name = format!("{}_{}", source, f.coef.name().to_lowercase());
    let name = if f.coef == Coef::Cl {
        format!("{name}_roll")
    } else {
        name
    };
    plots::fit_figure(
        &name,
        &title,
        &format!("{what} (–)"),
        &subtitle,
        &groups,
        f.rms,
    )
    .map(Some)
}

/// Fit statistics of every coefficient of a sweeps source, with its anomalies.
pub fn fit_table(source: &str, fits: &[CoefFit]) -> Table {
    let mut rows = Vec::new();
    let mut notes = vec!["Terms per radian (V terms per m/s); ± one standard error.".to_string()];
    for f in fits {
        for (i, t) in f.terms.iter().enumerate() {
            rows.push(vec![
                if i == 0 {
                    f.coef.to_string()
                } else {
                    String::new()
                },
                pretty_term(&t.name),
                with_sigma(t.value, Some(t.sigma)),
                format!("{:.1}", t.t),
                if i == 0 {
                    format!("{:.4}", f.r2)
                } else {
                    String::new()
                },
                if i == 0 { g6(f.rms) } else { String::new() },
                if i == 0 {
                    f.n.to_string()
                } else {
                    String::new()
                },
            ]);
        }
        for a in &f.anomalies {
            notes.push(format!("{} anomaly: {a}", f.coef));
        }
    }
    Table {
        title: format!("Wind-tunnel fits ({source}): terms with standard errors"),
        header: ["coefficient", "term", "value ± σ", "t", "R²", "RMS", "n"]
            .map(String::from)
            .to_vec(),
        rows,
        notes,
    }
}

// ---------------------------------------------------------------- sources, mass

/// Table 5-4's analogue: every source's value of every derivative, the one used marked.
pub fn sources_table(l: &Characterization) -> Table {
    let rows = build::side_by_side(l);
    let names: Vec<String> = l.aero.iter().map(|s| s.name.clone()).collect();
    let mut header = vec!["coefficient".to_string(), "term".to_string()];
    header.extend(names.iter().cloned());
    header.push("used".into());
    header.push("flag".into());
    let body = rows
        .iter()
        .map(|r| {
            let mut v = vec![r.coef.to_string(), pretty_term(&r.term.to_string())];
            for n in &names {
                v.push(
                    r.offers
                        .iter()
                        .find(|(m, _)| m == n)
                        .map_or("–".into(), |(_, o)| with_sigma(o.value, o.sigma)),
                );
            }
            v.push(match (&r.chosen, r.in_model) {
                (Some(c), _) => c.clone(),
                (None, true) => "none".into(),
                (None, false) => "not in model".into(),
            });
            v.push(if r.disagree.is_empty() {
                String::new()
            } else {
                let k = r.disagree.iter().map(|d| d.2).fold(0.0, f64::max);
                format!("disagree {k:.1}σ")
            });
            v
        })
        .collect();
    let mut notes = vec![format!(
        "Per radian, mavid body axes. \"used\" is the source `mavid build` takes ([choose] of {}). \"disagree\": two sources differ by more than 2 combined σ (a value without σ counts ±{:.0}%).",
        l.manifest.path.display(),
        100.0 * l.manifest.relative_uncertainty
    )];
    for s in &l.aero {
        for a in &s.anomalies {
            notes.push(format!("{}: {a}", s.name));
        }
    }
    Table {
        title: format!(
            "{}: aerodynamic derivatives by source (Table 5-4)",
            l.manifest.name
        ),
        header,
        rows: body,
        notes,
    }
}

/// Table 5-1's analogue: the component masses of the manifest's first `components` source.
pub fn components_table(l: &Characterization) -> Result<Option<Table>, ReportError> {
    let m = &l.manifest;
    let Some((name, file)) = m.sources.iter().find_map(|s| match &s.spec {
        SourceSpec::Components(f) => Some((s.name.as_str(), f.file.as_str())),
        _ => None,
    }) else {
        return Ok(None);
    };
    let p = m.resolve(file);
    let items = read_component_masses(&p)?;
    let total: f64 = items.iter().map(|x| x.1).sum();
    let mut rows: Vec<Vec<String>> = items
        .iter()
        .map(|(n, m)| {
            vec![
                n.clone(),
                format!("{:.1}", m * 1e3),
                format!("{:.1}", 100.0 * m / total),
            ]
        })
        .collect();
    rows.push(vec![
        "total".into(),
        format!("{:.1}", total * 1e3),
        "100.0".into(),
    ]);
    Ok(Some(Table {
        title: format!("{}: component masses (Table 5-1)", l.manifest.name),
        header: ["component", "mass (g)", "share (%)"]
            .map(String::from)
            .to_vec(),
        rows,
        notes: vec![format!(
            "Source \"{name}\": {}. The aircraft file's mass is {} kg ({}).",
            p.display(),
            g6(l.mass_value.0),
            l.mass_value.1
        )],
    }))
}

/// (name, mass kg) of a component table: `name` and `mass` (kg), `mass_g` or `mass_lb`.
pub fn read_component_masses(path: &Path) -> Result<Vec<(String, f64)>, ReportError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| err(&file, e))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| err(&file, "empty component table"))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let ni = cols
        .iter()
        .position(|c| *c == "name")
        .ok_or_else(|| err(&file, "no name column"))?;
    let (mi, scale) = [("mass", 1.0), ("mass_g", 1e-3), ("mass_lb", 0.453_592_37)]
        .iter()
        .find_map(|(c, s)| cols.iter().position(|x| x == c).map(|i| (i, *s)))
        .ok_or_else(|| err(&file, "no mass, mass_g or mass_lb column"))?;
    let mut out = Vec::new();
    for (i, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let m: f64 = f
            .get(mi)
            .and_then(|v| v.parse().ok())
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| err(&file, format!("line {}: mass is not a number", i + 1)))?;
        out.push((f.get(ni).unwrap_or(&"").to_string(), m * scale));
    }
    Ok(out)
}

/// Table 5-2's analogue: the inertia source as its file gives it and in mavid's body axes.
pub fn inertia_table(l: &Characterization) -> Option<Table> {
    let (md, src) = (&l.inertia.0, &l.inertia.1);
    let j = md.tensor?;
    let b = md.to_body()?;
    // The file's products as integrals (Ixy = +∫xy dm), like the thesis' Table 5-2.
    let file = [
        j[(0, 0)],
        j[(1, 1)],
        j[(2, 2)],
        -j[(0, 1)],
        -j[(0, 2)],
        -j[(1, 2)],
    ];
    let body = [b.ixx, b.iyy, b.izz, b.ixy, b.ixz, b.iyz];
    let names = ["Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"];
    let rows = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            vec![
                n.to_string(),
                format!("{:.4e}", file[i]),
                format!("{:.4e}", body[i]),
            ]
        })
        .chain([vec![
            "mass (kg)".into(),
            format!("{:.4}", md.mass),
            format!("{:.4}", l.mass_value.0),
        ]])
        .collect();
    let mut notes = vec![format!(
        "kg m²; products as integrals (Ixy = +∫ x y dm). Source \"{src}\": {}. Body axes: x forward, y right, z down (conventions.md); the aircraft's mass: {}.",
        md.file, l.mass_value.1
    )];
    notes.extend(md.notes.iter().cloned());
    Some(Table {
        title: format!(
            "{}: mass and inertia about the CG (Table 5-2)",
            l.manifest.name
        ),
        header: vec![
            "quantity".into(),
            format!("{src} file (its frame)"),
            "mavid body axes".into(),
        ],
        rows,
        notes,
    })
}

// ---------------------------------------------------------------- trim, modes

/// Table 5-6's analogue: the trim.
pub fn trim_table(name: &str, r: &crate::linear::Report) -> Table {
    let t = &r.trim;
    let deg = |v: f64| format!("{:.4}", v.to_degrees());
    let rows = vec![
        vec![
            "airspeed V".into(),
            format!("{:.3}", t.condition.speed),
            "m/s".into(),
        ],
        vec![
            "altitude h".into(),
            format!("{:.1}", t.condition.altitude),
            "m".into(),
        ],
        vec![
            "flight-path angle γ".into(),
            deg(t.condition.gamma),
            "deg".into(),
        ],
        vec!["angle of attack α".into(), deg(t.alpha), "deg".into()],
        vec!["pitch angle θ".into(), deg(t.theta), "deg".into()],
        vec!["sideslip β".into(), deg(t.beta), "deg".into()],
        vec!["bank φ".into(), deg(t.phi), "deg".into()],
        vec!["elevator δe_sym".into(), deg(t.de_sym), "deg".into()],
        vec!["aileron δe_asy".into(), deg(t.de_asy), "deg".into()],
        vec!["rudder δr".into(), deg(t.dr), "deg".into()],
        vec!["throttle".into(), format!("{:.4}", t.thr), "0..1".into()],
    ];
    Table {
        title: format!("{name}: trim (Table 5-6)"),
        header: ["quantity", "value", "unit"].map(String::from).to_vec(),
        rows,
        notes: vec![format!(
            "Steady straight flight on the nonlinear plant; residual {:.1e} after {} iterations.",
            t.residual, t.iterations
        )],
    }
}

/// Table 5-9's analogue: modes of the decoupled models.
pub fn modes_table(name: &str, r: &crate::linear::Report) -> Table {
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.3}"));
    let mut rows = Vec::new();
    for (model, an) in [
        ("longitudinal", &r.lon_modes),
        ("lateral-directional", &r.lat_modes),
    ] {
        for m in &an.modes {
            let ev = if m.eigenvalue[1] != 0.0 {
                format!("{:.4} ± {:.4}i", m.eigenvalue[0], m.eigenvalue[1].abs())
            } else {
                format!("{:.4}", m.eigenvalue[0])
            };
            rows.push(vec![
                m.name.clone(),
                model.to_string(),
                ev,
                format!("{:.4}", m.wn),
                format!("{:.4}", m.zeta),
                opt(m.period),
                opt(m.time_to_half),
                opt(m.time_to_double),
            ]);
        }
    }
    Table {
        title: format!("{name}: modes at trim (Table 5-9)"),
        header: [
            "mode",
            "model",
            "eigenvalue λ (1/s)",
            "ωn (rad/s)",
            "ζ",
            "period (s)",
            "t_half (s)",
            "t_double (s)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        notes: vec![format!(
            "Decoupled models ({} axes) from the 12-state Jacobian at the trim above.",
            r.axes.name()
        )],
    }
}

fn poles(an: &Analysis) -> Vec<Pole> {
    an.modes
        .iter()
        .map(|m| Pole {
            mode: m.name.clone(),
            re: m.eigenvalue[0],
            im: m.eigenvalue[1],
        })
        .collect()
}

/// The s-plane plot of the decoupled models' modes.
pub fn s_plane(name: &str, r: &crate::linear::Report) -> Result<Figure, ReportError> {
    let mut p = poles(&r.lon_modes);
    p.extend(poles(&r.lat_modes));
    plots::s_plane(
        "s_plane",
        &format!("{name}: eigenvalues in the s-plane"),
        &p,
    )
}

/// Mode-shape phasors of every oscillatory mode of the decoupled models.
pub fn mode_shapes(name: &str, r: &crate::linear::Report) -> Result<Option<Figure>, ReportError> {
    let mut shapes = Vec::new();
    for an in [&r.lon_modes, &r.lat_modes] {
        for m in an.modes.iter().filter(|m| m.oscillatory) {
            shapes.push(Phasors {
                mode: m.name.clone(),
                caption: format!("ωn = {:.2} rad/s, ζ = {:.3}", m.wn, m.zeta),
                components: m
                    .eigenvector
                    .iter()
                    .map(|c| (c.state.clone(), c.magnitude, c.phase_deg))
                    .collect(),
            });
        }
    }
    if shapes.is_empty() {
        return Ok(None);
    }
    let nd = r
        .lon_modes
        .modes
        .iter()
        .chain(&r.lat_modes.modes)
        .all(|m| m.nondimensional);
    let title = format!(
        "{name}: mode shapes ({} states, largest = 1)",
        if nd { "non-dimensional" } else { "SI" }
    );
    plots::phasors("mode_shapes", &title, &shapes).map(Some)
}

// ---------------------------------------------------------------- time histories

/// Replays a flight log's surface positions through the model from the log's first state and
/// plots model against log. `duration` limits the replay (s).
pub fn replay(
    aircraft: &Aircraft,
    log_path: &Path,
    duration: Option<f64>,
) -> Result<Figure, ReportError> {
    replay_models(
        &[("model (open-loop replay)".to_string(), aircraft)],
        log_path,
        duration,
    )
}

/// [`replay`] for several models at once (e.g. the prior and the identified model), each a
/// labelled series against the log.
pub fn replay_models(
    models: &[(String, &Aircraft)],
    log_path: &Path,
    duration: Option<f64>,
) -> Result<Figure, ReportError> {
    let shown = log_path.display().to_string();
    let log = FlightLog::read(log_path).map_err(|e| err(&shown, e))?;
    if log.is_empty() {
        return Err(err(&shown, "the log has no rows"));
    }
    let inputs = ControlSchedule::from_table(&log.table).map_err(|e| err(&shown, e))?;
    let init = InitialCondition::from_log(&log, 0, 100.0);
    let (t0, t1) = inputs.span();
    let span = t1 - t0;
    let dur = duration.map_or(span, |d| d.min(span));
    let rho_std = crate::environment::atmosphere::Atmosphere::Standard1976;
    let cfg = SimConfig {
        dt: 0.001,
        rate: 100.0,
        duration: dur,
        atmosphere: rho_std,
        wind_ned: Vector3::zeros(),
        // Logged de_l, de_r, dr, thr are surface positions (conventions.md).
        bypass_actuators: true,
    };
    let mut results = Vec::with_capacity(models.len());
    for (label, aircraft) in models {
        let mut sched = inputs.clone();
        let res = simulate(aircraft, &init, &mut sched, &cfg).map_err(|e| err("simulate", e))?;
        results.push((label.clone(), res));
    }
    let t = log.t();
    let n_log = t.iter().take_while(|&&x| x - t[0] <= dur + 1e-9).count();
    let log_series = |col: &str, k: f64| -> Vec<(f64, f64)> {
        let v = log.col(col);
        plots::thin((0..n_log).map(|i| (t[i] - t[0], v[i] * k)).collect(), 2500)
    };
    let d = crate::DEG_PER_RAD;
    let sim = |f: &dyn Fn(&crate::dynamics::simulate::Sample) -> f64| -> Vec<Vec<(f64, f64)>> {
        results
            .iter()
            .map(|(_, res)| plots::thin(res.samples.iter().map(|s| (s.t, f(s))).collect(), 2500))
            .collect()
    };
    let traces = vec![
        ("airspeed V (m/s)", log_series("V", 1.0), sim(&|s| s.v)),
        (
            "angle of attack α (deg)",
            log_series("alpha", d),
            sim(&|s| s.alpha * d),
        ),
        (
            "pitch angle θ (deg)",
            log_series("theta", d),
            sim(&|s| s.theta * d),
        ),
        (
            "pitch rate q (deg/s)",
            log_series("q", d),
            sim(&|s| s.q * d),
        ),
        (
            "sideslip β (deg)",
            log_series("beta", d),
            sim(&|s| s.beta * d),
        ),
        (
            "bank angle φ (deg)",
            log_series("phi", d),
            sim(&|s| s.phi * d),
        ),
        ("roll rate p (deg/s)", log_series("p", d), sim(&|s| s.p * d)),
        ("yaw rate r (deg/s)", log_series("r", d), sim(&|s| s.r * d)),
    ]
    .into_iter()
    .map(|(desc, l, m)| Trace {
        y_desc: desc.to_string(),
        series: std::iter::once(("flight log".to_string(), l))
            .chain(results.iter().map(|r| r.0.clone()).zip(m))
            .collect(),
    })
    .collect::<Vec<_>>();
    let file = log_path
        .file_name()
        .map_or(shown.clone(), |f| f.to_string_lossy().to_string());
    plots::time_histories(
        "time_histories",
        &format!("Time histories: model vs flight log {file} (first {dur:.0} s)"),
        &traces,
    )
}

// ---------------------------------------------------------------- identification

/// Identification results as plain data (what the report shows of `mavid identify`, whatever
/// its internal API): one row per estimated term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentResults {
    /// "output error", "equation error", ...
    pub method: String,
    /// The flight log(s) identified from.
    pub data: String,
    /// One row per estimated term.
    pub rows: Vec<IdentRow>,
    /// Lines printed under the table (how the inputs were reconstructed, output-error
    /// iterations); none when absent.
    #[serde(default)]
    pub notes: Vec<String>,
    /// Terms the logs cannot identify, kept at the prior model's value; none when absent.
    #[serde(default)]
    pub held: Vec<HeldTerm>,
}

/// A term the identification kept at the prior model's value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldTerm {
    /// Coefficient name ("CL".."Cn").
    pub coef: String,
    /// The term as the aircraft file writes it.
    pub term: String,
    /// The value it keeps.
    pub value: f64,
    /// Why the logs cannot identify it.
    pub reason: String,
}

/// One identified term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentRow {
    /// Coefficient name ("CL".."Cn").
    pub coef: String,
    /// The term as the aircraft file writes it ("alpha*de_sym").
    pub term: String,
    /// Identified value.
    pub value: f64,
    /// 1-sigma uncertainty of the identified value, when the method gives one.
    pub sigma: Option<f64>,
    /// The prior model's value, if any.
    #[serde(default)]
    pub prior: Option<f64>,
    /// Where the identified value comes from (the term's `source` in the new revision).
    #[serde(default)]
    pub source: Option<String>,
}

/// The identification-results table: prior and identified value of each term, its sigma, how
/// far the estimate moved from the prior in sigmas, and its source.
pub fn ident_table(r: &IdentResults) -> Table {
    let rows = r
        .rows
        .iter()
        .map(|x| {
            let rel = match x.sigma {
                Some(s) if x.value != 0.0 => format!("{:.1}", 100.0 * s / x.value.abs()),
                _ => "–".into(),
            };
            let moved = match (x.prior, x.sigma) {
                (Some(p), Some(s)) if s > 0.0 && s.is_finite() => {
                    format!("{:+.1}", (x.value - p) / s)
                }
                _ => "–".into(),
            };
            vec![
                x.coef.clone(),
                pretty_term(&x.term),
                x.prior.map_or("–".into(), g6),
                with_sigma(x.value, x.sigma),
                rel,
                moved,
                x.source.clone().unwrap_or_else(|| "–".into()),
            ]
        })
        .collect();
    let mut notes = vec![format!(
        "Method: {}. Data: {}. ± one standard error. \"moved\": (identified − prior) / σ.",
        r.method, r.data
    )];
    notes.extend(r.notes.iter().cloned());
    notes.extend(r.held.iter().map(|h| {
        format!(
            "{} {} kept at the prior's {} (not identifiable from the data: {}).",
            h.coef,
            h.term,
            crate::format::g6(h.value),
            h.reason
        )
    }));
    Table {
        title: format!("Identification results ({})", r.method),
        header: [
            "coefficient",
            "term",
            "prior",
            "identified ± σ",
            "σ (%)",
            "moved (σ)",
            "source",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        notes,
    }
}

// ---------------------------------------------------------------- closed loop

/// A closed-loop flight as the report shows it (plain data: `mavid fly`'s result).
#[derive(Debug, Clone)]
pub struct FlightTrack {
    /// Mission file name.
    pub mission: String,
    /// Aircraft flown (name and revision).
    pub aircraft: String,
    /// Start position (north, east) (m).
    pub start: (f64, f64),
    /// The mission's waypoints with their capture circles.
    pub waypoints: Vec<plots::WaypointMark>,
    /// (t, north, east, h, target altitude) (s, m).
    pub track: Vec<(f64, f64, f64, f64, f64)>,
    /// One line: laps, altitude error, miss distances.
    pub summary: String,
}

impl FlightTrack {
    /// From a mission and the result of flying it (with a recorded track).
    pub fn of(
        mission_name: &str,
        aircraft: &str,
        m: &crate::closed_loop::mission::Mission,
        r: &crate::closed_loop::FlightResult,
    ) -> FlightTrack {
        let mut miss = r.miss_distances.clone();
        miss.sort_by(f64::total_cmp);
        let med = miss.get(miss.len() / 2).copied().unwrap_or(f64::NAN);
        let max = miss.last().copied().unwrap_or(f64::NAN);
        FlightTrack {
            mission: mission_name.to_string(),
            aircraft: aircraft.to_string(),
            start: (m.start.north, m.start.east),
            waypoints: m
                .waypoints
                .iter()
                .map(|w| plots::WaypointMark {
                    north: w.north,
                    east: w.east,
                    altitude: w.altitude,
                    radius: w.radius,
                })
                .collect(),
            track: r
                .track
                .iter()
                .map(|s| (s.t, s.n, s.e, s.h, m.waypoints[s.waypoint].altitude))
                .collect(),
            summary: format!(
                "{} of {} laps{}, max altitude error {:.1} m, miss distance median {:.1} m, max {:.1} m, {:.0} s",
                r.laps_completed,
                m.laps,
                if r.crashed { ", crashed" } else { "" },
                r.max_altitude_error,
                med,
                max,
                r.flight_time
            ),
        }
    }
}

/// Figure 1-8's analogue: the flown track over the waypoints, and altitude against time.
pub fn flight_track(f: &FlightTrack, index: usize) -> Result<Figure, ReportError> {
    let name = if index == 0 {
        "mission_track".to_string()
    } else {
        format!("mission_track_{}", index + 1)
    };
    plots::mission_track(
        &name,
        &format!("Closed-loop mission track: {} ({})", f.mission, f.aircraft),
        &f.summary,
        &f.waypoints,
        f.start,
        &f.track,
    )
}

// ---------------------------------------------------------------- discrepancy workflow

/// One channel of a validation: the log and the model before and after the discrepancy
/// workflow, on one time base.
#[derive(Debug, Clone)]
pub struct ChannelHistory {
    /// Axis text with unit: "q (deg/s)".
    pub y_desc: String,
    /// Time base (s).
    pub t: Vec<f64>,
    /// The log's values, in the unit of `y_desc`.
    pub measured: Vec<f64>,
    /// The model's values before the workflow, same unit.
    pub before: Vec<f64>,
    /// The model's values after the workflow (effects added), same unit.
    pub after: Vec<f64>,
}

/// A physical effect the discrepancy workflow named (a term added to the model).
#[derive(Debug, Clone)]
pub struct EffectRow {
    /// The effect's name in discover's library.
    pub effect: String,
    /// Coefficient the term was added to ("CL".."Cn").
    pub coef: String,
    /// The term added, as the aircraft file writes it.
    pub term: String,
    /// Estimated value of the term.
    pub value: f64,
    /// 1-sigma uncertainty of the value.
    pub sigma: Option<f64>,
    /// The validation gap (e.g. Theil's U) before and after adding the effect.
    pub gap_before: f64,
    /// The validation gap after adding the effect (the pipeline gives every row the gaps of
    /// the whole workflow, all effects added).
    pub gap_after: f64,
}

/// What the discrepancy section is made from: `validate` before and after, and `discover`'s
/// effects, as plain data (the integrator maps `crate::validate::ValidateReport` and
/// `crate::discover`'s result into it).
#[derive(Debug, Clone)]
pub struct Discrepancy {
    /// The flight log(s) validated on, for the captions.
    pub log: String,
    /// Overall Theil inequality coefficient of the model before the workflow (0 = perfect).
    pub theil_before: f64,
    /// Overall Theil inequality coefficient after the effects were added.
    pub theil_after: f64,
    /// Channels to draw, one panel each.
    pub channels: Vec<ChannelHistory>,
    /// The effects named, one table row each.
    pub effects: Vec<EffectRow>,
}

/// The discrepancy workflow's pages: validation time histories before/after, and the effects
/// table.
pub fn discrepancy(d: &Discrepancy) -> Result<Vec<Figure>, ReportError> {
    let traces: Vec<Trace> = d
        .channels
        .iter()
        .map(|c| {
            let z =
                |v: &[f64]| plots::thin(c.t.iter().copied().zip(v.iter().copied()).collect(), 2500);
            Trace {
                y_desc: c.y_desc.clone(),
                series: vec![
                    ("flight log".into(), z(&c.measured)),
                    ("model before".into(), z(&c.before)),
                    ("model after".into(), z(&c.after)),
                ],
            }
        })
        .collect();
    let fig = plots::time_histories(
        "discrepancy_validation",
        &format!(
            "Discrepancy workflow: validation on {} before and after (Theil U {:.3} → {:.3})",
            d.log, d.theil_before, d.theil_after
        ),
        &traces,
    )?;
    let table = Table {
        title: "Discrepancy workflow: effects named".into(),
        header: [
            "effect",
            "coefficient",
            "term",
            "value ± σ",
            "gap before",
            "gap after",
        ]
        .map(String::from)
        .to_vec(),
        rows: d
            .effects
            .iter()
            .map(|e| {
                vec![
                    e.effect.clone(),
                    e.coef.clone(),
                    pretty_term(&e.term),
                    with_sigma(e.value, e.sigma),
                    format!("{:.3}", e.gap_before),
                    format!("{:.3}", e.gap_after),
                ]
            })
            .collect(),
        notes: vec!["Gap: the validation's Theil inequality coefficient (0 = perfect).".into()],
    };
    Ok(vec![fig, table.figure("table_discrepancy_effects")])
}

/// The frequency-response pages: one Bode plot with coherence per response (the measured
/// points, the model's line) and a table of how far apart they are where the measurement is
/// coherent.
pub fn frequency(list: &[crate::freq::Comparison], log: &str) -> Result<Vec<Figure>, ReportError> {
    let mut figures = Vec::new();
    let mut rows = Vec::new();
    for c in list {
        let measured: Vec<plots::BodePoint> = c
            .points
            .iter()
            .map(|p| (p.f_hz, p.magnitude_db, p.phase_deg, p.coherence))
            .collect();
        let model: Vec<plots::BodePoint> = c
            .model
            .iter()
            .map(|p| (p.f_hz, p.magnitude_db, p.phase_deg, f64::NAN))
            .collect();
        let name = format!("freqresp_{}_{}", c.output, c.input);
        let title = format!(
            "Frequency response {} / {} from {log} (conditioned on {})",
            c.output,
            c.input,
            c.others.join(", ")
        );
        figures.push(plots::bode(
            &name,
            &title,
            &[("measured", measured), ("linear model", model)],
        )?);
        let a = &c.agreement;
        rows.push(vec![
            format!("{} / {}", c.output, c.input),
            format!("{}-{}", g6(c.band_hz[0]), g6(c.band_hz[1])),
            format!("{} of {}", a.coherent_points, c.points.len()),
            format!("{:.2}", a.worst_magnitude_db),
            format!("{:.1}", a.worst_phase_deg),
            format!(
                "{:.2} m/s, {:.0} m, {}",
                c.trim.speed, c.trim.altitude, c.trim.between_samples
            ),
        ]);
    }
    let table = Table {
        title: format!("Frequency responses from {log} against the linear model"),
        header: [
            "response",
            "band (Hz)",
            "points with coherence >= 0.8",
            "worst |dB|",
            "worst |deg|",
            "model trim, input between samples",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        notes: vec![
            "Measured: spectra averaged over overlapping windows (a composite of five lengths), each response conditioned on the other surface inputs; coherence is the partial coherence.".into(),
            "Model: the 12-state linear model at trim in level flight at the record's mean airspeed and altitude, its input taken between samples as the log holds it.".into(),
        ],
    };
    figures.push(table.figure("table_frequency"));
    Ok(figures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_terms_are_named_under_the_identification_table() {
        let r = IdentResults {
            method: "equation error".into(),
            data: "flight.csv".into(),
            rows: Vec::new(),
            notes: Vec::new(),
            held: vec![HeldTerm {
                coef: "CY".into(),
                term: "de_asy".into(),
                value: 0.1556,
                reason: "its regressor is zero throughout the data".into(),
            }],
        };
        let t = ident_table(&r);
        assert_eq!(
            t.notes.last().unwrap(),
            "CY de_asy kept at the prior's 0.155600 (not identifiable from the data: its \
             regressor is zero throughout the data)."
        );
        // identify.json written before the field existed still reads.
        let old = r#"{"method": "ee", "data": "f.csv", "rows": []}"#;
        assert!(serde_json::from_str::<IdentResults>(old)
            .unwrap()
            .held
            .is_empty());
    }
}
