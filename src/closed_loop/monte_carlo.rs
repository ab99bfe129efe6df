//! Monte Carlo campaigns that split across machines: run `i` of a campaign of `n` flies the
//! case [`dispersed`] draws from [`run_seed`]`(seed, i)`, so any slice of the runs, on any
//! machine and thread count, flies exactly the runs the whole campaign would. A shard (the
//! K-th of M contiguous slices, 1-based as Slurm's `--array=1-M`) records each run's figures
//! ([`RunRecord`]); [`merge`] pools the shards' records into the [`CampaignSummary`] the whole
//! campaign gives, every figure equal bit for bit (the pooled quantiles are order statistics,
//! and JSON carries shortest round-trip floats).

use super::campaign::{campaign_summary, dispersed, CampaignSummary};
use super::{fly, FlightResult, Gains, Mission};
use crate::dynamics::Plant;
use crate::environment::Atmosphere;
use crate::model::Aircraft;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::ops::Range;

/// The `format` of a shard file.
pub const SHARD_FORMAT: &str = "mavid-fly-shard";
/// The shard file's version.
pub const SHARD_VERSION: u32 = 1;

/// The dispersion seed of run `index` of a campaign with master seed `seed`.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(index as u64)
}

/// What a campaign's summary needs of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The run's index in the campaign (0-based).
    pub index: usize,
    /// Why the run could not fly (its dispersed aircraft did not trim); None when it flew.
    pub error: Option<String>,
    /// Every lap flown without a crash.
    pub success: bool,
    /// The flight ended in the ground.
    pub crashed: bool,
    /// Closest approach to each waypoint per pass (m; finite values only).
    pub miss_distances: Vec<f64>,
    /// Distance at which each waypoint was captured (m; finite values only).
    pub capture_distances: Vec<f64>,
    /// Largest cross-track error of each leg (m; finite values only).
    pub cross_track_max: Vec<f64>,
    /// RMS distance from the mission's path over the flight (m;
    /// [`FlightResult::cross_track_path_rms`]); None when the run did not fly (or, in a
    /// shard written without it, is not recorded).
    #[serde(default)]
    pub cross_track_rms_m: Option<f64>,
    /// Largest distance from the mission's path over the flight (m); None as above.
    #[serde(default)]
    pub cross_track_max_m: Option<f64>,
    /// Largest |h - altitude reference| over the flight (m;
    /// [`FlightResult::max_altitude_reference_error`]); None as above.
    #[serde(default)]
    pub max_altitude_reference_error_m: Option<f64>,
}

impl RunRecord {
    /// The record of run `index` that ended as `r`. Non-finite distances are left out, as the
    /// summary's quantiles leave them out.
    pub fn of(index: usize, r: &Result<FlightResult, String>) -> RunRecord {
        let finite = |v: &[f64]| v.iter().copied().filter(|x| x.is_finite()).collect();
        let one = |x: f64| Some(x).filter(|x| x.is_finite());
        match r {
            Ok(f) => RunRecord {
                index,
                error: None,
                success: f.success,
                crashed: f.crashed,
                miss_distances: finite(&f.miss_distances),
                capture_distances: finite(&f.capture_distances),
                cross_track_max: finite(&f.cross_track_max),
                cross_track_rms_m: one(f.cross_track_path_rms),
                cross_track_max_m: one(f.cross_track_path_max),
                max_altitude_reference_error_m: one(f.max_altitude_reference_error),
            },
            Err(e) => RunRecord {
                index,
                error: Some(e.clone()),
                success: false,
                crashed: false,
                miss_distances: Vec::new(),
                capture_distances: Vec::new(),
                cross_track_max: Vec::new(),
                cross_track_rms_m: None,
                cross_track_max_m: None,
                max_altitude_reference_error_m: None,
            },
        }
    }
}

/// One slice of a campaign: the `k`-th of `m` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, 1..=m.
    pub k: usize,
    /// How many slices.
    pub m: usize,
}

impl Shard {
    /// Parses "K/M" (1 <= K <= M).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad =
            || format!("--shard {s:?}: expected K/M with 1 <= K <= M (as Slurm's --array=1-M)");
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let (k, m) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            m.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if k == 0 || k > m {
            return Err(bad());
        }
        Ok(Shard { k, m })
    }

    /// The runs of this slice in a campaign of `n`: [(k-1) n / m, k n / m).
    pub fn runs(&self, n: usize) -> Range<usize> {
        let at = |j: usize| (j as u128 * n as u128 / self.m as u128) as usize;
        at(self.k - 1)..at(self.k)
    }
}

