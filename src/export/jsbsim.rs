//! The aircraft as a JSBSim 1.3 flight-dynamics model (FDM XML), docs/export.md.
//!
//! What the XML holds, and in which frames and units:
//! - `<metrics>`: S, b, c in SI with JSBSim unit attributes; the aerodynamic reference point,
//!   the eye point and the visual reference point all at the CG, the origin of JSBSim's
//!   structural frame (x aft, y right, z up).
//! - `<mass_balance>`: mass and inertia about the CG. JSBSim's default
//!   (`negated_crossproduct_inertia="true"`, written explicitly) builds the body-axis tensor
//!   as [[ixx, -ixy, ixz], [-ixy, iyy, -iyz], [ixz, -iyz, izz]]; mavid's is
//!   [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] (conventions.md), so the file
//!   carries ixy = Ixy, ixz = -Ixz, iyz = Iyz.
//! - `<aerodynamics>`: one function per `[[aero]]` term (value times the product of its
//!   regressors), the six coefficients as their sums, and the forces and moments in JSBSim's
//!   body axes X, Y, Z, ROLL, PITCH, YAW (lbf, ft lbf) from conventions.md's force equations.
//! - `<external_reactions>`: the thrust, along body x through the CG ([`propulsion_xml`]).
//! - `<flight_control>`: mavid's actuator chain per control (delay, position limit, lag,
//!   rate limit), from the `fcs/*-cmd-*` commands to the `fcs/*-pos-*` positions: a first
//!   component with the delay and the limits, an actuator with the lag and the rate limit.
//! - `<planet>`: mavid's world as JSBSim can hold it: a non-rotating sphere of radius
//!   [`PLANET_RADIUS`], J2 = 0, whose gravity is exactly [`G0`] at the reference altitude.

use crate::environment::Atmosphere;
use crate::model::{content_hash, Aircraft, Coef, Monomial, Regressor};
use crate::G0;
use std::fmt::Write as _;

/// Metres per international foot.
pub const M_PER_FT: f64 = 0.3048;
/// Kilograms per international avoirdupois pound.
pub const KG_PER_LB: f64 = 0.453_592_37;
/// Newtons per pound-force (the pound times standard gravity).
pub const N_PER_LBF: f64 = KG_PER_LB * G0;
/// Kilograms per slug (the mass a pound-force accelerates at 1 ft/s^2).
pub const KG_PER_SLUG: f64 = N_PER_LBF / M_PER_FT;
/// Kilogram square metres per slug square foot.
pub const KG_M2_PER_SLUG_FT2: f64 = KG_PER_SLUG * M_PER_FT * M_PER_FT;
/// Pounds-force per newton.
pub const LBF_PER_N: f64 = 1.0 / N_PER_LBF;
/// Radius of the exported planet (m): the mean Earth radius.
pub const PLANET_RADIUS: f64 = 6_371_000.0;
/// Default reference altitude (m) at which the exported gravity is exactly [`G0`].
pub const DEFAULT_REFERENCE_ALTITUDE: f64 = 100.0;
/// Default JSBSim time step (s) the export's delay lines are counted in (1 kHz).
pub const DEFAULT_DT: f64 = 1e-3;

/// The command properties the export reads, one per control: (control, property). Angles
/// in rad (conventions.md signs), throttle 0..1.
pub const COMMANDS: [(&str, &str); 4] = [
    ("de_l", "fcs/de_l-cmd-rad"),
    ("de_r", "fcs/de_r-cmd-rad"),
    ("dr", "fcs/dr-cmd-rad"),
    ("thr", "fcs/thr-cmd-norm"),
];

/// The position properties the actuators write and the aerodynamics and thrust read:
/// (control, property), same units as [`COMMANDS`].
pub const POSITIONS: [(&str, &str); 4] = [
    ("de_l", "fcs/de_l-pos-rad"),
    ("de_r", "fcs/de_r-pos-rad"),
    ("dr", "fcs/dr-pos-rad"),
    ("thr", "fcs/thr-pos-norm"),
];

/// Choices of the export.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JsbsimOptions {
    /// Altitude (m above the sphere) where the planet's gravity is exactly [`G0`].
    pub reference_altitude: f64,
    /// JSBSim time step (s) the model is meant to run at: delays are written as whole
    /// frames of this step.
    pub dt: f64,
}

impl Default for JsbsimOptions {
    fn default() -> JsbsimOptions {
        JsbsimOptions {
            reference_altitude: DEFAULT_REFERENCE_ALTITUDE,
            dt: DEFAULT_DT,
        }
    }
}

