//! `mavid inspect AIRCRAFT [--json]`: validate an aircraft file and summarise it.

use super::{g6, print_json, table, Status};
use clap::Args;
use mavid::model::check_str;
use mavid::model::inspect_summary;
use std::path::PathBuf;

/// Validate an aircraft file and summarise it (geometry, mass, terms, warnings).
///
/// Exit status 0 when valid, 1 when it has errors, 2 when it cannot be read (missing, not
/// UTF-8 text, or not TOML).
#[derive(Debug, Args)]
pub struct InspectArgs {
    pub aircraft: PathBuf,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &InspectArgs) -> Status {
    let text = match mavid::ingest::read_text(&a.aircraft) {
        Ok(t) => t,
        Err(e) => return super::unusable(format!("{}: {e}", a.aircraft.display())),
    };
    let r = check_str(&text, &a.aircraft);
    let file = a.aircraft.display().to_string();
    if a.json {
        print_json(&inspect_summary(&r));
    } else {
        match &r.aircraft {
            Some(ac) => {
                let g = ac.geometry;
                let m = ac.mass;
                println!(
                    "{file}: {} revision {}{}",
                    ac.name,
                    ac.revision,
                    if ac.parent.is_empty() {
                        String::new()
                    } else {
                        format!(" (parent {})", &ac.parent[..12])
                    }
                );
                println!(
                    "geometry  S = {} m^2, b = {} m, c = {} m, aspect ratio {:.2}",
                    g6(g.s),
                    g6(g.b),
                    g6(g.c),
                    g.b * g.b / g.s
                );
                println!(
                    "mass      m = {} kg; Ixx {} Iyy {} Izz {} Ixy {} Ixz {} Iyz {} kg m^2",
                    g6(m.m),
                    g6(m.ixx),
                    g6(m.iyy),
                    g6(m.izz),
                    g6(m.ixy),
                    g6(m.ixz),
                    g6(m.iyz)
                );
                let p = ac.propulsion;
                println!(
                    "thrust    T = thr ({} + {} V + {} V^2) N",
                    g6(p.t0),
                    g6(p.t1),
                    g6(p.t2)
                );
                print_propulsion_geometry(&p);
                println!();
                let rows: Vec<Vec<String>> = ac
                    .aero
                    .iter()
                    .map(|t| {
                        vec![
                            t.coef.to_string(),
                            t.term.to_string(),
                            g6(t.value),
                            t.sigma.map_or("-".into(), g6),
                            t.source.clone().unwrap_or_default(),
                        ]
                    })
                    .collect();
                print!(
                    "{}",
                    table(&["coef", "term", "value", "sigma", "source"], &rows)
                );
            }
            None => println!("{file}: not a usable aircraft file"),
        }
        for e in &r.errors {
            println!("error: {e}");
        }
        for w in &r.warnings {
            println!("warning: {w}");
        }
    }
    if r.errors.is_empty() {
        Status::Success
    } else if text.parse::<toml::Table>().is_err() {
        // Not TOML at all: the file cannot be read as an aircraft file.
        Status::Unusable
    } else {
        Status::Failed
    }
}

/// The optional `[propulsion]` keys that are set, with their units, one line per group.
fn print_propulsion_geometry(p: &mavid::model::Propulsion) {
    let [x, y, z] = p.offset;
    if p.offset != [0.0; 3] || p.angle != 0.0 || p.yaw != 0.0 {
        println!(
            "  line    through ({}, {}, {}) m from the CG, tilted {} rad up, {} rad right",
            g6(x),
            g6(y),
            g6(z),
            g6(p.angle),
            g6(p.yaw)
        );
    }
    let [q0, q1, q2] = p.torque;
    if p.torque_per_thrust != 0.0 || p.torque != [0.0; 3] {
        println!(
            "  torque  Q = {} m T + thr ({} + {} V + {} V^2) N m about the thrust line",
            g6(p.torque_per_thrust),
            g6(q0),
            g6(q1),
            g6(q2)
        );
    }
    if p.rotor_inertia != 0.0 {
        println!(
            "  rotor   {} kg m^2 at thr x {} rad/s",
            g6(p.rotor_inertia),
            g6(p.rotor_speed)
        );
    }
}
