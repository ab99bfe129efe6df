//! `mavid fly AIRCRAFT --mission M.toml [--gains G.toml] [--out track.csv] [--json]
//! [--monte-carlo N --seed S [--shard K/M]] [--design-gains OUT.toml]`

use super::args::load_aircraft;
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::closed_loop::Gains;
use mavid::closed_loop::Mission;
use mavid::closed_loop::{campaign_id, fly_runs, Shard, ShardFile, SHARD_FORMAT, SHARD_VERSION};
use mavid::closed_loop::{campaign_summary, fly_summary, write_track, CampaignSummary};
use mavid::closed_loop::{design, gains_toml, Choices};
use mavid::closed_loop::{fly, FlightOptions};
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::model::Aircraft;
use std::path::PathBuf;

/// Fly a waypoint mission closed-loop: the AVCAAF camera/GPS/altimeter, servos and autopilot,
/// trimmed at the mission's start. Exit 0 when every lap is flown without a crash (in Monte
/// Carlo: every run), 1 otherwise, 2 unusable input.
#[derive(Debug, Args)]
pub struct FlyArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    /// Mission file (TOML: laps, [start], [[waypoint]], optional [wind] and seed).
    #[arg(long, required_unless_present = "design_gains")]
    pub mission: Option<PathBuf>,
    /// Gains file (mavid-gains TOML); without it the gains are designed for this aircraft at
    /// the start condition.
    #[arg(long)]
    pub gains: Option<PathBuf>,
    /// Design gains from the linearized model (at 13 m/s, 50 m, or the mission's start) and
    /// write them to this file.
    #[arg(long)]
    pub design_gains: Option<PathBuf>,
    /// Write the track (CSV) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Run this many dispersed flights in parallel (parameters by their sigmas, wind,
    /// turbulence, sensor noise).
    #[arg(long)]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo dispersions (and of the flight when the mission has none).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run only the K-th of M slices of the --monte-carlo runs (K = 1..M, as Slurm's
    /// --array=1-M); its --json holds each run's figures for `mavid merge`.
    #[arg(long, value_name = "K/M", requires = "monte_carlo")]
    pub shard: Option<String>,
}

pub fn run(a: &FlyArgs) -> Status {
    let outs = [a.out.as_deref(), a.design_gains.as_deref()];
    if let Err(s) = super::check_outputs(&outs, a.force) {
        return s;
    }
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    if a.monte_carlo == Some(0) {
        return unusable("--monte-carlo needs at least 1 flight");
    }
    let plant = Plant::new(&aircraft, Atmosphere::Standard1976);
    let mission = match &a.mission {
        None => None,
        Some(p) => match std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| Mission::parse(&t))
        {
            Ok(mut m) => {
                if let Some(s) = a.seed {
                    m.seed = Some(s);
                }
                Some(m)
            }
            Err(e) => return unusable(format!("{}: {e}", p.display())),
        },
    };
    let (speed, altitude) = mission
        .as_ref()
        .map_or((13.0, 50.0), |m| (m.start.speed, m.start.altitude));
    let gains = if let Some(p) = &a.gains {
        match std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| Gains::from_toml(&t))
        {
            Ok(g) => g,
            Err(e) => return unusable(format!("{}: {e}", p.display())),
        }
    } else {
        let d = match design(&aircraft, &plant, speed, altitude, &Choices::default()) {
            Ok(d) => d,
            Err(e) => return unusable(e),
        };
        if let Some(out) = &a.design_gains {
            let text = gains_toml(&d, &aircraft.name);
            if let Err(e) = mavid::io::write_output(out, text.as_bytes(), a.force) {
                return unusable(e);
            }
            eprintln!("mavid: gains written to {}", out.display());
            for (re, im) in &d.eigenvalues {
                eprintln!("  closed-loop eigenvalue {} {:+}i", g6(*re), g6(*im));
            }
        }
        d.gains
    };
    let Some(mission) = mission else {
        return Status::Success;
    };
    let opts = FlightOptions {
        record_every: if a.out.is_some() { 5 } else { 0 },
        ..FlightOptions::default()
    };
    if let Some(n) = a.monte_carlo {
        return monte_carlo(&aircraft, &mission, &gains, n, a);
    }
    let r = match fly(&aircraft, &plant, &mission, &gains, &opts) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    if let Some(out) = &a.out {
        if let Err(e) = write_track(out, &r, a.force) {
            return unusable(e);
        }
    }
    if a.json {
        print_json(&fly_summary(&r));
    } else {
        let f = fly_summary(&r).figures;
        print!(
            "{}",
            table(
                &["quantity", "value"],
                &[
                    vec!["waypoints reached".into(), r.waypoints_reached.to_string()],
                    vec![
                        "laps completed".into(),
                        format!("{} of {}", r.laps_completed, mission.laps)
                    ],
                    vec!["max altitude error (m)".into(), g6(r.max_altitude_error)],
                    vec!["crashed".into(), r.crashed.to_string()],
                    vec![
                        "miss distance, closest approach per pass (m)".into(),
                        f.miss_distance.human()
                    ],
                    vec![
                        "largest cross-track error per leg (m)".into(),
                        f.cross_track.human()
                    ],
                    vec!["cross-track rms (m)".into(), g6(r.cross_track_rms)],
                    vec![
                        "max altitude error from the reference (m)".into(),
                        g6(r.max_altitude_reference_error)
                    ],
                    vec![
                        "distance from the path, rms / max (m)".into(),
                        format!(
                            "{} / {}",
                            g6(r.cross_track_path_rms),
                            g6(r.cross_track_path_max)
                        )
                    ],
                    vec!["flight time (s)".into(), g6(r.flight_time)],
                ]
            )
        );
    }
    if r.success {
        Status::Success
    } else {
        Status::Failed
    }
}