/// What the export made.
#[derive(Debug, Clone, PartialEq)]
pub struct JsbsimExport {
    /// JSBSim's model name: the aircraft name made file-safe (lower case, letters, digits,
    /// '_' and '-'); the FDM goes to `<aircraft_path>/<model>/<model>.xml`.
    pub model: String,
    /// The FDM XML.
    pub xml: String,
    /// sha256 of the aircraft's canonical content.
    pub sha256: String,
    /// Gravitational parameter of the exported planet (m^3/s^2).
    pub gm: f64,
    /// Air density of mavid's standard atmosphere at the reference altitude (kg/m^3), which
    /// JSBSim's US-1976 atmosphere reproduces.
    pub rho_reference: f64,
    /// Delay of the commands in JSBSim frames (0: no delay element). The file's `<delay>`
    /// says one frame more: a JSBSim delay line of N frames delays by N - 1.
    pub delay_frames: u32,
    /// Number of `[[aero]]` terms written.
    pub terms: usize,
}

/// Why an aircraft could not be exported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JsbsimError {
    /// A value that would go into the file is not finite.
    #[error("{what} is not finite ({value}); nothing exported")]
    NonFinite {
        /// Which value.
        what: String,
        /// The value.
        value: f64,
    },
    /// An option out of its range.
    #[error("{0}")]
    Option(String),
    /// The aircraft name leaves no letter or digit for a model name.
    #[error("aircraft name \"{0}\" has no letter or digit to name the JSBSim model by")]
    Name(String),
}

/// The JSBSim FDM of aircraft `a` with options `o`.
pub fn jsbsim(a: &Aircraft, o: &JsbsimOptions) -> Result<JsbsimExport, JsbsimError> {
    check_options(o)?;
    check_finite(a)?;
    let model = model_name(&a.name)?;
    let gm = gravitational_parameter(o.reference_altitude);
    let delay_frames = delay_frames(a.actuators.delay, o.dt);
    let sha256 = content_hash(a);
    let mut xml = String::new();
    xml.push_str(&header(a, &sha256, o, delay_frames));
    let _ = writeln!(
        xml,
        "<fdm_config name=\"{}\" version=\"2.0\" release=\"ALPHA\">",
        escape(&a.name)
    );
    xml.push_str(&fileheader(a, &sha256));
    xml.push_str(&metrics_xml(a));
    xml.push_str(&mass_xml(a));
    xml.push_str("  <ground_reactions/>\n");
    xml.push_str(&planet_xml(gm));
    xml.push_str(&propulsion_xml(a));
    xml.push_str(&flight_control_xml(a, delay_frames));
    xml.push_str(&aerodynamics_xml(a));
    xml.push_str("</fdm_config>\n");
    Ok(JsbsimExport {
        model,
        xml,
        sha256,
        gm,
        rho_reference: Atmosphere::Standard1976.density(o.reference_altitude),
        delay_frames,
        terms: a.aero.len(),
    })
}

/// The options' ranges: the reference altitude inside the standard atmosphere, dt in
/// (0, 0.1] s.
fn check_options(o: &JsbsimOptions) -> Result<(), JsbsimError> {
    let (lo, hi) = Atmosphere::Standard1976.range();
    if !(lo..=hi).contains(&o.reference_altitude) {
        return Err(JsbsimError::Option(format!(
            "reference altitude {} m is outside the standard atmosphere's {lo} m to {hi} m",
            o.reference_altitude
        )));
    }
    if !(o.dt > 0.0 && o.dt <= 0.1) {
        return Err(JsbsimError::Option(format!(
            "time step {} s is outside (0, 0.1] s",
            o.dt
        )));
    }
    Ok(())
}

/// Refuses an aircraft with a non-finite value anywhere the file would carry it.
fn check_finite(a: &Aircraft) -> Result<(), JsbsimError> {
    let g = &a.geometry;
    let m = &a.mass;
    let p = &a.propulsion;
    let act = &a.actuators;
    let mut values: Vec<(String, f64)> = vec![
        ("geometry S".into(), g.s),
        ("geometry b".into(), g.b),
        ("geometry c".into(), g.c),
        ("mass m".into(), m.m),
        ("mass Ixx".into(), m.ixx),
        ("mass Iyy".into(), m.iyy),
        ("mass Izz".into(), m.izz),
        ("mass Ixy".into(), m.ixy),
        ("mass Ixz".into(), m.ixz),
        ("mass Iyz".into(), m.iyz),
        ("propulsion T0".into(), p.t0),
        ("propulsion T1".into(), p.t1),
        ("propulsion T2".into(), p.t2),
    ];
    for (k, v) in [
        ("de_limit", act.de_limit),
        ("dr_limit", act.dr_limit),
        ("rate_limit", act.rate_limit),
        ("delay", act.delay),
        ("lag", act.lag),
    ] {
        if let Some(v) = v {
            values.push((format!("actuators {k}"), v));
        }
    }
    for t in &a.aero {
        values.push((format!("{} term {}", t.coef.name(), t.term), t.value));
    }
    match values.into_iter().find(|(_, v)| !v.is_finite()) {
        Some((what, value)) => Err(JsbsimError::NonFinite { what, value }),
        None => Ok(()),
    }
}

