//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod accuracy;
pub mod dataflash;
pub mod matw;
pub mod pdf;

use mavid::model::{
    Actuators, AeroTerm, Aircraft, Coef, Geometry, MassProps, Monomial, Propulsion,
};
use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the mavid binary with `args` from the repository's folder.
pub fn run_mavid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

/// A finished command's stderr as text.
pub fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A file of the AVCAAF reference flights (`flight_logs/avcaaf/`: JSBSim flights of the truth
/// model and the truth files).
pub fn flight(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/flight_logs/avcaaf")).join(rel)
}

/// `bytes` gzip-compressed (as a user's `gzip` makes a `.csv.gz`).
pub fn gzip_bytes(bytes: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(bytes).unwrap();
    z.finish().unwrap()
}

/// A path under the repository.
pub fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// An AVCAAF-sized body with the given aero terms, no thrust, no actuator limits.
pub fn body(mass: MassProps, terms: &[(Coef, &str, f64)]) -> Aircraft {
    Aircraft {
        name: "test body".into(),
        revision: 1,
        parent: String::new(),
        geometry: Geometry {
            s: 0.0567,
            b: 0.6096,
            c: 0.093,
        },
        mass,
        propulsion: Propulsion::default(),
        actuators: Actuators::default(),
        aero: terms
            .iter()
            .map(|&(coef, term, value)| AeroTerm {
                coef,
                term: Monomial::parse(term).unwrap(),
                value,
                sigma: None,
                source: None,
            })
            .collect(),
        history: Vec::new(),
    }
}

/// The AVCAAF inertia (thesis Table 5-2 in body axes): all three products non-zero.
pub fn avcaaf_mass() -> MassProps {
    MassProps {
        m: 0.54,
        ixx: 1.127e-3,
        iyy: 6.604e-3,
        izz: 7.130e-3,
        ixy: 3.920e-5,
        ixz: 3.798e-4,
        iyz: -9.670e-6,
    }
}

/// The repository's manifest with its relative paths made absolute, so a copy can be written
/// anywhere; `edit` changes its text.
pub fn manifest_copy(dir: &std::path::Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let base = repo("");
    let text = std::fs::read_to_string(repo("avcaaf.toml"))
        .unwrap()
        .replace(
            "\"wind_tunnel/",
            &format!("\"{}/wind_tunnel/", base.display()),
        )
        .replace("\"tornado/", &format!("\"{}/tornado/", base.display()))
        .replace("\"mass/", &format!("\"{}/mass/", base.display()));
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).unwrap();
    p
}

/// A servo map for the sample log's AUX outputs (actuator_outputs instance 1). Which
/// output drives which surface on this airframe is not documented in the log; this map is
/// for checking the conversion (shapes, time base, values passed through unaltered), not a
/// statement about the aircraft.
pub const SAMPLE_SERVO_MAP: &str = r#"
format = "mavid-servo-map"
topic = "actuator_outputs"
instance = 1
[thr]
channel = 0
range = [1000, 2000]
[de_l]
channel = 1
range = [1000, 2000]
deg = [-25, 25]
[de_r]
channel = 2
range = [1000, 2000]
deg = [25, -25]
[dr]
channel = 3
range = [1000, 2000]
rad = [-0.3, 0.3]
sign = -1
"#;