fn monte_carlo(
    aircraft: &Aircraft,
    mission: &Mission,
    gains: &Gains,
    n: usize,
    a: &FlyArgs,
) -> Status {
    let seed = a.seed.unwrap_or(1);
    let shard = match a.shard.as_deref().map(Shard::parse).transpose() {
        Ok(s) => s,
        Err(e) => return unusable(e),
    };
    let runs = shard.map_or(0..n, |s| s.runs(n));
    let records = fly_runs(aircraft, mission, gains, seed, runs.clone());
    let Some(s) = shard else {
        let c = campaign_summary(&records);
        return print_campaign(&c, a.json);
    };
    let file = ShardFile {
        format: SHARD_FORMAT.into(),
        version: SHARD_VERSION,
        campaign: campaign_id(aircraft, mission, gains, n, seed),
        runs_total: n,
        seed,
        shard: s.k,
        shards: s.m,
        runs: records,
    };
    let c = campaign_summary(&file.runs);
    if a.json {
        print_json(&file);
    } else {
        println!(
            "shard {}/{}: runs {}..{} of {n} (merge the shards' --json with mavid merge)",
            s.k, s.m, runs.start, runs.end
        );
        print_campaign(&c, false);
    }
    campaign_status(&c)
}

/// Prints a campaign's summary (JSON or a table) and returns its status.
pub fn print_campaign(c: &CampaignSummary, json: bool) -> Status {
    if json {
        print_json(c);
    } else {
        print!(
            "{}",
            table(
                &["quantity", "value"],
                &[
                    vec![
                        "success rate".into(),
                        format!(
                            "{}/{} ({:.1} %)",
                            c.successes,
                            c.runs,
                            100.0 * c.success_rate
                        )
                    ],
                    vec!["crashes".into(), c.crashes.to_string()],
                    vec!["untrimmable".into(), c.untrimmable.to_string()],
                    vec![
                        "miss distance, closest approach per pass (m)".into(),
                        c.miss_distance.human()
                    ],
                    vec![
                        "largest cross-track error per leg (m)".into(),
                        c.cross_track.human()
                    ],
                    vec![
                        "RMS distance from the path per run (m)".into(),
                        c.cross_track_rms_m.human()
                    ],
                    vec![
                        "largest distance from the path per run (m)".into(),
                        c.cross_track_max_m.human()
                    ],
                    vec![
                        "largest altitude reference error per run (m)".into(),
                        c.max_altitude_reference_error_m.human()
                    ],
                ]
            )
        );
    }
    campaign_status(c)
}

/// Success when every run flew every lap without a crash.
fn campaign_status(c: &CampaignSummary) -> Status {
    if c.successes == c.runs {
        Status::Success
    } else {
        Status::Failed
    }
}