/// The aircraft name as a JSBSim model (and file) name: lower case; characters other than
/// letters, digits, '_' and '-' become '_'.
pub fn model_name(name: &str) -> Result<String, JsbsimError> {
    let s: String = name
        .trim()
        .chars()
        .map(|c| match c {
            'a'..='z' | '0'..='9' | '_' | '-' => c,
            'A'..='Z' => c.to_ascii_lowercase(),
            _ => '_',
        })
        .collect();
    if !s.chars().any(|c| c.is_ascii_alphanumeric()) {
        return Err(JsbsimError::Name(name.to_string()));
    }
    Ok(s)
}

/// GM (m^3/s^2) of the sphere of radius [`PLANET_RADIUS`] whose gravity GM / r^2 is exactly
/// [`G0`] at `reference_altitude` (m).
pub fn gravitational_parameter(reference_altitude: f64) -> f64 {
    let r = PLANET_RADIUS + reference_altitude;
    G0 * r * r
}

/// The command delay as whole JSBSim frames of `dt` (rounded; 0 without a delay).
fn delay_frames(delay: Option<f64>, dt: f64) -> u32 {
    match delay {
        Some(d) if d > 0.0 => (d / dt).round() as u32,
        _ => 0,
    }
}

/// A number as the file writes it: the shortest text that reads back to the same f64.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// Text made safe for XML attributes, element text and comments ("--" may not appear in a
/// comment).
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace("--", "- -")
}

/// The leading comment: what made the file and how to drive it.
fn header(a: &Aircraft, sha256: &str, o: &JsbsimOptions, delay_frames: u32) -> String {
    let parent = if a.parent.is_empty() {
        "none (first revision)".to_string()
    } else {
        a.parent.clone()
    };
    let mut h = String::from("<?xml version=\"1.0\"?>\n<!--\n");
    let _ = writeln!(
        h,
        "  JSBSim 1.3 aircraft written by mavid {} (mavid export jsbsim).",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        h,
        "  Aircraft: {}, revision {}",
        escape(&a.name),
        a.revision
    );
    let _ = writeln!(h, "  sha256:   {sha256}\n  parent:   {}", escape(&parent));
    h.push_str("\n  Commands (set these; angles rad, conventions.md signs; throttle 0..1):\n");
    for (c, p) in COMMANDS {
        let _ = writeln!(h, "    {c:<5} {p}");
    }
    h.push_str("  Surface positions after the actuators (what the aerodynamics use):\n");
    for (c, p) in POSITIONS {
        let _ = writeln!(h, "    {c:<5} {p}");
    }
    let _ = writeln!(
        h,
        "\n  World: non-rotating sphere R = {} m, J2 = 0, g = {G0} m/s^2 at {} m;\n  \
         US-1976 atmosphere. Run at dt = {} s (the command delay is {delay_frames} frames of it).",
        num(PLANET_RADIUS),
        num(o.reference_altitude),
        num(o.dt)
    );
    h.push_str(
        "  Integrators: Adams-Bashforth 3 (simulation/integrator/*/* = 4) for mavid's accuracy.\n  \
         Start: ic/lat-geod-deg, ic/long-gc-deg, ic/h-sl-ft, ic/phi-rad, ic/theta-rad,\n  \
         ic/psi-true-rad, ic/u-fps, ic/v-fps, ic/w-fps, ic/p-rad_sec, ic/q-rad_sec,\n  \
         ic/r-rad_sec; the commands at their trim values; then set_trim_status(True),\n  \
         run_ic(), set_trim_status(False), so that the delay lines start full of the trim.\n-->\n",
    );
    h
}

/// `<fileheader>`: author and description.
fn fileheader(a: &Aircraft, sha256: &str) -> String {
    format!(
        "  <fileheader>\n    <author>mavid</author>\n    <description>{} revision {} \
         (sha256 {sha256}), exported by mavid</description>\n  </fileheader>\n",
        escape(&a.name),
        a.revision
    )
}

/// A location at the origin of the structural frame (the CG), in metres.
fn origin(name: &str) -> String {
    format!("    <location name=\"{name}\" unit=\"M\"> <x>0</x> <y>0</y> <z>0</z> </location>\n")
}

/// `<metrics>`: S (ft^2), b, c (ft); every reference point at the CG.
fn metrics_xml(a: &Aircraft) -> String {
    let g = &a.geometry;
    let ft2 = g.s / (M_PER_FT * M_PER_FT);
    let mut s = String::from("  <metrics>\n");
    let _ = writeln!(s, "    <wingarea unit=\"FT2\">{}</wingarea>", num(ft2));
    let _ = writeln!(
        s,
        "    <wingspan unit=\"FT\">{}</wingspan>",
        num(g.b / M_PER_FT)
    );
    let _ = writeln!(s, "    <chord unit=\"FT\">{}</chord>", num(g.c / M_PER_FT));
    for name in ["AERORP", "EYEPOINT", "VRP"] {
        s.push_str(&origin(name));
    }
    s.push_str("  </metrics>\n");
    s
}