/// The identity of a campaign: sha256 of the aircraft, mission and gains flown, the run count
/// and the master seed; shards merge only when theirs agree.
pub fn campaign_id(a: &Aircraft, m: &Mission, g: &Gains, n: usize, seed: u64) -> String {
    let text = format!(
        "{}\n{m:?}\n{g:?}\n{n}\n{seed}",
        crate::model::content_hash(a)
    );
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Flies the runs `runs` of the campaign of `aircraft` on `mission` with `gains` and master seed
/// `seed`, in parallel, reporting each finished run ([`crate::progress`]). The records come in
/// index order whatever the thread count.
pub fn fly_runs(
    aircraft: &Aircraft,
    mission: &Mission,
    gains: &Gains,
    seed: u64,
    runs: Range<usize>,
) -> Vec<RunRecord> {
    let task = crate::progress::Task::new("Monte Carlo flights", Some(runs.len() as u64));
    runs.into_par_iter()
        .map(|i| {
            let (a, m, o) = dispersed(aircraft, mission, run_seed(seed, i));
            let plant = Plant::new(&a, Atmosphere::Standard1976);
            let r = fly(&a, &plant, &m, gains, &o);
            task.inc();
            RunRecord::of(i, &r)
        })
        .collect()
}

/// What `mavid fly --monte-carlo N --shard K/M --json` prints: the slice and its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// [`SHARD_FORMAT`].
    pub format: String,
    /// [`SHARD_VERSION`].
    pub version: u32,
    /// [`campaign_id`] of the campaign the slice belongs to.
    pub campaign: String,
    /// Runs in the whole campaign.
    pub runs_total: usize,
    /// Master seed.
    pub seed: u64,
    /// This slice, 1-based.
    pub shard: usize,
    /// Slices in all.
    pub shards: usize,
    /// The slice's runs, in index order.
    pub runs: Vec<RunRecord>,
}

/// Pools the shard files `files` (each with the name its errors use) into the whole
/// campaign's summary: every slice 1..=M exactly once, of one campaign, each holding exactly
/// its runs; otherwise an error naming the file and what is wrong.
pub fn merge(files: &[(String, ShardFile)]) -> Result<CampaignSummary, String> {
    let Some((first_name, first)) = files.first() else {
        return Err("no shard file given".into());
    };
    let mut seen = vec![None::<&str>; first.shards];
    let mut runs = Vec::with_capacity(first.runs_total);
    for (name, f) in files {
        check_shard(name, f, first_name, first)?;
        if let Some(other) = seen[f.shard - 1] {
            return Err(format!(
                "{name}: shard {}/{} is also in {other}",
                f.shard, f.shards
            ));
        }
        seen[f.shard - 1] = Some(name);
        runs.extend(f.runs.iter().cloned());
    }
    let missing: Vec<String> = (1..=first.shards)
        .filter(|k| seen[k - 1].is_none())
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "shard(s) {} of {} missing",
            missing.join(", "),
            first.shards
        ));
    }
    runs.sort_by_key(|r| r.index);
    Ok(campaign_summary(&runs))
}

/// Whether shard file `f` (named `name`) is a well-formed slice of the campaign of `first`.
fn check_shard(
    name: &str,
    f: &ShardFile,
    first_name: &str,
    first: &ShardFile,
) -> Result<(), String> {
    if f.format != SHARD_FORMAT || f.version != SHARD_VERSION {
        return Err(format!(
            "{name}: not a shard file (format {:?} version {}, expected {SHARD_FORMAT:?} version {SHARD_VERSION})",
            f.format, f.version
        ));
    }
    if (f.campaign.as_str(), f.runs_total, f.seed, f.shards)
        != (
            first.campaign.as_str(),
            first.runs_total,
            first.seed,
            first.shards,
        )
    {
        return Err(format!(
            "{name}: another campaign than {first_name}'s (aircraft, mission, gains, runs {} vs {}, seed {} vs {}, shards {} vs {})",
            f.runs_total, first.runs_total, f.seed, first.seed, f.shards, first.shards
        ));
    }
    if f.shard == 0 || f.shard > f.shards {
        return Err(format!("{name}: shard {} of {}", f.shard, f.shards));
    }
    let want = Shard {
        k: f.shard,
        m: f.shards,
    }
    .runs(f.runs_total);
    let indices: Vec<usize> = f.runs.iter().map(|r| r.index).collect();
    if indices != want.clone().collect::<Vec<_>>() {
        return Err(format!(
            "{name}: shard {}/{} must hold runs {}..{} in order, holds {} run(s)",
            f.shard,
            f.shards,
            want.start,
            want.end,
            indices.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_runs_without_gap_or_overlap() {
        for (n, m) in [(10, 3), (3, 5), (100_000, 7), (1, 1)] {
            let mut next = 0;
            for k in 1..=m {
                let r = Shard { k, m }.runs(n);
                assert_eq!(r.start, next, "n {n} m {m} k {k}");
                next = r.end;
            }
            assert_eq!(next, n);
        }
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { k: 2, m: 4 });
        for bad in ["0/4", "5/4", "2", "a/b", "2/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