/// `<mass_balance>`: weight (lbs) and inertia about the CG (slug ft^2), products in JSBSim's
/// default sign convention (module docs): ixy = Ixy, ixz = -Ixz, iyz = Iyz.
fn mass_xml(a: &Aircraft) -> String {
    let m = &a.mass;
    let mut s = String::from(
        "  <!-- Products of inertia in JSBSim's default convention: the tensor is\n       \
         [[ixx, -ixy, ixz], [-ixy, iyy, -iyz], [ixz, -iyz, izz]]; mavid's Ixz = integral(x z dm)\n       \
         enters it with a minus sign, so ixz = -Ixz, ixy = Ixy, iyz = Iyz. -->\n",
    );
    s.push_str("  <mass_balance negated_crossproduct_inertia=\"true\">\n");
    for (k, v) in [
        ("ixx", m.ixx),
        ("iyy", m.iyy),
        ("izz", m.izz),
        ("ixy", m.ixy),
        ("ixz", -m.ixz),
        ("iyz", m.iyz),
    ] {
        let v = v / KG_M2_PER_SLUG_FT2;
        let _ = writeln!(s, "    <{k} unit=\"SLUG*FT2\">{}</{k}>", num(v));
    }
    let _ = writeln!(
        s,
        "    <emptywt unit=\"LBS\">{}</emptywt>",
        num(m.m / KG_PER_LB)
    );
    s.push_str(&origin("CG"));
    s.push_str("  </mass_balance>\n");
    s
}

/// `<planet>`: the sphere of [`PLANET_RADIUS`] (written in ft), not rotating, J2 = 0, GM
/// `gm` (m^3/s^2) written in ft^3/s^2.
fn planet_xml(gm: f64) -> String {
    let gm_ft = gm / (M_PER_FT * M_PER_FT * M_PER_FT);
    let r = num(PLANET_RADIUS / M_PER_FT);
    format!(
        "  <planet name=\"mavid sphere\">\n    \
         <semimajor_axis unit=\"FT\">{r}</semimajor_axis>\n    \
         <semiminor_axis unit=\"FT\">{r}</semiminor_axis>\n    \
         <rotation_rate unit=\"RAD/SEC\">0</rotation_rate>\n    \
         <GM unit=\"FT3/SEC2\">{}</GM>\n    \
         <J2>0</J2>\n  </planet>\n",
        num(gm_ft)
    )
}

/// N m in ft lbf.
const FT_LBF_PER_N_M: f64 = LBF_PER_N / M_PER_FT;

/// `<external_reactions>`: the propulsion ([`crate::dynamics::Thruster`], docs/conventions.md).
/// Thrust T = thr (T0 + T1 V + T2 V^2) (N, V the true airspeed in m/s, written in lbf) along the
/// body-axis direction d through the thrust line's point (structural frame: x aft, z up, from
/// the CG), which makes JSBSim add r x T d; the motor's reaction torque Q d (ft lbf); the
/// rotor's gyroscopic moment -omega x h = I Omega_max thr (d x omega) as three body-axis
/// moments of the body rates. Everything the propulsion adds to the FDM is made here.
pub fn propulsion_xml(a: &Aircraft) -> String {
    let p = &a.propulsion;
    let thr = POSITIONS[3].1;
    let d = thrust_direction(p);
    let mut s = String::from("  <external_reactions>\n");
    s.push_str("    <!-- Thrust (lbf) = LBF_PER_N * thr * (T0 + T1 V + T2 V^2), V in m/s. -->\n");
    s.push_str("    <force name=\"thrust\" frame=\"BODY\">\n      <function>\n        <product>\n");
    let _ = writeln!(s, "          <value>{}</value>", num(LBF_PER_N));
    let _ = writeln!(s, "          <property>{thr}</property>");
    s.push_str(&speed_polynomial([p.t0, p.t1, p.t2]));
    s.push_str("        </product>\n      </function>\n");
    let [x, y, z] = p.offset;
    let _ = writeln!(
        s,
        "      <location unit=\"M\"> <x>{}</x> <y>{}</y> <z>{}</z> </location>",
        num(-x),
        num(y),
        num(-z)
    );
    s.push_str(&format!("{}    </force>\n", direction_xml(d)));
    if p.torque_per_thrust != 0.0 || p.torque != [0.0; 3] {
        s.push_str(&torque_xml(p, d, thr));
    }
    if p.rotor_inertia != 0.0 {
        s.push_str(&gyro_xml(p, d, thr));
    }
    s.push_str("  </external_reactions>\n");
    s
}

/// The unit thrust direction d in body axes (docs/conventions.md).
fn thrust_direction(p: &crate::model::Propulsion) -> [f64; 3] {
    let (se, ce) = p.angle.sin_cos();
    let (sy, cy) = p.yaw.sin_cos();
    [ce * cy, ce * sy, -se]
}

/// `<direction>` of a body-axis vector.
fn direction_xml(d: [f64; 3]) -> String {
    format!(
        "      <direction> <x>{}</x> <y>{}</y> <z>{}</z> </direction>\n",
        num(d[0]),
        num(d[1]),
        num(d[2])
    )
}

/// `<sum>` c0 + c1 V + c2 V^2 with V the true airspeed in m/s.
fn speed_polynomial(c: [f64; 3]) -> String {
    let v = format!(
        "<product><value>{}</value><property>velocities/vt-fps</property></product>",
        num(M_PER_FT)
    );
    format!(
        "          <sum>\n            <value>{}</value>\n            \
         <product><value>{}</value>{v}</product>\n            \
         <product><value>{}</value>{v}{v}</product>\n          </sum>\n",
        num(c[0]),
        num(c[1]),
        num(c[2])
    )
}

/// The motor's reaction torque Q = torque_per_thrust T + thr (Q0 + Q1 V + Q2 V^2) about d:
/// thr ((k T0 + Q0) + (k T1 + Q1) V + (k T2 + Q2) V^2), in ft lbf.
fn torque_xml(p: &crate::model::Propulsion, d: [f64; 3], thr: &str) -> String {
    let k = p.torque_per_thrust;
    let c = [
        k * p.t0 + p.torque[0],
        k * p.t1 + p.torque[1],
        k * p.t2 + p.torque[2],
    ];
    let mut s = String::from(
        "    <!-- Motor reaction torque (ft lbf) about the thrust line. -->\n    \
         <moment name=\"motor_torque\" frame=\"BODY\">\n      <function>\n        <product>\n",
    );
    let _ = writeln!(s, "          <value>{}</value>", num(FT_LBF_PER_N_M));
    let _ = writeln!(s, "          <property>{thr}</property>");
    s.push_str(&speed_polynomial(c));
    s.push_str("        </product>\n      </function>\n");
    s.push_str(&format!("{}    </moment>\n", direction_xml(d)));
    s
}

/// The gyroscopic moment I Omega_max thr (d x omega), one body-axis moment per component:
/// (d_y r - d_z q, d_z p - d_x r, d_x q - d_y p), in ft lbf.
fn gyro_xml(p: &crate::model::Propulsion, d: [f64; 3], thr: &str) -> String {
    let h = p.rotor_inertia * p.rotor_speed * FT_LBF_PER_N_M;
    let rate = [
        "velocities/p-rad_sec",
        "velocities/q-rad_sec",
        "velocities/r-rad_sec",
    ];
    let mut s = String::from("    <!-- Rotor gyroscopic moment -omega x h (ft lbf). -->\n");
    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
        // Component `axis` of d x omega = d[j] w[k] - d[k] w[j], (j, k) the next two axes.
        let (j, k) = ((axis + 1) % 3, (axis + 2) % 3);
        let _ = write!(
            s,
            "    <moment name=\"rotor_gyroscopic_{name}\" frame=\"BODY\">\n      <function>\n        \
             <product>\n          <value>{}</value>\n          <property>{thr}</property>\n          \
             <difference>\n            <product><value>{}</value><property>{}</property></product>\n            \
             <product><value>{}</value><property>{}</property></product>\n          </difference>\n        \
             </product>\n      </function>\n",
            num(h),
            num(d[j]),
            rate[k],
            num(d[k]),
            rate[j]
        );
        let mut unit = [0.0; 3];
        unit[axis] = 1.0;
        s.push_str(&format!("{}    </moment>\n", direction_xml(unit)));
    }
    s
}

/// One stage of an actuator channel.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Delay (frames, 0: none) and position limits (min, max): a unit gain, or an actuator
    /// when there is a delay. A pure delay commutes with the other (time-invariant) stages,
    /// so where JSBSim applies it inside the component does not matter.
    Gain {
        delay: u32,
        clip: Option<(f64, f64)>,
    },
    /// A JSBSim actuator: the first-order lag of time constant `tau` (s), then the rate
    /// limit (units/s), as mavid orders them. (A separate lag_filter would start from 0 after
    /// run_ic with the trim status on; the actuator's lag starts at its input.)
    Servo { tau: Option<f64>, rate: Option<f64> },
}

/// The stages of one surface, in mavid's order (delay, position limit, lag, rate limit),
/// always at least one.
fn surface_stages(limit: Option<f64>, a: &Aircraft, delay: u32) -> Vec<Stage> {
    let mut v = Vec::new();
    let clip = limit.map(|l| (-l, l));
    if delay > 0 || clip.is_some() {
        v.push(Stage::Gain { delay, clip });
    }
    let tau = a.actuators.lag.filter(|&t| t > 0.0);
    let rate = a.actuators.rate_limit;
    if tau.is_some() || rate.is_some() {
        v.push(Stage::Servo { tau, rate });
    }
    if v.is_empty() {
        v.push(Stage::Gain { delay, clip: None });
    }
    v
}

/// The XML of one stage named `name` fed by `input`.
fn stage_xml(stage: Stage, name: &str, input: &str) -> String {
    let mut s = String::new();
    match stage {
        Stage::Gain { delay, clip } => {
            // JSBSim's pure_gain ignores <delay>; an actuator with no lag or rate limit is
            // the delay followed by the clip.
            let tag = if delay > 0 { "actuator" } else { "pure_gain" };
            let _ = writeln!(s, "      <{tag} name=\"{name}\">");
            let _ = writeln!(s, "        <input>{input}</input>");
            if delay > 0 {
                // A JSBSim delay line of N frames delays by N - 1 frames.
                let _ = writeln!(s, "        <delay type=\"frames\">{}</delay>", delay + 1);
            } else {
                s.push_str("        <gain>1</gain>\n");
            }
            if let Some((lo, hi)) = clip {
                let _ = writeln!(
                    s,
                    "        <clipto> <min>{}</min> <max>{}</max> </clipto>",
                    num(lo),
                    num(hi)
                );
            }
            let _ = writeln!(s, "      </{tag}>");
        }
        Stage::Servo { tau, rate } => {
            let _ = writeln!(s, "      <actuator name=\"{name}\">");
            let _ = writeln!(s, "        <input>{input}</input>");
            if let Some(tau) = tau {
                let _ = writeln!(s, "        <lag>{}</lag>", num(1.0 / tau));
            }
            if let Some(r) = rate {
                let _ = writeln!(s, "        <rate_limit>{}</rate_limit>", num(r));
            }
            s.push_str("      </actuator>\n");
        }
    }
    s
}

/// A channel: `stages` from `command` to `position`, intermediate outputs named
/// `fcs/<control>-<kind>`.
fn channel_xml(control: &str, command: &str, position: &str, stages: &[Stage]) -> String {
    let mut s = format!("    <channel name=\"{control}\">\n");
    let mut input = command.to_string();
    for (i, st) in stages.iter().enumerate() {
        let name = if i + 1 == stages.len() {
            position.to_string()
        } else {
            // Only the delay-and-limit stage is ever followed by another.
            format!("fcs/{control}-limited")
        };
        s.push_str(&stage_xml(*st, &name, &input));
        input = name;
    }
    s.push_str("    </channel>\n");
    s
}

/// `<flight_control>`: the command properties (declared, 0 until set) and one channel per
/// control. Surfaces: delay, position limit, lag, rate limit; throttle: delay and 0..1.
fn flight_control_xml(a: &Aircraft, delay: u32) -> String {
    let mut s = String::from("  <flight_control name=\"mavid actuators\">\n");
    for (_, p) in COMMANDS {
        let _ = writeln!(s, "    <property value=\"0\">{p}</property>");
    }
    let act = &a.actuators;
    for (i, limit) in [act.de_limit, act.de_limit, act.dr_limit]
        .into_iter()
        .enumerate()
    {
        let stages = surface_stages(limit, a, delay);
        s.push_str(&channel_xml(
            COMMANDS[i].0,
            COMMANDS[i].1,
            POSITIONS[i].1,
            &stages,
        ));
    }
    let thr = [Stage::Gain {
        delay,
        clip: Some((0.0, 1.0)),
    }];
    s.push_str(&channel_xml(
        COMMANDS[3].0,
        COMMANDS[3].1,
        POSITIONS[3].1,
        &thr,
    ));
    s.push_str("  </flight_control>\n");
    s
}

/// The property that holds regressor `r`'s value.
fn regressor_property(r: Regressor) -> String {
    format!("aero/mavid/{}", r.name())
}

/// The JSBSim expression of regressor `r` (conventions.md definitions over JSBSim's
/// air-relative quantities: alpha, beta in rad, the aerodynamic rates over 2V).
fn regressor_expression(r: Regressor) -> String {
    let prod = |a: &str, b: &str| {
        format!("<product><property>{a}</property><property>{b}</property></product>")
    };
    let half = |op: &str| {
        format!(
            "<product><value>0.5</value><{op}><property>{}</property>\
             <property>{}</property></{op}></product>",
            POSITIONS[0].1, POSITIONS[1].1
        )
    };
    match r {
        Regressor::Alpha => "<property>aero/alpha-rad</property>".into(),
        Regressor::Beta => "<property>aero/beta-rad</property>".into(),
        Regressor::PHat => prod("velocities/p-aero-rad_sec", "aero/bi2vel"),
        Regressor::QHat => prod("velocities/q-aero-rad_sec", "aero/ci2vel"),
        Regressor::RHat => prod("velocities/r-aero-rad_sec", "aero/bi2vel"),
        Regressor::AlphaDotHat => prod("aero/alphadot-rad_sec", "aero/ci2vel"),
        Regressor::DeSym => half("sum"),
        Regressor::DeAsy => half("difference"),
        Regressor::Dr => format!("<property>{}</property>", POSITIONS[2].1),
        Regressor::Thr => format!("<property>{}</property>", POSITIONS[3].1),
    }
}

/// The property name of a term: `aero/mavid/<coef>/<factors>`, factors joined by "-x-",
/// a power k > 1 as "-powk", the constant term "const".
fn term_property(coef: Coef, term: &Monomial) -> String {
    let f = term.factors();
    let body = if f.is_empty() {
        "const".to_string()
    } else {
        f.iter()
            .map(|(r, p)| match p {
                1 => r.name().to_string(),
                _ => format!("{}-pow{p}", r.name()),
            })
            .collect::<Vec<_>>()
            .join("-x-")
    };
    format!("aero/mavid/{}/{body}", coef.name())
}

/// The property holding coefficient `coef`'s sum.
fn coefficient_property(coef: Coef) -> String {
    format!("aero/mavid/{}", coef.name())
}

/// One function per term: value times the product of its regressors (powers as repeated
/// factors).
fn term_functions(a: &Aircraft) -> String {
    let mut s = String::new();
    for t in &a.aero {
        let _ = writeln!(
            s,
            "    <function name=\"{}\">\n      <description>{} term {}</description>",
            term_property(t.coef, &t.term),
            t.coef.name(),
            t.term
        );
        if t.term.factors().is_empty() {
            let _ = writeln!(s, "      <value>{}</value>\n    </function>", num(t.value));
            continue;
        }
        let _ = write!(s, "      <product><value>{}</value>", num(t.value));
        for &(r, p) in t.term.factors() {
            for _ in 0..p {
                let _ = write!(s, "<property>{}</property>", regressor_property(r));
            }
        }
        s.push_str("</product>\n    </function>\n");
    }
    s
}

/// The six coefficient functions: the sum of their terms (0 without any).
fn coefficient_functions(a: &Aircraft) -> String {
    let mut s = String::new();
    for coef in Coef::ALL {
        let _ = write!(
            s,
            "    <function name=\"{}\">\n      <sum><value>0</value>",
            coefficient_property(coef)
        );
        for t in a.terms_of(coef) {
            let _ = write!(s, "<property>{}</property>", term_property(coef, &t.term));
        }
        s.push_str("</sum>\n    </function>\n");
    }
    s
}

/// One axis with one function `name` whose value is qbar S (psf ft^2 = lbf) times `rest`.
fn axis_xml(axis: &str, name: &str, rest: &str) -> String {
    format!(
        "    <axis name=\"{axis}\">\n      <function name=\"{name}\">\n        \
         <product><property>aero/qbar-psf</property><property>metrics/Sw-sqft</property>\
         {rest}</product>\n      </function>\n    </axis>\n"
    )
}

/// `<aerodynamics>`: regressors, terms, coefficients, then the forces (lbf) and moments
/// (ft lbf) in body axes (conventions.md):
/// X = qbar S (CL sin a - CD cos a), Y = qbar S CY, Z = -qbar S (CL cos a + CD sin a),
/// ROLL = qbar S b Cl, PITCH = qbar S c Cm, YAW = qbar S b Cn.
fn aerodynamics_xml(a: &Aircraft) -> String {
    let mut s = String::from("  <aerodynamics>\n");
    for r in Regressor::ALL {
        let _ = writeln!(
            s,
            "    <function name=\"{}\">\n      {}\n    </function>",
            regressor_property(r),
            regressor_expression(r)
        );
    }
    s.push_str(&term_functions(a));
    s.push_str(&coefficient_functions(a));
    let p = |c: Coef| format!("<property>{}</property>", coefficient_property(c));
    let sin = "<sin><property>aero/alpha-rad</property></sin>";
    let cos = "<cos><property>aero/alpha-rad</property></cos>";
    let (cl, cd) = (p(Coef::CL), p(Coef::CD));
    let x = format!(
        "<difference><product>{cl}{sin}</product><product>{cd}{cos}</product></difference>"
    );
    let z = format!(
        "<value>-1</value><sum><product>{cl}{cos}</product><product>{cd}{sin}</product></sum>"
    );
    s.push_str(&axis_xml("X", "aero/mavid/force-x-lbs", &x));
    s.push_str(&axis_xml("Y", "aero/mavid/force-y-lbs", &p(Coef::CY)));
    s.push_str(&axis_xml("Z", "aero/mavid/force-z-lbs", &z));
    let b = "<property>metrics/bw-ft</property>";
    let c = "<property>metrics/cbarw-ft</property>";
    let roll = format!("{b}{}", p(Coef::Cl));
    let pitch = format!("{c}{}", p(Coef::Cm));
    let yaw = format!("{b}{}", p(Coef::Cn));
    s.push_str(&axis_xml("ROLL", "aero/mavid/moment-roll-lbsft", &roll));
    s.push_str(&axis_xml("PITCH", "aero/mavid/moment-pitch-lbsft", &pitch));
    s.push_str(&axis_xml("YAW", "aero/mavid/moment-yaw-lbsft", &yaw));
    s.push_str("  </aerodynamics>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Actuators, AeroTerm};

    fn aircraft() -> Aircraft {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/flight_logs/avcaaf/avcaaf_truth.toml"
        );
        crate::model::load(std::path::Path::new(path)).unwrap().0
    }

    #[test]
    fn gravity_is_g0_at_the_reference_altitude() {
        for h in [0.0, 100.0, 2500.0] {
            let gm = gravitational_parameter(h);
            let g = gm / (PLANET_RADIUS + h).powi(2);
            assert!((g - G0).abs() < 1e-12, "{h}: {g}");
        }
        assert!((N_PER_LBF - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((KG_PER_SLUG - 14.593_902_937_206_364).abs() < 1e-9);
    }

    #[test]
    fn model_names_are_file_safe_and_bad_input_is_refused() {
        assert_eq!(model_name("AVCAAF").unwrap(), "avcaaf");
        assert_eq!(model_name(" My MAV/2 ").unwrap(), "my_mav_2");
        assert!(model_name("--/").is_err());
        let mut a = aircraft();
        a.aero[3].value = f64::NAN;
        let e = jsbsim(&a, &JsbsimOptions::default()).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let o = JsbsimOptions {
            dt: 0.0,
            ..JsbsimOptions::default()
        };
        assert!(jsbsim(&aircraft(), &o).is_err());
    }

    #[test]
    fn the_file_carries_terms_inertia_signs_and_commands() {
        let a = aircraft();
        let x = jsbsim(&a, &JsbsimOptions::default()).unwrap();
        assert_eq!(x.model, "avcaaf");
        assert_eq!(x.terms, 30);
        let xml = &x.xml;
        assert!(xml.contains("<function name=\"aero/mavid/Cm/alpha-pow3\">"));
        assert!(xml.contains("<function name=\"aero/mavid/CL/const\">"));
        let ixz = format!(
            "<ixz unit=\"SLUG*FT2\">{}</ixz>",
            num(-a.mass.ixz / KG_M2_PER_SLUG_FT2)
        );
        assert!(xml.contains(&ixz), "{ixz}");
        for (_, p) in COMMANDS.iter().chain(POSITIONS.iter()) {
            assert!(xml.contains(p), "{p}");
        }
        assert!(!xml.contains("NaN") && !xml.contains("inf"));
        assert_eq!(xml.matches("<axis name=").count(), 6);
    }

    #[test]
    fn the_actuator_chain_is_delay_limit_lag_rate_limit() {
        let mut a = aircraft();
        a.actuators = Actuators {
            de_limit: Some(0.3),
            dr_limit: None,
            rate_limit: Some(4.0),
            delay: Some(0.03),
            lag: Some(0.05),
        };
        a.aero.push(AeroTerm {
            coef: Coef::CD,
            term: Monomial::parse("thr").unwrap(),
            value: 0.01,
            sigma: None,
            source: None,
        });
        let x = jsbsim(&a, &JsbsimOptions::default()).unwrap();
        assert_eq!(x.delay_frames, 30);
        let ch = &x.xml[x.xml.find("<channel name=\"de_l\">").unwrap()..];
        let ch = &ch[..ch.find("</channel>").unwrap()];
        let at = |s: &str| ch.find(s).unwrap_or_else(|| panic!("{s} missing"));
        assert!(at("<delay type=\"frames\">31</delay>") < at("<clipto> <min>-0.3</min>"));
        assert!(at("<actuator name=\"fcs/de_l-limited\">") < at("<clipto>"));
        assert!(at("<clipto>") < at("<actuator name=\"fcs/de_l-pos-rad\">"));
        assert!(at("<actuator name=\"fcs/de_l-pos-rad\">") < at("<lag>20.0</lag>"));
        assert!(at("<lag>20.0</lag>") < at("<rate_limit>4.0</rate_limit>"));
        // Rudder: no position limit, so the delay alone, then lag and rate limit.
        let dr = &x.xml[x.xml.find("<channel name=\"dr\">").unwrap()..];
        let dr = &dr[..dr.find("</channel>").unwrap()];
        assert!(!dr.contains("<clipto>") && dr.contains("<delay"));
        // No actuator keys: one unit gain straight to the position.
        a.actuators = Actuators::default();
        let x = jsbsim(&a, &JsbsimOptions::default()).unwrap();
        assert!(x.xml.contains("<pure_gain name=\"fcs/dr-pos-rad\">"));
        assert!(!x.xml.contains("<delay") && !x.xml.contains("<actuator "));
    }
}
